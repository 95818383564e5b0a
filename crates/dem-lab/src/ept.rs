//! The Edinburgh Powder Tester (EPT) uniaxial test, simulated (ept.md §5.1).
//!
//! One run, for one consolidation stress σc and one seed:
//!
//! 1. **fill**: `count` spheres inserted at random (no overlaps) into the die above a pedestal
//!    at a loose solid fraction, then settled under gravity until E_kin < `settle_ke` · N m g d̄;
//!    fill porosity η_f = 1 − V_s/(A h₀), with h₀ the mean top height (z + r) of the highest 5 %
//!    of the particles (a robust surface height for rough cohesive fills);
//! 2. **confined consolidation**: the top platen descends at the strain rate
//!    `consolidation_strain_rate` · h₀ until the platen stress reaches σc, then a PI servo holds
//!    σc for `hold_time`; the die wall's radial stress gives K₀ = σ_h/σ_v;
//! 3. **unloading**: the platen rises at the same strain rate until its stress falls to zero;
//!    recovered strain and bulk plasticity λ_b = ε_p/ε_max;
//! 4. **die removal**: the die slides down past the pedestal at `die_speed` (the Edinburgh
//!    model), then the sample relaxes for `relax_time`;
//! 5. **unconfined compression**: the platen descends at `unconfined_strain_rate` · h past the
//!    peak of σ = F/A (smoothed over `smooth` records); σu, strain at peak, and at the peak the
//!    coordination number Z, porosity η = 1 − V_s/(A h) and the mean contact pull-off force.
//!
//! All stresses are compressive-positive (Pa); strains are engineering strains (−), positive in
//! compression; A is the die cross-section. The sweep ([`run_sweep`]) fills once per seed and
//! reuses the settled fill for every σc (a built copy of the filled state), running (σc, seed)
//! pairs in parallel.

use crate::plot;
use anyhow::{bail, Context};
use dem_core::{ContactLawConfig, Domain, Material, Particles, Simulation, SimulationBuilder, Vec3};
use dem_geometry::insertion::{place_spheres, push_spheres, Rng};
use dem_geometry::{CylinderSide, CylinderWall, Motion, PlatenWall, Region, ServoConfig, SizeDistribution};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;
use std::path::Path;
use std::time::Instant;

/// Particles of the material.
#[derive(Debug, Deserialize, Serialize, Clone)]
#[serde(deny_unknown_fields)]
pub struct ParticleSpec {
    /// Radius distribution (m), e.g. `{ kind = "uniform", min = 4.5e-4, max = 5.5e-4 }`.
    pub distribution: SizeDistribution,
    /// Number of particles.
    pub count: usize,
    /// Density (kg/m³).
    pub density: f64,
    /// Young's modulus (Pa), usually scaled down for speed.
    pub youngs_modulus: f64,
    /// Poisson's ratio.
    pub poisson_ratio: f64,
}

/// Elastic constants of the platens, pedestal and die.
#[derive(Debug, Deserialize, Serialize, Clone)]
#[serde(deny_unknown_fields)]
pub struct WallSpec {
    /// Young's modulus (Pa); `inf` for rigid walls.
    pub youngs_modulus: f64,
    /// Poisson's ratio.
    pub poisson_ratio: f64,
}

/// Test settings (SI units).
#[derive(Debug, Deserialize, Serialize, Clone)]
#[serde(deny_unknown_fields)]
pub struct EptTest {
    /// Die inner diameter (m).
    pub die_diameter: f64,
    /// Consolidation stresses σc (Pa), > 0.
    pub consolidation_stresses: Vec<f64>,
    /// Random seeds of the fill.
    #[serde(default = "default_seeds")]
    pub seeds: Vec<u64>,
    /// Solid fraction of the random insertion before settling (−), default 0.3.
    #[serde(default = "default_fill_fraction")]
    pub fill_solid_fraction: f64,
    /// Platen strain rate during consolidation and unloading (1/s), default 0.5.
    #[serde(default = "default_rate")]
    pub consolidation_strain_rate: f64,
    /// Platen strain rate during unconfined compression (1/s), default 0.5.
    #[serde(default = "default_rate")]
    pub unconfined_strain_rate: f64,
    /// Speed of the die when it slides down past the sample (m/s), default 0.2.
    #[serde(default = "default_die_speed")]
    pub die_speed: f64,
    /// Servo hold at σc (s), default 0.01.
    #[serde(default = "default_hold")]
    pub hold_time: f64,
    /// Relaxation after die removal (s), default 0.005.
    #[serde(default = "default_relax")]
    pub relax_time: f64,
    /// Settling criterion E_kin / (N m̄ g d̄), default 1e-6.
    #[serde(default = "default_settle_ke")]
    pub settle_ke: f64,
    /// Longest settling time (s), default 0.5.
    #[serde(default = "default_max_settle")]
    pub max_settle_time: f64,
    /// Strain past the peak at which unconfined compression stops (−), default 0.03.
    #[serde(default = "default_post_peak")]
    pub post_peak_strain: f64,
    /// Largest unconfined strain (−), default 0.15.
    #[serde(default = "default_max_strain")]
    pub max_unconfined_strain: f64,
    /// Time step (s); default 0.2 of the stability limit.
    #[serde(default)]
    pub dt: Option<f64>,
    /// Neighbour skin (m); default 0.2 mean radius.
    #[serde(default)]
    pub skin: Option<f64>,
    /// Steps between recorded rows, default 50.
    #[serde(default = "default_record")]
    pub record_every: u64,
    /// Records in the moving average of the unconfined stress, default 20.
    #[serde(default = "default_smooth")]
    pub smooth: usize,
    /// Gravitational acceleration (m/s², acting along −z), default 9.81.
    #[serde(default = "default_g")]
    pub gravity: f64,
    /// Write VTU snapshots at the end of each stage, default true.
    #[serde(default = "default_true")]
    pub snapshots: bool,
}

fn default_seeds() -> Vec<u64> {
    vec![1]
}
fn default_fill_fraction() -> f64 {
    0.3
}
fn default_rate() -> f64 {
    0.5
}
fn default_die_speed() -> f64 {
    0.2
}
fn default_hold() -> f64 {
    0.01
}
fn default_relax() -> f64 {
    0.005
}
fn default_settle_ke() -> f64 {
    1e-6
}
fn default_max_settle() -> f64 {
    0.5
}
fn default_post_peak() -> f64 {
    0.03
}
fn default_max_strain() -> f64 {
    0.15
}
fn default_record() -> u64 {
    50
}
fn default_smooth() -> usize {
    20
}
fn default_g() -> f64 {
    9.81
}
fn default_true() -> bool {
    true
}

/// A material description for `dem ept` (TOML).
#[derive(Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct EptMaterial {
    /// Particles.
    pub particles: ParticleSpec,
    /// Particle-particle contact law (a registered law table with `type = "..."`).
    pub law: Box<dyn ContactLawConfig>,
    /// Particle-platen and particle-pedestal law; default: `law`.
    #[serde(default)]
    pub platen_law: Option<Box<dyn ContactLawConfig>>,
    /// Particle-die law; default: `law`.
    #[serde(default)]
    pub die_law: Option<Box<dyn ContactLawConfig>>,
    /// Wall elastic constants; default: rigid, ν = 0.3.
    #[serde(default)]
    pub walls: Option<WallSpec>,
    /// Test settings.
    pub test: EptTest,
}

impl EptMaterial {
    /// Reads and validates a material file; errors name the file and key.
    pub fn from_file(path: &Path) -> anyhow::Result<Self> {
        let text = std::fs::read_to_string(path).with_context(|| format!("{}: cannot read the material file", path.display()))?;
        Self::from_str_named(&text, &path.display().to_string())
    }

    /// Parses and validates a material description; `name` labels errors.
    pub fn from_str_named(text: &str, name: &str) -> anyhow::Result<Self> {
        let m: EptMaterial = toml::from_str(text).map_err(|e| anyhow::anyhow!("{name}: {e}"))?;
        m.validate().with_context(|| name.to_string())?;
        Ok(m)
    }

    /// Checks ranges.
    pub fn validate(&self) -> anyhow::Result<()> {
        let t = &self.test;
        let pos = |k: &str, v: f64| -> anyhow::Result<()> {
            if !(v > 0.0 && v.is_finite()) {
                bail!("`{k}` = {v}; allowed: a finite value > 0");
            }
            Ok(())
        };
        pos("test.die_diameter", t.die_diameter)?;
        pos("test.consolidation_strain_rate", t.consolidation_strain_rate)?;
        pos("test.unconfined_strain_rate", t.unconfined_strain_rate)?;
        pos("test.die_speed", t.die_speed)?;
        pos("particles.density", self.particles.density)?;
        if t.consolidation_stresses.is_empty() {
            bail!("`test.consolidation_stresses` is empty; allowed: one or more stresses > 0 (Pa)");
        }
        for s in &t.consolidation_stresses {
            pos("test.consolidation_stresses", *s)?;
        }
        if t.seeds.is_empty() {
            bail!("`test.seeds` is empty; allowed: one or more integers");
        }
        if !(t.fill_solid_fraction > 0.0 && t.fill_solid_fraction < 0.6) {
            bail!("`test.fill_solid_fraction` = {}; allowed: 0 < φ < 0.6", t.fill_solid_fraction);
        }
        if self.particles.count < 10 {
            bail!("`particles.count` = {}; allowed: ≥ 10", self.particles.count);
        }
        if t.record_every == 0 || t.smooth == 0 {
            bail!("`test.record_every` and `test.smooth` must be ≥ 1");
        }
        self.particles.distribution.validate().context("particles.distribution")?;
        Material::new(
            "powder",
            self.particles.density,
            self.particles.youngs_modulus,
            self.particles.poisson_ratio,
        )
        .validate()
        .context("particles")?;
        self.law.validate().context("law")?;
        if let Some(l) = &self.platen_law {
            l.validate().context("platen_law")?;
        }
        if let Some(l) = &self.die_law {
            l.validate().context("die_law")?;
        }
        Ok(())
    }
}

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

/// Results of one (σc, seed) run.
#[derive(Clone, Debug, Serialize)]
pub struct RunResult {
    /// Target consolidation stress (Pa).
    pub sigma_c: f64,
    /// Seed.
    pub seed: u64,
    /// Particles.
    pub particles: usize,
    /// Fill height h₀ (m).
    pub fill_height: f64,
    /// Fill porosity η_f (−).
    pub fill_porosity: f64,
    /// Bulk density after fill (kg/m³).
    pub bulk_density: f64,
    /// Mean platen stress over the second half of the servo hold (Pa).
    pub sigma_c_reached: f64,
    /// Strain at the end of consolidation (−).
    pub strain_consolidated: f64,
    /// Porosity at the end of consolidation (−).
    pub porosity_consolidated: f64,
    /// Lateral pressure ratio K₀ = σ_h/σ_v at the end of consolidation (−).
    pub k0: f64,
    /// Strain after unloading (−).
    pub strain_unloaded: f64,
    /// Recovered fraction of the consolidation strain (ε_max − ε_after)/ε_max (−).
    pub recovered_fraction: f64,
    /// Bulk plasticity λ_b = ε_p / ε_max (−).
    pub bulk_plasticity: f64,
    /// Unconfined strength σu (Pa).
    pub sigma_u: f64,
    /// Unconfined strain at the peak (−).
    pub strain_at_peak: f64,
    /// Coordination number at the peak (−).
    pub coordination_at_peak: f64,
    /// Porosity at the peak (−).
    pub porosity_at_peak: f64,
    /// Mean pull-off force magnitude of the contacts at the peak (N).
    pub pull_off_at_peak: f64,
    /// Simulated steps.
    pub steps: u64,
    /// Wall-clock seconds.
    pub wall_seconds: f64,
    /// Every recorded row.
    #[serde(skip)]
    pub rows: Vec<Row>,
}

/// Wall indices of the tester.
// Wall 0 is the pedestal (a disc under the sample, radius of the die).
const DIE: usize = 1;
const PLATEN: usize = 2;

/// Geometry derived from the material: die radius, fill region, particle means.
struct Geometry {
    radius: f64,
    area: f64,
    fill_height: f64,
    d_mean: f64,
    m_mean: f64,
    v_solid: f64,
}

fn geometry(m: &EptMaterial, radii: &[f64]) -> Geometry {
    let radius = 0.5 * m.test.die_diameter;
    let area = PI * radius * radius;
    let v_solid: f64 = radii.iter().map(|r| 4.0 / 3.0 * PI * r * r * r).sum();
    let n = radii.len() as f64;
    let d_mean = 2.0 * radii.iter().sum::<f64>() / n;
    Geometry {
        radius,
        area,
        fill_height: v_solid / (m.test.fill_solid_fraction * area),
        d_mean,
        m_mean: v_solid * m.particles.density / n,
        v_solid,
    }
}

fn clone_law(l: &dyn ContactLawConfig) -> anyhow::Result<Box<dyn ContactLawConfig>> {
    // typetag configs are serde values: a round trip through TOML clones them.
    let t = toml::to_string(l).context("law")?;
    toml::from_str(&t).context("law")
}

/// Builds the tester around `particles` (walls: pedestal, die, top platen).
fn build(m: &EptMaterial, g: &Geometry, particles: Particles, platen_z: f64) -> anyhow::Result<Simulation> {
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

fn platen_mut(sim: &mut Simulation) -> anyhow::Result<&mut PlatenWall> {
    sim.walls[PLATEN]
        .as_any_mut()
        .and_then(|a| a.downcast_mut::<PlatenWall>())
        .context("ept: the top platen is not a platen wall")
}

fn die_mut(sim: &mut Simulation) -> anyhow::Result<&mut CylinderWall> {
    sim.walls[DIE]
        .as_any_mut()
        .and_then(|a| a.downcast_mut::<CylinderWall>())
        .context("ept: the die is not a cylinder wall")
}

fn set_motion(kin: &mut dem_geometry::Kinematics, motion: Motion) {
    kin.motion = motion;
}

/// Platen height above the pedestal (m).
fn platen_height(sim: &mut Simulation) -> anyhow::Result<f64> {
    Ok(platen_mut(sim)?.current_centre().z)
}

/// Compressive stress on the top platen (Pa).
fn platen_stress(sim: &Simulation, area: f64) -> f64 {
    dem_geometry::normal_stress(&sim.wall_loads[PLATEN], &(-Vec3::z()), area)
}

/// Radial stress on the die (Pa) over the wetted height `h`: Σ of the outward radial force of
/// each die contact divided by 2πRh.
fn die_stress(sim: &Simulation, radius: f64, h: f64) -> f64 {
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
fn surface_height(p: &Particles) -> f64 {
    let mut tops: Vec<f64> = (0..p.len()).map(|k| p.pos[k].z + p.radius[k]).collect();
    tops.sort_by(|a, b| b.total_cmp(a));
    let n = (tops.len() / 20).max(1);
    tops[..n].iter().sum::<f64>() / n as f64
}

struct Recorder<'a> {
    rows: Vec<Row>,
    g: &'a Geometry,
    every: u64,
}

impl Recorder<'_> {
    fn record(&mut self, sim: &mut Simulation, stage: &'static str, h_ref: f64) -> anyhow::Result<Row> {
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

/// Inserts and settles the fill for `seed`; returns the settled particles.
pub fn fill(m: &EptMaterial, seed: u64) -> anyhow::Result<(Particles, f64, u64)> {
    let mut rng = Rng::new(seed);
    let radii: Vec<f64> = (0..m.particles.count).map(|_| m.particles.distribution.sample(&mut rng)).collect();
    let g = geometry(m, &radii);
    let rmax = radii.iter().copied().fold(0.0, f64::max);
    let region = Region::Cylinder {
        centre: [0.0, 0.0, 0.0],
        axis: [0.0, 0.0, 1.0],
        radius: g.radius,
        height: g.fill_height,
    };
    let (placed, failed) = place_spheres(&region, &radii, &[], &mut rng, 20_000)?;
    if !failed.is_empty() {
        bail!(
            "ept fill: {} of {} particles found no place; lower `test.fill_solid_fraction`",
            failed.len(),
            radii.len()
        );
    }
    let mut p = Particles::default();
    push_spheres(&mut p, &placed, 1, m.particles.density, 0, Vec3::zeros());
    let mut sim = build(m, &g, p, g.fill_height + 2.0 * rmax + 2.0 * g.d_mean)?;
    let ke_ref = m.particles.count as f64 * g.m_mean * m.test.gravity * g.d_mean;
    let t_fall = (2.0 * g.fill_height / m.test.gravity).sqrt();
    loop {
        sim.run(200)?;
        let ke = sim.particles.kinetic_energy();
        if sim.time > t_fall && ke < m.test.settle_ke * ke_ref {
            break;
        }
        if sim.time > m.test.max_settle_time {
            tracing::warn!("ept fill: not settled after {:.3} s (E_kin ratio {:.2e})", sim.time, ke / ke_ref);
            break;
        }
    }
    let mut p = sim.particles.clone();
    for v in p.vel.iter_mut().chain(p.omega.iter_mut()) {
        *v = Vec3::zeros();
    }
    Ok((p, sim.time, sim.step_count))
}

/// Runs stages 2-5 from a settled fill for one σc.
pub fn run_from_fill(
    m: &EptMaterial,
    filled: &Particles,
    sigma_c: f64,
    seed: u64,
    fill_steps: u64,
    snapshot_dir: Option<&Path>,
) -> anyhow::Result<RunResult> {
    let t_start = Instant::now();
    let g = geometry(m, &filled.radius);
    let t = &m.test;
    let h0 = surface_height(filled);
    let top = (0..filled.len()).map(|k| filled.pos[k].z + filled.radius[k]).fold(0.0, f64::max);
    let mut sim = build(m, &g, filled.clone(), top + 0.05 * g.d_mean)?;
    let dt = sim.dt;
    let mut rec = Recorder {
        rows: Vec::new(),
        g: &g,
        every: t.record_every,
    };
    let fill_porosity = 1.0 - g.v_solid / (g.area * h0);
    let mass: f64 = filled.mass.iter().sum();
    let snap = |sim: &Simulation, name: &str| -> anyhow::Result<()> {
        if let Some(d) = snapshot_dir {
            std::fs::create_dir_all(d)?;
            write_atomic(&d.join(format!("{name}_particles.vtu")), &dem_io::vtu::particles_vtu(sim))?;
            write_atomic(&d.join(format!("{name}_walls.vtu")), &dem_io::vtu::walls_vtu(sim))?;
        }
        Ok(())
    };
    snap(&sim, "1_fill")?;
    rec.record(&mut sim, "fill", h0)?;

    // 2. confined consolidation at constant speed, then a servo hold at σc
    let v_c = t.consolidation_strain_rate * h0;
    set_motion(
        &mut platen_mut(&mut sim)?.kin,
        Motion::Velocity {
            velocity: [0.0, 0.0, -v_c],
        },
    );
    let max_steps = ((0.9 * h0 / v_c) / dt) as u64 + 1;
    let mut last: Option<Row> = None;
    let mut k = 0u64;
    loop {
        sim.step()?;
        k += 1;
        let s = platen_stress(&sim, g.area);
        if k.is_multiple_of(rec.every) {
            last = Some(rec.record(&mut sim, "consolidation", h0)?);
        }
        if s >= sigma_c {
            break;
        }
        if k > max_steps {
            bail!("ept: consolidation did not reach σc = {sigma_c} Pa before 90 % strain (stress {s:.1} Pa)");
        }
    }
    // servo gain from the tangent stiffness of the loading curve: dσ/dz ≈ σ / (strain-dependent
    // height change); a closed-loop time constant of 300 steps.
    let cur = rec.record(&mut sim, "consolidation", h0)?;
    let slope = match &last {
        Some(l) if cur.height < l.height => ((cur.sigma_v - l.sigma_v) / (l.height - cur.height)).max(sigma_c / h0),
        _ => 10.0 * sigma_c / h0,
    };
    let tau = 300.0 * dt;
    let servo = ServoConfig {
        direction: [0.0, 0.0, -1.0],
        target_force: None,
        target_stress: Some(sigma_c),
        area: Some(g.area),
        gain: 1.0 / (tau * slope),
        integral_time: Some(3.0 * tau),
        max_velocity: Some(v_c),
        skin_fraction: 0.1,
        start: 0.0,
    };
    {
        let skin = sim.skin;
        let pl = platen_mut(&mut sim)?;
        set_motion(&mut pl.kin, Motion::Servo(servo));
        pl.kin.integral = 0.0;
        pl.kin.prepare(skin, dt);
    }
    let hold_steps = ((t.hold_time / dt) as u64).max(2 * rec.every);
    let mut held = Vec::new();
    for s in 0..hold_steps {
        sim.step()?;
        if s >= hold_steps / 2 {
            held.push(platen_stress(&sim, g.area));
        }
        if (s + 1) % rec.every == 0 {
            rec.record(&mut sim, "hold", h0)?;
        }
    }
    let sigma_c_reached = held.iter().sum::<f64>() / held.len().max(1) as f64;
    let end_c = rec.record(&mut sim, "hold", h0)?;
    snap(&sim, "2_consolidated")?;
    let k0 = if end_c.sigma_v > 0.0 {
        end_c.sigma_h / end_c.sigma_v
    } else {
        f64::NAN
    };

    // 3. unloading
    set_motion(&mut platen_mut(&mut sim)?.kin, Motion::Velocity { velocity: [0.0, 0.0, v_c] });
    let mut k = 0u64;
    loop {
        sim.step()?;
        k += 1;
        if k.is_multiple_of(rec.every) {
            rec.record(&mut sim, "unloading", h0)?;
        }
        if platen_stress(&sim, g.area) <= 0.0 {
            break;
        }
        if k > max_steps {
            bail!("ept: unloading did not release the platen");
        }
    }
    set_motion(&mut platen_mut(&mut sim)?.kin, Motion::Fixed);
    let end_u = rec.record(&mut sim, "unloading", h0)?;
    snap(&sim, "3_unloaded")?;
    let eps_max = end_c.strain;
    let eps_after = end_u.strain;

    // 4. die removal: the die slides down past the pedestal, then becomes inactive. Its rim
    // is first moved (with no particle near it) from the height of the loose fill down to one
    // diameter above the platen, so the slide covers only the sample height.
    let v_die = t.die_speed;
    let h_sample = platen_height(&mut sim)?;
    {
        let die = die_mut(&mut sim)?;
        let rim = die.current_centre().z + die.length;
        let drop = (rim - (h_sample + g.d_mean)).max(0.0);
        die.kin.offset.z -= drop;
    }
    sim.force_rebuild = true;
    let travel = h_sample + 2.5 * g.d_mean;
    set_motion(
        &mut die_mut(&mut sim)?.kin,
        Motion::Velocity {
            velocity: [0.0, 0.0, -v_die],
        },
    );
    let die_steps = ((travel / v_die) / dt) as u64 + 1;
    for s in 0..die_steps {
        sim.step()?;
        if (s + 1) % rec.every == 0 {
            rec.record(&mut sim, "die_removal", h0)?;
        }
    }
    {
        let die = die_mut(&mut sim)?;
        set_motion(&mut die.kin, Motion::Fixed);
        die.kin.active = false;
    }
    sim.force_rebuild = true;
    let relax_steps = ((t.relax_time / dt) as u64).max(1);
    for s in 0..relax_steps {
        sim.step()?;
        if (s + 1) % rec.every == 0 {
            rec.record(&mut sim, "relax", h0)?;
        }
    }
    snap(&sim, "4_unconfined")?;

    // 5. unconfined compression past the peak
    let h_u = platen_height(&mut sim)?;
    let v_u = t.unconfined_strain_rate * h_u;
    set_motion(
        &mut platen_mut(&mut sim)?.kin,
        Motion::Velocity {
            velocity: [0.0, 0.0, -v_u],
        },
    );
    let first_uc = rec.rows.len();
    let mut best = (f64::NEG_INFINITY, 0usize, 0.0f64); // smoothed σ, row index, pull-off
    let mut k = 0u64;
    loop {
        sim.step()?;
        k += 1;
        if !k.is_multiple_of(rec.every) {
            continue;
        }
        let row = rec.record(&mut sim, "unconfined", h_u)?;
        let uc = &rec.rows[first_uc..];
        let w = t.smooth.min(uc.len());
        let smooth = uc[uc.len() - w..].iter().map(|r| r.sigma_v).sum::<f64>() / w as f64;
        if smooth > best.0 {
            let po = sim.contact_pull_off_forces(40);
            let mean_po = if po.is_empty() {
                0.0
            } else {
                -po.iter().sum::<f64>() / po.len() as f64
            };
            best = (smooth, rec.rows.len() - 1 - w / 2, mean_po);
        }
        let peak_strain = rec.rows[best.1].strain;
        if (row.strain > peak_strain + t.post_peak_strain && smooth < 0.9 * best.0) || row.strain > t.max_unconfined_strain {
            break;
        }
    }
    snap(&sim, "5_failed")?;
    let peak = rec.rows[best.1].clone();
    Ok(RunResult {
        sigma_c,
        seed,
        particles: filled.len(),
        fill_height: h0,
        fill_porosity,
        bulk_density: mass / (g.area * h0),
        sigma_c_reached,
        strain_consolidated: eps_max,
        porosity_consolidated: end_c.porosity,
        k0,
        strain_unloaded: eps_after,
        recovered_fraction: (eps_max - eps_after) / eps_max,
        bulk_plasticity: eps_after / eps_max,
        sigma_u: best.0,
        strain_at_peak: peak.strain,
        coordination_at_peak: peak.coordination,
        porosity_at_peak: peak.porosity,
        pull_off_at_peak: best.2,
        steps: sim.step_count + fill_steps,
        wall_seconds: t_start.elapsed().as_secs_f64(),
        rows: rec.rows,
    })
}

/// One point of the flow function.
#[derive(Clone, Debug, Serialize)]
pub struct FlowPoint {
    /// Consolidation stress σc (Pa).
    pub sigma_c: f64,
    /// Mean unconfined strength over the seeds (Pa).
    pub sigma_u: f64,
    /// Flow function coefficient ffc = σc/σu (−).
    pub ffc: f64,
    /// Sample standard deviation of σu over the seeds (Pa; 0 for one seed).
    pub sigma_u_std: f64,
    /// Coefficient of variation of σu (−).
    pub sigma_u_cv: f64,
    /// Seeds.
    pub n: usize,
}

/// Results of a sweep.
#[derive(Clone, Debug, Serialize)]
pub struct Sweep {
    /// Every run.
    pub runs: Vec<RunResult>,
    /// The flow function, one point per σc.
    pub flow_function: Vec<FlowPoint>,
    /// Least-squares slope dσu/dσc (−) and intercept (Pa).
    pub slope: f64,
    /// Intercept of the fit (Pa).
    pub intercept: f64,
    /// Linear fit of σu d²/f_atp against (1 − η) Z: slope, intercept, R².
    pub micro_fit: (f64, f64, f64),
    /// Wall-clock seconds of the sweep.
    pub wall_seconds: f64,
}

/// Least squares y = a x + b; returns (a, b, R²).
pub fn linear_fit(x: &[f64], y: &[f64]) -> (f64, f64, f64) {
    let n = x.len() as f64;
    if x.len() < 2 {
        return (f64::NAN, f64::NAN, f64::NAN);
    }
    let mx = x.iter().sum::<f64>() / n;
    let my = y.iter().sum::<f64>() / n;
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = x.iter().map(|a| (a - mx) * (a - mx)).sum();
    let syy: f64 = y.iter().map(|b| (b - my) * (b - my)).sum();
    let a = sxy / sxx;
    let b = my - a * mx;
    let r2 = if syy > 0.0 { sxy * sxy / (sxx * syy) } else { 1.0 };
    (a, b, r2)
}

/// Receives progress of a sweep (implemented by the CLI's progress bar).
pub trait Progress: Sync {
    /// Called once with the number of fills and runs.
    fn start(&self, fills: usize, runs: usize);
    /// A fill (seed) has settled.
    fn fill_done(&self, seed: u64, steps: u64, particles: usize, seconds: f64);
    /// A run has finished.
    fn run_done(&self, r: &RunResult);
}

/// Progress as plain lines on standard error.
pub struct LineProgress;

impl Progress for LineProgress {
    fn start(&self, fills: usize, runs: usize) {
        eprintln!("ept: {fills} fill(s), {runs} run(s)");
    }
    fn fill_done(&self, seed: u64, steps: u64, particles: usize, seconds: f64) {
        eprintln!("ept: fill of seed {seed} settled: {particles} particles, {steps} steps, {seconds:.1} s");
    }
    fn run_done(&self, r: &RunResult) {
        eprintln!(
            "ept: σc = {:>9.1} Pa seed {:>3}: σu = {:>9.1} Pa at ε = {:.3}, K0 = {:.2}, {} steps, {:.1} s",
            r.sigma_c, r.seed, r.sigma_u, r.strain_at_peak, r.k0, r.steps, r.wall_seconds
        );
    }
}

/// Runs the whole sweep (every σc for every seed), writing into `out` if given.
pub fn run_sweep(m: &EptMaterial, out: Option<&Path>, progress: Option<&dyn Progress>) -> anyhow::Result<Sweep> {
    let t0 = Instant::now();
    // fills, one per seed, in parallel
    if let Some(pr) = progress {
        pr.start(m.test.seeds.len(), m.test.seeds.len() * m.test.consolidation_stresses.len());
    }
    let fills: Vec<(u64, Particles, u64)> = m
        .test
        .seeds
        .par_iter()
        .map(|&seed| {
            let t = Instant::now();
            let r = fill(m, seed).map(|(p, _, steps)| (seed, p, steps));
            if let (Some(pr), Ok((_, p, steps))) = (progress, &r) {
                pr.fill_done(seed, *steps, p.len(), t.elapsed().as_secs_f64());
            }
            r
        })
        .collect::<anyhow::Result<_>>()?;
    let jobs: Vec<(usize, f64, usize)> = fills
        .iter()
        .enumerate()
        .flat_map(|(fi, _)| m.test.consolidation_stresses.iter().enumerate().map(move |(ci, s)| (fi, *s, ci)))
        .collect();
    let runs: Vec<RunResult> = jobs
        .par_iter()
        .map(|&(fi, sc, ci)| {
            let (seed, p, steps) = &fills[fi];
            let dir = match out {
                Some(o) if m.test.snapshots => Some(o.join(format!("run_sc{ci}_seed{seed}"))),
                _ => None,
            };
            let r = run_from_fill(m, p, sc, *seed, *steps, dir.as_deref()).with_context(|| format!("ept run σc = {sc} Pa, seed {seed}"))?;
            if let Some(pr) = progress {
                pr.run_done(&r);
            }
            Ok(r)
        })
        .collect::<anyhow::Result<_>>()?;
    let mut flow = Vec::new();
    for &sc in &m.test.consolidation_stresses {
        let su: Vec<f64> = runs.iter().filter(|r| r.sigma_c == sc).map(|r| r.sigma_u).collect();
        let n = su.len() as f64;
        let mean = su.iter().sum::<f64>() / n;
        let std = if su.len() > 1 {
            (su.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
        } else {
            0.0
        };
        flow.push(FlowPoint {
            sigma_c: sc,
            sigma_u: mean,
            ffc: sc / mean,
            sigma_u_std: std,
            sigma_u_cv: std / mean,
            n: su.len(),
        });
    }
    let (slope, intercept, _) = linear_fit(
        &flow.iter().map(|f| f.sigma_c).collect::<Vec<_>>(),
        &flow.iter().map(|f| f.sigma_u).collect::<Vec<_>>(),
    );
    // σu d²/f_atp against (1 − η_c) Z
    let d2 = {
        let mut rng = Rng::new(0);
        let d: f64 = (0..1000).map(|_| 2.0 * m.particles.distribution.sample(&mut rng)).sum::<f64>() / 1000.0;
        d * d
    };
    let xs: Vec<f64> = runs
        .iter()
        .map(|r| (1.0 - r.porosity_consolidated) * r.coordination_at_peak)
        .collect();
    let ys: Vec<f64> = runs.iter().map(|r| r.sigma_u * d2 / r.pull_off_at_peak.max(1e-300)).collect();
    let micro_fit = linear_fit(&xs, &ys);
    let sweep = Sweep {
        runs,
        flow_function: flow,
        slope,
        intercept,
        micro_fit,
        wall_seconds: t0.elapsed().as_secs_f64(),
    };
    if let Some(o) = out {
        write_outputs(&sweep, o)?;
    }
    Ok(sweep)
}

/// Writes per-run CSVs, `flow_function.csv`, the two PNG plots and `summary.json` into `out`.
pub fn write_outputs(s: &Sweep, out: &Path) -> anyhow::Result<()> {
    std::fs::create_dir_all(out).with_context(|| format!("{}: cannot create the output folder", out.display()))?;
    for r in &s.runs {
        let mut csv = String::from("stage,time_s,height_m,strain,sigma_v_pa,sigma_h_pa,porosity,coordination,kinetic_energy_j\n");
        for w in &r.rows {
            csv += &format!(
                "{},{:.9e},{:.9e},{:.6e},{:.6e},{:.6e},{:.6e},{:.4},{:.4e}\n",
                w.stage, w.time, w.height, w.strain, w.sigma_v, w.sigma_h, w.porosity, w.coordination, w.kinetic_energy
            );
        }
        write_atomic(&out.join(format!("run_sc{:.0}_seed{}.csv", r.sigma_c, r.seed)), csv.as_bytes())?;
    }
    let mut ff = String::from("sigma_c,sigma_u,ffc,sigma_u_std,sigma_u_cv,n\n");
    for f in &s.flow_function {
        ff += &format!(
            "{:.6e},{:.6e},{:.6e},{:.6e},{:.6e},{}\n",
            f.sigma_c, f.sigma_u, f.ffc, f.sigma_u_std, f.sigma_u_cv, f.n
        );
    }
    write_atomic(&out.join("flow_function.csv"), ff.as_bytes())?;
    plot::flow_function_png(&out.join("flow_function.png"), &s.flow_function, &s.runs)?;
    plot::stress_strain_png(&out.join("unconfined_stress_strain.png"), &s.runs)?;
    let summary = serde_json::json!({
        "runs": s.runs,
        "flow_function": s.flow_function,
        "slope": s.slope,
        "intercept_pa": s.intercept,
        "micro_fit": { "slope": s.micro_fit.0, "intercept": s.micro_fit.1, "r2": s.micro_fit.2,
                        "x": "(1 - porosity_consolidated) * coordination_at_peak", "y": "sigma_u d^2 / pull_off_at_peak" },
        "wall_seconds": s.wall_seconds,
    });
    write_atomic(&out.join("summary.json"), serde_json::to_string_pretty(&summary)?.as_bytes())?;
    Ok(())
}

/// Writes `bytes` to `path` through a temporary name and a rename.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> anyhow::Result<()> {
    dem_io::write_atomic(path, bytes).with_context(|| format!("{}: cannot write", path.display()))
}
