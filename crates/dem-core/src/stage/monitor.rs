//! Stage monitors: quantities sampled after every step of a stage and summarised into
//! readings when it ends (`[[stage]] monitor = [{ name = "drag", quantity = "wall_fx", wall =
//! "blade" }]`): the mean, standard deviation, minimum and maximum over the stage's steps and
//! the time integral, as readings `drag_mean`, `drag_std`, `drag_min`, `drag_max` and
//! `drag_integral` (unit × s).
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

/// Running summary of one monitor: `[n, mean, m2, min, max, integral, px, py, pz]` as a
/// checkpoint vector (`p` is the wall's reference point after the last sample, `wall_power`
/// only).
#[derive(Clone, Debug, PartialEq)]
pub struct MonitorState {
    n: f64,
    mean: f64,
    m2: f64,
    min: f64,
    max: f64,
    integral: f64,
    prev: Vec3,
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
        st.n += 1.0;
        let d = v - st.mean;
        st.mean += d / st.n;
        st.m2 += d * (v - st.mean);
        st.min = st.min.min(v);
        st.max = st.max.max(v);
        st.integral += v * dt;
        Ok(())
    }

    /// The five readings `(name_suffix, value)` at the end of the stage (none when no step was
    /// sampled).
    pub fn readings(&self, st: &MonitorState) -> Vec<(String, f64)> {
        if st.n == 0.0 {
            return Vec::new();
        }
        let n = &self.0.name;
        vec![
            (format!("{n}_mean"), st.mean),
            (format!("{n}_std"), (st.m2 / st.n).max(0.0).sqrt()),
            (format!("{n}_min"), st.min),
            (format!("{n}_max"), st.max),
            (format!("{n}_integral"), st.integral),
        ]
    }
}

impl MonitorState {
    /// The state as checkpoint words.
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
        ]
    }

    /// Restores what [`to_vec`](Self::to_vec) returned.
    pub fn from_slice(s: &[f64]) -> anyhow::Result<Self> {
        if s.len() != 9 {
            bail!("monitor checkpoint: {} values, expected 9", s.len());
        }
        Ok(Self {
            n: s[0],
            mean: s[1],
            m2: s[2],
            min: s[3],
            max: s[4],
            integral: s[5],
            prev: Vec3::new(s[6], s[7], s[8]),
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
        assert_eq!(MonitorState::from_slice(&st.to_vec()).unwrap(), st);
        assert!(MonitorState::from_slice(&[1.0]).is_err());
    }
}
