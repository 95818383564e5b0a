//! The virtual test of a study at one parameter vector: the material file with the free
//! parameters set (by key path, in the TOML tree of the material) and its seeds replaced by the
//! study's; for the powder tester its consolidation stresses replaced by those of the
//! measurements and its contact dumps off (`test.pictures = false`), for the concrete test see
//! [`super::virtual_concrete`]; and the readings of the finished runs beside the measurements
//! (the objective's terms).
//!
//! ## The objective
//!
//! J(θ) = Σ_k w_k ((y_k(θ) − ŷ_k)/s_k)² over the fitted measurements (calibration.md §2), with
//! y_k the mean of the reading over the evaluation's seeds, ŷ_k the measured value and
//! s_k² = s_meas,k² + s_sim,k², s_sim the standard error of the seed mean (the seed scatter of
//! the simulation adds to the measurement's; with one seed it is 0).

use super::outcome::ReadingValue;
use super::study::{Measurement, Parameter, ReadingKind, TestKind};
use super::virtual_concrete::{self, SeedReadings};
use crate::concrete::material::ConcreteMaterial;
use crate::ept::{mean_std, run_sweep_until, EptMaterial, Sweep, SweepState};
use anyhow::{bail, Context};
use std::path::Path;
use std::sync::atomic::AtomicUsize;

/// The parsed material: the powder tester's, or a checked concrete material (set up per seed
/// by [`virtual_concrete::configure`]).
#[derive(Debug)]
enum Parsed {
    Ept(Box<EptMaterial>),
    Concrete,
}

/// The base material of a study: the TOML tree of its file and the material it gives.
#[derive(Debug)]
pub struct BaseMaterial {
    tree: toml::Table,
    name: String,
    material: Parsed,
}

/// The virtual test at one parameter vector, ready to run.
#[derive(Debug)]
pub enum Configured {
    /// A powder-tester sweep over the seeds and consolidation stresses.
    Ept(Box<EptMaterial>),
    /// One concrete suite per seed.
    Concrete(Vec<(u64, ConcreteMaterial)>),
}

/// The finished virtual test.
#[derive(Debug)]
pub enum Finished {
    /// The powder-tester sweep.
    Ept(Sweep),
    /// The readings of each seed's concrete suite.
    Concrete(Vec<SeedReadings>),
}

impl BaseMaterial {
    /// Parses and checks the material file `text` of a `test` study (named `name` in errors).
    pub fn parse(test: TestKind, text: &str, name: &str) -> anyhow::Result<Self> {
        let material = match test {
            TestKind::Ept => Parsed::Ept(Box::new(EptMaterial::from_str_named(text, name)?)),
            TestKind::Concrete => {
                ConcreteMaterial::from_str_named(text, name)?;
                Parsed::Concrete
            }
        };
        let tree: toml::Table = toml::from_str(text).with_context(|| format!("{name}: not TOML"))?;
        Ok(Self {
            tree,
            name: name.to_string(),
            material,
        })
    }

    /// The virtual test with `values` at the keys of `params` and the seeds `seeds`, for the
    /// readings of `measurements` (the fitted ones only with `fitted_only`: the consolidation
    /// stresses of the sweep, the concrete tests run); checked as the material file itself
    /// would be, the message naming the parameters.
    pub fn at(
        &self,
        params: &[Parameter],
        values: &[f64],
        seeds: &[u64],
        measurements: &[Measurement],
        fitted_only: bool,
    ) -> anyhow::Result<Configured> {
        let mut t = self.tree.clone();
        for (p, &v) in params.iter().zip(values) {
            set_number(&mut t, &p.key, v)?;
        }
        let what: Vec<String> = params.iter().zip(values).map(|(p, v)| format!("{} = {v:e}", p.key)).collect();
        let what = format!("{} with {}", self.name, what.join(", "));
        if let Parsed::Concrete = self.material {
            let tests = virtual_concrete::tests_for(measurements, fitted_only);
            return Ok(Configured::Concrete(virtual_concrete::configure(&t, seeds, &tests, &what)?));
        }
        let stresses = self.stresses(measurements, fitted_only);
        let test = table(&mut t, "test")?;
        test.insert(
            "seeds".into(),
            toml::Value::Array(seeds.iter().map(|&s| toml::Value::Integer(s as i64)).collect()),
        );
        test.insert(
            "consolidation_stresses".into(),
            toml::Value::Array(stresses.iter().map(|&s| toml::Value::Float(s)).collect()),
        );
        test.insert("pictures".into(), toml::Value::Boolean(false));
        let text = toml::to_string(&t).context("the material of an evaluation")?;
        Ok(Configured::Ept(Box::new(EptMaterial::from_str_named(&text, &what)?)))
    }

    /// Runs (or continues, or reads back) the configured test in `dir`; `None` when a signal
    /// stopped it (its checkpoints are kept).
    pub fn run(&self, c: &Configured, dir: &Path, stop: &AtomicUsize) -> anyhow::Result<Option<Finished>> {
        match c {
            Configured::Ept(m) => {
                let s = run_sweep_until(m, Some(dir), None, Some(stop))?;
                Ok((s.state == SweepState::Complete).then_some(Finished::Ept(s)))
            }
            Configured::Concrete(runs) => Ok(virtual_concrete::run(runs, dir, stop)?.map(Finished::Concrete)),
        }
    }

    /// The consolidation stresses (Pa) a sweep needs for `measurements` (see [`stresses`]),
    /// the material's own first stress when no measurement has one (empty for concrete).
    fn stresses(&self, measurements: &[Measurement], fitted_only: bool) -> Vec<f64> {
        match &self.material {
            Parsed::Ept(m) => {
                let first = m.test.consolidation_stresses.first().copied().unwrap_or(f64::NAN);
                stresses(measurements, fitted_only, first)
            }
            Parsed::Concrete => Vec::new(),
        }
    }

    /// The number at a dotted key path of the material file, if there is one.
    pub fn number(&self, key: &str) -> Option<f64> {
        let (last, tables) = key.rsplit_once('.').map_or((key, ""), |(t, l)| (l, t));
        let mut t = &self.tree;
        for k in tables.split('.').filter(|k| !k.is_empty()) {
            t = t.get(k.trim())?.as_table()?;
        }
        let v = t.get(last.trim())?;
        v.as_float().or_else(|| v.as_integer().map(|i| i as f64))
    }

    /// The readings of a finished test beside `measurements` (see [`readings`]).
    pub fn readings(&self, f: &Finished, measurements: &[Measurement], fitted_only: bool) -> anyhow::Result<Vec<ReadingValue>> {
        match f {
            Finished::Ept(s) => {
                let density = match &self.material {
                    Parsed::Ept(m) => m.particles.density,
                    Parsed::Concrete => f64::NAN,
                };
                readings(measurements, fitted_only, |m| sweep_values(s, density, m))
            }
            Finished::Concrete(runs) => readings(measurements, fitted_only, |m| {
                runs.iter().filter_map(|r| r.get(m.reading)).collect()
            }),
        }
    }
}

/// The table at `key` of `t`, created when missing; a non-table there is refused.
pub(super) fn table<'a>(t: &'a mut toml::Table, key: &str) -> anyhow::Result<&'a mut toml::Table> {
    t.entry(key)
        .or_insert_with(|| toml::Value::Table(toml::Table::new()))
        .as_table_mut()
        .with_context(|| format!("the material's `{key}` is not a table"))
}

/// Sets the number at the dotted `key` of `t`, creating missing tables; a path through a
/// non-table or onto a non-number is refused.
fn set_number(t: &mut toml::Table, key: &str, v: f64) -> anyhow::Result<()> {
    let parts: Vec<&str> = key.split('.').map(str::trim).collect();
    let mut cur = t;
    for (i, k) in parts.iter().enumerate() {
        if i + 1 == parts.len() {
            if let Some(old) = cur.get(*k) {
                if !(old.is_float() || old.is_integer()) {
                    bail!("`{key}` holds a {} in the material file, not a number", old.type_str());
                }
            }
            cur.insert(k.to_string(), toml::Value::Float(v));
            return Ok(());
        }
        let next = cur.entry(k.to_string()).or_insert_with(|| toml::Value::Table(toml::Table::new()));
        cur = match next.as_table_mut() {
            Some(x) => x,
            None => bail!("`{key}`: `{}` is not a table in the material file", parts[..=i].join(".")),
        };
    }
    bail!("`{key}`: an empty key path")
}

/// The consolidation stresses (Pa) a sweep needs for `measurements` (sorted, distinct), those
/// of the fitted ones only when `fitted_only`; `fallback` (the material's own first stress)
/// when none has one.
pub fn stresses(measurements: &[Measurement], fitted_only: bool, fallback: f64) -> Vec<f64> {
    let mut s: Vec<f64> = measurements
        .iter()
        .filter(|m| m.fit || !fitted_only)
        .filter_map(|m| m.sigma_c)
        .collect();
    s.sort_by(f64::total_cmp);
    s.dedup();
    if s.is_empty() {
        s.push(fallback);
    }
    s
}

/// The values of a sweep (one per seed) for measurement `m`.
fn sweep_values(sweep: &Sweep, density: f64, m: &Measurement) -> Vec<f64> {
    match m.reading {
        ReadingKind::FillBulkDensity => {
            // every σc of a seed continues the same fill: one value per seed
            let first = sweep.runs.iter().map(|r| r.sigma_c).fold(f64::INFINITY, f64::min);
            sweep.runs.iter().filter(|r| r.sigma_c == first).map(|r| r.bulk_density).collect()
        }
        k => {
            let sc = m.sigma_c.unwrap_or(f64::NAN);
            sweep
                .runs
                .iter()
                .filter(|r| (r.sigma_c - sc).abs() <= 1e-9 * sc.abs())
                .filter_map(|r| match k {
                    ReadingKind::SigmaU => Some(r.sigma_u),
                    ReadingKind::BulkDensity => Some(density * (1.0 - r.porosity_consolidated)),
                    ReadingKind::Strain => Some(r.strain_consolidated),
                    ReadingKind::BulkPlasticity => Some(r.bulk_plasticity),
                    _ => None,
                })
                .collect()
        }
    }
}

/// The readings beside `measurements` (those fitted, or all with `fitted_only` false), each
/// from the values over the seeds that `values` gives, with each fitted reading's term of J;
/// a reading without values (no run gave it) or that is not finite is an error.
pub fn readings(
    measurements: &[Measurement],
    fitted_only: bool,
    values: impl Fn(&Measurement) -> Vec<f64>,
) -> anyhow::Result<Vec<ReadingValue>> {
    let mut out = Vec::new();
    for m in measurements.iter().filter(|m| m.fit || !fitted_only) {
        let vals = values(m);
        if vals.is_empty() {
            bail!("the virtual test has no run for the reading {}", m.label());
        }
        let (mean, std) = mean_std(&vals);
        if !(mean.is_finite() && std.is_finite()) {
            bail!("the reading {} is not finite ({mean})", m.label());
        }
        let se = std / (vals.len() as f64).sqrt();
        let s2 = m.std_dev().powi(2) + se * se;
        let term = if m.fit { m.weight * (mean - m.value).powi(2) / s2 } else { 0.0 };
        out.push(ReadingValue {
            label: m.label(),
            reading: m.reading.name().to_string(),
            sigma_c: m.sigma_c,
            mean,
            std_error: se,
            std,
            measured: m.value,
            measured_std: m.std_dev(),
            fit: m.fit,
            term,
        });
    }
    Ok(out)
}

/// J of a set of readings: the sum of the fitted terms.
pub fn objective(r: &[ReadingValue]) -> f64 {
    r.iter().filter(|x| x.fit).map(|x| x.term).sum()
}
