//! The `dem` command line as a library (the `dem` binary is a one-line `main` over
//! [`main_with`]): run, check and resume scenarios, list the registered models, and
//! benchmark the step.
//!
//! Exit codes: 0 success; 1 a run-time failure; 2 invalid input (scenario, checkpoint, output
//! folder, command-line usage, an allocation above the memory limit); 3 a blow-up (a particle's
//! state became non-finite or moved too far in one step: nothing from the broken state is
//! written); 128 + N when stopped by signal N after writing a checkpoint.

mod args;
mod bench;
mod calibrate_cmd;
mod check_cmd;
mod concrete_cmd;
mod ept_cmd;
mod heap_cmd;
mod run_cmd;

use anyhow::Context;
use args::{Cli, Command, ResumeArgs, RunArgs};
use check_cmd::cmd_check;
use clap::Parser;
use dem_io::run::OutDirError;
use ept_cmd::cmd_ept;
use run_cmd::{cmd_resume, cmd_run};
use std::io::IsTerminal;
use std::process::ExitCode;

/// An input error (exit code 2) that is not a scenario error.
#[derive(Debug)]
pub(crate) struct InputError(pub(crate) String);
impl std::fmt::Display for InputError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}
impl std::error::Error for InputError {}

/// The `dem` command line with the built-in plugins and those that `link` registers: parses
/// the arguments, runs the command and returns its exit code. A downstream crate with a law of
/// its own writes its binary as `fn main() -> ExitCode { dem_cli::main_with(my_law::link) }`.
pub fn main_with(link: impl FnOnce()) -> ExitCode {
    // The plugin crates register their laws and walls in linker sections: name them so the
    // linker keeps them.
    dem_contact::link();
    dem_geometry::link();
    dem::link();
    link();
    let cli = Cli::parse();
    // the processes of this job (one, or the ranks of `mpirun -np N` with the `mpi` feature)
    let job = match dem_mpi::start() {
        Ok(j) => j,
        Err(e) => {
            eprintln!("error: {e:#}");
            return ExitCode::from(2);
        }
    };
    let comm = job.comm();
    let quiet = matches!(
        &cli.command,
        Command::Run(RunArgs { quiet: true, .. })
            | Command::Resume(ResumeArgs { quiet: true, .. })
            | Command::Concrete(args::ConcreteArgs { quiet: true, .. })
            | Command::Ept(args::EptArgs { quiet: true, .. })
            | Command::Calibrate(args::CalibrateArgs { quiet: true, .. })
    );
    // a study runs hundreds of tester runs: their stage lines stay out of its log (warnings stay)
    let quiet = quiet || matches!(&cli.command, Command::Calibrate(_));
    // ranks other than 0 keep their logs to warnings (rank 0 reports the job)
    let quiet = quiet || !comm.is_root();
    let filter = std::env::var("RUST_LOG").unwrap_or_else(|_| if quiet { "warn".into() } else { "info".into() });
    let _ = tracing_subscriber::fmt()
        .with_env_filter(tracing_subscriber::EnvFilter::new(filter))
        .with_writer(std::io::stderr)
        .with_ansi(std::io::stderr().is_terminal())
        .with_target(false)
        .without_time()
        .try_init();
    match dispatch(cli, comm) {
        Ok(code) => code,
        Err(e) => {
            // every rank ends with the error; rank 0 prints it once
            if comm.is_root() {
                eprintln!("error: {e:#}");
            }
            ExitCode::from(exit_code(&e))
        }
    }
}

/// The exit code of a failed command: 3 for a blow-up (the run stopped on a non-finite or
/// runaway particle) or for particles that left the domain under `lost_particles = "stop"`,
/// 2 for invalid input (scenario, material file, checkpoint, output folder,
/// usage, a planned allocation above the memory limit), 1 for any other run-time failure.
pub(crate) fn exit_code(e: &anyhow::Error) -> u8 {
    if let Some(r) = e.chain().find_map(|c| c.downcast_ref::<dem_core::comm::RemoteError>()) {
        return r.exit_code;
    }
    if e.chain()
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

/// The name of a command as typed (for messages).
fn command_name(c: &Command) -> &'static str {
    match c {
        Command::Run(_) => "run",
        Command::Check { .. } => "check",
        Command::Resume(_) => "resume",
        Command::Models { .. } => "models",
        Command::Ept(_) => "ept",
        Command::Calibrate(_) => "calibrate",
        Command::Concrete(_) => "concrete",
        Command::Heap(_) => "heap",
        Command::Cg { .. } => "cg",
        Command::Bench(_) => "bench",
    }
}

fn dispatch(cli: Cli, comm: &dyn dem_core::comm::Comm) -> anyhow::Result<ExitCode> {
    if comm.size() > 1 && !matches!(cli.command, Command::Ept(_)) {
        // one simulation is not yet spread over ranks: p copies would each run the whole job
        return Err(InputError(format!(
            "`dem {}` runs on one process; of the commands only `dem ept` spreads its runs over the {} ranks of \
             mpirun (run this one without mpirun, and use --threads for the cores)",
            command_name(&cli.command),
            comm.size()
        ))
        .into());
    }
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
        Command::Ept(a) => cmd_ept(a, comm),
        Command::Calibrate(a) => calibrate_cmd::cmd_calibrate(a),
        Command::Concrete(a) => concrete_cmd::cmd_concrete(a),
        Command::Heap(a) => heap_cmd::cmd_heap(a),
        Command::Cg { config } => {
            // bad input (a `dem_analysis::CgInputError` in the chain) exits with 2 by
            // `exit_code`, like a memory-limit refusal; a failure to write an output stays 1
            let cfg = dem_analysis::load_config(&config)?;
            let f = dem_analysis::cg_from_files(&cfg)?;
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

pub(crate) fn set_threads(n: Option<usize>) -> anyhow::Result<()> {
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
