//! The tester around a particle set (the pedestal, the die and the top platen as walls of a
//! [`Simulation`]: the trial tester of [`super::plan`]), its geometry, and the recorded rows
//! of a run.

use super::material::EptMaterial;
use crate::rig::declare_materials;
use dem_core::{Domain, Particles, Simulation, SimulationBuilder, Vec3};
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

/// Geometry derived from the material: die radius, fill region, particle means.
pub(crate) struct Geometry {
    pub radius: f64,
    pub fill_height: f64,
    pub d_mean: f64,
    pub m_mean: f64,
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
        fill_height: v_solid / (m.test.fill_solid_fraction * area),
        d_mean: 2.0 * sum_r / n,
        m_mean: v_solid * m.particles.density / n,
    }
}

/// Builds the tester around `particles` (walls: pedestal, die, top platen at `platen_z`).
pub(crate) fn build(m: &EptMaterial, g: &Geometry, particles: Particles, platen_z: f64) -> anyhow::Result<Simulation> {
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
    b.add_wall(CylinderWall::new(
        Vec3::new(0.0, 0.0, -0.5 * g.d_mean),
        Vec3::z(),
        r,
        die_len,
        CylinderSide::Inside,
        2,
    )?);
    b.add_wall(PlatenWall::disc(Vec3::new(0.0, 0.0, platen_z), -Vec3::z(), r, 1)?);
    b.set_particles(particles).gravity(Vec3::new(0.0, 0.0, -m.test.gravity));
    if let Some(dt) = m.test.dt {
        b.dt(dt);
    }
    b.skin(m.test.skin.unwrap_or(0.1 * g.d_mean));
    b.build()
}
