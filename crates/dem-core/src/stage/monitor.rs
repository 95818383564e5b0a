//! Stage monitors: quantities sampled after every step of a stage and summarised into
//! readings when it ends (`[[stage]] monitor = [{ name = "drag", quantity = "wall_fx", wall =
//! "blade" }]`): the mean, standard deviation, minimum and maximum over the stage's steps and
//! the time integral, as readings `drag_mean`, `drag_std`, `drag_min`, `drag_max` and
//! `drag_integral` (unit × s), and `drag_slope`: the least-squares slope of the quantity
//! against the wall's travel along its normal since the stage started (unit per m) for a
//! monitor with a `wall` (a mesh wall without `normal`: against its distance from where it
//! started), against the time since the stage started (unit per s) otherwise — a
//! bed's loading stiffness dσ/dz from a `wall_stress` monitor, to tune a servo with. With
//! `window = N` the slope is taken over the last N samples only (a local tangent).
//!
//! Quantities: those of [`RecordReading`] (`wall_fx`, `wall_stress`, `particle_y`, ...), and
//! `wall_power` (W): the power the wall delivers to the particles, −F·v, with F the force of
//! the particles on the wall and v its reference point's displacement in the step over the
//! step (translation only), so that `_integral` is the work done on the particles (J).
//!
//! Sampling is serial, after each step's force pass; the mean is over steps (equal weights,
//! as the time step is constant within a stage unless `set_dt` changes it at its start); the
//! standard deviation is the population one, from Welford's update (no cancellation).

use super::{RecordReading, WallProbe};
use crate::{Simulation, Vec3};
use anyhow::{bail, Context};
use serde::{Deserialize, Serialize};

/// One monitor of a stage (see the module docs). The keys are those of
/// [`RecordReading`]; `name` prefixes the five readings.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(transparent)]
pub struct Monitor(pub RecordReading);

/// Running summary of one monitor: `[n, mean, m2, min, max, integral, px, py, pz, t, mx, m2x,
/// cxy, sx, sy, sz]` as a checkpoint vector (`p` is the wall's reference point after the last
/// sample, `wall_power` only; `t` the time since the stage started; `mx`, `m2x`, `cxy` the
/// running mean and sums for the slope against `x`, the travel or the time; `s` the wall's
/// reference point at the start).
#[derive(Clone, Debug, PartialEq)]
pub struct MonitorState {
    n: f64,
    mean: f64,
    m2: f64,
    min: f64,
    max: f64,
    integral: f64,
    prev: Vec3,
    t: f64,
    mx: f64,
    m2x: f64,
    cxy: f64,
    start: Vec3,
    /// The last `window` samples (x, value), oldest first, when the monitor has a window.
    recent: std::collections::VecDeque<(f64, f64)>,
}

impl Monitor {
    fn power(&self) -> bool {
        self.0.quantity == "wall_power"
    }

    /// Checks the monitor against the simulation (names, wall, particle id).
    pub fn check(&self, sim: &Simulation) -> anyhow::Result<()> {
        if self.0.name.trim().is_empty() {
            bail!("key `name`: empty; allowed: a non-empty name, the prefix of the readings");
        }
        if self.0.window == Some(0) {
            bail!("key `window` = 0; allowed: at least 1 sample (or leave it out: the slope over the whole stage)");
        }
        if self.power() {
            return self.position(sim).map(|_| ());
        }
        self.0.value(sim).map(|_| ()).map_err(|e| {
            if format!("{e:#}").contains("key `quantity`") {
                anyhow::anyhow!("{e:#}, \"wall_power\"")
            } else {
                e
            }
        })
    }

    /// The wall of a `wall_power` monitor.
    fn probe(&self) -> anyhow::Result<WallProbe> {
        let mut r = self.0.clone();
        r.quantity = "wall_x".into();
        r.probe()?.context("key `wall`: quantity `wall_power` needs the wall's name")
    }

    fn position(&self, sim: &Simulation) -> anyhow::Result<Vec3> {
        self.probe()?.position(sim)
    }

    /// The wall whose travel the slope is taken against (`None`: against time).
    fn travel_probe(&self) -> Option<WallProbe> {
        self.0.wall.as_ref().map(|w| WallProbe {
            wall: w.clone(),
            normal: self.0.normal,
            area: self.0.area,
        })
    }

    /// The state when the stage starts.
    pub fn start(&self, sim: &Simulation) -> anyhow::Result<MonitorState> {
        Ok(MonitorState {
            n: 0.0,
            mean: 0.0,
            m2: 0.0,
            min: f64::INFINITY,
            max: f64::NEG_INFINITY,
            integral: 0.0,
            prev: if self.power() { self.position(sim)? } else { Vec3::zeros() },
            t: 0.0,
            mx: 0.0,
            m2x: 0.0,
            cxy: 0.0,
            start: match self.travel_probe() {
                Some(p) => p.position(sim)?,
                None => Vec3::zeros(),
            },
            recent: Default::default(),
        })
    }

    /// Samples the quantity after a step of length `dt` (s).
    pub fn sample(&self, sim: &Simulation, st: &mut MonitorState, dt: f64) -> anyhow::Result<()> {
        let v = if self.power() {
            let probe = self.probe()?;
            let x = probe.position(sim)?;
            let f = sim.wall_loads.get(probe.index(sim)?).map(|l| l.force).unwrap_or_default();
            let p = -f.dot(&(x - st.prev)) / dt;
            st.prev = x;
            p
        } else {
            self.0.value(sim)?
        };
        st.t += dt;
        let x = match self.travel_probe() {
            Some(p) => {
                let d = p.position(sim)? - st.start;
                match p.normal_if_any(sim)? {
                    Some(n) => d.dot(&n),
                    // a wall with no single normal (a mesh): the distance from where it started
                    None => d.norm(),
                }
            }
            None => st.t,
        };
        st.n += 1.0;
        let d = v - st.mean;
        let dx = x - st.mx;
        st.mean += d / st.n;
        st.mx += dx / st.n;
        st.m2 += d * (v - st.mean);
        st.m2x += dx * (x - st.mx);
        st.cxy += dx * (v - st.mean);
        if let Some(w) = self.0.window {
            if st.recent.len() as u64 >= w {
                st.recent.pop_front();
            }
            st.recent.push_back((x, v));
        }
        st.min = st.min.min(v);
        st.max = st.max.max(v);
        st.integral += v * dt;
        Ok(())
    }

    /// The readings `(name_suffix, value)` at the end of the stage: the five statistics and,
    /// when the travel or time changed, the slope (none when no step was sampled).
    pub fn readings(&self, st: &MonitorState) -> Vec<(String, f64)> {
        if st.n == 0.0 {
            return Vec::new();
        }
        let n = &self.0.name;
        let mut v = vec![
            (format!("{n}_mean"), st.mean),
            (format!("{n}_std"), (st.m2 / st.n).max(0.0).sqrt()),
            (format!("{n}_min"), st.min),
            (format!("{n}_max"), st.max),
            (format!("{n}_integral"), st.integral),
        ];
        let (m2x, cxy) = match self.0.window {
            None => (st.m2x, st.cxy),
            Some(_) => {
                let k = st.recent.len() as f64;
                let mx = st.recent.iter().map(|s| s.0).sum::<f64>() / k;
                let my = st.recent.iter().map(|s| s.1).sum::<f64>() / k;
                st.recent
                    .iter()
                    .fold((0.0, 0.0), |a, s| (a.0 + (s.0 - mx) * (s.0 - mx), a.1 + (s.0 - mx) * (s.1 - my)))
            }
        };
        // no slope when x never changed (a wall at rest)
        if m2x > 0.0 {
            v.push((format!("{n}_slope"), cxy / m2x));
        }
        v
    }
}

impl MonitorState {
    /// The state as checkpoint words (16, then the windowed samples as pairs).
    pub fn to_vec(&self) -> Vec<f64> {
        vec![
            self.n,
            self.mean,
            self.m2,
            self.min,
            self.max,
            self.integral,
            self.prev.x,
            self.prev.y,
            self.prev.z,
            self.t,
            self.mx,
            self.m2x,
            self.cxy,
            self.start.x,
            self.start.y,
            self.start.z,
        ]
        .into_iter()
        .chain(self.recent.iter().flat_map(|s| [s.0, s.1]))
        .collect()
    }

    /// Restores what [`to_vec`](Self::to_vec) returned (also the 9 values of a checkpoint
    /// written before slopes existed: the slope then covers the samples after the resume).
    pub fn from_slice(s: &[f64]) -> anyhow::Result<Self> {
        if s.len() != 9 && (s.len() < 16 || !s.len().is_multiple_of(2)) {
            bail!("monitor checkpoint: {} values, expected 16 and two per windowed sample", s.len());
        }
        let e = |k: usize| s.get(k).copied().unwrap_or(0.0);
        Ok(Self {
            n: s[0],
            mean: s[1],
            m2: s[2],
            min: s[3],
            max: s[4],
            integral: s[5],
            prev: Vec3::new(s[6], s[7], s[8]),
            t: e(9),
            mx: e(10),
            m2x: e(11),
            cxy: e(12),
            start: Vec3::new(e(13), e(14), e(15)),
            recent: s.get(16..).unwrap_or(&[]).chunks_exact(2).map(|c| (c[0], c[1])).collect(),
        })
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use crate::{Domain, Material, SimulationBuilder};

    /// A monitor of `time` over four steps: the values dt, 2dt, 3dt, 4dt, so the mean is
    /// 2.5 dt, the population standard deviation √1.25 dt, the integral 10 dt²; the state
    /// round-trips through its checkpoint words.
    #[test]
    fn summary_of_the_time_over_four_steps() {
        let mut b = SimulationBuilder::new(Domain::new(Vec3::new(-1.0, -1.0, -1.0), Vec3::new(1.0, 1.0, 1.0), [false; 3]));
        let m = b.material(Material::new("m", 1000.0, 1e7, 0.3));
        b.particles_mut().push_sphere(0, Vec3::zeros(), 0.01, 1000.0, m);
        b.dt(1e-3);
        let mut sim = b.build().unwrap();
        let mon = Monitor(RecordReading {
            name: "t".into(),
            quantity: "time".into(),
            wall: None,
            normal: None,
            area: None,
            id: None,
            ids: None,
            axis: None,
            window: None,
        });
        mon.check(&sim).unwrap();
        let mut st = mon.start(&sim).unwrap();
        for _ in 0..4 {
            sim.step().unwrap();
            mon.sample(&sim, &mut st, sim.dt).unwrap();
        }
        let r: std::collections::BTreeMap<String, f64> = mon.readings(&st).into_iter().collect();
        let dt = 1e-3;
        assert!((r["t_mean"] - 2.5 * dt).abs() < 1e-15);
        assert!((r["t_std"] - 1.25f64.sqrt() * dt).abs() < 1e-15);
        assert!((r["t_min"] - dt).abs() < 1e-15 && (r["t_max"] - 4.0 * dt).abs() < 1e-15);
        assert!((r["t_integral"] - 10.0 * dt * dt).abs() < 1e-17);
        // the time against the time since the stage started: slope 1
        assert!((r["t_slope"] - 1.0).abs() < 1e-12, "slope {}", r["t_slope"]);
        assert_eq!(MonitorState::from_slice(&st.to_vec()).unwrap(), st);
        assert!(MonitorState::from_slice(&[1.0]).is_err());
    }
}
