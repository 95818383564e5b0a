//! The material file of `dem concrete`: the specimens, the particles, the packing, the bonds,
//! the loading and the output of the bonded-concrete tests, with every key's default and range.
//!
//! [`ConcreteMaterial::from_str_named`] parses and checks every key before any work starts;
//! each error is a [`dem_io::ScenarioError`] located at `file:line:column`, naming the key and
//! its allowed range (exit code 2 in the `dem` command line). [`ConcreteMaterial::params`]
//! turns the file into the [`Params`] of the pipeline.
//!
//! ```toml
//! [specimen]
//! diameter = 0.1           # m, the compression cylinder
//! height = 0.2             # m
//! disc_diameter = 0.1      # m, the Brazilian disc
//! disc_thickness = 0.05    # m
//! tests = ["compression", "brazilian"]
//! seed = 2014
//!
//! [particles]
//! distribution = { kind = "uniform", min = 1.28e-3, max = 3.02e-3 }   # radii, m
//! density = 2500.0
//! youngs_modulus = 40e9
//! poisson_ratio = 0.25
//!
//! [bonds]
//! bonds_per_particle = 9.58
//! youngs_modulus = 35e9
//! tensile_strength = 50e6  # mean of the drawn strengths, Pa
//! shear_strength = 100e6
//! strength_law = "weibull" # weibull_modulus = 1.1 (CoV 0.91), or "normal" with strength_cov
//!
//! [loading]
//! speed = 0.05             # m/s, both platens together
//! ```

use crate::ept::locate::{at_key, toml_error, KeyError};
use dem_geometry::{PorosityBasis, SizeDistribution};
use dem_io::locate::Source;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;
use std::path::Path;

use super::Params;

/// The two tests a material file can ask for.
#[derive(Debug, Deserialize, Serialize, Clone, Copy, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum TestKind {
    /// Uniaxial compression of the cylinder: UCS, E, ν.
    Compression,
    /// Brazilian disc: the splitting tensile strength σt = 2P/(πDt).
    Brazilian,
}

/// The specimens and which tests run.
#[derive(Debug, Deserialize, Serialize, Clone)]
#[serde(deny_unknown_fields)]
pub struct SpecimenSpec {
    /// Cylinder diameter (m), > 0; at least 4 of the largest particle diameters. Default 0.1.
    #[serde(default = "d_diameter")]
    pub diameter: f64,
    /// Cylinder height (m), > 0; at least 4 of the largest particle diameters. Default 0.2.
    #[serde(default = "d_height")]
    pub height: f64,
    /// Disc diameter (m), as `diameter`. Default 0.1.
    #[serde(default = "d_diameter")]
    pub disc_diameter: f64,
    /// Disc thickness (m), at least 2 of the largest particle diameters. Default 0.05.
    #[serde(default = "d_thickness")]
    pub disc_thickness: f64,
    /// Tests to run, in this order, each at most once; default both.
    #[serde(default = "d_tests")]
    pub tests: Vec<TestKind>,
    /// Seed of the packing and of the bond strengths. Default 2014.
    #[serde(default = "d_seed")]
    pub seed: u64,
}

/// The spheres.
#[derive(Debug, Deserialize, Serialize, Clone)]
#[serde(deny_unknown_fields)]
pub struct ParticleSpec {
    /// Radius distribution (m), as in the powder tester's material file; default uniform by
    /// number on [1.28, 3.02] mm (bond-model.md §5.1, mean 2.15 mm).
    #[serde(default = "d_distribution")]
    pub distribution: SizeDistribution,
    /// Density (kg/m³), finite > 0. Default 2500.
    #[serde(default = "d_density")]
    pub density: f64,
    /// Young's modulus (Pa), finite > 0. Default 40e9 (G = 16 GPa at ν = 0.25).
    #[serde(default = "d_particle_e")]
    pub youngs_modulus: f64,
    /// Poisson's ratio (−), −1 < ν < 0.5. Default 0.25.
    #[serde(default = "d_particle_nu")]
    pub poisson_ratio: f64,
    /// Friction between touching spheres that are not bonded (−), ≥ 0. Default 1.0.
    #[serde(default = "d_friction")]
    pub friction: f64,
    /// Restitution between touching spheres (−), 0 < e ≤ 1. Default 0.5.
    #[serde(default = "d_restitution")]
    pub restitution: f64,
}

/// Radius-expansion packing (bond-model.md §5.2, method 1).
#[derive(Debug, Deserialize, Serialize, Clone)]
#[serde(deny_unknown_fields)]
pub struct PackingSpec {
    /// Target porosity (−), 0.3 ≤ n ≤ 0.6. Default 0.37.
    #[serde(default = "d_porosity")]
    pub porosity: f64,
    /// Where `porosity` is measured: `"interior"` (default: the cylinder less a layer of
    /// 2 r_max at its walls, bond-model.md §5.2) or `"whole"` (solid volume over the cylinder's
    /// volume, as a specimen table states it; the looser layer at the walls then needs a denser
    /// interior).
    #[serde(default)]
    pub porosity_basis: PorosityBasis,
    /// Friction during the first packing stage (−), ≥ 0. Default 0.05.
    #[serde(default = "d_pack_friction")]
    pub friction: f64,
    /// Local damping during packing (−), 0 ≤ α < 1. Default 0.3.
    #[serde(default = "d_pack_damping")]
    pub local_damping: f64,
    /// Largest locked-in stress of the packing (Pa), finite > 0. Default 1e5.
    #[serde(default = "d_pack_stress")]
    pub max_stress: f64,
}

/// Strength law of the bonds.
#[derive(Debug, Deserialize, Serialize, Clone, Copy, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum StrengthLaw {
    /// Weibull with `weibull_modulus`, scaled so that its mean is the given strength.
    Weibull,
    /// Normal truncated to positive strengths, with `strength_cov` and the given mean as the
    /// drawn strengths' own moments.
    Normal,
}

/// Timoshenko-beam bonds between neighbours (bond-model.md §1, §5.1).
#[derive(Debug, Deserialize, Serialize, Clone)]
#[serde(deny_unknown_fields)]
pub struct BondSpec {
    /// Target bonds per particle Z = 2 N_bonds / N (−), 2 ≤ Z ≤ 14: the contact-radius
    /// multiplier μ_c ∈ [1, 1.5] is chosen for it. Default 9.58.
    #[serde(default = "d_z")]
    pub bonds_per_particle: f64,
    /// Bond Young's modulus E_b (Pa), finite > 0. Default 35e9.
    #[serde(default = "d_bond_e")]
    pub youngs_modulus: f64,
    /// Bond Poisson ratio ν_b (−), −1 < ν < 0.5. Default 0.2.
    #[serde(default = "d_bond_nu")]
    pub poisson_ratio: f64,
    /// Bond radius multiplier λ (−), 0 < λ ≤ 2. Default 1.0.
    #[serde(default = "d_lambda")]
    pub radius_multiplier: f64,
    /// Mean tensile strength of the bonds (Pa), finite > 0. Default 50e6.
    #[serde(default = "d_tensile")]
    pub tensile_strength: f64,
    /// Mean shear strength of the bonds (Pa), finite > 0. Default 100e6.
    #[serde(default = "d_shear")]
    pub shear_strength: f64,
    /// `"weibull"` (default) or `"normal"`.
    #[serde(default = "d_law")]
    pub strength_law: StrengthLaw,
    /// Weibull modulus (−), 0.5 ≤ m ≤ 50 (`weibull` only). Default 1.1 (CoV 0.91).
    #[serde(default)]
    pub weibull_modulus: Option<f64>,
    /// Coefficient of variation of the drawn strengths (−), 0 ≤ c ≤ 0.95 (`normal` only).
    #[serde(default)]
    pub strength_cov: Option<f64>,
}

/// Loading between two plane platens.
#[derive(Debug, Deserialize, Serialize, Clone)]
#[serde(deny_unknown_fields)]
pub struct LoadingSpec {
    /// Closing speed of the platens together (m/s), 1e-4 ≤ v ≤ 1. Default 0.05.
    #[serde(default = "d_speed")]
    pub speed: f64,
    /// Cundall local damping α during loading (−), 0 ≤ α < 1. Default 0.1.
    #[serde(default = "d_damping")]
    pub local_damping: f64,
    /// Platen–particle friction (−), ≥ 0. Default 0 (frictionless platens).
    #[serde(default)]
    pub platen_friction: f64,
    /// The loading stops after the peak once the stress is below this fraction of the peak
    /// (−), 0 < f < 1. Default 0.5.
    #[serde(default = "d_stop")]
    pub stop_fraction: f64,
    /// The loading stops at this platen strain at the latest (−), 0 < ε ≤ 0.1. Default 0.012.
    #[serde(default = "d_max_strain")]
    pub max_strain: f64,
    /// Time step as a fraction of the bonds' stability limit (−), 0 < f ≤ 1. Default 0.7.
    #[serde(default = "d_dt_fraction")]
    pub dt_fraction: f64,
    /// Steps between two rows of the loading curves, ≥ 1. Default 100.
    #[serde(default = "d_sample")]
    pub sample_every: u64,
    /// Load the Brazilian disc through bearing strips (default true; false: plane platens).
    #[serde(default = "d_true")]
    pub bearing_strips: bool,
    /// Strip width (m), 0 < b ≤ disc diameter / 2; default a tenth of the disc diameter (EN
    /// 12390-6: 15 mm for 150 mm).
    #[serde(default)]
    pub strip_width: Option<f64>,
    /// Strip Young's modulus (Pa), finite > 0; default 4e9 (hardboard).
    #[serde(default = "d_strip_e")]
    pub strip_youngs_modulus: f64,
}

/// What is written besides the readings.
#[derive(Debug, Deserialize, Serialize, Clone)]
#[serde(deny_unknown_fields)]
pub struct OutputSpec {
    /// Particle and bond VTU snapshots (one PVD series each) at the start and the end of each
    /// test. Default true.
    #[serde(default = "d_true")]
    pub vtu: bool,
    /// The PNG pictures: particle and bond slices before and after, the crack, the
    /// stress–strain curve. Default true.
    #[serde(default = "d_true")]
    pub pictures: bool,
}

/// A `dem concrete` material file (see the module docs).
#[derive(Debug, Deserialize, Serialize, Clone)]
#[serde(deny_unknown_fields)]
pub struct ConcreteMaterial {
    /// Free text.
    #[serde(default)]
    pub description: String,
    /// The specimens.
    #[serde(default = "d_specimen")]
    pub specimen: SpecimenSpec,
    /// The spheres.
    #[serde(default = "d_particles")]
    pub particles: ParticleSpec,
    /// The packing.
    #[serde(default = "d_packing")]
    pub packing: PackingSpec,
    /// The bonds.
    #[serde(default = "d_bonds")]
    pub bonds: BondSpec,
    /// The loading.
    #[serde(default = "d_loading")]
    pub loading: LoadingSpec,
    /// The output.
    #[serde(default = "d_output")]
    pub output: OutputSpec,
}

fn d_diameter() -> f64 {
    0.1
}
fn d_height() -> f64 {
    0.2
}
fn d_thickness() -> f64 {
    0.05
}
fn d_tests() -> Vec<TestKind> {
    vec![TestKind::Compression, TestKind::Brazilian]
}
fn d_seed() -> u64 {
    2014
}
fn d_distribution() -> SizeDistribution {
    Params::default().distribution
}
fn d_density() -> f64 {
    super::RHO
}
fn d_particle_e() -> f64 {
    super::E_PARTICLE
}
fn d_particle_nu() -> f64 {
    super::NU_PARTICLE
}
fn d_friction() -> f64 {
    1.0
}
fn d_restitution() -> f64 {
    0.5
}
fn d_porosity() -> f64 {
    super::POROSITY
}
fn d_pack_friction() -> f64 {
    0.05
}
fn d_pack_damping() -> f64 {
    0.3
}
fn d_pack_stress() -> f64 {
    1e5
}
fn d_z() -> f64 {
    super::TARGET_Z
}
fn d_bond_e() -> f64 {
    35e9
}
fn d_bond_nu() -> f64 {
    0.2
}
fn d_lambda() -> f64 {
    1.0
}
fn d_tensile() -> f64 {
    50e6
}
fn d_shear() -> f64 {
    100e6
}
fn d_law() -> StrengthLaw {
    StrengthLaw::Weibull
}
fn d_speed() -> f64 {
    0.05
}
fn d_damping() -> f64 {
    0.1
}
fn d_stop() -> f64 {
    0.5
}
fn d_max_strain() -> f64 {
    0.012
}
fn d_dt_fraction() -> f64 {
    0.7
}
fn d_sample() -> u64 {
    100
}
fn d_strip_e() -> f64 {
    4e9
}
fn d_true() -> bool {
    true
}
fn d_specimen() -> SpecimenSpec {
    toml::from_str("").unwrap_or_else(|_| unreachable!("every specimen key has a default"))
}
fn d_particles() -> ParticleSpec {
    toml::from_str("").unwrap_or_else(|_| unreachable!("every particle key has a default"))
}
fn d_packing() -> PackingSpec {
    toml::from_str("").unwrap_or_else(|_| unreachable!("every packing key has a default"))
}
fn d_bonds() -> BondSpec {
    toml::from_str("").unwrap_or_else(|_| unreachable!("every bond key has a default"))
}
fn d_loading() -> LoadingSpec {
    toml::from_str("").unwrap_or_else(|_| unreachable!("every loading key has a default"))
}
fn d_output() -> OutputSpec {
    toml::from_str("").unwrap_or_else(|_| unreachable!("every output key has a default"))
}

/// Largest number of particles the packing of one specimen may hold (estimated before
/// packing from the volume, the porosity and the mean sphere volume).
pub const MAX_PARTICLES: f64 = 2e6;

fn err(path: &[&str], m: String) -> KeyError {
    KeyError::new(at_key(path), m)
}

fn range(path: &[&str], v: f64, lo: f64, hi: f64, lo_open: bool, unit: &str) -> Result<(), KeyError> {
    let ok = v.is_finite() && (if lo_open { v > lo } else { v >= lo }) && v <= hi;
    if ok {
        return Ok(());
    }
    let lo_s = if lo_open { "<" } else { "≤" };
    let u = if unit.is_empty() { String::new() } else { format!(" {unit}") };
    Err(err(
        path,
        format!("`{}` = {v}{u}; allowed: {lo} {lo_s} value ≤ {hi}{u}", path.join(".")),
    ))
}

impl ConcreteMaterial {
    /// Reads and checks the file at `path` (see [`Self::from_str_named`]).
    pub fn load(path: &Path) -> anyhow::Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|e| anyhow::anyhow!("{}: cannot read: {e}", path.display()))?;
        Self::from_str_named(&text, &path.display().to_string())
    }

    /// Parses `text` (named `name` in messages) and checks every key.
    pub fn from_str_named(text: &str, name: &str) -> anyhow::Result<Self> {
        let src = Source::new(name, text);
        let m: ConcreteMaterial = toml::from_str(text).map_err(|e| toml_error(&src, &e))?;
        m.check().map_err(|e| e.locate(&src))?;
        Ok(m)
    }

    /// Every key's range, in file order, and the estimated particle counts.
    pub(crate) fn check(&self) -> Result<(), KeyError> {
        let p = &self.particles;
        p.distribution
            .validate()
            .map_err(|e| err(&["particles", "distribution"], format!("particles.distribution: {e:#}")))?;
        let r_max = p.distribution.max_radius();
        if !(r_max.is_finite() && r_max > 0.0) {
            return Err(err(
                &["particles", "distribution"],
                "particles.distribution: needs a finite largest radius (give `max`)".into(),
            ));
        }
        let d_max = 2.0 * r_max;
        let s = &self.specimen;
        range(&["specimen", "diameter"], s.diameter, 4.0 * d_max, 10.0, false, "m")?;
        range(&["specimen", "height"], s.height, 4.0 * d_max, 10.0, false, "m")?;
        range(&["specimen", "disc_diameter"], s.disc_diameter, 4.0 * d_max, 10.0, false, "m")?;
        range(&["specimen", "disc_thickness"], s.disc_thickness, 2.0 * d_max, 10.0, false, "m")?;
        if s.tests.is_empty() {
            return Err(err(
                &["specimen", "tests"],
                "`specimen.tests` is empty; allowed: \"compression\", \"brazilian\" or both".into(),
            ));
        }
        if s.tests.len() == 2 && s.tests[0] == s.tests[1] {
            return Err(err(
                &["specimen", "tests"],
                "`specimen.tests` names a test twice; allowed: each at most once".into(),
            ));
        }
        range(&["particles", "density"], p.density, 0.0, 1e5, true, "kg/m³")?;
        range(&["particles", "youngs_modulus"], p.youngs_modulus, 0.0, 1e13, true, "Pa")?;
        range(&["particles", "poisson_ratio"], p.poisson_ratio, -1.0, 0.499_999, true, "")?;
        range(&["particles", "friction"], p.friction, 0.0, 10.0, false, "")?;
        range(&["particles", "restitution"], p.restitution, 0.0, 1.0, true, "")?;
        let k = &self.packing;
        range(&["packing", "porosity"], k.porosity, 0.3, 0.6, false, "")?;
        range(&["packing", "friction"], k.friction, 0.0, 10.0, false, "")?;
        range(&["packing", "local_damping"], k.local_damping, 0.0, 0.99, false, "")?;
        range(&["packing", "max_stress"], k.max_stress, 0.0, 1e9, true, "Pa")?;
        let b = &self.bonds;
        range(&["bonds", "bonds_per_particle"], b.bonds_per_particle, 2.0, 14.0, false, "")?;
        range(&["bonds", "youngs_modulus"], b.youngs_modulus, 0.0, 1e13, true, "Pa")?;
        range(&["bonds", "poisson_ratio"], b.poisson_ratio, -1.0, 0.499_999, true, "")?;
        range(&["bonds", "radius_multiplier"], b.radius_multiplier, 0.0, 2.0, true, "")?;
        range(&["bonds", "tensile_strength"], b.tensile_strength, 0.0, 1e12, true, "Pa")?;
        range(&["bonds", "shear_strength"], b.shear_strength, 0.0, 1e12, true, "Pa")?;
        match b.strength_law {
            StrengthLaw::Weibull => {
                if b.strength_cov.is_some() {
                    return Err(err(
                        &["bonds", "strength_cov"],
                        "`bonds.strength_cov` belongs to strength_law = \"normal\"; a Weibull law's spread is `weibull_modulus`".into(),
                    ));
                }
                if let Some(m) = b.weibull_modulus {
                    range(&["bonds", "weibull_modulus"], m, 0.5, 50.0, false, "")?;
                }
            }
            StrengthLaw::Normal => {
                if b.weibull_modulus.is_some() {
                    return Err(err(
                        &["bonds", "weibull_modulus"],
                        "`bonds.weibull_modulus` belongs to strength_law = \"weibull\"; a normal law's spread is `strength_cov`".into(),
                    ));
                }
                let c = b.strength_cov.ok_or_else(|| {
                    err(
                        &["bonds", "strength_law"],
                        "strength_law = \"normal\" needs `bonds.strength_cov` (0 ≤ c ≤ 0.95)".into(),
                    )
                })?;
                range(&["bonds", "strength_cov"], c, 0.0, dem_bond::strength::MAX_NORMAL_COV, false, "")?;
            }
        }
        let l = &self.loading;
        range(&["loading", "speed"], l.speed, 1e-4, 1.0, false, "m/s")?;
        range(&["loading", "local_damping"], l.local_damping, 0.0, 0.99, false, "")?;
        range(&["loading", "platen_friction"], l.platen_friction, 0.0, 10.0, false, "")?;
        range(&["loading", "stop_fraction"], l.stop_fraction, 0.0, 0.99, true, "")?;
        range(&["loading", "max_strain"], l.max_strain, 0.0, 0.1, true, "")?;
        range(&["loading", "dt_fraction"], l.dt_fraction, 0.0, 1.0, true, "")?;
        if let Some(b) = l.strip_width {
            range(&["loading", "strip_width"], b, 0.0, 0.5 * s.disc_diameter, true, "m")?;
        }
        range(&["loading", "strip_youngs_modulus"], l.strip_youngs_modulus, 0.0, 1e13, true, "Pa")?;
        if l.sample_every == 0 {
            return Err(err(
                &["loading", "sample_every"],
                "`loading.sample_every` = 0; allowed: at least 1 step".into(),
            ));
        }
        for (t, key) in [(TestKind::Compression, "diameter"), (TestKind::Brazilian, "disc_diameter")] {
            if !s.tests.contains(&t) {
                continue;
            }
            let n = self.estimated_particles(t);
            dem_core::guard::check_particle_count(n, "concrete: the specimen")
                .map_err(|e| err(&["specimen", key], format!("`specimen.{key}`: {e}")))?;
            if n > MAX_PARTICLES {
                return Err(err(
                    &["specimen", key],
                    format!("`specimen.{key}`: the specimen would hold about {n:.0} spheres; allowed: at most {MAX_PARTICLES:.0} (a smaller specimen or larger spheres)"),
                ));
            }
        }
        Ok(())
    }

    /// Estimated number of spheres of the `test` specimen: solid volume / mean sphere volume.
    pub fn estimated_particles(&self, test: TestKind) -> f64 {
        let s = &self.specimen;
        let v = match test {
            TestKind::Compression => PI * 0.25 * s.diameter * s.diameter * s.height,
            TestKind::Brazilian => PI * 0.25 * s.disc_diameter * s.disc_diameter * s.disc_thickness,
        };
        v * (1.0 - self.packing.porosity) / self.particles.distribution.mean_volume().max(1e-300)
    }

    /// The pipeline's parameters.
    pub fn params(&self) -> Params {
        let (p, k, b, l) = (&self.particles, &self.packing, &self.bonds, &self.loading);
        Params {
            distribution: p.distribution.clone(),
            porosity: k.porosity,
            porosity_basis: k.porosity_basis,
            density: p.density,
            youngs_modulus: p.youngs_modulus,
            poisson_ratio: p.poisson_ratio,
            friction: p.friction,
            restitution: p.restitution,
            bonds_per_particle: b.bonds_per_particle,
            weibull_modulus: b.weibull_modulus.unwrap_or(super::WEIBULL_MODULUS),
            bond_e: b.youngs_modulus,
            bond_nu: b.poisson_ratio,
            lambda: b.radius_multiplier,
            tensile_mean: b.tensile_strength,
            shear_mean: b.shear_strength,
            normal_cov: match b.strength_law {
                StrengthLaw::Weibull => None,
                StrengthLaw::Normal => b.strength_cov,
            },
            speed: l.speed,
            local_damping: l.local_damping,
            platen_friction: l.platen_friction,
            dt_fraction: l.dt_fraction,
            stop_fraction: l.stop_fraction,
            max_strain: l.max_strain,
            sample_every: l.sample_every,
            peak_min_stress: None,
            seed: self.specimen.seed,
            pack_friction: k.friction,
            pack_damping: k.local_damping,
            pack_max_stress: k.max_stress,
            bearing_strip: l.bearing_strips.then(|| super::BearingStrip {
                width: l.strip_width.unwrap_or(self.specimen.disc_diameter / 10.0),
                youngs_modulus: l.strip_youngs_modulus,
            }),
            vtu: self.output.vtu,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_empty_file_is_the_seed_specimen() {
        let m = ConcreteMaterial::from_str_named("", "empty.toml").unwrap_or_else(|e| panic!("{e:#}"));
        let p = m.params();
        let d = Params::default();
        assert_eq!(p.bond_e, d.bond_e);
        assert_eq!(p.tensile_mean, d.tensile_mean);
        assert_eq!(p.weibull_modulus, d.weibull_modulus);
        assert_eq!(p.normal_cov, None);
        assert_eq!(p.seed, d.seed);
        // 100 × 200 mm at porosity 0.37, uniform radii 1.28-3.02 mm: about 20 400 spheres
        let n = m.estimated_particles(TestKind::Compression);
        assert!((n - 20_427.0).abs() < 30.0, "{n}");
    }

    #[test]
    fn the_example_material_files_load() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/concrete");
        let full = ConcreteMaterial::load(&dir.join("material.toml")).unwrap_or_else(|e| panic!("{e:#}"));
        let small = ConcreteMaterial::load(&dir.join("small.toml")).unwrap_or_else(|e| panic!("{e:#}"));
        // the full file writes out the defaults, but for the stop fraction
        let (mut f, d) = (
            full.params(),
            ConcreteMaterial::from_str_named("", "d")
                .unwrap_or_else(|e| panic!("{e:#}"))
                .params(),
        );
        assert_eq!(f.stop_fraction, 0.6);
        f.stop_fraction = d.stop_fraction;
        assert_eq!(format!("{f:?}"), format!("{d:?}"));
        // the small one halves every length
        assert_eq!(small.specimen.diameter, 0.5 * full.specimen.diameter);
        assert_eq!(small.specimen.disc_thickness, 0.5 * full.specimen.disc_thickness);
        let n = small.estimated_particles(TestKind::Compression);
        assert!((2000.0..3000.0).contains(&n), "{n}");
    }

    #[test]
    fn bad_keys_name_the_key_and_the_range() {
        for (text, want) in [
            ("[loading]\nspeed = 0.0\n", "loading.speed"),
            ("[bonds]\nstrength_law = \"normal\"\n", "strength_cov"),
            ("[bonds]\nstrength_cov = 0.5\n", "strength_cov"),
            ("[specimen]\ndiameter = 0.005\n", "specimen.diameter"),
            ("[specimen]\ntests = []\n", "specimen.tests"),
            ("[packing]\nporosity = 0.9\n", "packing.porosity"),
            ("[specimen]\ndiameter = 5.0\nheight = 5.0\n", "specimen.diameter"),
            ("[loadng]\nspeed = 0.1\n", "loading"),
        ] {
            let e = ConcreteMaterial::from_str_named(text, "m.toml")
                .err()
                .map(|e| format!("{e:#}"))
                .unwrap_or_default();
            assert!(e.contains(want) && e.contains("m.toml:"), "{text:?}: {e}");
        }
    }
}
