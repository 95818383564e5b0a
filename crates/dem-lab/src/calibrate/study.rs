//! The study file of `dem calibrate` (TOML, SI units), read and checked before any run starts.
//!
//! ```toml
//! description = "EPT example powder: pull-off force and adhesive stiffness"
//! test = "ept"                      # the virtual test: "ept" (powder tester) or "concrete"
//! material = "material.toml"        # its material file, relative to this file
//! seeds = [1, 2]                    # seeds of every evaluation (replace test.seeds;
//!                                   # concrete: specimen.seed, one run per seed)
//! confirm_seeds = [101, 102, 103]   # fresh seeds of the confirmation run (default: 3 new ones)
//! seed = 1                          # the study's own seed (design and infill)
//!
//! [[parameter]]
//! key = "law.pull_off_force"        # a numeric key of the material file
//! lower = 2.0e-5                    # bounds, in the key's unit (N)
//! upper = 2.0e-3
//! scale = "log"                     # "linear" (default) or "log"
//!
//! [[measurement]]
//! reading = "sigma_u"               # ept: sigma_u, bulk_density, strain, bulk_plasticity (at
//! sigma_c = 20.0e3                  # sigma_c, Pa) or fill_bulk_density (no sigma_c); concrete:
//!                                   # ucs, sigma_t, youngs_modulus, poisson_ratio (no sigma_c)
//! value = 2300.0                    # Pa (the reading's unit)
//! std = 230.0                       # measurement s.d.; default 10 % of |value|
//! weight = 1.0                      # default 1
//! fit = true                        # false: not fitted, predicted (and reported)
//!
//! [budget]
//! evaluations = 30                  # the most evaluations of the study
//! initial = 10                      # the Latin hypercube, default 5 × parameters
//! batch = 2                         # evaluations proposed (and run) at once, default the cores
//!
//! [scaling]                         # optional: carry the result to another particle size
//! factor = 2.0                      # new mean radius / calibrated mean radius
//! ```
//!
//! Refused before any run, naming the file, line and key: an unknown key; no parameter; a key
//! path the material file does not take as a number (checked by setting it there); bounds that
//! are not finite, not increasing, not positive on a log scale, or outside the law's valid range
//! (the material is built at each bound); no measurement, or none fitted with a positive
//! weight; a reading of the other test; a reading without the σc it needs or with one it does
//! not take; `[scaling]` in a concrete study; a non-finite value
//! or a non-positive s.d.; a budget smaller than the initial design, an initial design smaller
//! than parameters + 1, a batch of 0 or more than 64; empty or repeated seeds.

use crate::ept::locate::{at_key, toml_error, KeyError};
use dem_io::locate::{Seg, Source};
use serde::{Deserialize, Serialize};

/// The virtual test a study runs.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum TestKind {
    /// The Edinburgh Powder Tester sweep (`dem ept`); material: an EPT material file.
    Ept,
    /// The bonded-concrete cylinder and Brazilian disc (`dem concrete`); material: a concrete
    /// material file, whose `specimen.seed` each evaluation seed replaces.
    Concrete,
}

impl TestKind {
    /// The name used in files.
    pub fn name(self) -> &'static str {
        match self {
            Self::Ept => "ept",
            Self::Concrete => "concrete",
        }
    }

    /// The readings this test gives, by file name.
    pub fn readings(self) -> &'static [ReadingKind] {
        match self {
            Self::Ept => &[
                ReadingKind::SigmaU,
                ReadingKind::BulkDensity,
                ReadingKind::Strain,
                ReadingKind::BulkPlasticity,
                ReadingKind::FillBulkDensity,
            ],
            Self::Concrete => &[
                ReadingKind::Ucs,
                ReadingKind::SigmaT,
                ReadingKind::YoungsModulus,
                ReadingKind::PoissonRatio,
            ],
        }
    }
}

/// How a parameter is spaced between its bounds.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum Scale {
    /// Uniform in the value.
    #[default]
    Linear,
    /// Uniform in the logarithm of the value (bounds > 0).
    Log,
}

/// A free parameter: a numeric key of the material file and its bounds.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Parameter {
    /// Dotted key path in the material file, e.g. `law.pull_off_force`, `law.rolling.mu_r`.
    pub key: String,
    /// Lower bound (the key's unit).
    pub lower: f64,
    /// Upper bound (the key's unit), > lower.
    pub upper: f64,
    /// Spacing, default linear.
    #[serde(default)]
    pub scale: Scale,
}

impl Parameter {
    /// The value at unit coordinate `u` ∈ [0, 1].
    pub fn at_unit(&self, u: f64) -> f64 {
        match self.scale {
            Scale::Linear => self.lower + u * (self.upper - self.lower),
            Scale::Log => (self.lower.ln() + u * (self.upper.ln() - self.lower.ln())).exp(),
        }
    }

    /// The unit coordinate of value `v`.
    pub fn to_unit(&self, v: f64) -> f64 {
        match self.scale {
            Scale::Linear => (v - self.lower) / (self.upper - self.lower),
            Scale::Log => (v.ln() - self.lower.ln()) / (self.upper.ln() - self.lower.ln()),
        }
    }
}

/// A reading of the powder tester that a measurement can be compared with.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum ReadingKind {
    /// Unconfined strength σu at σc (Pa), the flow-function value.
    SigmaU,
    /// Bulk density after consolidation to σc, ρ_p (1 − η_c) (kg/m³).
    BulkDensity,
    /// Axial strain of consolidation to σc (−).
    Strain,
    /// Bulk plasticity at σc: the unrecovered fraction of the consolidation strain on unloading (−).
    BulkPlasticity,
    /// Bulk density of the settled fill, before consolidation (kg/m³).
    FillBulkDensity,
    /// Concrete: uniaxial compressive strength, the peak platen stress of the cylinder (Pa).
    Ucs,
    /// Concrete: Brazilian splitting tensile strength 2 P_max/(π D t) of the disc (Pa); the
    /// Eurocode 2 axial f_ctm is 0.9 of it (EN 1992-1-1 §3.1.2(8)).
    SigmaT,
    /// Concrete: the 10-40 % chord modulus of the stress against the gauge (mid-height) strain
    /// of the cylinder (Pa).
    YoungsModulus,
    /// Concrete: Poisson's ratio of the cylinder over the same chord, −lateral/axial strain (−).
    PoissonRatio,
}

impl ReadingKind {
    /// The name used in files.
    pub fn name(self) -> &'static str {
        match self {
            Self::SigmaU => "sigma_u",
            Self::BulkDensity => "bulk_density",
            Self::Strain => "strain",
            Self::BulkPlasticity => "bulk_plasticity",
            Self::FillBulkDensity => "fill_bulk_density",
            Self::Ucs => "ucs",
            Self::SigmaT => "sigma_t",
            Self::YoungsModulus => "youngs_modulus",
            Self::PoissonRatio => "poisson_ratio",
        }
    }

    /// Whether the reading is taken at a consolidation stress.
    pub fn needs_sigma_c(self) -> bool {
        matches!(self, Self::SigmaU | Self::BulkDensity | Self::Strain | Self::BulkPlasticity)
    }

    /// The test that gives the reading.
    pub fn test(self) -> TestKind {
        match self {
            Self::Ucs | Self::SigmaT | Self::YoungsModulus | Self::PoissonRatio => TestKind::Concrete,
            _ => TestKind::Ept,
        }
    }
}

/// A measured value to fit (or to predict).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Measurement {
    /// Which reading.
    pub reading: ReadingKind,
    /// The consolidation stress of the reading (Pa), for the readings taken at one.
    #[serde(default)]
    pub sigma_c: Option<f64>,
    /// The measured value (the reading's unit).
    pub value: f64,
    /// Its standard deviation (the reading's unit), > 0; default 10 % of |value|.
    #[serde(default)]
    pub std: Option<f64>,
    /// Weight in the objective, ≥ 0, default 1.
    #[serde(default = "one")]
    pub weight: f64,
    /// Fitted (true, default) or only predicted (false).
    #[serde(default = "yes")]
    pub fit: bool,
}

impl Measurement {
    /// The standard deviation in effect.
    pub fn std_dev(&self) -> f64 {
        self.std.unwrap_or(0.1 * self.value.abs())
    }

    /// A label naming the reading and its σc (Pa), e.g. `sigma_u@20000`.
    pub fn label(&self) -> String {
        match self.sigma_c {
            Some(s) => format!("{}@{}", self.reading.name(), s),
            None => self.reading.name().to_string(),
        }
    }
}

/// How many evaluations, and how many at once.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Budget {
    /// The most evaluations of the study (initial design included).
    pub evaluations: usize,
    /// Points of the initial Latin hypercube, default 5 × parameters.
    #[serde(default)]
    pub initial: Option<usize>,
    /// Evaluations proposed and run at once, default the number of threads.
    #[serde(default)]
    pub batch: Option<usize>,
    /// Stop once the best J is within the measurement noise (J ≤ the number of fitted
    /// readings), default true; false spends the whole budget (a better map of the
    /// acceptable set).
    #[serde(default = "yes")]
    pub stop_within_noise: bool,
}

/// Carrying the calibrated set to another meso particle size (calibration.md §4).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Scaling {
    /// New mean radius over the calibrated mean radius (−), finite > 0.
    pub factor: f64,
}

/// The study file.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct StudyFile {
    /// One line saying what is calibrated.
    #[serde(default)]
    pub description: String,
    /// The virtual test.
    pub test: TestKind,
    /// Its material file, relative to the study file.
    pub material: String,
    /// Seeds of every evaluation, default `[1]`.
    #[serde(default = "default_seeds")]
    pub seeds: Vec<u64>,
    /// Seeds of the confirmation run, default three seeds above every evaluation seed.
    #[serde(default)]
    pub confirm_seeds: Option<Vec<u64>>,
    /// The study's own seed (design and infill), default 1.
    #[serde(default = "default_study_seed")]
    pub seed: u64,
    /// The free parameters.
    #[serde(default)]
    pub parameter: Vec<Parameter>,
    /// The measurements.
    #[serde(default)]
    pub measurement: Vec<Measurement>,
    /// The budget.
    pub budget: Budget,
    /// Optional scaling of the result to another particle size.
    #[serde(default)]
    pub scaling: Option<Scaling>,
}

fn one() -> f64 {
    1.0
}
fn yes() -> bool {
    true
}
fn default_seeds() -> Vec<u64> {
    vec![1]
}
fn default_study_seed() -> u64 {
    1
}

/// Largest batch.
pub const MAX_BATCH: usize = 64;

impl StudyFile {
    /// Parses `text` (named `name` in errors) and checks every key that needs no material;
    /// errors are located at `name:line:column` and name the key.
    pub fn parse(text: &str, name: &str) -> anyhow::Result<Self> {
        let src = Source::new(name, text);
        let s: StudyFile = toml::from_str(text).map_err(|e| toml_error(&src, &e))?;
        s.check().map_err(|e| e.locate(&src))?;
        Ok(s)
    }

    /// The initial design size in effect.
    pub fn initial(&self) -> usize {
        self.budget.initial.unwrap_or(5 * self.parameter.len())
    }

    /// The batch size in effect.
    pub fn batch(&self) -> usize {
        self.budget
            .batch
            .unwrap_or_else(|| rayon::current_num_threads().clamp(1, MAX_BATCH))
    }

    /// The confirmation seeds in effect.
    pub fn confirmation_seeds(&self) -> Vec<u64> {
        self.confirm_seeds.clone().unwrap_or_else(|| {
            let top = self.seeds.iter().copied().max().unwrap_or(0);
            (1..=3).map(|k| top + 1000 + k).collect()
        })
    }

    fn check(&self) -> Result<(), KeyError> {
        let err = |path: Vec<Seg>, m: String| Err(KeyError::new(path, m));
        let idx = |table: &str, i: usize, key: &str| vec![Seg::from(table), Seg::Index(i), Seg::from(key)];
        seeds(&self.seeds, "seeds")?;
        if let Some(c) = &self.confirm_seeds {
            seeds(c, "confirm_seeds")?;
        }
        if self.parameter.is_empty() {
            return err(
                at_key(&["parameter"]),
                "no `parameter`; allowed: one or more [[parameter]] tables (key, lower, upper)".into(),
            );
        }
        for (i, p) in self.parameter.iter().enumerate() {
            if p.key.trim().is_empty() || p.key.split('.').any(|k| k.trim().is_empty()) {
                return err(
                    idx("parameter", i, "key"),
                    format!(
                        "`parameter[{i}].key` = \"{}\"; allowed: a dotted key path such as \"law.friction\"",
                        p.key
                    ),
                );
            }
            if self.parameter[..i].iter().any(|q| q.key == p.key) {
                return err(
                    idx("parameter", i, "key"),
                    format!("`parameter[{i}].key` = \"{}\" appears twice; allowed: distinct keys", p.key),
                );
            }
            for (k, v) in [("lower", p.lower), ("upper", p.upper)] {
                if !v.is_finite() || (p.scale == Scale::Log && v <= 0.0) {
                    let allowed = if p.scale == Scale::Log {
                        "a finite value > 0 (log scale)"
                    } else {
                        "a finite value"
                    };
                    return err(idx("parameter", i, k), format!("`parameter[{i}].{k}` = {v}; allowed: {allowed}"));
                }
            }
            if p.upper <= p.lower {
                return err(
                    idx("parameter", i, "upper"),
                    format!("`parameter[{i}].upper` = {} ≤ lower = {}; allowed: upper > lower", p.upper, p.lower),
                );
            }
        }
        if self.measurement.is_empty() {
            return err(
                at_key(&["measurement"]),
                "no `measurement`; allowed: one or more [[measurement]] tables (reading, value, ...)".into(),
            );
        }
        for (i, m) in self.measurement.iter().enumerate() {
            if m.reading.test() != self.test {
                let allowed: Vec<&str> = self.test.readings().iter().map(|r| r.name()).collect();
                return err(
                    idx("measurement", i, "reading"),
                    format!(
                        "`measurement[{i}].reading` = \"{}\" is a reading of the {} test; allowed for test = \"{}\": {}",
                        m.reading.name(),
                        m.reading.test().name(),
                        self.test.name(),
                        allowed.join(", ")
                    ),
                );
            }
            match (m.reading.needs_sigma_c(), m.sigma_c) {
                (true, None) => {
                    return err(
                        idx("measurement", i, "reading"),
                        format!(
                            "`measurement[{i}].sigma_c` is missing; allowed: the reading `{}` is taken at a consolidation stress (Pa, > 0)",
                            m.reading.name()
                        ),
                    )
                }
                (false, Some(_)) => {
                    return err(
                        idx("measurement", i, "sigma_c"),
                        format!(
                            "`measurement[{i}].sigma_c` is given; allowed: none for the reading `{}`",
                            m.reading.name()
                        ),
                    )
                }
                (true, Some(s)) if !(s.is_finite() && s > 0.0) => {
                    return err(
                        idx("measurement", i, "sigma_c"),
                        format!("`measurement[{i}].sigma_c` = {s}; allowed: a finite value > 0 (Pa)"),
                    )
                }
                _ => {}
            }
            if !m.value.is_finite() {
                return err(
                    idx("measurement", i, "value"),
                    format!("`measurement[{i}].value` = {}; allowed: a finite value", m.value),
                );
            }
            let s = m.std_dev();
            if !(s.is_finite() && s > 0.0) {
                return err(
                    idx("measurement", i, if m.std.is_some() { "std" } else { "value" }),
                    format!("`measurement[{i}].std` = {s}; allowed: a finite value > 0 (give `std` when the value is 0)"),
                );
            }
            if !(m.weight.is_finite() && m.weight >= 0.0) {
                return err(
                    idx("measurement", i, "weight"),
                    format!("`measurement[{i}].weight` = {}; allowed: a finite value ≥ 0", m.weight),
                );
            }
            if self.measurement[..i].iter().any(|o| o.label() == m.label()) {
                return err(
                    idx("measurement", i, "reading"),
                    format!(
                        "`measurement[{i}]` repeats the reading {}; allowed: one measurement per reading and σc",
                        m.label()
                    ),
                );
            }
        }
        if !self.measurement.iter().any(|m| m.fit && m.weight > 0.0) {
            return err(
                at_key(&["measurement"]),
                "no `measurement` is fitted with a weight > 0; allowed: at least one with fit = true and weight > 0".into(),
            );
        }
        let n0 = self.initial();
        let dim = self.parameter.len();
        if n0 < dim + 1 {
            return err(
                at_key(&["budget", "initial"]),
                format!("`budget.initial` = {n0}; allowed: at least parameters + 1 = {}", dim + 1),
            );
        }
        if self.budget.evaluations < n0 {
            return err(
                at_key(&["budget", "evaluations"]),
                format!(
                    "`budget.evaluations` = {} is smaller than the initial design of {n0} points; allowed: ≥ {n0}",
                    self.budget.evaluations
                ),
            );
        }
        if self.budget.evaluations > 100_000 {
            return err(
                at_key(&["budget", "evaluations"]),
                format!("`budget.evaluations` = {}; allowed: at most 100000", self.budget.evaluations),
            );
        }
        if let Some(b) = self.budget.batch {
            if b == 0 || b > MAX_BATCH {
                return err(
                    at_key(&["budget", "batch"]),
                    format!("`budget.batch` = {b}; allowed: 1 to {MAX_BATCH}"),
                );
            }
        }
        if let Some(s) = &self.scaling {
            if self.test == TestKind::Concrete {
                return err(
                    at_key(&["scaling"]),
                    "`scaling` is given in a concrete study; allowed: only for test = \"ept\" (the rules of calibration.md §4 are those of adhesive contacts, not of bond strengths, whose specimen-size effect they do not cover)".into(),
                );
            }
            if !(s.factor.is_finite() && s.factor > 0.0) {
                return err(
                    at_key(&["scaling", "factor"]),
                    format!("`scaling.factor` = {}; allowed: a finite value > 0", s.factor),
                );
            }
        }
        Ok(())
    }
}

fn seeds(s: &[u64], key: &str) -> Result<(), KeyError> {
    if s.is_empty() {
        return Err(KeyError::new(
            at_key(&[key]),
            format!("`{key}` is empty; allowed: one or more integers"),
        ));
    }
    for (i, v) in s.iter().enumerate() {
        if s[..i].contains(v) {
            return Err(KeyError::at_index(
                &[key],
                i,
                format!("`{key}[{i}]` = {v} appears twice; allowed: distinct seeds"),
            ));
        }
    }
    Ok(())
}
