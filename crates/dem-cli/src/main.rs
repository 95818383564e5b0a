//! The `dem` command line: run, check and resume scenarios, list the registered models, and
//! benchmark the step.
//!
//! Exit codes: 0 success; 1 a run-time failure; 2 invalid input (scenario, checkpoint, output
//! folder, command-line usage, an allocation above the memory limit); 3 a blow-up (a particle's
//! state became non-finite or moved too far in one step: nothing from the broken state is
//! written); 128 + N when stopped by signal N after writing a checkpoint.

mod bench;

use anyhow::Context;
use clap::{Args, Parser, Subcommand};
use dem_io::run::{check_out_dir, OutDirError, Outcome, Progress, Runner};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, AtomicUsize};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Discrete element simulations of powders and cementitious materials.
#[derive(Parser, Debug)]
#[command(name = "dem", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Run a scenario file, writing VTU/PVD snapshots, a CSV series, checkpoints and
    /// summary.json into the output folder.
    Run(RunArgs),
    /// Validate a scenario without running or writing anything: particle count, time step
    /// against the stability limit, estimated cost.
    Check {
        /// The scenario file (TOML).
        scenario: PathBuf,
    },
    /// Continue a run from a checkpoint, bit for bit.
    Resume(ResumeArgs),
    /// List every registered contact law, bond model and wall type with its parameters.
    Models {
        /// Print a Markdown reference page (docs/models.md).
        #[arg(long)]
        markdown: bool,
    },
    /// Time the step on the shared benchmark bed; prints one JSON line.
    Bench(BenchCmd),
    /// Simulate the Edinburgh Powder Tester for a material: fill, confined consolidation,
    /// unloading, die removal and unconfined compression for every consolidation stress and
    /// seed; writes flow_function.csv, PNG plots, per-run CSVs, VTU snapshots and summary.json.
    Ept(EptArgs),
    /// Coarse-grain snapshot files (particles and contacts CSV) into continuum fields (VTI, CSV,
    /// PNG profiles), as described by a TOML file. Every key and every dump row is checked
    /// before any work (exit 2 naming the file and key, or line and column); the output folders
    /// are created when missing; nothing non-finite is written.
    Cg {
        /// The coarse-graining description (TOML).
        config: PathBuf,
    },
}

#[derive(Args, Debug)]
struct EptArgs {
    /// The material and test description (TOML), e.g. examples/ept/material.toml.
    material: PathBuf,
    /// Output folder (default: `<material name>_ept` in the current folder).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Worker threads (default: all cores); runs of the sweep go in parallel.
    #[arg(long)]
    threads: Option<usize>,
    /// No progress output.
    #[arg(long, short)]
    quiet: bool,
    /// Write into a non-empty output folder that holds something else. A folder holding an
    /// interrupted sweep of the same material is continued without it (finished runs in
    /// `OUT/runs/` are kept, the rest computed).
    #[arg(long)]
    force: bool,
}

#[derive(Args, Debug)]
struct RunArgs {
    /// The scenario file (TOML).
    scenario: PathBuf,
    /// Output folder (default: `<scenario name>_out` in the current folder).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Worker threads (default: all cores). Results do not depend on it.
    #[arg(long)]
    threads: Option<usize>,
    /// No progress, no timer report; warnings and errors only.
    #[arg(long, short)]
    quiet: bool,
    /// Write into a non-empty output folder that holds something else than this scenario's
    /// output, or start an unfinished run there over: the files dem wrote there (listed in its
    /// manifest.json) are deleted, all others left alone.
    #[arg(long)]
    force: bool,
}

#[derive(Args, Debug)]
struct ResumeArgs {
    /// The checkpoint file (`checkpoint.ckpt` in a run's output folder).
    checkpoint: PathBuf,
    /// Output folder (default: the checkpoint's folder).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// No progress, no timer report.
    #[arg(long, short)]
    quiet: bool,
    /// Write into a non-empty folder that holds other output.
    #[arg(long)]
    force: bool,
}

#[derive(Args, Debug)]
struct BenchCmd {
    /// Tiles of the bed in x.
    #[arg(long, default_value_t = 1)]
    nx: usize,
    /// Tiles of the bed in y.
    #[arg(long, default_value_t = 1)]
    ny: usize,
    /// Timed steps.
    #[arg(long, default_value_t = 1000)]
    steps: u64,
    /// Worker threads.
    #[arg(long, default_value_t = 1)]
    threads: usize,
    /// Untimed warm-up steps.
    #[arg(long, default_value_t = 200)]
    warmup: u64,
    /// Contact law.
    #[arg(long, default_value = "hertz_mindlin", value_parser = ["hertz_mindlin", "eepa"])]
    law: String,
    /// Bed file (CSV id,x,y,z); default: the shared benchmark bed.
    #[arg(long)]
    bed: Option<PathBuf>,
}

/// An input error (exit code 2) that is not a scenario error.
#[derive(Debug)]
struct InputError(String);
impl std::fmt::Display for InputError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}
impl std::error::Error for InputError {}

fn main() -> ExitCode {
    // The plugin crates register their laws and walls in linker sections: name them so the
    // linker keeps them.
    dem_contact::link();
    dem_geometry::link();
    dem::link();
    let cli = Cli::parse();
    let quiet = matches!(
        &cli.command,
        Command::Run(RunArgs { quiet: true, .. }) | Command::Resume(ResumeArgs { quiet: true, .. })
    );
    let filter = std::env::var("RUST_LOG").unwrap_or_else(|_| if quiet { "warn".into() } else { "info".into() });
    let _ = tracing_subscriber::fmt()
        .with_env_filter(tracing_subscriber::EnvFilter::new(filter))
        .with_writer(std::io::stderr)
        .with_ansi(std::io::stderr().is_terminal())
        .with_target(false)
        .without_time()
        .try_init();
    match dispatch(cli) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(exit_code(&e))
        }
    }
}

/// The exit code of a failed command: 3 for a blow-up (the run stopped on a non-finite or
/// runaway particle) or for particles that left the domain under `lost_particles = "stop"`,
/// 2 for invalid input (scenario, material file, checkpoint, output folder,
/// usage, a planned allocation above the memory limit), 1 for any other run-time failure.
fn exit_code(e: &anyhow::Error) -> u8 {
    if e
        .chain()
        .any(|c| c.downcast_ref::<dem_core::BlowUp>().is_some() || c.downcast_ref::<dem_core::LostParticles>().is_some())
    {
        return 3;
    }
    let input = e.chain().any(|c| {
        c.downcast_ref::<dem_io::ScenarioError>().is_some()
            || c.downcast_ref::<OutDirError>().is_some()
            || c.downcast_ref::<InputError>().is_some()
            || c.downcast_ref::<dem_core::MemoryLimit>().is_some()
            || c.downcast_ref::<dem_core::BadInput>().is_some()
            || c.downcast_ref::<dem_analysis::CgInputError>().is_some()
    });
    if input {
        2
    } else {
        1
    }
}

fn dispatch(cli: Cli) -> anyhow::Result<ExitCode> {
    match cli.command {
        Command::Run(a) => cmd_run(a),
        Command::Check { scenario } => cmd_check(&scenario),
        Command::Resume(a) => cmd_resume(a),
        Command::Models { markdown } => {
            print!(
                "{}",
                if markdown {
                    dem_io::models::markdown()
                } else {
                    dem_io::models::text()
                }
            );
            Ok(ExitCode::SUCCESS)
        }
        Command::Ept(a) => cmd_ept(a),
        Command::Cg { config } => {
            // Bad input (a `dem_analysis::CgInputError` in the chain) becomes an `InputError`,
            // so it exits with 2 like every other input error; a memory-limit refusal keeps its
            // `MemoryLimit` (also 2); a failure to write an output stays 1.
            let input = |e: anyhow::Error| {
                if e.chain().any(|c| c.downcast_ref::<dem_analysis::CgInputError>().is_some()) {
                    anyhow::Error::new(InputError(format!("{e:#}")))
                } else {
                    e
                }
            };
            let cfg = dem_analysis::load_config(&config).map_err(input)?;
            let f = dem_analysis::cg_from_files(&cfg).map_err(input)?;
            println!(
                "coarse-grained {} snapshot(s) on {:?} cells (mean time {} s), as described in {}",
                f.snapshots,
                f.grid.cells,
                f.time,
                config.display()
            );
            for p in cfg.output.paths() {
                println!("wrote {}", p.display());
            }
            Ok(ExitCode::SUCCESS)
        }
        Command::Bench(b) => {
            let args = bench::BenchArgs {
                nx: b.nx,
                ny: b.ny,
                steps: b.steps,
                threads: b.threads,
                warmup: b.warmup,
                law: b.law,
                bed: b.bed,
            };
            let v = bench::run(&args)?;
            println!("{}", serde_json::to_string(&v)?);
            Ok(ExitCode::SUCCESS)
        }
    }
}

/// Output-folder rule of `dem ept`: a missing or empty folder, or one holding the output of the
/// same material file (its `material.toml` copy is identical), is written; anything else needs
/// `--force`. A folder holding only the temporary of `material.toml` (a sweep killed while
/// writing it) counts as empty. A folder of the same material holding an interrupted sweep is
/// continued (see `cmd_ept`).
fn check_ept_out(dir: &Path, text: &str, force: bool) -> anyhow::Result<()> {
    if !dir.exists() || force {
        return Ok(());
    }
    if !dir.is_dir() {
        return Err(OutDirError(format!("output folder {}: exists and is not a folder", dir.display())).into());
    }
    let empty = std::fs::read_dir(dir)
        .map(|d| d.flatten().all(|e| e.file_name() == "material.toml.tmp"))
        .unwrap_or(false);
    let same = std::fs::read_to_string(dir.join("material.toml"))
        .map(|t| t == text)
        .unwrap_or(false);
    if empty || same {
        return Ok(());
    }
    Err(OutDirError(format!(
        "output folder {}: not empty and not the output of this material file; choose another --out or pass --force",
        dir.display()
    ))
    .into())
}

struct EptBar {
    bar: indicatif::ProgressBar,
    t0: Instant,
    steps: std::sync::Mutex<f64>,
}

impl dem_lab::ept::Progress for EptBar {
    fn start(&self, fills: usize, runs: usize) {
        self.bar.set_length((fills + runs) as u64);
    }
    fn fill_done(&self, seed: u64, steps: u64, particles: usize, _seconds: f64) {
        self.add(steps as f64 * particles as f64);
        self.bar
            .println(format!("fill of seed {seed} settled ({particles} particles, {steps} steps)"));
    }
    fn run_reused(&self, r: &dem_lab::RunResult) {
        self.bar.inc(1);
        self.bar.println(format!(
            "σc = {:>8.1} Pa, seed {}: finished earlier, not recomputed",
            r.sigma_c, r.seed
        ));
    }
    fn run_done(&self, r: &dem_lab::RunResult) {
        self.add(r.steps as f64 * r.particles as f64);
        self.bar.println(format!(
            "σc = {:>8.1} Pa, seed {}: σu = {:>8.1} Pa at {:.2} % strain, K0 = {:.2}, fill porosity {:.3}",
            r.sigma_c,
            r.seed,
            r.sigma_u,
            100.0 * r.strain_at_peak,
            r.k0,
            r.fill_porosity
        ));
    }
}

impl EptBar {
    fn add(&self, ps: f64) {
        if let Ok(mut s) = self.steps.lock() {
            *s += ps;
            let rate = *s / self.t0.elapsed().as_secs_f64().max(1e-9);
            self.bar.set_message(format!("{rate:.3e} particle-steps/s"));
        }
        self.bar.inc(1);
    }
}

/// `dem ept`: validates the material file (every key, the time step, the memory, the step
/// bound of every stage; exit 2 naming the key), then runs the sweep. SIGINT/SIGTERM stop it
/// within a few hundred steps: the finished runs' flow-function points are written, the
/// command to continue is printed and the exit code is 128 + the signal; a second signal ends
/// the process at once. Running the same command again continues: finished runs (stored in
/// `OUT/runs/`) are read back, the rest computed; a folder holding a complete sweep of the
/// material is re-read with nothing recomputed (exit 0).
fn cmd_ept(a: EptArgs) -> anyhow::Result<ExitCode> {
    let stop = Arc::new(AtomicUsize::new(0));
    let again = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register_conditional_shutdown(sig, 128 + sig, Arc::clone(&again))?;
        signal_hook::flag::register(sig, Arc::clone(&again))?;
        signal_hook::flag::register_usize(sig, Arc::clone(&stop), sig as usize)?;
    }
    set_threads(a.threads)?;
    let text = std::fs::read_to_string(&a.material)
        .map_err(|e| InputError(format!("{}: cannot read the material file: {e}", a.material.display())))?;
    let m = dem_lab::EptMaterial::from_str_named(&text, &a.material.display().to_string())?;
    let out = a.out.clone().unwrap_or_else(|| {
        let stem = a
            .material
            .file_stem()
            .map(|s| s.to_string_lossy().to_string())
            .unwrap_or_else(|| "material".into());
        PathBuf::from(format!("{stem}_ept"))
    });
    check_ept_out(&out, &text, a.force)?;
    std::fs::create_dir_all(&out).with_context(|| format!("{}: cannot create the output folder", out.display()))?;
    dem_lab::ept::write_atomic(&out.join("material.toml"), text.as_bytes())?;
    let bar = indicatif::ProgressBar::new(1);
    if a.quiet || !std::io::stderr().is_terminal() {
        bar.set_draw_target(indicatif::ProgressDrawTarget::hidden());
    }
    bar.set_style(
        indicatif::ProgressStyle::with_template("{spinner} [{elapsed_precise}] {bar:30} {pos}/{len} fills+runs, ETA {eta} ({msg})")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    bar.enable_steady_tick(Duration::from_millis(500));
    let eb = EptBar {
        bar,
        t0: Instant::now(),
        steps: std::sync::Mutex::new(0.0),
    };
    let lines = dem_lab::ept::LineProgress;
    let progress: Option<&dyn dem_lab::ept::Progress> = if a.quiet {
        None
    } else if std::io::stderr().is_terminal() {
        Some(&eb)
    } else {
        Some(&lines)
    };
    let sweep = dem_lab::ept::run_sweep_until(&m, Some(&out), progress, Some(&stop))?;
    eb.bar.finish_and_clear();
    if let dem_lab::ept::SweepState::Interrupted { signal, missing } = &sweep.state {
        let total = sweep.runs.len() + missing.len();
        eprintln!(
            "interrupted by signal {signal}: {} of {total} runs finished; their flow-function points are in {} (summary.json: \"state\": \"interrupted\")",
            sweep.runs.len(),
            out.join("flow_function.csv").display()
        );
        let mut cmd = format!("dem ept {} --out {}", a.material.display(), out.display());
        if let Some(t) = a.threads {
            cmd += &format!(" --threads {t}");
        }
        eprintln!(
            "continue with: {cmd}   (finished runs are kept in {}, the rest are computed)",
            out.join("runs").display()
        );
        return Ok(ExitCode::from(u8::try_from(128 + *signal).unwrap_or(255)));
    }
    if !a.quiet {
        if sweep.reused == sweep.runs.len() {
            println!(
                "{}: the sweep of this material was already complete ({} runs); nothing recomputed (delete {} to recompute)",
                out.display(),
                sweep.runs.len(),
                out.join("runs").display()
            );
        } else if sweep.reused > 0 {
            println!(
                "continued: {} of {} runs were finished earlier and not recomputed",
                sweep.reused,
                sweep.runs.len()
            );
        }
        println!("flow function ({}):", out.join("flow_function.csv").display());
        println!("{:>12} {:>12} {:>8} {:>10}", "sigma_c/Pa", "sigma_u/Pa", "ffc", "spread/Pa");
        for f in &sweep.flow_function {
            println!("{:>12.1} {:>12.1} {:>8.2} {:>10.1}", f.sigma_c, f.sigma_u, f.ffc, f.sigma_u_std);
        }
        println!(
            "slope dσu/dσc = {:.4}; σu d²/f_atp vs (1-η)Z: R² = {:.3}; plots: flow_function.png, unconfined_stress_strain.png; {:.1} s",
            sweep.slope, sweep.micro_fit.2, sweep.wall_seconds
        );
    }
    Ok(ExitCode::SUCCESS)
}

fn set_threads(n: Option<usize>) -> anyhow::Result<()> {
    if let Some(n) = n {
        if n == 0 {
            return Err(InputError("--threads 0: allowed: ≥ 1".into()).into());
        }
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global()
            .context("cannot start the thread pool")?;
    }
    Ok(())
}

fn default_out(scenario: &Path) -> PathBuf {
    let stem = scenario
        .file_stem()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_else(|| "dem".into());
    PathBuf::from(format!("{stem}_out"))
}

/// SIGINT and SIGTERM set the returned value to the signal number; the run loop checkpoints and
/// stops. A second signal ends the process at once.
fn install_signals() -> anyhow::Result<Arc<AtomicUsize>> {
    let stop = Arc::new(AtomicUsize::new(0));
    let again = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register_conditional_shutdown(sig, 128 + sig, Arc::clone(&again))?;
        signal_hook::flag::register(sig, Arc::clone(&again))?;
        signal_hook::flag::register_usize(sig, Arc::clone(&stop), sig as usize)?;
    }
    Ok(stop)
}

fn cmd_check(path: &Path) -> anyhow::Result<ExitCode> {
    let sc = dem_io::load(path)?;
    let sim = &sc.sim;
    let (limit, by) = &sc.stability_limit;
    println!("scenario: {}", path.display());
    if let Some(d) = &sc.description {
        println!("  {}", d.trim());
    }
    let mut per_mat = vec![0usize; sim.materials.len()];
    for &m in &sim.particles.material {
        per_mat[m as usize] += 1;
    }
    let mats: Vec<String> = sim
        .materials
        .iter()
        .zip(&per_mat)
        .filter(|(_, n)| **n > 0)
        .map(|(m, n)| format!("{} {n}", m.name))
        .collect();
    println!("particles: {} ({})", sim.particles.len(), mats.join(", "));
    println!("walls: {}, contact laws: {}", sim.walls.len(), sim.laws.len());
    println!(
        "memory: about {} estimated for the run (limit {}; {} overrides it)",
        dem_core::guard::human_bytes(sim.particles.len() as f64 * dem_core::guard::BYTES_PER_PARTICLE),
        dem_core::guard::human_bytes(dem_core::guard::memory_limit()),
        dem_core::guard::MEMORY_LIMIT_ENV
    );
    if sim.domain.periodic.iter().any(|p| !p) {
        let lost = match sc.lost_particles {
            dem_core::LostPolicy::Warn => "reported (`lost_particles = \"warn\"`)",
            dem_core::LostPolicy::Remove => "removed and reported (`lost_particles = \"remove\"`)",
            dem_core::LostPolicy::Stop => "stop the run (`lost_particles = \"stop\"`)",
        };
        println!("particles leaving the box: {lost}");
    }
    if limit.is_finite() {
        println!(
            "time step: {:.4e} s = {:.3} × the stability limit {:.4e} s (set by {by})",
            sim.dt,
            sim.dt / limit,
            limit
        );
    } else {
        println!("time step: {:.4e} s (no contact law sets a stability limit)", sim.dt);
    }
    let mut total = 0u64;
    for (i, s) in sc.stages.iter().enumerate() {
        let n = s.max_steps(sim.dt);
        total += n;
        let mut until = Vec::new();
        if let Some(t) = s.time {
            until.push(format!("time {t} s"));
        }
        if let Some(k) = s.steps {
            until.push(format!("{k} steps"));
        }
        if let Some(k) = s.ke_below {
            until.push(format!("kinetic energy < {k:e} J"));
        }
        if let Some(r) = s.ke_ratio_below {
            until.push(format!("kinetic energy < {r:e} × peak"));
        }
        println!("stage {}: `{}` until {} (at most {n} steps)", i + 1, s.name, until.join(" or "));
    }
    let cost = total as f64 * sim.particles.len() as f64;
    println!(
        "estimated cost: at most {cost:.3e} particle-steps ({total} steps × {} particles; ≈ {:.0} s at 3e6 particle-steps/s)",
        sim.particles.len(),
        cost / 3e6
    );
    println!("ok");
    Ok(ExitCode::SUCCESS)
}

fn cmd_run(a: RunArgs) -> anyhow::Result<ExitCode> {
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
        sc.stages.iter().map(|s| s.max_steps(sc.sim.dt)).sum::<u64>(),
        out.display()
    );
    let runner = Runner::new(sc, &a.scenario, &out)?;
    drive(runner, &stop, a.quiet)
}

fn cmd_resume(a: ResumeArgs) -> anyhow::Result<ExitCode> {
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

fn human(x: f64) -> String {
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

fn drive(mut runner: Runner, stop: &AtomicUsize, quiet: bool) -> anyhow::Result<ExitCode> {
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
