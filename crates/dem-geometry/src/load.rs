//! Wall loads as time series: force, torque and the normal stress over a stated area.
//!
//! Sign convention: [`WallLoad::force`] is the total force the particles exert **on** the wall
//! (N). For a wall with unit normal `n` pointing towards the particles, the compressive normal
//! stress is `σ = −force · n / area` (Pa), positive when the particles push against the wall.

use dem_core::wall::WallLoad;
use dem_core::{Simulation, Vec3};

/// Compressive normal stress (Pa) of `load` on a wall with unit `normal` towards the particles
/// over `area` (m²): `−load.force · normal / area`; positive in compression.
pub fn normal_stress(load: &WallLoad, normal: &Vec3, area: f64) -> f64 {
    -load.force.dot(normal) / area
}

/// Time series of one wall's load: time (s), force (N) and torque (N·m) on the wall, and
/// compressive normal stress (Pa) over `area` with the fixed unit `normal` towards the
/// particles.
#[derive(Clone, Debug, Default)]
pub struct WallSeries {
    /// Index of the wall in `Simulation::walls`.
    pub wall: usize,
    /// Unit normal towards the particles used for the stress.
    pub normal: Vec3,
    /// Area for the stress (m²).
    pub area: f64,
    /// Sample times (s).
    pub time: Vec<f64>,
    /// Force on the wall (N).
    pub force: Vec<Vec3>,
    /// Torque on the wall about its reference point (N·m).
    pub torque: Vec<Vec3>,
    /// Compressive normal stress (Pa).
    pub stress: Vec<f64>,
}

impl WallSeries {
    /// A recorder for wall `wall`; `normal` is normalised, `area` must be > 0 (m²).
    pub fn new(wall: usize, normal: Vec3, area: f64) -> anyhow::Result<Self> {
        if !(area > 0.0 && area.is_finite()) {
            anyhow::bail!("wall series: `area` = {area} m²; allowed: a finite value > 0");
        }
        let l = normal.norm();
        if !(l > 0.0 && l.is_finite()) {
            anyhow::bail!("wall series: `normal` = {normal:?}; allowed: a non-zero finite vector");
        }
        Ok(Self {
            wall,
            normal: normal / l,
            area,
            ..Default::default()
        })
    }

    /// Appends the current load of the wall (the last force pass) at the simulation time.
    pub fn record(&mut self, sim: &Simulation) -> anyhow::Result<()> {
        let l = sim
            .wall_loads
            .get(self.wall)
            .ok_or_else(|| anyhow::anyhow!("wall series: wall index {} out of range (0..{})", self.wall, sim.wall_loads.len()))?;
        self.time.push(sim.time);
        self.force.push(l.force);
        self.torque.push(l.torque);
        self.stress.push(normal_stress(l, &self.normal, self.area));
        Ok(())
    }

    /// Mean and largest absolute deviation from `target` of the stress samples with
    /// `time ≥ t0` (Pa); `None` when there is none.
    pub fn stress_stats(&self, t0: f64, target: f64) -> Option<(f64, f64)> {
        let v: Vec<f64> = self
            .time
            .iter()
            .zip(&self.stress)
            .filter(|(t, _)| **t >= t0)
            .map(|(_, s)| *s)
            .collect();
        if v.is_empty() {
            return None;
        }
        let mean = v.iter().sum::<f64>() / v.len() as f64;
        let dev = v.iter().map(|s| (s - target).abs()).fold(0.0, f64::max);
        Some((mean, dev))
    }

    /// The series as CSV text: `time,fx,fy,fz,tx,ty,tz,stress`.
    pub fn to_csv(&self) -> String {
        let mut s = String::from("time,fx,fy,fz,tx,ty,tz,stress\n");
        for k in 0..self.time.len() {
            let (f, t) = (self.force[k], self.torque[k]);
            s += &format!(
                "{},{},{},{},{},{},{},{}\n",
                self.time[k], f.x, f.y, f.z, t.x, t.y, t.z, self.stress[k]
            );
        }
        s
    }
}
