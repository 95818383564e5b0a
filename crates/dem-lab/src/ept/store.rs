//! Finished runs kept in the output folder, so that an interrupted sweep continues where it
//! stopped.
//!
//! Each finished (σc, seed) run is written, atomically, the moment it finishes, to
//! `runs/sc<i>_seed<seed>.json` (i: the index of σc in `test.consolidation_stresses`). The file
//! holds a fingerprint of the material (every key except the sweep lists
//! `consolidation_stresses` and `seeds` and the `snapshots` switch, plus the dem version),
//! the format version (`dem-ept-run/2`: a run stored by an older format is recomputed), σc, the
//! seed, the σu rule, the flags and warnings of the run, and every result and recorded row with its floating-point values written
//! exactly (shortest round-trip decimal, `NaN` and `inf` included), so a stored run read back
//! gives the bits it was computed with and the flow function computed from stored runs is
//! byte-identical to an uninterrupted sweep's. A stored run is used only when its fingerprint,
//! σc (bit for bit) and seed match; anything else (another material, a damaged or foreign
//! file) is recomputed and overwritten.

use super::material::EptMaterial;
use super::output::write_atomic;
use super::point::RunResult;
use super::tester::Row;
use anyhow::Context;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The folder of stored runs inside the output folder.
pub const RUNS_DIR: &str = "runs";

/// Version 3: σu of a ductile curve is the plateau stress (the mean over `test.plateau_strain`
/// from the onset) and a first peak is σu only when the curve softens after it; version 2 had
/// the inertial numbers, the fill's settle state and the run's warnings. Runs stored by an
/// older version are recomputed.
const FORMAT: &str = "dem-ept-run/3";

static RULES: [&str; 3] = ["first_peak", "plateau", "global_max"];

static STAGES: [&str; 7] = ["fill", "consolidation", "hold", "unloading", "die_removal", "relax", "unconfined"];

#[derive(Serialize, Deserialize)]
struct StoredRun {
    format: String,
    material: String,
    sigma_c: String,
    seed: u64,
    particles: usize,
    steps: u64,
    values: BTreeMap<String, String>,
    rule: String,
    flags: BTreeMap<String, bool>,
    warnings: Vec<String>,
    /// stage, then time, height, strain, sigma_v, sigma_h, porosity, coordination, kinetic energy.
    rows: Vec<(String, [String; 8])>,
}

/// The fingerprint of `m` that a stored run must match: the material as JSON without the sweep
/// lists and the snapshot switch, with the dem version.
pub fn fingerprint(m: &EptMaterial) -> anyhow::Result<String> {
    let mut v = serde_json::to_value(m).context("ept: material fingerprint")?;
    if let Some(t) = v.get_mut("test").and_then(|t| t.as_object_mut()) {
        t.remove("consolidation_stresses");
        t.remove("seeds");
        t.remove("snapshots");
    }
    Ok(format!("{} {}", env!("CARGO_PKG_VERSION"), serde_json::to_string(&v)?))
}

/// Path of the stored run for σc number `ci` and `seed`.
pub fn run_path(out: &Path, ci: usize, seed: u64) -> PathBuf {
    out.join(RUNS_DIR).join(format!("sc{ci}_seed{seed}.json"))
}

/// A reading as text: `{:?}` is the shortest decimal that parses back to the same bits; a reading
/// that does not exist (NaN, e.g. no plateau found) is stored as `undefined` and ±∞ as
/// `±infinite`, so that no output file carries a non-finite number.
fn x(v: f64) -> String {
    if v.is_nan() {
        "undefined".into()
    } else if v.is_infinite() {
        if v > 0.0 { "infinite" } else { "-infinite" }.into()
    } else {
        format!("{v:?}")
    }
}

/// Reads back what [`x`] wrote.
fn parse_x(t: &str) -> Result<f64, String> {
    match t {
        "undefined" => Ok(f64::NAN),
        "infinite" => Ok(f64::INFINITY),
        "-infinite" => Ok(f64::NEG_INFINITY),
        _ => t.parse::<f64>().map_err(|_| format!("`{t}` is not a number")),
    }
}

fn flags(r: &RunResult) -> [(&'static str, bool); 4] {
    [
        ("fill_settled", r.fill_settled),
        ("no_peak", r.no_peak),
        ("max_at_strain_cap", r.max_at_strain_cap),
        ("quasi_static", r.quasi_static),
    ]
}

fn scalars(r: &RunResult) -> [(&'static str, f64); 28] {
    [
        ("fill_height", r.fill_height),
        ("fill_porosity", r.fill_porosity),
        ("bulk_density", r.bulk_density),
        ("sigma_c_reached", r.sigma_c_reached),
        ("strain_consolidated", r.strain_consolidated),
        ("porosity_consolidated", r.porosity_consolidated),
        ("k0", r.k0),
        ("strain_unloaded", r.strain_unloaded),
        ("recovered_fraction", r.recovered_fraction),
        ("bulk_plasticity", r.bulk_plasticity),
        ("sigma_u", r.sigma_u),
        ("strain_at_peak", r.strain_at_peak),
        ("coordination_at_peak", r.coordination_at_peak),
        ("porosity_at_peak", r.porosity_at_peak),
        ("pull_off_at_peak", r.pull_off_at_peak),
        ("fill_ke_ratio", r.fill_ke_ratio),
        ("sigma_u_first_peak", r.sigma_u_first_peak),
        ("strain_first_peak", r.strain_first_peak),
        ("sigma_u_plateau", r.sigma_u_plateau),
        ("strain_plateau", r.strain_plateau),
        ("sigma_u_max", r.sigma_u_max),
        ("strain_max", r.strain_max),
        ("inertial_consolidation", r.inertial_consolidation),
        ("inertial_unloading", r.inertial_unloading),
        ("inertial_unconfined", r.inertial_unconfined),
        ("wall_seconds", r.wall_seconds),
        // kept for a complete record; σc and the seed are checked separately
        ("sigma_c", r.sigma_c),
        ("seed", r.seed as f64),
    ]
}

/// Stores a finished run (atomically: a temporary file and a rename).
pub fn save(out: &Path, ci: usize, fingerprint: &str, r: &RunResult) -> anyhow::Result<()> {
    let dir = out.join(RUNS_DIR);
    std::fs::create_dir_all(&dir).with_context(|| format!("{}: cannot create the folder of finished runs", dir.display()))?;
    let text = encode(fingerprint, r)?;
    Ok(write_atomic(&run_path(out, ci, r.seed), text.as_bytes())?)
}

/// A finished run as the text [`save`] stores (every value exact); [`decode`] reads it back to
/// the same bits. Also the form in which runs travel between the processes of a job.
pub fn encode(fingerprint: &str, r: &RunResult) -> anyhow::Result<String> {
    let s = StoredRun {
        format: FORMAT.into(),
        material: fingerprint.into(),
        sigma_c: x(r.sigma_c),
        seed: r.seed,
        particles: r.particles,
        steps: r.steps,
        values: scalars(r).iter().map(|(k, v)| (k.to_string(), x(*v))).collect(),
        rule: r.sigma_u_rule.into(),
        flags: flags(r).iter().map(|(k, v)| (k.to_string(), *v)).collect(),
        warnings: r.warnings.clone(),
        rows: r
            .rows
            .iter()
            .map(|w| {
                (
                    w.stage.to_string(),
                    [
                        x(w.time),
                        x(w.height),
                        x(w.strain),
                        x(w.sigma_v),
                        x(w.sigma_h),
                        x(w.porosity),
                        x(w.coordination),
                        x(w.kinetic_energy),
                    ],
                )
            })
            .collect(),
    };
    serde_json::to_string(&s).context("ept: stored run")
}

/// The stored run for σc number `ci` = `sigma_c` and `seed`, if one exists and matches
/// `fingerprint`; `None` otherwise (a file that does not match is reported once and ignored).
pub fn load(out: &Path, ci: usize, sigma_c: f64, seed: u64, fingerprint: &str) -> Option<RunResult> {
    let path = run_path(out, ci, seed);
    let text = std::fs::read_to_string(&path).ok()?;
    match decode(&text, sigma_c, seed, fingerprint) {
        Ok(r) => Some(r),
        Err(e) => {
            tracing::warn!("{}: not used, the run is recomputed: {e}", path.display());
            None
        }
    }
}

/// Reads back what [`encode`] wrote, checking the format, the fingerprint, σc (bit for bit)
/// and the seed; the message says what did not match.
pub fn decode(text: &str, sigma_c: f64, seed: u64, fingerprint: &str) -> Result<RunResult, String> {
    let s: StoredRun = serde_json::from_str(text).map_err(|e| format!("unreadable ({e})"))?;
    if s.format != FORMAT {
        return Err(format!("format `{}`, expected `{FORMAT}`", s.format));
    }
    if s.material != fingerprint {
        return Err("it was computed for another material or dem version".into());
    }
    let f = parse_x;
    if f(&s.sigma_c)?.to_bits() != sigma_c.to_bits() || s.seed != seed {
        return Err(format!(
            "it holds σc = {} Pa, seed {}, expected σc = {sigma_c} Pa, seed {seed}",
            s.sigma_c, s.seed
        ));
    }
    let v = |k: &str| -> Result<f64, String> { f(s.values.get(k).ok_or_else(|| format!("`{k}` missing"))?) };
    let flag = |k: &str| -> Result<bool, String> { s.flags.get(k).copied().ok_or_else(|| format!("`{k}` missing")) };
    let rule: &'static str = RULES
        .iter()
        .find(|n| **n == s.rule.as_str())
        .ok_or_else(|| format!("unknown σu rule `{}`", s.rule))?;
    let mut rows = Vec::with_capacity(s.rows.len());
    for (stage, w) in &s.rows {
        let name: &'static str = STAGES
            .iter()
            .find(|n| **n == stage.as_str())
            .ok_or_else(|| format!("unknown stage `{stage}`"))?;
        rows.push(Row {
            stage: name,
            time: f(&w[0])?,
            height: f(&w[1])?,
            strain: f(&w[2])?,
            sigma_v: f(&w[3])?,
            sigma_h: f(&w[4])?,
            porosity: f(&w[5])?,
            coordination: f(&w[6])?,
            kinetic_energy: f(&w[7])?,
        });
    }
    Ok(RunResult {
        sigma_c,
        seed,
        particles: s.particles,
        fill_height: v("fill_height")?,
        fill_porosity: v("fill_porosity")?,
        bulk_density: v("bulk_density")?,
        fill_settled: flag("fill_settled")?,
        fill_ke_ratio: v("fill_ke_ratio")?,
        sigma_c_reached: v("sigma_c_reached")?,
        strain_consolidated: v("strain_consolidated")?,
        porosity_consolidated: v("porosity_consolidated")?,
        k0: v("k0")?,
        strain_unloaded: v("strain_unloaded")?,
        recovered_fraction: v("recovered_fraction")?,
        bulk_plasticity: v("bulk_plasticity")?,
        sigma_u: v("sigma_u")?,
        strain_at_peak: v("strain_at_peak")?,
        sigma_u_rule: rule,
        sigma_u_first_peak: v("sigma_u_first_peak")?,
        strain_first_peak: v("strain_first_peak")?,
        sigma_u_plateau: v("sigma_u_plateau")?,
        strain_plateau: v("strain_plateau")?,
        sigma_u_max: v("sigma_u_max")?,
        strain_max: v("strain_max")?,
        no_peak: flag("no_peak")?,
        max_at_strain_cap: flag("max_at_strain_cap")?,
        coordination_at_peak: v("coordination_at_peak")?,
        porosity_at_peak: v("porosity_at_peak")?,
        pull_off_at_peak: v("pull_off_at_peak")?,
        inertial_consolidation: v("inertial_consolidation")?,
        inertial_unloading: v("inertial_unloading")?,
        inertial_unconfined: v("inertial_unconfined")?,
        quasi_static: flag("quasi_static")?,
        warnings: s.warnings.clone(),
        steps: s.steps,
        wall_seconds: v("wall_seconds")?,
        rows,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exact_decimal_round_trip() {
        for v in [
            0.1 + 0.2,
            1.0 / 3.0,
            f64::MIN_POSITIVE,
            5e-324,
            1.7976931348623157e308,
            -0.0,
            f64::INFINITY,
        ] {
            assert_eq!(parse_x(&x(v)).map(f64::to_bits), Ok(v.to_bits()), "{v:e}");
        }
        assert!(parse_x(&x(f64::NAN)).is_ok_and(f64::is_nan));
        assert_eq!(x(f64::NAN), "undefined");
        assert!(x(f64::NEG_INFINITY).parse::<f64>().is_err(), "no non-finite number in the file");
    }
}
