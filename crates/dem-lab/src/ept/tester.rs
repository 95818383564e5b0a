//! The tester around a particle set (the pedestal, the die and the top platen as walls of a
//! [`Simulation`]: the trial tester of [`super::plan`]), its geometry, and the recorded rows
//! of a run.

use super::locate::{at_key, KeyError};
use super::material::EptMaterial;
use crate::rig::declare_materials;
use dem_core::clump::ClumpTemplate;
use dem_core::{Domain, Particles, Simulation, SimulationBuilder, UnitQuaternion, Vec3};
use dem_geometry::SizeDistribution;
use dem_geometry::{CylinderSide, CylinderWall, PlatenWall};
use dem_io::scenario::insertion::shape::ClumpKind;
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

/// The clumps of a material with a `shape` (see [`super::program`](mod@super::program)): the
/// validated shape and the per-size constants every count and reading is made from. Lengths
/// scale with the member size radius r = d/2 of the distribution, masses and volumes with r³.
#[derive(Clone, Debug)]
pub(crate) struct Clumps {
    /// The validated shape and mass mode.
    pub kind: ClumpKind,
    /// Clump mass over r³ in the material's mass mode (kg/m³).
    pub mass_r3: f64,
    /// Union volume (the overlaps counted once) over r³ (−), whatever the mass mode.
    pub volume_r3: f64,
    /// Mean member size radius r̄ of the distribution (m).
    pub r_mean: f64,
    /// Mean r³ of the distribution (m³).
    pub r3_mean: f64,
}

impl Clumps {
    /// The clumps of `m`, `None` for spheres; errors name the key.
    pub(crate) fn of(m: &EptMaterial) -> Result<Option<Self>, KeyError> {
        let Some(kind) = m.particles.clump()? else {
            return Ok(None);
        };
        let rho = m.particles.density;
        let bad = |e: dem_core::clump::ClumpError| KeyError::new(at_key(&["particles", "shape"]), format!("particles.shape: {e}"));
        let t = kind.shape.template(1.0, rho, kind.mode).map_err(bad)?;
        let exact = kind.shape.template(1.0, rho, dem_core::clump::MassMode::Exact).map_err(bad)?;
        let d = &m.particles.distribution;
        super::program::template_size(d).map_err(|e| KeyError::new(at_key(&["particles", "distribution"]), e))?;
        let r_mean = d.mean_radius();
        Ok(Some(Self {
            mass_r3: t.mass(),
            volume_r3: exact.volume(),
            r_mean,
            r3_mean: d.mean_volume() / (4.0 / 3.0 * PI),
            kind,
        }))
    }

    /// Union volume over clump mass (m³/kg): the solid volume of a given clump mass.
    pub(crate) fn volume_per_mass(&self) -> f64 {
        self.volume_r3 / self.mass_r3
    }

    /// The expected mass of `n` clumps (kg): n M(r) for one size, n ⟨M⟩ otherwise.
    pub(crate) fn expected_mass(&self, m: &EptMaterial, n: usize) -> f64 {
        match &m.particles.distribution {
            SizeDistribution::Constant { radius } => match self.template(m, *radius) {
                Ok(t) => n as f64 * t.mass(),
                Err(_) => n as f64 * self.mass_r3 * self.r3_mean,
            },
            _ => n as f64 * self.mass_r3 * self.r3_mean,
        }
    }

    /// The clump of member size radius `r` (m) of material `m`.
    pub(crate) fn template(&self, m: &EptMaterial, r: f64) -> anyhow::Result<ClumpTemplate> {
        self.kind
            .shape
            .template(r, m.particles.density, self.kind.mode)
            .map_err(|e| anyhow::anyhow!("ept: the clump of member radius {r:e} m: {e}"))
    }

    /// The geometry of `n` clumps: the loose fill height from their **bounding spheres**
    /// (radius: the max reach), the volume the placement fills at `fill_solid_fraction`, so the
    /// clumps' own solid fraction before settling is `fill_solid_fraction` × M/(ρ V_bound)
    /// (0.5 for paired spheres of AR 1.5); the mean member diameter; the mean clump mass.
    pub(crate) fn geometry(&self, m: &EptMaterial, n: usize) -> Geometry {
        let radius = 0.5 * m.test.die_diameter;
        let area = PI * radius * radius;
        let v_bound = n as f64 * 4.0 / 3.0 * PI * self.kind.reach.powi(3) * self.r3_mean;
        Geometry {
            radius,
            fill_height: v_bound / (m.test.fill_solid_fraction * area),
            d_mean: 2.0 * self.r_mean,
            m_mean: self.mass_r3 * self.r3_mean,
        }
    }
}

/// Builds the tester around `particles` (walls: pedestal, die, top platen at `platen_z`) and,
/// when `clump` is given, one clump of that template at rest at its centre of mass (m).
pub(crate) fn build_with(
    m: &EptMaterial,
    g: &Geometry,
    particles: Particles,
    platen_z: f64,
    clump: Option<(&ClumpTemplate, Vec3)>,
) -> anyhow::Result<Simulation> {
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
    if let Some((t, x)) = clump {
        b.add_clump(t, 0, x, UnitQuaternion::identity(), Vec3::zeros(), Vec3::zeros());
    }
    if let Some(dt) = m.test.dt {
        b.dt(dt);
    }
    b.skin(m.test.skin.unwrap_or(0.1 * g.d_mean));
    b.build()
}
