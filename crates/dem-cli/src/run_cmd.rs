//! `dem run` and `dem resume`: the scenario runner with its progress bar, signals and summary.

use crate::args::{ResumeArgs, RunArgs};
use crate::{set_threads, InputError};
use dem_io::run::{check_out_dir, Outcome, Progress, Runner};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, AtomicUsize};
use std::sync::Arc;
use std::time::{Duration, Instant};

pub(crate) fn default_out(scenario: &Path) -> PathBuf {
    let stem = scenario
        .file_stem()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_else(|| "dem".into());
    PathBuf::from(format!("{stem}_out"))
}

/// SIGINT and SIGTERM set the returned value to the signal number; the run loop checkpoints and
/// stops. A second signal ends the process at once.
pub(crate) fn install_signals() -> anyhow::Result<Arc<AtomicUsize>> {
    let stop = Arc::new(AtomicUsize::new(0));
    let again = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register_conditional_shutdown(sig, 128 + sig, Arc::clone(&again))?;
        signal_hook::flag::register(sig, Arc::clone(&again))?;
        signal_hook::flag::register_usize(sig, Arc::clone(&stop), sig as usize)?;
    }
    Ok(stop)
}

pub(crate) fn cmd_run(a: RunArgs) -> anyhow::Result<ExitCode> {
    set_threads(a.threads)?;
    // Validate everything before touching the output folder.
    let sc = dem_io::load(&a.scenario)?;
    let out = a.out.clone().unwrap_or_else(|| default_out(&a.scenario));
    // no other run writing it, the same scenario (or --force), no unfinished run to lose
    dem_io::run::check_run_dir(&out, &sc.text, a.force)?;
    let stop = install_signals()?;
    let (limit, _) = sc.stability_limit;
    tracing::info!(
        "{}: {} particles, {} walls, dt = {:.4e} s ({:.2} × stability limit), at most {} steps; output in {}",
        a.scenario.display(),
        sc.sim.particles.len(),
        sc.sim.walls.len(),
        sc.sim.dt,
        sc.sim.dt / limit,
        sc.stages.iter().fold(0u64, |a, s| a.saturating_add(s.max_steps(sc.sim.dt))),
        out.display()
    );
    let runner = Runner::new(sc, &a.scenario, &out)?;
    drive(runner, &stop, a.quiet)
}

pub(crate) fn cmd_resume(a: ResumeArgs) -> anyhow::Result<ExitCode> {
    // the folder of a calibration study (it holds a material.toml too: checked first)
    if a.checkpoint.is_dir() && a.checkpoint.join(dem_lab::calibrate::driver::STUDY_FILE).is_file() {
        return crate::calibrate_cmd::cmd_calibrate(crate::args::CalibrateArgs {
            study: None,
            out: None,
            resume: Some(a.checkpoint.clone()),
            threads: a.threads,
            quiet: a.quiet,
            json: false,
            check: false,
            force: false,
        });
    }
    // the folder of a powder-tester sweep: continue the sweep (finished runs are read back,
    // stopped ones resume from their checkpoints)
    if a.checkpoint.is_dir() && a.checkpoint.join("material.toml").is_file() {
        return crate::ept_cmd::cmd_ept(
            crate::args::EptArgs {
                material: a.checkpoint.join("material.toml"),
                out: Some(a.out.clone().unwrap_or_else(|| a.checkpoint.clone())),
                threads: a.threads,
                quiet: a.quiet,
                force: a.force,
                write_scenario: None,
                // a sweep whose rate check had started continues it
                rate_check: a.checkpoint.join(dem_lab::ept::rate_check::HALF_SPEED_DIR).is_dir(),
                compare_elastic: a.checkpoint.join(crate::ept_cmd::ELASTIC_DIR).is_dir(),
                json: false,
            },
            // `dem resume` runs on one process (the dispatch refuses it under mpirun)
            &dem_core::comm::SerialComm,
        );
    }
    // the folder of a run: its checkpoint, output in the same folder
    let mut a = a;
    if a.checkpoint.is_dir() && a.checkpoint.join(dem_io::run::CHECKPOINT).is_file() {
        a.out.get_or_insert_with(|| a.checkpoint.clone());
        a.checkpoint = a.checkpoint.join(dem_io::run::CHECKPOINT);
    }
    // the folder of a `dem concrete` run: continue its tests
    if a.checkpoint.is_dir() && a.checkpoint.join(crate::concrete_cmd::MATERIAL_COPY).is_file() {
        return crate::concrete_cmd::cmd_concrete(crate::args::ConcreteArgs {
            material: a.checkpoint.join(crate::concrete_cmd::MATERIAL_COPY),
            out: Some(a.out.clone().unwrap_or_else(|| a.checkpoint.clone())),
            threads: a.threads,
            quiet: a.quiet,
            json: false,
            force: a.force,
        });
    }
    set_threads(a.threads)?;
    let ck = dem_io::checkpoint::read(&a.checkpoint).map_err(|e| InputError(format!("{e:#}")))?;
    let out = match &a.out {
        Some(o) => o.clone(),
        None => a
            .checkpoint
            .parent()
            .map(Path::to_path_buf)
            .filter(|p| !p.as_os_str().is_empty())
            .unwrap_or_else(|| PathBuf::from(".")),
    };
    dem_io::outdir::check_lock(&out)?;
    check_out_dir(&out, &ck.scenario_text, a.force)?;
    let stop = install_signals()?;
    tracing::info!(
        "resuming {} at step {} (t = {:.6} s) from {}; output in {}",
        ck.scenario_name,
        ck.step_count,
        ck.time,
        a.checkpoint.display(),
        out.display()
    );
    let runner = Runner::resume(ck, &out).map_err(|e| InputError(format!("{}: {e:#}", a.checkpoint.display())))?;
    drive(runner, &stop, a.quiet)
}

pub(crate) fn human(x: f64) -> String {
    if x >= 1e9 {
        format!("{:.2}G", x / 1e9)
    } else if x >= 1e6 {
        format!("{:.2}M", x / 1e6)
    } else if x >= 1e3 {
        format!("{:.1}k", x / 1e3)
    } else {
        format!("{x:.0}")
    }
}

pub(crate) fn drive(mut runner: Runner, stop: &AtomicUsize, quiet: bool) -> anyhow::Result<ExitCode> {
    let tty = std::io::stderr().is_terminal();
    let bar = if quiet || !tty {
        indicatif::ProgressBar::hidden()
    } else {
        let b = indicatif::ProgressBar::new(runner.planned_steps());
        b.set_style(
            indicatif::ProgressStyle::with_template("{spinner} [{elapsed_precise}] {wide_bar} {pos}/{len} steps, ETA {eta} | {msg}")
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        b.set_position(runner.scenario.sim.step_count);
        b.enable_steady_tick(Duration::from_millis(200));
        b
    };
    let start = Instant::now();
    let mut last_line = Instant::now();
    let line_every = Duration::from_secs(5);
    let mut progress = |p: &Progress<'_>| {
        let secs = start.elapsed().as_secs_f64().max(1e-9);
        let rate = (p.step - p.first_step) as f64 * p.particles as f64 / secs;
        let msg = format!("t = {:.5} s | {} particle-steps/s | stage {}", p.time, human(rate), p.stage);
        if !bar.is_hidden() {
            bar.set_length(p.planned_steps);
            bar.set_position(p.step);
            bar.set_message(msg);
        } else if !quiet && last_line.elapsed() >= line_every {
            last_line = Instant::now();
            let done = (p.step - p.first_step) as f64;
            let left = p.planned_steps.saturating_sub(p.step) as f64;
            let eta = if done > 0.0 { left * secs / done } else { 0.0 };
            eprintln!(
                "step {}/{} ({:.1} %), {msg}, ETA {:.0} s",
                p.step,
                p.planned_steps,
                100.0 * p.step as f64 / p.planned_steps.max(1) as f64,
                eta
            );
        }
    };
    let outcome = runner.run(stop, &mut progress)?;
    bar.finish_and_clear();
    let out = runner.out.display().to_string();
    match outcome {
        Outcome::Finished(s) => {
            if !quiet {
                println!(
                    "finished: {} steps, t = {:.6} s, {} particles, wall time {:.2} s, {} particle-steps/s, state_hash {}",
                    s["steps"],
                    s["simulated_time"].as_f64().unwrap_or(0.0),
                    s["particles"],
                    s["wall_time"].as_f64().unwrap_or(0.0),
                    human(s["particle_steps_per_second"].as_f64().unwrap_or(0.0)),
                    s["state_hash"].as_str().unwrap_or("")
                );
                print!("{}", runner.scenario.sim.timers.report());
                println!("output: {out}/ (particles.pvd, series.csv, summary.json, checkpoint.ckpt)");
            }
            Ok(ExitCode::SUCCESS)
        }
        Outcome::Interrupted { signal, checkpoint, .. } => {
            let sim = &runner.scenario.sim;
            eprintln!(
                "interrupted by signal {signal} at step {} (t = {:.6} s); checkpoint written to {}\ncontinue with: dem resume {}",
                sim.step_count,
                sim.time,
                checkpoint.display(),
                checkpoint.display()
            );
            Ok(ExitCode::from((128 + signal.min(127)) as u8))
        }
    }
}
