//! `dem calibrate`: a calibration study with its progress lines, output folder rule, signals
//! and continuation (`--resume DIR`).

use crate::args::CalibrateArgs;
use crate::ept_cmd::check_material_out;
use crate::{set_threads, InputError};
use anyhow::Context;
use dem_lab::calibrate::{run_study, Evaluation, Study, StudyProgress, StudyState};
use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;

/// Progress on stderr: a bar with the ETA over the budget on a terminal, and one line per
/// evaluation and per batch.
struct Lines {
    keys: Vec<String>,
    bar: indicatif::ProgressBar,
}

impl StudyProgress for Lines {
    fn evaluation(&self, e: &Evaluation, reused: bool, total: usize) {
        let p: Vec<String> = self.keys.iter().zip(&e.params).map(|(k, v)| format!("{k} = {v:.4e}")).collect();
        let what = match &e.failure {
            Some(f) => format!("FAILED: {f}"),
            None => format!("J = {:.4}", e.objective),
        };
        let again = if reused { " (finished earlier, read back)" } else { "" };
        self.bar.set_length(total as u64);
        self.bar.inc(1);
        let line = format!(
            "evaluation {:>3} of at most {total} (batch {}): {}: {what}{again}",
            e.index + 1,
            e.batch,
            p.join(", ")
        );
        self.bar.suspend(|| eprintln!("{line}"));
    }
    fn note(&self, line: &str) {
        self.bar.suspend(|| eprintln!("{line}"));
    }
}

/// `dem calibrate STUDY.toml --out DIR` or `dem calibrate --resume DIR`: checks the study and
/// its material before any run (exit 2 naming the file, line and key), then runs or continues
/// the study. SIGINT/SIGTERM stop it (every running sweep checkpoints; exit 128 + signal) and
/// print the command that continues it.
pub(crate) fn cmd_calibrate(a: CalibrateArgs) -> anyhow::Result<ExitCode> {
    let stop = crate::run_cmd::install_signals()?;
    set_threads(a.threads)?;
    let (study, out) = match (&a.resume, &a.study) {
        (Some(dir), _) => {
            if !dir.join(dem_lab::calibrate::driver::STUDY_FILE).is_file() {
                return Err(InputError(format!(
                    "--resume {}: not a study folder (no {})",
                    dir.display(),
                    dem_lab::calibrate::driver::STUDY_FILE
                ))
                .into());
            }
            (Study::from_folder(dir)?, dir.clone())
        }
        (None, Some(path)) => {
            let study = Study::from_file(path)?;
            let out = a.out.clone().unwrap_or_else(|| {
                let stem = path
                    .file_stem()
                    .map(|s| s.to_string_lossy().to_string())
                    .unwrap_or_else(|| "study".into());
                PathBuf::from(format!("{stem}_calibration"))
            });
            if !a.check {
                check_material_out(&out, dem_lab::calibrate::driver::STUDY_FILE, &study.text, a.force)?;
            }
            (study, out)
        }
        (None, None) => return Err(InputError("give a study file, or --resume DIR".into()).into()),
    };
    if a.check {
        println!(
            "{}: the study is valid ({} parameter(s) checked at both bounds, {} measurement(s), {} evaluations of {} seed(s))",
            a.study.as_ref().unwrap_or(&out).display(),
            study.file.parameter.len(),
            study.file.measurement.len(),
            study.file.budget.evaluations,
            study.file.seeds.len()
        );
        return Ok(ExitCode::SUCCESS);
    }
    let bar = indicatif::ProgressBar::new(study.file.budget.evaluations as u64);
    if a.quiet || !std::io::stderr().is_terminal() {
        bar.set_draw_target(indicatif::ProgressDrawTarget::hidden());
    }
    bar.set_style(
        indicatif::ProgressStyle::with_template("{spinner} [{elapsed_precise}] {bar:30} {pos}/{len} evaluations (at most), ETA {eta}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let lines = Lines {
        keys: study.file.parameter.iter().map(|p| p.key.clone()).collect(),
        bar,
    };
    let progress: Option<&dyn StudyProgress> = if a.quiet { None } else { Some(&lines) };
    let state = run_study(&study, &out, Some(&stop), progress)?;
    lines.bar.finish_and_clear();
    match state {
        StudyState::Interrupted { signal, finished } => {
            eprintln!(
                "interrupted by signal {signal}: {finished} evaluation(s) finished, recorded in {}",
                out.join("evaluations.csv").display()
            );
            eprintln!("continue with: dem calibrate --resume {}", out.display());
            Ok(ExitCode::from(u8::try_from(128 + signal).unwrap_or(255)))
        }
        StudyState::Complete(r) => {
            if a.json {
                println!("{}", serde_json::to_string(&*r).context("result.json")?);
            } else if !a.quiet {
                println!(
                    "calibrated ({}: {} evaluations; best J = {:.4} for {} fitted readings):",
                    r.stop, r.evaluations, r.best_objective, r.fitted_readings
                );
                for p in &r.parameters {
                    println!(
                        "  {:<28} best {:.4e}   acceptable {:.4e} … {:.4e}",
                        p.key, p.best, p.range[0], p.range[1]
                    );
                }
                println!("confirmation with seeds {:?}:", r.confirmation_seeds);
                for c in &r.confirmation {
                    println!(
                        "  {:<24} measured {:>12.5e} ± {:<10.3e} calibrated {:>12.5e} ± {:<10.3e} {}",
                        c.label,
                        c.measured,
                        c.measured_std,
                        c.mean,
                        c.std,
                        if c.fit { "fitted" } else { "predicted" }
                    );
                }
                println!("report: {}", out.join("report.md").display());
            }
            Ok(ExitCode::SUCCESS)
        }
    }
}
