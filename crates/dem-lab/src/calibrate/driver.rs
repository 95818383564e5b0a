//! Running a study into its folder, which is the record of the study:
//!
//! | file | what |
//! |---|---|
//! | `study.toml`, `material.toml` | copies of the study file and its material file |
//! | `proposals.json` | every proposed point, in order, with its batch (written before it runs) |
//! | `evals/eNNNN/` | the virtual test of evaluation NNNN: the powder-tester sweep (its runs, `flow_function.csv`, ...) or one concrete suite per seed (`seed_S/`, as `dem concrete --out` writes it); and `evaluation.json` (parameters, readings, J) once finished |
//! | `evaluations.csv` | one row per finished evaluation: index, batch, parameters, J, the fitted readings, failure |
//! | `confirm/` | the virtual test of the best point with the confirmation seeds, for every measurement (fitted or predicted) |
//! | `result.json`, `report.md`, `*.png` | the result ([`super::outcome::StudyResult`]) and the report |
//!
//! The study proceeds in batches: the initial design (batch 0), then `batch` proposals at a
//! time by expected improvement, until the best J is within the measurement noise (J ≤ the
//! number of fitted readings) or the budget is spent. The evaluations of a batch run at once.
//!
//! **Stopping and continuing**: on a signal every running sweep checkpoints and stops and the
//! study returns [`StudyState::Interrupted`]. Running the study again into the same folder (or
//! `dem calibrate --resume DIR`) reads `proposals.json` and the finished evaluations back, runs
//! what is missing (stopped sweeps resume from their checkpoints, bit for bit) and carries on;
//! a proposal depends only on the evaluations before it and the study's seed, so a continued
//! study gives the `result.json` of an uninterrupted one. A folder holding a finished study is
//! re-read and its report rewritten, nothing recomputed.

use super::method::{initial_design, propose, ReadingData, ReadingSurrogate, SURROGATE_SAMPLES};
use super::outcome::{chi2_95, Evaluation, ParameterResult, StudyResult};
use super::scaling::scale;
use super::study::{Scale, StudyFile};
use super::virtual_test::{objective, BaseMaterial};
use anyhow::Context;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

/// A proposed point of the study.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Proposal {
    /// The batch (0: the initial design).
    pub batch: usize,
    /// Unit-cube coordinates.
    pub unit: Vec<f64>,
}

/// Where a study stands when [`run_study`] returns.
#[derive(Clone, Debug, PartialEq)]
pub enum StudyState {
    /// Finished: the result (also in `result.json`).
    Complete(Box<StudyResult>),
    /// Stopped by a signal after this many finished evaluations.
    Interrupted {
        /// The signal number.
        signal: usize,
        /// Evaluations finished so far.
        finished: usize,
    },
}

/// Reports of a study's progress.
pub trait StudyProgress: Sync {
    /// An evaluation finished (or was read back, `reused`).
    fn evaluation(&self, e: &Evaluation, reused: bool, total: usize);
    /// A line of news (a batch proposed, the stop, the confirmation).
    fn note(&self, line: &str);
}

/// A checked study, ready to run: the study file, its material and their texts.
#[derive(Debug)]
pub struct Study {
    /// The study file.
    pub file: StudyFile,
    /// The material, with the parameter key paths and bounds checked.
    pub base: BaseMaterial,
    /// The study file's text (copied into the folder).
    pub text: String,
    /// The material file's text.
    pub material_text: String,
}

impl Study {
    /// Parses and checks a study (`text`, named `name`) and its material file (`material_text`,
    /// named `material_name`): each parameter is set at its lower and upper bound in turn (the
    /// others as in the material file) and the material must be accepted there; errors name
    /// the study file's line and key.
    pub fn new(text: &str, name: &str, material_text: &str, material_name: &str) -> anyhow::Result<Self> {
        let file = StudyFile::parse(text, name)?;
        let base = BaseMaterial::parse(file.test, material_text, material_name)?;
        let src = dem_io::locate::Source::new(name, text);
        let seeds = file.seeds.clone();
        for (i, p) in file.parameter.iter().enumerate() {
            for (k, v) in [("key", p.at_unit(0.5)), ("lower", p.lower), ("upper", p.upper)] {
                if let Err(e) = base.at(std::slice::from_ref(p), &[v], &seeds, &file.measurement, true) {
                    let what = if k == "key" {
                        format!("`parameter[{i}].key` = \"{}\" is not a number the material file takes", p.key)
                    } else {
                        format!("`parameter[{i}].{k}` = {v}: the material is refused at this bound")
                    };
                    let path = vec![
                        dem_io::locate::Seg::from("parameter"),
                        dem_io::locate::Seg::Index(i),
                        dem_io::locate::Seg::from(k),
                    ];
                    return Err(src.error_at(&path, format!("{what}: {e:#}")).into());
                }
            }
        }
        Ok(Self {
            file,
            base,
            text: text.to_string(),
            material_text: material_text.to_string(),
        })
    }

    /// Reads a study file and the material file it names (relative to the study file).
    pub fn from_file(path: &Path) -> anyhow::Result<Self> {
        let name = path.display().to_string();
        let text = std::fs::read_to_string(path)
            .map_err(|e| dem_io::ScenarioError::file_level(&name, format!("cannot read the study file: {e}")))?;
        let file = StudyFile::parse(&text, &name)?;
        let mpath = path.parent().unwrap_or(Path::new(".")).join(&file.material);
        let mname = mpath.display().to_string();
        let mtext = std::fs::read_to_string(&mpath)
            .map_err(|e| dem_io::ScenarioError::file_level(&name, format!("key `material`: cannot read the material file {mname}: {e}")))?;
        Self::new(&text, &name, &mtext, &mname)
    }

    /// The study recorded in a study folder (its copies of both files).
    pub fn from_folder(dir: &Path) -> anyhow::Result<Self> {
        let read =
            |f: &str| std::fs::read_to_string(dir.join(f)).with_context(|| format!("{}: not a study folder (no {f})", dir.display()));
        let (t, m) = (read(STUDY_FILE)?, read(MATERIAL_FILE)?);
        Self::new(
            &t,
            &dir.join(STUDY_FILE).display().to_string(),
            &m,
            &dir.join(MATERIAL_FILE).display().to_string(),
        )
    }
}

/// The copy of the study file in a study folder.
pub const STUDY_FILE: &str = "study.toml";
/// The copy of the material file in a study folder.
pub const MATERIAL_FILE: &str = "material.toml";

/// Writes `bytes` to `path` through a temporary and a rename; errors name the path.
fn write_atomic(path: &Path, bytes: &[u8]) -> anyhow::Result<()> {
    dem_io::write_atomic(path, bytes).with_context(|| format!("{}: cannot write", path.display()))
}

fn eval_dir(out: &Path, i: usize) -> PathBuf {
    out.join("evals").join(format!("e{i:04}"))
}

fn write_json<T: Serialize>(path: &Path, v: &T) -> anyhow::Result<()> {
    write_atomic(path, serde_json::to_string_pretty(v)?.as_bytes())
}

fn read_json<T: for<'a> Deserialize<'a>>(path: &Path) -> Option<T> {
    std::fs::read_to_string(path).ok().and_then(|t| serde_json::from_str(&t).ok())
}

/// Runs one evaluation (its virtual test into its folder); `None` when a signal stopped it.
fn evaluate(study: &Study, out: &Path, index: usize, p: &Proposal, stop: &AtomicUsize) -> anyhow::Result<Option<Evaluation>> {
    let f = &study.file;
    let params: Vec<f64> = f.parameter.iter().zip(&p.unit).map(|(q, &u)| q.at_unit(u)).collect();
    let dir = eval_dir(out, index);
    std::fs::create_dir_all(&dir).with_context(|| format!("{}: cannot create", dir.display()))?;
    let base = &study.base;
    // the fitted readings, or why there are none
    let outcome: Result<Vec<_>, String> = match base.at(&f.parameter, &params, &f.seeds, &f.measurement, true) {
        Err(e) => Err(format!("{e:#}")),
        Ok(c) => match base.run(&c, &dir, stop) {
            Err(e) => Err(format!("{e:#}")),
            Ok(None) => return Ok(None),
            Ok(Some(done)) => base.readings(&done, &f.measurement, true).map_err(|e| format!("{e:#}")),
        },
    };
    if stop.load(Ordering::SeqCst) != 0 && outcome.is_err() {
        // a failure while stopping may be the stop itself: leave it to the continuation
        return Ok(None);
    }
    let (readings, failure) = match outcome {
        Ok(r) => (r, None),
        Err(why) => (Vec::new(), Some(why)),
    };
    let e = Evaluation {
        index,
        batch: p.batch,
        unit: p.unit.clone(),
        params,
        objective: if failure.is_some() { f64::NAN } else { objective(&readings) },
        readings,
        failure,
    };
    write_json(&dir.join("evaluation.json"), &e)?;
    Ok(Some(e))
}

/// `evaluations.csv`: index, batch, the parameters (by key), J, every fitted reading's mean,
/// and the failure (empty for none).
fn write_evaluations_csv(out: &Path, study: &Study, evals: &[Evaluation]) -> anyhow::Result<()> {
    use std::fmt::Write as _;
    let f = &study.file;
    let fitted: Vec<String> = f.measurement.iter().filter(|m| m.fit).map(|m| m.label()).collect();
    let mut s = String::from("index,batch");
    for p in &f.parameter {
        write!(s, ",{}", p.key)?;
    }
    s.push_str(",objective");
    for l in &fitted {
        write!(s, ",{l}")?;
    }
    s.push_str(",failure\n");
    for e in evals {
        write!(s, "{},{}", e.index, e.batch)?;
        for v in &e.params {
            write!(s, ",{v:.9e}")?;
        }
        if e.objective.is_finite() {
            write!(s, ",{:.9e}", e.objective)?;
        } else {
            s.push(',');
        }
        for l in &fitted {
            match e.readings.iter().find(|r| &r.label == l) {
                Some(r) => write!(s, ",{:.9e}", r.mean)?,
                None => s.push(','),
            }
        }
        let why = e.failure.as_deref().unwrap_or("").replace(['"', '\n'], " ");
        writeln!(s, ",\"{why}\"")?;
    }
    write_atomic(&out.join("evaluations.csv"), s.as_bytes())
}

/// Runs (or continues) `study` into `out` (see the module docs); `signal` holding a signal
/// number stops it.
pub fn run_study(
    study: &Study,
    out: &Path,
    signal: Option<&AtomicUsize>,
    progress: Option<&dyn StudyProgress>,
) -> anyhow::Result<StudyState> {
    let t0 = Instant::now();
    let never = AtomicUsize::new(0);
    let stop = signal.unwrap_or(&never);
    let f = &study.file;
    let dim = f.parameter.len();
    std::fs::create_dir_all(out).with_context(|| format!("{}: cannot create the study folder", out.display()))?;
    write_atomic(&out.join(STUDY_FILE), study.text.as_bytes())?;
    write_atomic(&out.join(MATERIAL_FILE), study.material_text.as_bytes())?;
    let ppath = out.join("proposals.json");
    let mut proposals: Vec<Proposal> = read_json(&ppath).unwrap_or_default();
    if proposals.is_empty() {
        proposals = initial_design(dim, f.initial(), f.seed)
            .into_iter()
            .map(|unit| Proposal { batch: 0, unit })
            .collect();
        write_json(&ppath, &proposals)?;
    }
    let mut evals: Vec<Evaluation> = Vec::new();
    let budget = f.budget.evaluations;
    let n_fit = f.measurement.iter().filter(|m| m.fit && m.weight > 0.0).count();
    let stop_reason;
    loop {
        // read back what is finished, run the rest of the proposals
        let mut todo = Vec::new();
        for (i, p) in proposals.iter().enumerate().skip(evals.len()) {
            match read_json::<Evaluation>(&eval_dir(out, i).join("evaluation.json")) {
                Some(e) if e.unit == p.unit && todo.is_empty() => {
                    if let Some(pr) = progress {
                        pr.evaluation(&e, true, budget);
                    }
                    evals.push(e);
                }
                _ => todo.push(i),
            }
        }
        let done: Vec<anyhow::Result<Option<Evaluation>>> = todo
            .par_iter()
            .map(|&i| {
                let r = evaluate(study, out, i, &proposals[i], stop);
                if let (Ok(Some(e)), Some(pr)) = (&r, progress) {
                    pr.evaluation(e, false, budget);
                }
                r
            })
            .collect();
        let mut stopped = false;
        for r in done {
            match r? {
                Some(e) => evals.push(e),
                None => stopped = true,
            }
        }
        evals.sort_by_key(|e| e.index);
        write_evaluations_csv(out, study, &evals)?;
        let s = stop.load(Ordering::SeqCst);
        if stopped || s != 0 {
            return Ok(StudyState::Interrupted {
                signal: s,
                finished: evals.len(),
            });
        }
        let best = evals
            .iter()
            .map(|e| e.objective)
            .filter(|j| j.is_finite())
            .fold(f64::INFINITY, f64::min);
        if f.budget.stop_within_noise && best <= n_fit as f64 {
            stop_reason = "within_noise";
            break;
        }
        if evals.len() >= budget {
            stop_reason = "budget";
            break;
        }
        let batch = proposals.last().map_or(0, |p| p.batch) + 1;
        let q = f.batch().min(budget - evals.len());
        let x: Vec<Vec<f64>> = evals.iter().map(|e| e.unit.clone()).collect();
        let j: Vec<f64> = evals.iter().map(|e| e.objective).collect();
        let next = propose(&x, &j, q, f.seed.wrapping_add(batch as u64))?;
        if let Some(pr) = progress {
            pr.note(&format!(
                "batch {batch}: {} proposal(s) by expected improvement (best J so far {best:.4})",
                next.len()
            ));
        }
        proposals.extend(next.into_iter().map(|unit| Proposal { batch, unit }));
        write_json(&ppath, &proposals)?;
    }
    finish(study, out, &evals, stop_reason, stop, progress, t0)
}

/// The acceptable set, the ranges, the confirmation and the report of a finished study.
fn finish(
    study: &Study,
    out: &Path,
    evals: &[Evaluation],
    stop_reason: &str,
    stop: &AtomicUsize,
    progress: Option<&dyn StudyProgress>,
    t0: Instant,
) -> anyhow::Result<StudyState> {
    let f = &study.file;
    let dim = f.parameter.len();
    let n_fit = f.measurement.iter().filter(|m| m.fit && m.weight > 0.0).count();
    let best = evals
        .iter()
        .filter(|e| e.objective.is_finite())
        .min_by(|a, b| a.objective.total_cmp(&b.objective).then(a.index.cmp(&b.index)))
        .context("calibration: every evaluation failed; see evaluations.csv")?;
    let threshold = best.objective + chi2_95(dim);
    let x: Vec<Vec<f64>> = evals.iter().map(|e| e.unit.clone()).collect();
    // one surrogate per fitted reading (method.rs): values, measurement, s_meas² + mean s_sim²
    let data: Vec<ReadingData> = f
        .measurement
        .iter()
        .filter(|m| m.fit && m.weight > 0.0)
        .map(|m| {
            let label = m.label();
            let find = |e: &Evaluation| e.readings.iter().find(|r| r.label == label).cloned();
            let values: Vec<f64> = evals.iter().map(|e| find(e).map_or(f64::NAN, |r| r.mean)).collect();
            let se: Vec<f64> = evals.iter().filter_map(|e| find(e).map(|r| r.std_error * r.std_error)).collect();
            let se2 = if se.is_empty() {
                0.0
            } else {
                se.iter().sum::<f64>() / se.len() as f64
            };
            ReadingData {
                values,
                measured: m.value,
                variance: m.std_dev().powi(2) + se2,
                weight: m.weight,
            }
        })
        .collect();
    let sur = ReadingSurrogate::fit(&x, &data)?;
    let mut acceptable = sur.acceptable(dim, SURROGATE_SAMPLES, threshold, f.seed.wrapping_add(7919))?;
    acceptable.extend(evals.iter().filter(|e| e.objective <= threshold).map(|e| e.unit.clone()));
    let sens = sur.sensitivity(&best.unit)?;
    let to_params = |u: &[f64]| -> Vec<f64> { f.parameter.iter().zip(u).map(|(p, &v)| p.at_unit(v)).collect() };
    let acceptable_params: Vec<Vec<f64>> = acceptable.iter().map(|u| to_params(u)).collect();
    let parameters: Vec<ParameterResult> = f
        .parameter
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let (lo, hi) = acceptable_params
                .iter()
                .map(|v| v[i])
                .fold((f64::INFINITY, f64::NEG_INFINITY), |a, v| (a.0.min(v), a.1.max(v)));
            ParameterResult {
                key: p.key.clone(),
                bounds: [p.lower, p.upper],
                scale: if p.scale == Scale::Log { "log" } else { "linear" }.into(),
                best: best.params[i],
                range: [lo, hi],
                sensitivity: sens[i],
            }
        })
        .collect();
    // confirmation: the best point with fresh seeds at every σc of the measurements
    let cseeds = f.confirmation_seeds();
    if let Some(pr) = progress {
        pr.note(&format!(
            "stopped ({stop_reason}); confirming the best point (evaluation {}, J = {:.4}) with seeds {cseeds:?}",
            best.index, best.objective
        ));
    }
    let cm = study.base.at(&f.parameter, &best.params, &cseeds, &f.measurement, false)?;
    let cdir = out.join("confirm");
    std::fs::create_dir_all(&cdir).with_context(|| format!("{}: cannot create", cdir.display()))?;
    let Some(cs) = study.base.run(&cm, &cdir, stop).context("the confirmation run")? else {
        return Ok(StudyState::Interrupted {
            signal: stop.load(Ordering::SeqCst),
            finished: evals.len(),
        });
    };
    let confirmation = study.base.readings(&cs, &f.measurement, false)?;
    let rel = |fit: bool| {
        let e: Vec<f64> = confirmation
            .iter()
            .filter(|r| r.fit == fit)
            .map(|r| ((r.mean - r.measured) / r.measured).abs())
            .collect();
        if e.is_empty() {
            f64::NAN
        } else {
            e.iter().sum::<f64>() / e.len() as f64
        }
    };
    let result = StudyResult {
        test: f.test.name().into(),
        stop: stop_reason.into(),
        evaluations: evals.len(),
        fitted_readings: n_fit,
        best_index: best.index,
        best_objective: best.objective,
        acceptable_threshold: threshold,
        acceptable_points: acceptable.len(),
        parameters,
        fit_error: rel(true),
        prediction_error: rel(false),
        confirmation_seeds: cseeds,
        confirmation,
        scaling: f.scaling.as_ref().map(|s| scale(&study.base, &f.parameter, &best.params, s.factor)),
    };
    write_json(&out.join("result.json"), &result)?;
    super::report::write_report(
        out,
        &super::report::ReportInput {
            title: &f.description,
            result: &result,
            evaluations: evals,
            acceptable: &acceptable_params,
            wall_seconds: t0.elapsed().as_secs_f64(),
        },
    )?;
    Ok(StudyState::Complete(Box::new(result)))
}
