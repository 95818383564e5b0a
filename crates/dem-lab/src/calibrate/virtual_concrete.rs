//! The concrete virtual test of a study (`test = "concrete"`): the concrete material file of
//! `dem concrete` with the free parameters set, run once per seed of the evaluation (the seed
//! replaces `specimen.seed`; the disc takes seed + 1 as in `dem concrete`), only the tests the
//! measurements need (the cylinder for `ucs`, `youngs_modulus`, `poisson_ratio`, the disc for
//! `sigma_t`), without VTU or pictures. Each seed's suite runs in `seed_S/` of the evaluation's
//! folder (the layout of `dem concrete --out`), so it checkpoints, stops on a signal and
//! continues bit for bit, or is read back once finished.
//!
//! The readings are those of `summary.json`, defined as the laboratory defines them
//! ([`crate::concrete::reading`]): the UCS is the peak mean platen stress; E the 10-40 %
//! chord modulus against the gauge strain over the middle of the cylinder (as an
//! extensometer measures it, not the platen travel); ν over the same chord; σt = 2 P_max/(π D t)
//! of the disc loaded through bearing strips.

use super::study::{Measurement, ReadingKind};
use super::virtual_test::table;
use crate::concrete::material::{ConcreteMaterial, TestKind as ConcreteTest};
use crate::concrete::suite::{self, SuiteOutcome, SuiteProgress};
use anyhow::{bail, Context};
use dem_io::run::Progress;
use std::path::Path;
use std::sync::atomic::AtomicUsize;

/// The readings of one seed's suite (Pa, Pa, Pa, −); `None` for a test not run.
#[derive(Clone, Debug, PartialEq)]
pub struct SeedReadings {
    /// The seed (`specimen.seed`).
    pub seed: u64,
    /// Uniaxial compressive strength (Pa).
    pub ucs: Option<f64>,
    /// Brazilian splitting tensile strength (Pa).
    pub sigma_t: Option<f64>,
    /// Chord modulus against the gauge strain (Pa).
    pub youngs_modulus: Option<f64>,
    /// Poisson's ratio (−).
    pub poisson_ratio: Option<f64>,
}

impl SeedReadings {
    /// The value of reading `k`, if this run has it.
    pub fn get(&self, k: ReadingKind) -> Option<f64> {
        match k {
            ReadingKind::Ucs => self.ucs,
            ReadingKind::SigmaT => self.sigma_t,
            ReadingKind::YoungsModulus => self.youngs_modulus,
            ReadingKind::PoissonRatio => self.poisson_ratio,
            _ => None,
        }
    }
}

/// The tests `measurements` need (those fitted, or all unless `fitted_only`), in suite order.
pub fn tests_for(measurements: &[Measurement], fitted_only: bool) -> Vec<ConcreteTest> {
    let used = |ks: &[ReadingKind]| {
        measurements
            .iter()
            .filter(|m| m.fit || !fitted_only)
            .any(|m| ks.contains(&m.reading))
    };
    let mut t = Vec::new();
    if used(&[ReadingKind::Ucs, ReadingKind::YoungsModulus, ReadingKind::PoissonRatio]) {
        t.push(ConcreteTest::Compression);
    }
    if used(&[ReadingKind::SigmaT]) {
        t.push(ConcreteTest::Brazilian);
    }
    t
}

/// The material tree `t` (parameters already set) once per seed, with `tests` only and no
/// VTU or pictures, checked as the material file itself would be (`what` names the case in
/// messages).
pub fn configure(t: &toml::Table, seeds: &[u64], tests: &[ConcreteTest], what: &str) -> anyhow::Result<Vec<(u64, ConcreteMaterial)>> {
    let mut out = Vec::new();
    for &seed in seeds {
        let mut t = t.clone();
        let spec = table(&mut t, "specimen")?;
        let seed_value = i64::try_from(seed).with_context(|| format!("seed {seed}: allowed at most {}", i64::MAX))?;
        spec.insert("seed".into(), toml::Value::Integer(seed_value));
        let names = tests.iter().map(|&k| toml::Value::String(suite::name(k).into())).collect();
        spec.insert("tests".into(), toml::Value::Array(names));
        let output = table(&mut t, "output")?;
        output.insert("vtu".into(), toml::Value::Boolean(false));
        output.insert("pictures".into(), toml::Value::Boolean(false));
        let text = toml::to_string(&t).context("the material of an evaluation")?;
        out.push((seed, ConcreteMaterial::from_str_named(&text, what)?));
    }
    Ok(out)
}

/// A suite that reports nothing while it runs (its readings and warnings are in its
/// `summary.json`).
struct Silent;

impl SuiteProgress for Silent {
    fn log(&mut self, _line: &str) {}
    fn steps(&mut self, _test: ConcreteTest, _p: &Progress<'_>) {}
}

/// The folder of one seed's suite in an evaluation's folder.
pub fn seed_dir(dir: &Path, seed: u64) -> std::path::PathBuf {
    dir.join(format!("seed_{seed}"))
}

/// Runs (or continues, or reads back) the suite of every seed in `dir`; `None` when a signal
/// stopped one.
pub fn run(runs: &[(u64, ConcreteMaterial)], dir: &Path, stop: &AtomicUsize) -> anyhow::Result<Option<Vec<SeedReadings>>> {
    let mut out = Vec::new();
    for (seed, m) in runs {
        let d = seed_dir(dir, *seed);
        std::fs::create_dir_all(&d).with_context(|| format!("{}: cannot create", d.display()))?;
        match suite::run(m, &d, stop, &mut Silent).with_context(|| format!("the concrete tests of seed {seed}"))? {
            SuiteOutcome::Stopped { .. } => return Ok(None),
            SuiteOutcome::Done(summary) => out.push(from_summary(*seed, &summary)?),
        }
    }
    Ok(Some(out))
}

/// The readings of a suite's `summary.json` (see the module docs).
fn from_summary(seed: u64, s: &serde_json::Value) -> anyhow::Result<SeedReadings> {
    let get = |test: &str, key: &str| -> anyhow::Result<Option<f64>> {
        match s.get(test).and_then(|t| t.get("readings")) {
            None => Ok(None),
            Some(r) => match r.get(key).and_then(serde_json::Value::as_f64) {
                Some(v) => Ok(Some(v)),
                None => bail!("seed {seed}: the {test} readings have no number `{key}`"),
            },
        }
    };
    Ok(SeedReadings {
        seed,
        ucs: get("compression", "ucs_pa")?,
        youngs_modulus: get("compression", "e_chord_gauge_pa")?,
        poisson_ratio: get("compression", "poisson")?,
        sigma_t: get("brazilian", "sigma_t_pa")?,
    })
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    fn m(reading: ReadingKind, fit: bool) -> Measurement {
        Measurement {
            reading,
            sigma_c: None,
            value: 1.0,
            std: None,
            weight: 1.0,
            fit,
        }
    }

    #[test]
    fn only_the_tests_the_readings_need() {
        let ms = [m(ReadingKind::SigmaT, true), m(ReadingKind::PoissonRatio, false)];
        assert_eq!(tests_for(&ms, true), vec![ConcreteTest::Brazilian]);
        assert_eq!(tests_for(&ms, false), vec![ConcreteTest::Compression, ConcreteTest::Brazilian]);
    }

    #[test]
    fn each_seed_replaces_the_specimen_seed_and_turns_the_pictures_off() {
        let t: toml::Table = toml::from_str("[specimen]\nseed = 5\n[output]\nvtu = true\n").unwrap();
        let runs = configure(&t, &[7, 8], &[ConcreteTest::Compression], "test").unwrap();
        assert_eq!(runs.iter().map(|r| r.1.specimen.seed).collect::<Vec<_>>(), vec![7, 8]);
        assert!(runs.iter().all(|r| !r.1.output.vtu && !r.1.output.pictures));
        assert_eq!(runs[0].1.specimen.tests, vec![ConcreteTest::Compression]);
        assert!(configure(&t, &[u64::MAX], &[ConcreteTest::Compression], "test").is_err());
    }
}
