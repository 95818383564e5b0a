//! The material file of `dem ept`: its keys, their defaults and the range check of every key.
//!
//! [`EptMaterial::from_str_named`] parses, checks every key ([`EptMaterial::validate`]) and then
//! plans the test ([`super::plan`]: time step against the stability limit, skin, memory, the
//! step bound of every stage) before any work starts. Every error is a
//! [`dem_io::ScenarioError`] located at `file:line:column`, naming the key and its allowed range
//! (exit code 2 in the `dem` command line).

use super::locate::{at_key, toml_error, KeyError};
use dem_core::{ContactLawConfig, Material};
use dem_geometry::SizeDistribution;
use dem_io::locate::Source;
use dem_io::scenario::insertion::shape::{self, ClumpKind, ShapeSpec};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Particles of the material.
#[derive(Debug, Deserialize, Serialize, Clone)]
#[serde(deny_unknown_fields)]
pub struct ParticleSpec {
    /// Radius distribution (m), e.g. `{ kind = "uniform", min = 4.5e-4, max = 5.5e-4 }`; with
    /// `shape`, of the member spheres (constant, uniform, discrete or cumulative passing).
    pub distribution: SizeDistribution,
    /// Number of particles (of clumps, with `shape`), ≥ 10; a whole number, written as an integer or as a float
    /// (`1e5`); its memory is estimated before anything is allocated.
    #[serde(deserialize_with = "super::locate::de_count")]
    pub count: usize,
    /// Density (kg/m³), finite > 0.
    pub density: f64,
    /// Young's modulus (Pa), finite > 0, usually scaled down for speed.
    pub youngs_modulus: f64,
    /// Poisson's ratio (−), −1 < ν < 0.5.
    pub poisson_ratio: f64,
    /// The particle shape (default a sphere): a rigid clump, with the keys and ranges of a
    /// scenario `[[template]]` `shape` ([`dem_io::scenario::insertion::shape`]), e.g.
    /// `{ kind = "paired", aspect_ratio = 1.5 }` (1 < AR ≤ 2), `{ kind = "chain", count = 3,
    /// spacing_ratio = 0.5 }`, `{ kind = "tetra", edge_ratio = 1.0 }` or `{ kind = "spheres",
    /// members = [[x, y, z, r], ...] }` (m). With a shape, `distribution` gives the radius of
    /// the MEMBER spheres (d/2) and `count` counts clumps; see [`super::program`](mod@super::program)
    /// for how the clumps get into the die.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shape: Option<dem_io::scenario::insertion::shape::ShapeSpec>,
    /// Mass properties of a clump: `"exact"` (default: the union of the members, the overlap
    /// counted once) or `"sum"` (the member masses summed, as many codes do); only with
    /// `shape`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mass_properties: Option<String>,
}

impl ParticleSpec {
    /// The validated clump of the particles (`None` for spheres): shape, mass mode and the
    /// size-independent ratios (every length scales with the member diameter d, every mass
    /// with d³). Errors name the key under `particles`.
    pub(crate) fn clump(&self) -> Result<Option<ClumpKind>, KeyError> {
        match (&self.shape, &self.mass_properties) {
            (None | Some(ShapeSpec::Sphere), Some(mp)) => Err(KeyError::new(
                at_key(&["particles", "mass_properties"]),
                format!(
                    "`particles.mass_properties` = \"{mp}\" for spheres; allowed: only with `particles.shape` = a clump \
                     (paired, chain, tetra, spheres), and then \"exact\" or \"sum\""
                ),
            )),
            _ => shape::check(
                &at_key(&["particles"]),
                self.shape.as_ref(),
                self.mass_properties.as_deref(),
                self.density,
            )
            .map_err(|(path, m)| KeyError::new(path, format!("particles: {m}"))),
        }
    }
}

/// Elastic constants of the platens, pedestal and die.
#[derive(Debug, Deserialize, Serialize, Clone)]
#[serde(deny_unknown_fields)]
pub struct WallSpec {
    /// Young's modulus (Pa), > 0; `inf` for rigid walls.
    pub youngs_modulus: f64,
    /// Poisson's ratio (−), −1 < ν < 0.5.
    pub poisson_ratio: f64,
}

/// Test settings (SI units). The allowed range of each key is in its doc; see also
/// [`super::plan`] for the checks that need the sampled radii and the time step.
#[derive(Debug, Deserialize, Serialize, Clone)]
#[serde(deny_unknown_fields)]
pub struct EptTest {
    /// Die inner diameter (m), finite > 0 and at least two of the largest particle diameters.
    pub die_diameter: f64,
    /// Consolidation stresses σc (Pa): one or more, each finite > 0, at least 1 Pa apart.
    pub consolidation_stresses: Vec<f64>,
    /// Random seeds of the fill: one or more, distinct.
    #[serde(default = "default_seeds")]
    pub seeds: Vec<u64>,
    /// Solid fraction of the random insertion before settling (−), 0 < φ < 0.6, default 0.3.
    #[serde(default = "default_fill_fraction")]
    pub fill_solid_fraction: f64,
    /// Platen strain rate during consolidation and unloading (1/s, relative to the fill
    /// height), finite > 0; default 0.5, unless `consolidation_inertial_number` is given (the
    /// two keys exclude each other). Read it with [`EptTest::consolidation_rate`].
    #[serde(default)]
    pub consolidation_strain_rate: Option<f64>,
    /// Target inertial number of consolidation and unloading (−), 0 < I* ≤
    /// `max_inertial_number`: instead of one strain rate for every σc, each σc gets the rate
    /// γ̇ = I* √(σc/ρ_p) / d̄ (1/s, relative to the fill height; ρ_p the particle density, d̄
    /// the mean diameter of the run), so that every consolidation is equally quasi-static. The
    /// inertial number reported at the end of loading is I* · h_fill/h_c (the platen speed over
    /// the consolidated height h_c), about 1.15 I* at 13 % compaction. Low stresses get slow
    /// platens, high stresses fast ones: with one rate, the lowest σc is the least quasi-static
    /// (measured on the shipped example: 2 s⁻¹ gave I = 8.2e-4 at 20 kPa and σu moved by −7 %
    /// when that rate was halved).
    #[serde(default)]
    pub consolidation_inertial_number: Option<f64>,
    /// Platen strain rate during unconfined compression (1/s), finite > 0, default 0.5.
    #[serde(default = "default_rate")]
    pub unconfined_strain_rate: f64,
    /// Speed of the die when it slides down past the sample (m/s), finite > 0, default 0.2.
    #[serde(default = "default_die_speed")]
    pub die_speed: f64,
    /// Servo hold at σc (s), finite ≥ 0, default 0.01.
    #[serde(default = "default_hold")]
    pub hold_time: f64,
    /// Relaxation after die removal (s), finite ≥ 0, default 0.005.
    #[serde(default = "default_relax")]
    pub relax_time: f64,
    /// Settling criterion E_kin / (N m̄ g d̄) (−), finite ≥ 0, default 1e-6.
    #[serde(default = "default_settle_ke")]
    pub settle_ke: f64,
    /// Settling criterion on motion (−), finite ≥ 0: the fill is also settled when its mean
    /// particle displacement over 500 steps is below this fraction of the mean radius (the
    /// criterion cohesive fills reach; the `bed_settled` condition of [`super::program`](mod@super::program)); 0 turns it off. Default 1e-4, or
    /// 0 when `settle_ke` = 0 (a fill told not to settle on energy then settles by time only,
    /// running to `max_settle_time`).
    #[serde(default)]
    pub settle_displacement: Option<f64>,
    /// Longest settling time (s), finite > 0, default 0.5: the fill stops there, settled or not.
    #[serde(default = "default_max_settle")]
    pub max_settle_time: f64,
    /// Strain past the peak at which unconfined compression stops (−), finite ≥ 0, default 0.03.
    #[serde(default = "default_post_peak")]
    pub post_peak_strain: f64,
    /// Largest unconfined strain (−), 0 < ε < 1, default 0.15.
    #[serde(default = "default_max_strain")]
    pub max_unconfined_strain: f64,
    /// Time step (s), finite > 0 and at most the stability limit; default 0.2 of the limit.
    #[serde(default)]
    pub dt: Option<f64>,
    /// Neighbour skin (m), 0 ≤ skin ≤ 2 mean diameters; default 0.1 mean diameter.
    #[serde(default)]
    pub skin: Option<f64>,
    /// Steps between recorded rows, 1 to 1e6, default 50.
    #[serde(default = "default_record")]
    pub record_every: u64,
    /// Width of the strain window over which the unconfined stress is averaged before σu is read
    /// (axial strain, −), 0 < w ≤ 0.05, default 0.005 ([`super::reading`]).
    #[serde(default = "default_smooth_strain")]
    pub smooth_strain: f64,
    /// Fractional drop of the smoothed unconfined stress after a maximum that makes it the first
    /// peak (−), 0 < f < 1, default 0.05.
    #[serde(default = "default_peak_drop")]
    pub peak_drop: f64,
    /// Largest strain between the first peak and its drop (−), 0 < ε < 1, default 0.02.
    #[serde(default = "default_peak_drop_strain")]
    pub peak_drop_strain: f64,
    /// Fraction of the steepest loading modulus below which the tangent modulus marks the onset
    /// of a plateau (−), 0 < f < 1, default 0.05.
    #[serde(default = "default_plateau_fraction")]
    pub plateau_modulus_fraction: f64,
    /// Strain band after the plateau onset over which the smoothed stress is averaged into the
    /// plateau stress (−), 0 < ε ≤ 0.1, default 0.04 ([`super::reading`]).
    #[serde(default = "default_plateau_strain")]
    pub plateau_strain: f64,
    /// Loss of the mean smoothed stress over `plateau_strain` after a first peak, as a fraction of
    /// the peak, that makes the peak a brittle failure and σu (−), 0 < f < 1, default 0.15.
    #[serde(default = "default_softening_drop")]
    pub softening_drop: f64,
    /// Largest inertial number I = γ̇ d̄ √(ρ_p/p) of a platen-driven stage (−), finite > 0,
    /// default 1e-3 (ept.md §5.1); above it the run gets a warning ([`super::reading`]).
    #[serde(default = "default_max_inertial")]
    pub max_inertial_number: f64,
    /// Gravitational acceleration (m/s², acting along −z), finite > 0, default 9.81.
    #[serde(default = "default_g")]
    pub gravity: f64,
    /// Write VTU snapshots at the end of each stage, default true.
    #[serde(default = "default_true")]
    pub snapshots: bool,
    /// The first seed's runs write contact dumps (the consolidated state and every 1 % strain
    /// of unconfined compression, about 10 MB per run of 700 spheres) and the sweep draws
    /// `height_profile.png` and `shear_band.png` from them, default true.
    #[serde(default = "default_true")]
    pub pictures: bool,
}

impl EptTest {
    /// The settling criterion on motion in effect (−): `settle_displacement`, else 1e-4, or 0
    /// when `settle_ke` = 0.
    pub fn settle_displacement(&self) -> f64 {
        self.settle_displacement.unwrap_or(if self.settle_ke > 0.0 { 1e-4 } else { 0.0 })
    }

    /// The platen strain rate of consolidation and unloading at the consolidation stress
    /// `sigma_c` (Pa) for particles of density `density` (kg/m³) and mean diameter `d_mean`
    /// (m), in 1/s relative to the fill height: I* √(σc/ρ_p) / d̄ with
    /// `consolidation_inertial_number` = I*, else `consolidation_strain_rate` (default 0.5).
    pub fn consolidation_rate(&self, sigma_c: f64, density: f64, d_mean: f64) -> f64 {
        match self.consolidation_inertial_number {
            Some(i) => i * (sigma_c / density).sqrt() / d_mean,
            None => self.consolidation_strain_rate.unwrap_or_else(default_rate),
        }
    }
}

fn default_seeds() -> Vec<u64> {
    vec![1]
}
fn default_fill_fraction() -> f64 {
    0.3
}
pub(super) fn default_rate() -> f64 {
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
fn default_smooth_strain() -> f64 {
    0.005
}
fn default_peak_drop() -> f64 {
    0.05
}
fn default_peak_drop_strain() -> f64 {
    0.02
}
fn default_plateau_fraction() -> f64 {
    0.05
}
fn default_plateau_strain() -> f64 {
    0.04
}
fn default_softening_drop() -> f64 {
    0.15
}
fn default_max_inertial() -> f64 {
    1e-3
}
fn default_g() -> f64 {
    9.81
}
fn default_true() -> bool {
    true
}

/// Largest `test.record_every`.
pub const MAX_RECORD: u64 = 1_000_000;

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
    /// Reads, validates and plans a material file; errors name the file, line, column and key.
    pub fn from_file(path: &Path) -> anyhow::Result<Self> {
        let name = path.display().to_string();
        let text = std::fs::read_to_string(path)
            .map_err(|e| dem_io::ScenarioError::file_level(&name, format!("cannot read the material file: {e}")))?;
        Self::from_str_named(&text, &name)
    }

    /// Parses, validates and plans a material description; `name` labels errors, which are
    /// [`dem_io::ScenarioError`]s at `name:line:column` naming the key and its allowed range.
    pub fn from_str_named(text: &str, name: &str) -> anyhow::Result<Self> {
        let src = Source::new(name, text);
        let m: EptMaterial = toml::from_str(text).map_err(|e| toml_error(&src, &e))?;
        m.check().map_err(|e| e.locate(&src))?;
        super::plan::plan(&m).map_err(|e| e.locate(&src))?;
        Ok(m)
    }

    /// Checks the range of every key (no location; the message names the key). The checks that
    /// need the radii or the time step are in [`super::plan`].
    pub fn validate(&self) -> anyhow::Result<()> {
        self.check().map_err(|e| anyhow::anyhow!("{}", e.message))
    }

    /// Every key's range, in file order.
    pub(crate) fn check(&self) -> Result<(), KeyError> {
        let p = &self.particles;
        p.distribution
            .validate()
            .map_err(|e| KeyError::new(at_key(&["particles", "distribution"]), format!("particles.distribution: {e:#}")))?;
        if p.count < 10 {
            return Err(KeyError::new(
                at_key(&["particles", "count"]),
                format!("`particles.count` = {}; allowed: a whole number ≥ 10", p.count),
            ));
        }
        dem_core::guard::check_particle_count(p.count as f64, "ept: `particles.count`")
            .map_err(|e| KeyError::new(at_key(&["particles", "count"]), e.to_string()))?;
        finite_pos(&["particles", "density"], p.density, "kg/m³")?;
        finite_pos(&["particles", "youngs_modulus"], p.youngs_modulus, "Pa")?;
        poisson(&["particles", "poisson_ratio"], p.poisson_ratio)?;
        Material::new("powder", p.density, p.youngs_modulus, p.poisson_ratio)
            .validate()
            .map_err(|e| KeyError::new(at_key(&["particles"]), format!("particles: {e:#}")))?;
        p.clump()?;
        for (key, law) in [
            ("law", Some(&self.law)),
            ("platen_law", self.platen_law.as_ref()),
            ("die_law", self.die_law.as_ref()),
        ] {
            if let Some(l) = law {
                l.validate().map_err(|e| KeyError::new(at_key(&[key]), format!("{key}: {e:#}")))?;
            }
        }
        if let Some(w) = &self.walls {
            if w.youngs_modulus.is_nan() || w.youngs_modulus <= 0.0 {
                return Err(KeyError::new(
                    at_key(&["walls", "youngs_modulus"]),
                    format!(
                        "`walls.youngs_modulus` = {} Pa; allowed: > 0 (inf for rigid walls)",
                        w.youngs_modulus
                    ),
                ));
            }
            poisson(&["walls", "poisson_ratio"], w.poisson_ratio)?;
        }
        self.check_test()
    }

    fn check_test(&self) -> Result<(), KeyError> {
        let t = &self.test;
        finite_pos(&["test", "die_diameter"], t.die_diameter, "m")?;
        let sc = &["test", "consolidation_stresses"];
        if t.consolidation_stresses.is_empty() {
            return Err(KeyError::new(
                at_key(sc),
                "`test.consolidation_stresses` is empty; allowed: one or more finite stresses > 0 (Pa)".into(),
            ));
        }
        for (i, s) in t.consolidation_stresses.iter().enumerate() {
            if !(*s > 0.0 && s.is_finite()) {
                return Err(KeyError::at_index(
                    sc,
                    i,
                    format!("`test.consolidation_stresses[{i}]` = {s} Pa; allowed: a finite value > 0"),
                ));
            }
            if let Some(j) = t.consolidation_stresses[..i].iter().position(|o| (o - s).abs() < 1.0) {
                return Err(KeyError::at_index(
                    sc,
                    i,
                    format!(
                        "`test.consolidation_stresses[{i}]` = {s} Pa repeats [{j}] = {} Pa; allowed: distinct values at least 1 Pa apart",
                        t.consolidation_stresses[j]
                    ),
                ));
            }
        }
        if t.seeds.is_empty() {
            return Err(KeyError::new(
                at_key(&["test", "seeds"]),
                "`test.seeds` is empty; allowed: one or more integers".into(),
            ));
        }
        for (i, s) in t.seeds.iter().enumerate() {
            if t.seeds[..i].contains(s) {
                return Err(KeyError::at_index(
                    &["test", "seeds"],
                    i,
                    format!("`test.seeds[{i}]` = {s} appears twice; allowed: distinct seeds"),
                ));
            }
        }
        if !(t.fill_solid_fraction > 0.0 && t.fill_solid_fraction < 0.6) {
            return Err(KeyError::new(
                at_key(&["test", "fill_solid_fraction"]),
                format!("`test.fill_solid_fraction` = {}; allowed: 0 < φ < 0.6", t.fill_solid_fraction),
            ));
        }
        if let Some(r) = t.consolidation_strain_rate {
            finite_pos(&["test", "consolidation_strain_rate"], r, "1/s")?;
        }
        finite_pos(&["test", "max_inertial_number"], t.max_inertial_number, "")?;
        if let Some(i) = t.consolidation_inertial_number {
            if t.consolidation_strain_rate.is_some() {
                return Err(KeyError::new(
                    at_key(&["test", "consolidation_inertial_number"]),
                    "`test.consolidation_inertial_number` and `test.consolidation_strain_rate` are both given; \
                     allowed: one of them (the inertial number chooses the strain rate per σc)"
                        .into(),
                ));
            }
            if !(i > 0.0 && i <= t.max_inertial_number) {
                return Err(KeyError::new(
                    at_key(&["test", "consolidation_inertial_number"]),
                    format!(
                        "`test.consolidation_inertial_number` = {i}; allowed: 0 < I ≤ test.max_inertial_number = {}",
                        t.max_inertial_number
                    ),
                ));
            }
        }
        finite_pos(&["test", "unconfined_strain_rate"], t.unconfined_strain_rate, "1/s")?;
        finite_pos(&["test", "die_speed"], t.die_speed, "m/s")?;
        finite_nonneg(&["test", "hold_time"], t.hold_time, "s")?;
        finite_nonneg(&["test", "relax_time"], t.relax_time, "s")?;
        finite_nonneg(&["test", "settle_ke"], t.settle_ke, "")?;
        if let Some(d) = t.settle_displacement {
            finite_nonneg(&["test", "settle_displacement"], d, "")?;
        }
        finite_pos(&["test", "max_settle_time"], t.max_settle_time, "s")?;
        finite_nonneg(&["test", "post_peak_strain"], t.post_peak_strain, "")?;
        if !(t.max_unconfined_strain > 0.0 && t.max_unconfined_strain < 1.0) {
            return Err(KeyError::new(
                at_key(&["test", "max_unconfined_strain"]),
                format!("`test.max_unconfined_strain` = {}; allowed: 0 < ε < 1", t.max_unconfined_strain),
            ));
        }
        if let Some(dt) = t.dt {
            finite_pos(&["test", "dt"], dt, "s")?;
        }
        if let Some(s) = t.skin {
            finite_nonneg(&["test", "skin"], s, "m")?;
        }
        if t.record_every == 0 || t.record_every > MAX_RECORD {
            return Err(KeyError::new(
                at_key(&["test", "record_every"]),
                format!(
                    "`test.record_every` = {}; allowed: a whole number from 1 to {MAX_RECORD}",
                    t.record_every
                ),
            ));
        }
        open_range(&["test", "smooth_strain"], t.smooth_strain, 0.0, 0.05, true)?;
        open_range(&["test", "peak_drop"], t.peak_drop, 0.0, 1.0, false)?;
        open_range(&["test", "peak_drop_strain"], t.peak_drop_strain, 0.0, 1.0, false)?;
        open_range(&["test", "plateau_modulus_fraction"], t.plateau_modulus_fraction, 0.0, 1.0, false)?;
        open_range(&["test", "plateau_strain"], t.plateau_strain, 0.0, 0.1, true)?;
        open_range(&["test", "softening_drop"], t.softening_drop, 0.0, 1.0, false)?;
        finite_pos(&["test", "max_inertial_number"], t.max_inertial_number, "")?;
        finite_pos(&["test", "gravity"], t.gravity, "m/s²")?;
        Ok(())
    }
}

fn unit(u: &str) -> String {
    if u.is_empty() {
        String::new()
    } else {
        format!(" {u}")
    }
}

fn finite_pos(path: &[&str], v: f64, u: &str) -> Result<(), KeyError> {
    if v > 0.0 && v.is_finite() {
        return Ok(());
    }
    Err(KeyError::new(
        at_key(path),
        format!("`{}` = {v}{}; allowed: a finite value > 0", path.join("."), unit(u)),
    ))
}

fn finite_nonneg(path: &[&str], v: f64, u: &str) -> Result<(), KeyError> {
    if v >= 0.0 && v.is_finite() {
        return Ok(());
    }
    Err(KeyError::new(
        at_key(path),
        format!("`{}` = {v}{}; allowed: a finite value ≥ 0", path.join("."), unit(u)),
    ))
}

/// `lo < v < hi`, or `lo < v ≤ hi` with `hi_closed`.
fn open_range(path: &[&str], v: f64, lo: f64, hi: f64, hi_closed: bool) -> Result<(), KeyError> {
    if v > lo && (v < hi || (hi_closed && v == hi)) {
        return Ok(());
    }
    let op = if hi_closed { "≤" } else { "<" };
    Err(KeyError::new(
        at_key(path),
        format!("`{}` = {v}; allowed: {lo} < value {op} {hi}", path.join(".")),
    ))
}

fn poisson(path: &[&str], v: f64) -> Result<(), KeyError> {
    if v > -1.0 && v < 0.5 {
        return Ok(());
    }
    Err(KeyError::new(
        at_key(path),
        format!("`{}` = {v}; allowed: -1 < ν < 0.5", path.join(".")),
    ))
}
