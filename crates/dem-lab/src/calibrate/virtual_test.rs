//! The virtual test of a study at one parameter vector: the material file with the free
//! parameters set (by key path, in the TOML tree of the material), its seeds and consolidation
//! stresses replaced by the study's, its contact dumps off (`test.pictures = false`); and the
//! readings of the finished sweep beside the measurements (the objective's terms).
//!
//! ## The objective
//!
//! J(θ) = Σ_k w_k ((y_k(θ) − ŷ_k)/s_k)² over the fitted measurements (calibration.md §2), with
//! y_k the mean of the reading over the evaluation's seeds, ŷ_k the measured value and
//! s_k² = s_meas,k² + s_sim,k², s_sim the standard error of the seed mean (the seed scatter of
//! the simulation adds to the measurement's; with one seed it is 0).

use super::outcome::ReadingValue;
use super::study::{Measurement, Parameter, ReadingKind};
use crate::ept::{mean_std, EptMaterial, Sweep};
use anyhow::{bail, Context};

/// The base material of a study: the TOML tree of its file.
#[derive(Debug)]
pub struct BaseMaterial {
    tree: toml::Table,
    name: String,
    material: EptMaterial,
}

impl BaseMaterial {
    /// Parses and checks the material file `text` (named `name` in errors).
    pub fn parse(text: &str, name: &str) -> anyhow::Result<Self> {
        let material = EptMaterial::from_str_named(text, name)?;
        let tree: toml::Table = toml::from_str(text).with_context(|| format!("{name}: not TOML"))?;
        Ok(Self {
            tree,
            name: name.to_string(),
            material,
        })
    }

    /// The material with `values` at the keys of `params`, the seeds `seeds` and the
    /// consolidation stresses `stresses` (Pa), as TOML text and checked (refused as the
    /// material file itself would be, the message naming the parameters).
    pub fn at(&self, params: &[Parameter], values: &[f64], seeds: &[u64], stresses: &[f64]) -> anyhow::Result<(String, EptMaterial)> {
        let mut t = self.tree.clone();
        for (p, &v) in params.iter().zip(values) {
            set_number(&mut t, &p.key, v)?;
        }
        let test = t
            .entry("test")
            .or_insert_with(|| toml::Value::Table(toml::Table::new()))
            .as_table_mut()
            .context("the material's `test` is not a table")?;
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
        let what: Vec<String> = params.iter().zip(values).map(|(p, v)| format!("{} = {v:e}", p.key)).collect();
        let m = EptMaterial::from_str_named(&text, &format!("{} with {}", self.name, what.join(", ")))?;
        Ok((text, m))
    }

    /// The material as its file gives it (before any parameter is set).
    pub fn material(&self) -> &EptMaterial {
        &self.material
    }

    /// The particle density (kg/m³).
    pub fn density(&self) -> f64 {
        self.material.particles.density
    }

    /// The consolidation stresses (Pa) a sweep needs for `measurements` (see [`stresses`]),
    /// the material's own first stress when no measurement has one.
    pub fn stresses(&self, measurements: &[Measurement], fitted_only: bool) -> Vec<f64> {
        let first = self.material.test.consolidation_stresses.first().copied().unwrap_or(f64::NAN);
        stresses(measurements, fitted_only, first)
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

/// The readings of a finished sweep beside `measurements` (those fitted, or all with
/// `fitted_only` false), with each fitted reading's term of J; a reading the sweep lacks (no
/// run at its σc) or that is not finite is an error.
pub fn readings(sweep: &Sweep, density: f64, measurements: &[Measurement], fitted_only: bool) -> anyhow::Result<Vec<ReadingValue>> {
    let mut out = Vec::new();
    for m in measurements.iter().filter(|m| m.fit || !fitted_only) {
        let vals: Vec<f64> = match m.reading {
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
                    .map(|r| match k {
                        ReadingKind::SigmaU => r.sigma_u,
                        ReadingKind::BulkDensity => density * (1.0 - r.porosity_consolidated),
                        ReadingKind::Strain => r.strain_consolidated,
                        _ => r.bulk_plasticity,
                    })
                    .collect()
            }
        };
        if vals.is_empty() {
            bail!("the sweep has no run for the reading {}", m.label());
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
