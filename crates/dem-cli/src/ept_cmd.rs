//! `dem ept`: the powder tester sweep with its progress bar, output folder rule, signals and
//! continuation.

use crate::args::EptArgs;
use crate::{set_threads, InputError};
use anyhow::Context;
use dem_io::run::OutDirError;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::{Duration, Instant};

/// Output-folder rule of the virtual tests (`dem ept`, `dem concrete`): a missing or empty
/// folder, or one holding the output of the same material file (its copy `copy` there is
/// identical to `text`), is written; anything else needs `--force`. A folder holding only the
/// temporary of the copy (a run killed while writing it) counts as empty. A folder of the same
/// material holding an interrupted run is continued by the command.
pub(crate) fn check_material_out(dir: &Path, copy: &str, text: &str, force: bool) -> anyhow::Result<()> {
    if !dir.exists() || force {
        return Ok(());
    }
    if !dir.is_dir() {
        return Err(OutDirError(format!("output folder {}: exists and is not a folder", dir.display())).into());
    }
    let tmp = format!("{copy}.tmp");
    let empty = std::fs::read_dir(dir)
        .map(|d| d.flatten().all(|e| e.file_name() == tmp.as_str()))
        .unwrap_or(false);
    let same = std::fs::read_to_string(dir.join(copy)).map(|t| t == text).unwrap_or(false);
    if empty || same {
        return Ok(());
    }
    Err(OutDirError(format!(
        "output folder {}: not empty and not the output of this material file; choose another --out or pass --force",
        dir.display()
    ))
    .into())
}

/// Per run (σc bits, seed): (steps done, planned steps, particles, steps when first seen).
type RunSteps = std::collections::BTreeMap<(u64, u64), (u64, u64, usize, u64)>;

struct EptBar {
    bar: indicatif::ProgressBar,
    runs: std::sync::Mutex<RunSteps>,
    t0: Instant,
}

impl EptBar {
    /// Forgets the runs of the previous sweep (a second sweep reuses the (σc, seed) keys).
    fn new_sweep(&self) {
        if let Ok(mut r) = self.runs.lock() {
            r.clear();
        }
    }
}

impl dem_lab::ept::Progress for EptBar {
    fn start(&self, runs: usize) {
        self.bar.set_message(format!("{runs} run(s)"));
    }
    fn steps(&self, sigma_c: f64, seed: u64, step: u64, planned: u64, stage: &str, particles: usize) {
        let Ok(mut m) = self.runs.lock() else { return };
        let e = m.entry((sigma_c.to_bits(), seed)).or_insert((step, planned, particles, step));
        e.0 = step;
        e.1 = planned;
        e.2 = particles;
        let (done, total): (u64, u64) = m.values().fold((0, 0), |a, v| (a.0 + v.0, a.1 + v.1));
        let ps: f64 = m.values().map(|v| (v.0 - v.3) as f64 * v.2 as f64).sum();
        let rate = ps / self.t0.elapsed().as_secs_f64().max(1e-9);
        self.bar.set_length(total.max(1));
        self.bar.set_position(done);
        self.bar.set_message(format!(
            "{} particle-steps/s, σc = {sigma_c} Pa: {stage}",
            crate::run_cmd::human(rate)
        ));
    }
    fn run_reused(&self, r: &dem_lab::RunResult) {
        self.bar.println(format!(
            "σc = {:>8.1} Pa, seed {}: finished earlier, not recomputed",
            r.sigma_c, r.seed
        ));
    }
    fn run_done(&self, r: &dem_lab::RunResult) {
        self.bar.println(format!(
            "σc = {:>8.1} Pa, seed {}: σu = {:>8.1} Pa at {:.2} % strain, K0 = {:.2}, fill porosity {:.3}{}",
            r.sigma_c,
            r.seed,
            r.sigma_u,
            100.0 * r.strain_at_peak,
            r.k0,
            r.fill_porosity,
            if r.fill_settled { "" } else { " (fill NOT settled)" }
        ));
    }
}

/// Folder of the elastic reference sweep of `--compare-elastic` inside the output folder.
pub(crate) const ELASTIC_DIR: &str = "elastic";

/// The material of `text` with `law.plasticity_ratio` set to 0 (the elastic reference of
/// `--compare-elastic`); a law without that key is refused (exit 2).
fn elastic_material(text: &str, path: &Path) -> anyhow::Result<dem_lab::EptMaterial> {
    let mut v: toml::Table = toml::from_str(text).map_err(|e| InputError(format!("{}: {e}", path.display())))?;
    let law = v.get_mut("law").and_then(|l| l.as_table_mut());
    match law {
        Some(l) if l.contains_key("plasticity_ratio") => {
            l.insert("plasticity_ratio".into(), toml::Value::Float(0.0));
        }
        _ => {
            return Err(InputError(format!(
                "{}: --compare-elastic needs a `[law]` with `plasticity_ratio` (e.g. type = \"eepa\"); this one has none",
                path.display()
            ))
            .into())
        }
    }
    let t = toml::to_string(&v).context("the elastic material")?;
    dem_lab::EptMaterial::from_str_named(&t, &format!("{} (plasticity_ratio = 0)", path.display()))
}

/// `dem ept --write-scenario DIR`: the stage program of every run as a scenario file.
fn write_scenarios(m: &dem_lab::EptMaterial, dir: &Path) -> anyhow::Result<ExitCode> {
    std::fs::create_dir_all(dir).with_context(|| format!("{}: cannot create the folder", dir.display()))?;
    for &seed in &m.test.seeds {
        for &sc in &m.test.consolidation_stresses {
            let p = dem_lab::ept::program(m, sc, seed)?;
            let name = format!("{}.toml", dem_lab::ept::output::run_name(sc, seed));
            dem_io::write_atomic(&dir.join(&name), p.scenario.as_bytes())?;
            if let Some(f) = &p.particles_file {
                dem_io::write_atomic(&dir.join(f), p.particles_csv.as_bytes())?;
            }
            println!("dem run {}", dir.join(&name).display());
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// `dem ept`: validates the material file (every key, the time step, the memory, the step
/// bound of every stage; exit 2 naming the key), then runs the sweep. SIGINT/SIGTERM stop it
/// within a few hundred steps: the finished runs' flow-function points are written, the
/// command to continue is printed and the exit code is 128 + the signal; a second signal ends
/// the process at once. Running the same command again continues: finished runs (stored in
/// `OUT/runs/`) are read back, the rest computed; a folder holding a complete sweep of the
/// material is re-read with nothing recomputed (exit 0).
///
/// Under `mpirun -np N` (the `mpi` feature) the runs are spread over the ranks
/// ([`dem_lab::ept::run_sweep_on`]): every rank validates the same input, rank 0 writes the
/// folder's shared files, shows the progress of its own runs and prints the report, and each
/// rank uses `--threads` threads (default: this machine's cores shared among its ranks).
pub(crate) fn cmd_ept(a: EptArgs, comm: &dyn dem_core::comm::Comm) -> anyhow::Result<ExitCode> {
    let stop = crate::run_cmd::install_signals()?;
    let root = comm.is_root();
    let threads = a.threads.or_else(|| {
        (comm.size() > 1).then(|| {
            let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
            (cores / dem_core::comm::local_processes()).max(1)
        })
    });
    set_threads(threads)?;
    let text = std::fs::read_to_string(&a.material)
        .map_err(|e| InputError(format!("{}: cannot read the material file: {e}", a.material.display())))?;
    let m = dem_lab::EptMaterial::from_str_named(&text, &a.material.display().to_string())?;
    if let Some(dir) = &a.write_scenario {
        // one copy of the files, from rank 0
        return if root { write_scenarios(&m, dir) } else { Ok(ExitCode::SUCCESS) };
    }
    let out = a.out.clone().unwrap_or_else(|| {
        let stem = a
            .material
            .file_stem()
            .map(|s| s.to_string_lossy().to_string())
            .unwrap_or_else(|| "material".into());
        PathBuf::from(format!("{stem}_ept"))
    });
    check_material_out(&out, "material.toml", &text, a.force)?;
    root_only(comm, || {
        std::fs::create_dir_all(&out).with_context(|| format!("{}: cannot create the output folder", out.display()))?;
        Ok(dem_lab::ept::write_atomic(&out.join("material.toml"), text.as_bytes())?)
    })?;
    let bar = indicatif::ProgressBar::new(1);
    if a.quiet || !root || !std::io::stderr().is_terminal() {
        bar.set_draw_target(indicatif::ProgressDrawTarget::hidden());
    }
    bar.set_style(
        indicatif::ProgressStyle::with_template("{spinner} [{elapsed_precise}] {bar:30} {pos}/{len} steps of all runs, ETA {eta} ({msg})")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    bar.enable_steady_tick(Duration::from_millis(500));
    let eb = EptBar {
        bar,
        runs: std::sync::Mutex::new(Default::default()),
        t0: Instant::now(),
    };
    let lines = dem_lab::ept::LineProgress;
    let progress: Option<&dyn dem_lab::ept::Progress> = if a.quiet || !root {
        None
    } else if std::io::stderr().is_terminal() {
        Some(&eb)
    } else {
        Some(&lines)
    };
    let sweep = dem_lab::ept::run_sweep_on(&m, Some(&out), progress, Some(&stop), comm)?;
    let elastic = if a.compare_elastic && sweep.state == dem_lab::ept::SweepState::Complete {
        eb.new_sweep();
        let me = elastic_material(&text, &a.material)?;
        Some(dem_lab::ept::run_sweep_on(
            &me,
            Some(&out.join(ELASTIC_DIR)),
            progress,
            Some(&stop),
            comm,
        )?)
    } else {
        None
    };
    let half = if a.rate_check && sweep.state == dem_lab::ept::SweepState::Complete {
        eb.new_sweep();
        let mut mh = dem_lab::EptMaterial::from_str_named(&text, &a.material.display().to_string())?;
        dem_lab::ept::rate_check::at_speed(&mut mh, 0.5);
        let dir = out.join(dem_lab::ept::rate_check::HALF_SPEED_DIR);
        Some(dem_lab::ept::run_sweep_on(&mh, Some(&dir), progress, Some(&stop), comm)?)
    } else {
        None
    };
    eb.bar.finish_and_clear();
    let stopped = |s: &&dem_lab::ept::Sweep| matches!(s.state, dem_lab::ept::SweepState::Interrupted { .. });
    let interrupted = [Some(&sweep), elastic.as_ref(), half.as_ref()].into_iter().flatten().find(stopped);
    if let Some(dem_lab::ept::SweepState::Interrupted { signal, missing }) = interrupted.map(|s| &s.state) {
        if !root {
            return Ok(ExitCode::from(u8::try_from(128 + *signal).unwrap_or(255)));
        }
        let sweep = interrupted.unwrap_or(&sweep);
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
        if a.rate_check {
            cmd += " --rate-check";
        }
        if a.compare_elastic {
            cmd += " --compare-elastic";
        }
        eprintln!(
            "continue with: {cmd}   (or: dem resume {}; finished runs are kept in {}, stopped ones resume from their checkpoints)",
            out.display(),
            out.join("runs").display()
        );
        return Ok(ExitCode::from(u8::try_from(128 + *signal).unwrap_or(255)));
    }
    if !root {
        // rank 0 writes the comparisons and prints the report
        return Ok(ExitCode::SUCCESS);
    }
    let human = !a.quiet && !a.json;
    if human {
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
            "slope dσu/dσc = {:.4}; σu d²/f_atp vs (1-η)Z: R² = {:.3}; plots: flow_function.png, unconfined_stress_strain.png, compressibility.png (and, from the first seed, height_profile.png, shear_band.png); {:.1} s",
            sweep.slope, sweep.micro_fit.2, sweep.wall_seconds
        );
    }
    let mut rate = None;
    if let Some(e) = &elastic {
        let sets = [
            ("the material (plastic)".to_string(), sweep.flow_function.as_slice()),
            ("plasticity_ratio = 0 (elastic)".to_string(), e.flow_function.as_slice()),
        ];
        let png = out.join("plastic_vs_elastic.png");
        dem_lab::ept::pictures::comparison_png(&png, "Plastic against elastic contacts: the flow function", &sets)?;
        if human {
            println!("plastic against elastic ({}):", png.display());
            println!("{:>12} {:>12} {:>12}", "sigma_c/Pa", "plastic/Pa", "elastic/Pa");
            for f in &sweep.flow_function {
                let el = e
                    .flow_function
                    .iter()
                    .find(|x| x.sigma_c == f.sigma_c)
                    .map_or(f64::NAN, |x| x.sigma_u);
                println!("{:>12.1} {:>12.1} {:>12.1}", f.sigma_c, f.sigma_u, el);
            }
        }
    }
    if let Some(h) = &half {
        let rc = dem_lab::ept::rate_check::compare(&sweep, h, m.test.max_inertial_number);
        dem_lab::ept::rate_check::write(&rc, &sweep, h, &out)?;
        rate = Some(rc.clone());
        if human {
            println!("rate check ({}): every stage speed halved", out.join("rate_check.csv").display());
            println!(
                "{:>12} {:>12} {:>14} {:>8} {:>10} {:>12} {:>12}",
                "sigma_c/Pa", "sigma_u/Pa", "half speed/Pa", "change", "seed s.e.", "max I", "max I half"
            );
            for p in &rc.points {
                let se = p.change_se.map_or("—".to_string(), |v| format!("{:.1}%", 100.0 * v));
                println!(
                    "{:>12.1} {:>12.1} {:>14.1} {:>7.1}% {:>10} {:>12.2e} {:>12.2e}",
                    p.sigma_c,
                    p.sigma_u,
                    p.sigma_u_half,
                    100.0 * p.change,
                    se,
                    p.max_inertial,
                    p.max_inertial_half
                );
            }
            println!(
                "rate independent (|change| ≤ {:.0} % at every σc): {}; quasi-static (every inertial number ≤ {:.0e}): {}",
                100.0 * rc.max_change,
                if rc.rate_independent { "yes" } else { "NO" },
                rc.max_inertial_number,
                if rc.quasi_static { "yes" } else { "NO" }
            );
        }
    }
    if a.json {
        println!(
            "{}",
            serde_json::to_string(&json_line(&out, &sweep, elastic.as_ref(), rate.as_ref()))?
        );
    }
    Ok(ExitCode::SUCCESS)
}

/// Runs `f` (writing a shared file) on rank 0 only. Its failure on a job of several ranks ends
/// every rank (the others may already wait for rank 0), with the error printed and the exit code
/// the command would give.
fn root_only(comm: &dyn dem_core::comm::Comm, f: impl FnOnce() -> anyhow::Result<()>) -> anyhow::Result<()> {
    if !comm.is_root() {
        return Ok(());
    }
    match f() {
        Err(e) if comm.size() > 1 => {
            eprintln!("error: {e:#}");
            comm.abort(i32::from(crate::exit_code(&e)))
        }
        r => r,
    }
}

/// The readings of a finished sweep as one JSON object (`dem ept --json`, for calibration
/// loops): the output folder, the flow function, the linear fit, every run's σu with its rule
/// and strain, fill and consolidation state, inertial check and warnings, and the rate check
/// and elastic reference when they ran. Units SI.
fn json_line(
    out: &Path,
    s: &dem_lab::ept::Sweep,
    elastic: Option<&dem_lab::ept::Sweep>,
    rate: Option<&dem_lab::ept::rate_check::RateCheck>,
) -> serde_json::Value {
    let runs: Vec<serde_json::Value> = s
        .runs
        .iter()
        .map(|r| {
            serde_json::json!({
                "sigma_c": r.sigma_c, "seed": r.seed, "sigma_u": r.sigma_u, "sigma_u_rule": r.sigma_u_rule,
                "strain_at_peak": r.strain_at_peak, "fill_porosity": r.fill_porosity, "bulk_density": r.bulk_density,
                "porosity_consolidated": r.porosity_consolidated, "k0": r.k0, "quasi_static": r.quasi_static,
                "max_at_strain_cap": r.max_at_strain_cap, "warnings": r.warnings,
            })
        })
        .collect();
    let mut v = serde_json::json!({
        "out": out.display().to_string(),
        "flow_function": s.flow_function,
        "slope": s.slope,
        "intercept_pa": s.intercept,
        "runs": runs,
    });
    if let Some(e) = elastic {
        v["elastic_flow_function"] = serde_json::json!(e.flow_function);
    }
    if let Some(r) = rate {
        v["rate_check"] = serde_json::json!(r);
    }
    v
}
