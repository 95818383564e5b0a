//! One (σc, seed) run of the powder tester, run by the scenario runner of `dem-io`: its stage
//! program ([`super::program`](mod@super::program)) is written into the run's folder and run there, with
//! checkpoints, `dem resume`, progress and the common VTU/PVD/CSV output; the readings of the
//! run ([`RunResult`]) are then taken from what the runner wrote (`summary.json` readings and
//! stage ends, `series.csv` rows).
//!
//! # A run's folder
//!
//! `OUT/run_sc<σc Pa>_seed<seed>/` holds `program.toml` and `fill_seed<seed>.csv` (the
//! program, as `dem ept --write-scenario` writes it) and the runner's output (`scenario.toml`,
//! `series.csv`, `summary.json`, `checkpoint.ckpt`, `particles.pvd`, ...). A folder whose
//! `summary.json` says the run finished is read back; one whose checkpoint belongs to the same
//! program is continued from it (bit for bit); anything else is run afresh.
//!
//! # Readings
//!
//! All from the runner's output (ept.md §5.1; stresses compressive-positive, Pa): h₀ =
//! `fill_height`; σc reached = the mean platen stress of the second half of the hold
//! (`hold_mean`); K₀ = σ_h/σ_v at the end of the hold with σ_h = `die_load`/(2πR h); the
//! unconfined curve from the `series.csv` rows of the `unconfined` stage, strain (h_u − h)/h_u
//! with h_u = `sample_height`, read by [`super::reading`]; the pull-off force is the mean over
//! the contacts at the end of the test (`end_pull_off`).

use super::material::EptMaterial;
use super::program::{program, Program};
use super::reading::{inertial_number, read, Point, ReadingConfig};
use super::tester::Row;
use anyhow::{bail, Context};
use dem_io::run::{Outcome, Progress as StepProgress, Runner};
use serde::Serialize;
use std::collections::BTreeMap;
use std::f64::consts::PI;
use std::path::Path;
use std::sync::atomic::AtomicUsize;

/// Name of the program file in a run's folder.
pub const PROGRAM_FILE: &str = "program.toml";

/// Results of one (σc, seed) run. The unconfined readings are those of [`super::reading`].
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
    /// Fill porosity η_f (−), measured on the settled state the run continues.
    pub fill_porosity: f64,
    /// Bulk density after fill (kg/m³).
    pub bulk_density: f64,
    /// Whether the fill met a settle criterion (the `fill` stage of [`super::program`](mod@super::program)).
    pub fill_settled: bool,
    /// E_kin / (N m̄ g d̄) at the end of the fill (−).
    pub fill_ke_ratio: f64,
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
    /// Unconfined strength σu (Pa): the first peak of a brittle (softening) curve, else the
    /// plateau stress, else the global maximum of the smoothed curve (`sigma_u_rule` says which;
    /// [`super::reading`]).
    pub sigma_u: f64,
    /// Unconfined strain at the σu reading (−).
    pub strain_at_peak: f64,
    /// Which reading σu is: `first_peak`, `plateau` or `global_max`.
    pub sigma_u_rule: &'static str,
    /// First peak of the smoothed curve (Pa; NaN when it has none).
    pub sigma_u_first_peak: f64,
    /// Strain at the first peak (−; NaN when none).
    pub strain_first_peak: f64,
    /// Plateau stress: the mean smoothed stress over `test.plateau_strain` from the plateau
    /// onset (Pa; NaN when no onset was found or the curve ended before the band).
    pub sigma_u_plateau: f64,
    /// Strain at the onset of the plateau (−; NaN when none).
    pub strain_plateau: f64,
    /// Global maximum of the smoothed curve (Pa; the old reading, for comparison).
    pub sigma_u_max: f64,
    /// Strain at the global maximum (−).
    pub strain_max: f64,
    /// σu is not a peak: the curve has no first peak, or one that is a fluctuation of its
    /// plateau (σu is the plateau stress or the global maximum).
    pub no_peak: bool,
    /// The global maximum sits at the strain cap `test.max_unconfined_strain`.
    pub max_at_strain_cap: bool,
    /// Coordination number at the σu reading (−).
    pub coordination_at_peak: f64,
    /// Porosity at the σu reading (−).
    pub porosity_at_peak: f64,
    /// Mean pull-off force magnitude of the particle contacts at the end of the unconfined
    /// compression (N; `post_peak_strain` past the first peak).
    pub pull_off_at_peak: f64,
    /// Inertial number of confined consolidation at σc (−; [`super::reading`]).
    pub inertial_consolidation: f64,
    /// Inertial number of unloading, at its start (σc) (−).
    pub inertial_unloading: f64,
    /// Inertial number of unconfined compression at the σu reading (−).
    pub inertial_unconfined: f64,
    /// Every inertial number is at most `test.max_inertial_number`.
    pub quasi_static: bool,
    /// Warnings of the run (also logged): an unsettled fill, an inertial number above the
    /// bound, a maximum at the strain cap, σu taken as the global maximum.
    pub warnings: Vec<String>,
    /// Simulated steps.
    pub steps: u64,
    /// Wall-clock seconds.
    pub wall_seconds: f64,
    /// Every recorded row.
    #[serde(skip)]
    pub rows: Vec<Row>,
}

/// The reading settings of a material.
pub(crate) fn reading_config(m: &EptMaterial) -> ReadingConfig {
    let t = &m.test;
    ReadingConfig {
        smooth_strain: t.smooth_strain,
        peak_drop: t.peak_drop,
        peak_drop_strain: t.peak_drop_strain,
        plateau_modulus_fraction: t.plateau_modulus_fraction,
        plateau_strain: t.plateau_strain,
        softening_drop: t.softening_drop,
        max_strain: t.max_unconfined_strain,
    }
}

/// How [`run_point`] ended.
#[derive(Debug)]
pub enum PointOutcome {
    /// The run finished (now or earlier) and was read.
    Done(Box<RunResult>),
    /// Stopped by a signal after writing a checkpoint in the run's folder.
    Stopped {
        /// The signal number.
        signal: usize,
    },
}

/// Writes the program of (σc, seed) into `dir` ([`PROGRAM_FILE`] and its particle file), only
/// where the files differ, and returns it.
pub fn write_program(m: &EptMaterial, sigma_c: f64, seed: u64, dir: &Path) -> anyhow::Result<Program> {
    let p = program(m, sigma_c, seed)?;
    std::fs::create_dir_all(dir).with_context(|| format!("{}: cannot create the run folder", dir.display()))?;
    let mut files = vec![(PROGRAM_FILE, &p.scenario)];
    if let Some(f) = &p.particles_file {
        files.push((f.as_str(), &p.particles_csv));
    }
    for (name, text) in files {
        let path = dir.join(name);
        if std::fs::read_to_string(&path).ok().as_deref() != Some(text.as_str()) {
            dem_io::write_atomic(&path, text.as_bytes())?;
        }
    }
    Ok(p)
}

fn summary(dir: &Path) -> Option<serde_json::Value> {
    let t = std::fs::read_to_string(dir.join(dem_io::run::SUMMARY)).ok()?;
    serde_json::from_str(&t).ok()
}

/// Runs (or continues, or reads back) the run of (σc, seed) in `dir` (see the module docs).
/// `stop` holds a signal number once the run should stop; `progress` sees the runner's
/// progress reports.
pub fn run_point(
    m: &EptMaterial,
    sigma_c: f64,
    seed: u64,
    dir: &Path,
    stop: &AtomicUsize,
    progress: &mut dyn FnMut(&StepProgress<'_>),
) -> anyhow::Result<PointOutcome> {
    let p = write_program(m, sigma_c, seed, dir)?;
    let path = dir.join(PROGRAM_FILE);
    let ours = std::fs::read_to_string(dir.join(dem_io::run::SCENARIO_COPY)).ok().as_deref() == Some(p.scenario.as_str());
    let s = summary(dir);
    let finished = ours
        && s.as_ref()
            .is_some_and(|s| s["interrupted"] == false && s.get("failed").is_none() && s["stages"].is_array());
    if !finished {
        let ck_path = dir.join(dem_io::run::CHECKPOINT);
        let resumable = ours && s.as_ref().is_some_and(|s| s["interrupted"] == true) && ck_path.is_file();
        let mut runner = if resumable {
            let ck = dem_io::checkpoint::read(&ck_path)?;
            Runner::resume(ck, dir)?
        } else {
            let sc = dem_io::load(&path)?;
            dem_io::run::check_out_dir(dir, &sc.text, true)?;
            Runner::new(sc, &path, dir)?
        };
        match runner.run(stop, progress)? {
            Outcome::Finished(_) => {}
            Outcome::Interrupted { signal, .. } => return Ok(PointOutcome::Stopped { signal }),
        }
    }
    Ok(PointOutcome::Done(Box::new(read_run(m, sigma_c, seed, &p, dir)?)))
}

/// The rows of `series.csv` with their stage, and the stages' (name, end step, reason).
struct Series {
    rows: Vec<(usize, BTreeMap<&'static str, f64>)>,
}

const STAGES: [&str; 8] = [
    "fill",
    "consolidation",
    "hold",
    "hold_end",
    "unloading",
    "die_removal",
    "relax",
    "unconfined",
];

/// The stage name of a row as the run's CSV reports it (`hold_end` is part of the hold).
fn row_stage(k: usize) -> &'static str {
    match STAGES[k] {
        "hold_end" => "hold",
        s => s,
    }
}

fn read_series(dir: &Path, ends: &[u64]) -> anyhow::Result<Series> {
    let path = dir.join(dem_io::run::SERIES);
    let text = std::fs::read_to_string(&path).with_context(|| format!("{}: cannot read", path.display()))?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().context("series.csv is empty")?.split(',').collect();
    let cols = [
        ("step", "step"),
        ("time", "time"),
        ("kinetic_energy", "kinetic_energy"),
        ("coordination", "coordination"),
        ("wall2_z", "platen_z"),
        ("wall2_fz", "platen_fz"),
        ("wall1_fn", "die_fn"),
    ];
    let idx: Vec<(usize, &'static str)> = cols
        .iter()
        .map(|(c, k)| {
            header
                .iter()
                .position(|h| h == c)
                .map(|i| (i, *k))
                .with_context(|| format!("{}: no column `{c}`", path.display()))
        })
        .collect::<anyhow::Result<_>>()?;
    let mut rows = Vec::new();
    for l in lines {
        let f: Vec<&str> = l.split(',').collect();
        let mut v = BTreeMap::new();
        for &(i, k) in &idx {
            let x: f64 = f
                .get(i)
                .and_then(|s| s.parse().ok())
                .with_context(|| format!("{}: row `{l}`: column {i} unreadable", path.display()))?;
            v.insert(k, x);
        }
        let step = v["step"] as u64;
        let stage = ends.iter().position(|&e| step <= e).unwrap_or(ends.len().saturating_sub(1));
        rows.push((stage, v));
    }
    Ok(Series { rows })
}

/// The readings of a finished run in `dir` (see the module docs).
pub fn read_run(m: &EptMaterial, sigma_c: f64, seed: u64, p: &Program, dir: &Path) -> anyhow::Result<RunResult> {
    let s = summary(dir).with_context(|| format!("{}: no summary.json", dir.display()))?;
    let stages = s["stages"].as_array().context("summary.json: no stages")?;
    if stages.len() != STAGES.len() {
        bail!(
            "{}: {} stages finished, the program has {}",
            dir.display(),
            stages.len(),
            STAGES.len()
        );
    }
    let reason = |k: usize| stages[k]["reason"].as_str().unwrap_or("").to_string();
    let ends: Vec<u64> = stages.iter().map(|x| x["end_step"].as_u64().unwrap_or(0)).collect();
    let rd = |name: &str| -> anyhow::Result<f64> {
        s["readings"][name]
            .as_f64()
            .with_context(|| format!("{}: summary.json has no reading `{name}`", dir.display()))
    };
    if reason(1).starts_with("time") {
        bail!(
            "ept: consolidation did not reach σc = {sigma_c} Pa before 90 % strain ({})",
            reason(1)
        );
    }
    if reason(4).starts_with("time") {
        bail!("ept: unloading did not release the platen ({})", reason(4));
    }
    let t = &m.test;
    let area = PI * p.die_radius * p.die_radius;
    // clumps: the mass the insertion placed (the clumps' union mass in `exact` mode), and the
    // union volume of that mass (the overlaps counted once)
    let (v_s, mass) = match p.clump_volume_per_mass {
        None => (p.solid_volume, p.mass),
        Some(k) => {
            let placed = rd(&format!("{}_inserted_count", super::program::FILL_INSERTION))?;
            if placed != p.count as f64 {
                bail!(
                    "ept: the fill placed {placed} of {} clumps; lower `test.fill_solid_fraction` (the bounding spheres' \
                     solid fraction in the fill cylinder)",
                    p.count
                );
            }
            let mass = rd(&format!("{}_inserted_mass", super::program::FILL_INSERTION))?;
            (mass * k, mass)
        }
    };
    let d = p.d_mean;
    let rho = m.particles.density;
    let h0 = rd("fill_height")?;
    let h_c = rd("consolidated_height")?;
    let h_unl = rd("unloaded_height")?;
    let h_u = rd("sample_height")?;
    // N m̄ g d̄ (clumps: their masses, whatever the mass mode)
    let ke_ref = match p.clump_volume_per_mass {
        None => v_s * rho * t.gravity * d,
        Some(_) => mass * t.gravity * d,
    };
    let series = read_series(dir, &ends)?;
    let rows: Vec<Row> = series
        .rows
        .iter()
        .map(|(k, v)| {
            let h = v["platen_z"];
            let unconfined = STAGES[*k] == "unconfined";
            let h_ref = if unconfined { h_u } else { h0 };
            Row {
                stage: row_stage(*k),
                time: v["time"],
                height: h,
                strain: (h_ref - h) / h_ref,
                sigma_v: v["platen_fz"] / area,
                sigma_h: v["die_fn"] / (2.0 * PI * p.die_radius * h.max(1e-300)),
                porosity: 1.0 - v_s / (area * h),
                coordination: v["coordination"],
                kinetic_energy: v["kinetic_energy"],
            }
        })
        .collect();
    let uc: Vec<usize> = (0..rows.len()).filter(|&i| rows[i].stage == "unconfined").collect();
    let strain: Vec<f64> = uc.iter().map(|&i| rows[i].strain).collect();
    let stress: Vec<f64> = uc.iter().map(|&i| rows[i].sigma_v).collect();
    let cfg = reading_config(m);
    let reading = read(&strain, &stress, &cfg);
    let (su, rule) = reading.sigma_u().context("ept: no unconfined record")?;
    let rule = rule.name();
    let at = &rows[uc[su.index]];
    let c_rate = t.consolidation_rate(sigma_c, rho, d);
    let v_c = c_rate * h0;
    let v_u = t.unconfined_strain_rate * h_u;
    let inertial_consolidation = inertial_number(v_c, h_c, d, rho, sigma_c);
    let inertial_unloading = inertial_number(v_c, h_c, d, rho, sigma_c);
    let inertial_unconfined = inertial_number(v_u, at.height, d, rho, su.stress);
    let gmax = reading.max.unwrap_or(su);
    let nan = |p: Option<Point>| p.map_or((f64::NAN, f64::NAN), |p| (p.stress, p.strain));
    let (fp, fp_e) = nan(reading.first_peak);
    let (pl, pl_e) = nan(reading.plateau);
    let fill_settled = !reason(0).starts_with("time");
    let fill_ke_ratio = rd("fill_kinetic_energy")? / ke_ref;
    let consolidated_stress = rd("consolidated_stress")?;
    let sigma_h = rd("die_load")? / (2.0 * PI * p.die_radius * h_c);
    let k0 = if consolidated_stress > 0.0 {
        sigma_h / consolidated_stress
    } else {
        f64::NAN
    };
    let mut warnings = Vec::new();
    if !fill_settled {
        warnings.push(format!(
            "the fill did not settle by test.max_settle_time = {} s (E_kin ratio {fill_ke_ratio:.2e}; {})",
            t.max_settle_time,
            reason(0)
        ));
    }
    let bound = t.max_inertial_number;
    // the key that sets each stage's speed, and its value
    let (c_key, c_value, c_unit) = match t.consolidation_inertial_number {
        Some(i) => ("consolidation_inertial_number", i, ""),
        None => ("consolidation_strain_rate", c_rate, " 1/s"),
    };
    for (stage, i, key, value, unit) in [
        ("confined consolidation", inertial_consolidation, c_key, c_value, c_unit),
        ("unloading", inertial_unloading, c_key, c_value, c_unit),
        (
            "unconfined compression",
            inertial_unconfined,
            "unconfined_strain_rate",
            t.unconfined_strain_rate,
            " 1/s",
        ),
    ] {
        if i.is_nan() || i > bound {
            warnings.push(format!(
                "{stage} is not quasi-static: inertial number {i:.3e} > test.max_inertial_number = {bound:e} \
                 (test.{key} ≤ {:.3e}{unit} would keep it below)",
                value * bound / i
            ));
        }
    }
    if reading.max_at_strain_cap {
        warnings.push(format!(
            "the maximum of the smoothed unconfined stress ({:.1} Pa at ε = {:.4}) sits at the strain cap test.max_unconfined_strain = {}",
            gmax.stress, gmax.strain, t.max_unconfined_strain
        ));
    }
    if rule == "global_max" {
        warnings.push("the unconfined curve has neither a peak nor a plateau: σu is its global maximum".into());
    }
    for w in &warnings {
        tracing::warn!("ept σc = {sigma_c} Pa, seed {seed}: {w}");
    }
    let quasi_static = [inertial_consolidation, inertial_unloading, inertial_unconfined]
        .iter()
        .all(|i| *i <= bound);
    let eps_max = (h0 - h_c) / h0;
    let eps_after = (h0 - h_unl) / h0;
    Ok(RunResult {
        sigma_c,
        seed,
        particles: p.count,
        fill_height: h0,
        fill_porosity: 1.0 - v_s / (area * h0),
        bulk_density: mass / (area * h0),
        fill_settled,
        fill_ke_ratio,
        sigma_c_reached: rd("hold_mean")?,
        strain_consolidated: eps_max,
        porosity_consolidated: 1.0 - v_s / (area * h_c),
        k0,
        strain_unloaded: eps_after,
        recovered_fraction: (eps_max - eps_after) / eps_max,
        bulk_plasticity: eps_after / eps_max,
        sigma_u: su.stress,
        strain_at_peak: su.strain,
        sigma_u_rule: rule,
        sigma_u_first_peak: fp,
        strain_first_peak: fp_e,
        sigma_u_plateau: pl,
        strain_plateau: pl_e,
        sigma_u_max: gmax.stress,
        strain_max: gmax.strain,
        no_peak: rule != "first_peak",
        max_at_strain_cap: reading.max_at_strain_cap,
        coordination_at_peak: at.coordination,
        porosity_at_peak: at.porosity,
        pull_off_at_peak: rd("end_pull_off")?,
        inertial_consolidation,
        inertial_unloading,
        inertial_unconfined,
        quasi_static,
        warnings,
        steps: s["steps"].as_u64().unwrap_or(0),
        wall_seconds: s["wall_time_all_sessions"].as_f64().unwrap_or(0.0),
        rows,
    })
}
