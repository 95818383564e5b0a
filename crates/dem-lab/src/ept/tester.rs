//! The tester around a particle set: the pedestal, the die and the top platen as walls of a
//! [`Simulation`], the stresses they measure, and the recorded rows of a run.

use super::material::EptMaterial;
use crate::rig::{declare_materials, top_stress};
use dem_core::{Domain, Particles, Simulation, SimulationBuilder, Vec3, WallId};
use dem_geometry::{CylinderSide, CylinderWall, PlatenWall};
use serde::Serialize;
use std::f64::consts::PI;

/// One recorded row of a run.
#[derive(Clone, Debug, Serialize)]
pub struct Row {
    /// Stage name: fill, consolidation, hold, unloading, die_removal, relax, unconfined.
    pub stage: &'static str,
    /// Time (s).
    pub time: f64,
    /// Platen height above the pedestal (m).
    pub height: f64,
    /// Axial strain of the stage's reference: (h₀ − h)/h₀ in confined stages, (h_u − h)/h_u in
    /// the unconfined stage (−).
    pub strain: f64,
    /// Platen stress σ_v (Pa).
    pub sigma_v: f64,
    /// Die radial stress σ_h (Pa).
    pub sigma_h: f64,
    /// Porosity 1 − V_s/(A h) (−).
    pub porosity: f64,
    /// Mean particle-particle contacts per particle (−).
    pub coordination: f64,
    /// Kinetic energy (J).
    pub kinetic_energy: f64,
}

/// The walls of a tester, as [`build`] added them: wall 0 is the pedestal (a disc under the
/// sample, radius of the die), then the die and the top platen.
#[derive(Clone, Copy, Debug)]
pub(crate) struct TesterWalls {
    pub die: WallId<CylinderWall>,
    pub platen: WallId<PlatenWall>,
}

/// Geometry derived from the material: die radius, fill region, particle means.
pub(crate) struct Geometry {
    pub radius: f64,
    pub area: f64,
    pub fill_height: f64,
    pub d_mean: f64,
    pub m_mean: f64,
    pub v_solid: f64,
}

pub(crate) fn geometry(m: &EptMaterial, radii: &[f64]) -> Geometry {
    let v_solid: f64 = radii.iter().map(|r| 4.0 / 3.0 * PI * r * r * r).sum();
    geometry_of(m, radii.len(), radii.iter().sum::<f64>(), v_solid)
}

/// The geometry of `n` particles whose radii sum to `sum_r` (m) and volumes to `v_solid` (m³).
pub(crate) fn geometry_of(m: &EptMaterial, n: usize, sum_r: f64, v_solid: f64) -> Geometry {
    let radius = 0.5 * m.test.die_diameter;
    let area = PI * radius * radius;
    let n = n as f64;
    Geometry {
        radius,
        area,
        fill_height: v_solid / (m.test.fill_solid_fraction * area),
        d_mean: 2.0 * sum_r / n,
        m_mean: v_solid * m.particles.density / n,
        v_solid,
    }
}

/// Builds the tester around `particles` (walls: pedestal, die, top platen at `platen_z`).
pub(crate) fn build(m: &EptMaterial, g: &Geometry, particles: Particles, platen_z: f64) -> anyhow::Result<(Simulation, TesterWalls)> {
    let r = g.radius;
    let top = g.fill_height + 4.0 * g.d_mean;
    let domain = Domain::new(
        Vec3::new(-r - 2.0 * g.d_mean, -r - 2.0 * g.d_mean, -top - 2.0 * g.d_mean),
        Vec3::new(r + 2.0 * g.d_mean, r + 2.0 * g.d_mean, top + 2.0 * g.d_mean),
        [false; 3],
    );
    let mut b = SimulationBuilder::new(domain);
    declare_materials(&mut b, m, "die")?;
    b.add_wall(PlatenWall::disc(Vec3::zeros(), Vec3::z(), r, 1)?);
    let die_len = g.fill_height + 2.0 * g.d_mean;
    let die = b.add_wall(CylinderWall::new(
        Vec3::new(0.0, 0.0, -0.5 * g.d_mean),
        Vec3::z(),
        r,
        die_len,
        CylinderSide::Inside,
        2,
    )?);
    let platen = b.add_wall(PlatenWall::disc(Vec3::new(0.0, 0.0, platen_z), -Vec3::z(), r, 1)?);
    b.set_particles(particles).gravity(Vec3::new(0.0, 0.0, -m.test.gravity));
    if let Some(dt) = m.test.dt {
        b.dt(dt);
    }
    b.skin(m.test.skin.unwrap_or(0.1 * g.d_mean));
    Ok((b.build()?, TesterWalls { die, platen }))
}

/// Platen height above the pedestal (m).
pub(crate) fn platen_height(sim: &Simulation, w: &TesterWalls) -> anyhow::Result<f64> {
    Ok(sim.wall(w.platen)?.current_centre().z)
}

/// Compressive stress on the top platen (Pa).
pub(crate) fn platen_stress(sim: &Simulation, w: &TesterWalls, area: f64) -> f64 {
    top_stress(sim, w.platen, area)
}

/// Radial stress on the die (Pa) over the wetted height `h`: Σ of the outward radial force of
/// each die contact divided by 2πRh.
pub(crate) fn die_stress(sim: &Simulation, walls: &TesterWalls, radius: f64, h: f64) -> f64 {
    let mut f = 0.0;
    for (w, k, force, _) in sim.wall_contact_forces() {
        if w as usize == walls.die.index() {
            let x = sim.particles.pos[k as usize];
            let rho = (x.x * x.x + x.y * x.y).sqrt();
            if rho > 0.0 {
                // force on the particle points inwards; the wall feels the opposite
                f -= (force.x * x.x + force.y * x.y) / rho;
            }
        }
    }
    f / (2.0 * PI * radius * h.max(1e-300))
}

pub(crate) struct Recorder<'a> {
    pub rows: Vec<Row>,
    pub g: &'a Geometry,
    pub walls: TesterWalls,
    pub every: u64,
}

impl Recorder<'_> {
    pub(crate) fn record(&mut self, sim: &Simulation, stage: &'static str, h_ref: f64) -> anyhow::Result<Row> {
        let h = platen_height(sim, &self.walls)?;
        let sv = platen_stress(sim, &self.walls, self.g.area);
        let sh = die_stress(sim, &self.walls, self.g.radius, h);
        let row = Row {
            stage,
            time: sim.time,
            height: h,
            strain: (h_ref - h) / h_ref,
            sigma_v: sv,
            sigma_h: sh,
            porosity: 1.0 - self.g.v_solid / (self.g.area * h),
            coordination: sim.coordination(),
            kinetic_energy: sim.particles.kinetic_energy(),
        };
        self.rows.push(row.clone());
        Ok(row)
    }
}
