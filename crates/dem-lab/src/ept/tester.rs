//! The tester around a particle set: the pedestal, the die and the top platen as walls of a
//! [`Simulation`], the stresses they measure, and the recorded rows of a run.

use super::material::{EptMaterial, WallSpec};
use anyhow::Context;
use dem_core::{ContactLawConfig, Domain, Material, Particles, Simulation, SimulationBuilder, Vec3};
use dem_geometry::{CylinderSide, CylinderWall, Motion, PlatenWall};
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

/// Wall indices of the tester.
// Wall 0 is the pedestal (a disc under the sample, radius of the die).
pub(crate) const DIE: usize = 1;
pub(crate) const PLATEN: usize = 2;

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

pub(crate) fn clone_law(l: &dyn ContactLawConfig) -> anyhow::Result<Box<dyn ContactLawConfig>> {
    // typetag configs are serde values: a round trip through TOML clones them.
    let t = toml::to_string(l).context("law")?;
    toml::from_str(&t).context("law")
}

/// Builds the tester around `particles` (walls: pedestal, die, top platen).
pub(crate) fn build(m: &EptMaterial, g: &Geometry, particles: Particles, platen_z: f64) -> anyhow::Result<Simulation> {
    let r = g.radius;
    let top = g.fill_height + 4.0 * g.d_mean;
    let domain = Domain::new(
        Vec3::new(-r - 2.0 * g.d_mean, -r - 2.0 * g.d_mean, -top - 2.0 * g.d_mean),
        Vec3::new(r + 2.0 * g.d_mean, r + 2.0 * g.d_mean, top + 2.0 * g.d_mean),
        [false; 3],
    );
    let mut b = SimulationBuilder::new(domain);
    let p = &m.particles;
    b.material(Material::new("powder", p.density, p.youngs_modulus, p.poisson_ratio));
    let w = m.walls.clone().unwrap_or(WallSpec {
        youngs_modulus: f64::INFINITY,
        poisson_ratio: 0.3,
    });
    b.material(Material::new("platen", 7800.0, w.youngs_modulus, w.poisson_ratio));
    b.material(Material::new("die", 7800.0, w.youngs_modulus, w.poisson_ratio));
    b.interaction("powder", "powder", clone_law(m.law.as_ref())?);
    b.interaction("powder", "platen", clone_law(m.platen_law.as_deref().unwrap_or(m.law.as_ref()))?);
    b.interaction("powder", "die", clone_law(m.die_law.as_deref().unwrap_or(m.law.as_ref()))?);
    b.wall(Box::new(PlatenWall::disc(Vec3::zeros(), Vec3::z(), r, 1)?));
    let die_len = g.fill_height + 2.0 * g.d_mean;
    b.wall(Box::new(CylinderWall::new(
        Vec3::new(0.0, 0.0, -0.5 * g.d_mean),
        Vec3::z(),
        r,
        die_len,
        CylinderSide::Inside,
        2,
    )?));
    b.wall(Box::new(PlatenWall::disc(Vec3::new(0.0, 0.0, platen_z), -Vec3::z(), r, 1)?));
    b.set_particles(particles).gravity(Vec3::new(0.0, 0.0, -m.test.gravity));
    if let Some(dt) = m.test.dt {
        b.dt(dt);
    }
    b.skin(m.test.skin.unwrap_or(0.1 * g.d_mean));
    b.build()
}

pub(crate) fn platen_mut(sim: &mut Simulation) -> anyhow::Result<&mut PlatenWall> {
    sim.walls[PLATEN]
        .as_any_mut()
        .and_then(|a| a.downcast_mut::<PlatenWall>())
        .context("ept: the top platen is not a platen wall")
}

pub(crate) fn die_mut(sim: &mut Simulation) -> anyhow::Result<&mut CylinderWall> {
    sim.walls[DIE]
        .as_any_mut()
        .and_then(|a| a.downcast_mut::<CylinderWall>())
        .context("ept: the die is not a cylinder wall")
}

pub(crate) fn set_motion(kin: &mut dem_geometry::Kinematics, motion: Motion) {
    kin.motion = motion;
}

/// Platen height above the pedestal (m).
pub(crate) fn platen_height(sim: &mut Simulation) -> anyhow::Result<f64> {
    Ok(platen_mut(sim)?.current_centre().z)
}

/// Compressive stress on the top platen (Pa).
pub(crate) fn platen_stress(sim: &Simulation, area: f64) -> f64 {
    dem_geometry::normal_stress(&sim.wall_loads[PLATEN], &(-Vec3::z()), area)
}

/// Radial stress on the die (Pa) over the wetted height `h`: Σ of the outward radial force of
/// each die contact divided by 2πRh.
pub(crate) fn die_stress(sim: &Simulation, radius: f64, h: f64) -> f64 {
    let mut f = 0.0;
    for (w, k, force, _) in sim.wall_contact_forces() {
        if w as usize == DIE {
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

/// Mean height of the top 5 % of (z + r) (m).
pub(crate) fn surface_height(p: &Particles) -> f64 {
    let mut tops: Vec<f64> = (0..p.len()).map(|k| p.pos[k].z + p.radius[k]).collect();
    tops.sort_by(|a, b| b.total_cmp(a));
    let n = (tops.len() / 20).max(1);
    tops[..n].iter().sum::<f64>() / n as f64
}

pub(crate) struct Recorder<'a> {
    pub rows: Vec<Row>,
    pub g: &'a Geometry,
    pub every: u64,
}

impl Recorder<'_> {
    pub(crate) fn record(&mut self, sim: &mut Simulation, stage: &'static str, h_ref: f64) -> anyhow::Result<Row> {
        let h = platen_height(sim)?;
        let sv = platen_stress(sim, self.g.area);
        let sh = die_stress(sim, self.g.radius, h);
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
