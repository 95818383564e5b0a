//! `dem concrete`: the bonded-concrete tests of a material file, with a progress bar, the
//! output-folder rule, signals and continuation.

use crate::args::ConcreteArgs;
use crate::{set_threads, InputError};
use anyhow::Context;
use dem_io::run::Progress;
use dem_lab::concrete::material::{ConcreteMaterial, TestKind};
use dem_lab::concrete::suite::{self, SuiteOutcome, SuiteProgress};
use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

/// Name of the copy of the material file in the output folder (what `dem resume OUT` reads).
pub(crate) const MATERIAL_COPY: &str = "concrete.toml";

/// The progress bar of the running test and the log lines (stderr with `--json`).
struct Ui {
    bar: indicatif::ProgressBar,
    quiet: bool,
    to_stderr: bool,
    test: Option<TestKind>,
}

impl SuiteProgress for Ui {
    fn log(&mut self, line: &str) {
        if self.quiet {
            return;
        }
        if self.bar.is_hidden() {
            if self.to_stderr {
                eprintln!("{line}");
            } else {
                println!("{line}");
            }
        } else {
            self.bar.println(line);
        }
    }
    fn steps(&mut self, test: TestKind, p: &Progress<'_>) {
        if self.test != Some(test) {
            self.test = Some(test);
            self.bar.reset();
        }
        self.bar.set_length(p.planned_steps.max(1));
        self.bar.set_position(p.step);
        self.bar
            .set_message(format!("{} test, stage {}, {} spheres", suite::name(test), p.stage, p.particles));
    }
}

/// `dem concrete`: validates the material file (exit 2 naming the key), then runs every test
/// (see [`dem_lab::concrete::suite`]). SIGINT/SIGTERM stop the running test after its
/// checkpoint (exit 128 + the signal, the command to continue printed); the same command, or
/// `dem resume OUT`, continues it; a folder holding finished tests is read back.
pub(crate) fn cmd_concrete(a: ConcreteArgs) -> anyhow::Result<ExitCode> {
    let stop = crate::run_cmd::install_signals()?;
    set_threads(a.threads)?;
    let text = std::fs::read_to_string(&a.material)
        .map_err(|e| InputError(format!("{}: cannot read the material file: {e}", a.material.display())))?;
    let m = ConcreteMaterial::from_str_named(&text, &a.material.display().to_string())?;
    let out = a.out.clone().unwrap_or_else(|| {
        let stem = a
            .material
            .file_stem()
            .map(|s| s.to_string_lossy().to_string())
            .unwrap_or_else(|| "material".into());
        PathBuf::from(format!("{stem}_concrete"))
    });
    crate::ept_cmd::check_material_out(&out, MATERIAL_COPY, &text, a.force)?;
    std::fs::create_dir_all(&out).with_context(|| format!("{}: cannot create the output folder", out.display()))?;
    dem_io::write_atomic(&out.join(MATERIAL_COPY), text.as_bytes())?;
    let bar = indicatif::ProgressBar::new(1);
    if a.quiet || !std::io::stderr().is_terminal() {
        bar.set_draw_target(indicatif::ProgressDrawTarget::hidden());
    }
    bar.set_style(
        indicatif::ProgressStyle::with_template("{spinner} [{elapsed_precise}] {bar:30} {pos}/{len} steps at most, ETA {eta} ({msg})")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    bar.enable_steady_tick(Duration::from_millis(500));
    let mut ui = Ui {
        bar,
        quiet: a.quiet,
        to_stderr: a.json,
        test: None,
    };
    let outcome = suite::run(&m, &out, &stop, &mut ui)?;
    ui.bar.finish_and_clear();
    match outcome {
        SuiteOutcome::Stopped { signal, test } => {
            eprintln!(
                "interrupted by signal {signal} in the {} test; its checkpoint is in {}",
                suite::name(test),
                out.join(suite::name(test)).display()
            );
            eprintln!(
                "continue with: dem concrete {} --out {}   (or: dem resume {})",
                a.material.display(),
                out.display(),
                out.display()
            );
            Ok(ExitCode::from(u8::try_from(128 + signal).unwrap_or(255)))
        }
        SuiteOutcome::Done(summary) => {
            if a.json {
                let mut line = serde_json::json!({ "out": out.display().to_string() });
                for k in ["compression", "brazilian", "ratio", "warnings"] {
                    if let Some(v) = summary.get(k) {
                        line[k] = match k {
                            "compression" | "brazilian" => serde_json::json!({
                                "specimen": v.get("specimen"), "readings": v.get("readings"),
                            }),
                            _ => v.clone(),
                        };
                    }
                }
                println!("{}", serde_json::to_string(&line)?);
            } else if !a.quiet {
                println!(
                    "readings: {} (compression.csv, brazilian.csv, stress_strain.png, pictures/; the tests' own folders compression/ and brazilian/)",
                    out.join("summary.json").display()
                );
            }
            Ok(ExitCode::SUCCESS)
        }
    }
}
