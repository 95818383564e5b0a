//! The sweep: every σc for every seed, in parallel, with its flow function; continued from the
//! finished runs stored in the output folder ([`super::store`]) and stoppable by a signal.

use super::fan_out;
use super::material::EptMaterial;
use super::output::{remove_stale_temporaries, run_name, write_outputs};
use super::point::{run_point, PointOutcome, RunResult};
use super::store;
use anyhow::Context;
use dem_core::comm::Comm;
use dem_geometry::insertion::Rng;
use rayon::prelude::*;
use serde::Serialize;
use std::path::Path;
use std::sync::atomic::AtomicUsize;
use std::time::Instant;

/// One point of the flow function.
#[derive(Clone, Debug, Serialize)]
pub struct FlowPoint {
    /// Consolidation stress σc (Pa).
    pub sigma_c: f64,
    /// Mean unconfined strength over the seeds (Pa).
    pub sigma_u: f64,
    /// Flow function coefficient ffc = σc/σu (−).
    pub ffc: f64,
    /// Sample standard deviation of σu over the seeds (Pa; 0 for one seed).
    pub sigma_u_std: f64,
    /// Coefficient of variation of σu (−).
    pub sigma_u_cv: f64,
    /// Seeds.
    pub n: usize,
}

/// Results of a sweep.
#[derive(Clone, Debug, Serialize)]
pub struct Sweep {
    /// Every run.
    pub runs: Vec<RunResult>,
    /// The flow function, one point per σc.
    pub flow_function: Vec<FlowPoint>,
    /// Least-squares slope dσu/dσc (−) and intercept (Pa).
    pub slope: f64,
    /// Intercept of the fit (Pa).
    pub intercept: f64,
    /// Linear fit of σu d²/f_atp against (1 − η) Z: slope, intercept, R².
    pub micro_fit: (f64, f64, f64),
    /// Wall-clock seconds of the sweep.
    pub wall_seconds: f64,
    /// Complete, or interrupted by a signal (then `runs` and `flow_function` hold the finished
    /// runs only).
    pub state: SweepState,
    /// Runs read back from the output folder's `runs/` instead of computed.
    pub reused: usize,
}

/// Whether every run of a sweep finished.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub enum SweepState {
    /// Every (σc, seed) run finished.
    Complete,
    /// Stopped by `signal`; `missing` lists the (σc (Pa), seed) runs not finished.
    Interrupted {
        /// The signal number.
        signal: usize,
        /// (σc (Pa), seed) of every run that did not finish.
        missing: Vec<(f64, u64)>,
    },
}

/// Least squares y = a x + b; returns (a, b, R²).
pub fn linear_fit(x: &[f64], y: &[f64]) -> (f64, f64, f64) {
    let n = x.len() as f64;
    if x.len() < 2 {
        return (f64::NAN, f64::NAN, f64::NAN);
    }
    let mx = x.iter().sum::<f64>() / n;
    let my = y.iter().sum::<f64>() / n;
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = x.iter().map(|a| (a - mx) * (a - mx)).sum();
    let syy: f64 = y.iter().map(|b| (b - my) * (b - my)).sum();
    let a = sxy / sxx;
    let b = my - a * mx;
    let r2 = if syy > 0.0 { sxy * sxy / (sxx * syy) } else { 1.0 };
    (a, b, r2)
}

/// Reports of a sweep's progress (called from the threads running the runs).
pub trait Progress: Sync {
    /// The sweep starts `runs` runs (those not read back from an earlier sweep).
    fn start(&self, runs: usize);
    /// The runner's progress in the run (σc, seed): `step` of at most `planned` steps, in stage
    /// `stage`, with `particles` particles; called every 0.1 s or so.
    fn steps(&self, _sigma_c: f64, _seed: u64, _step: u64, _planned: u64, _stage: &str, _particles: usize) {}
    /// A run finished.
    fn run_done(&self, r: &RunResult);
    /// A run was finished by an earlier sweep and read back.
    fn run_reused(&self, r: &RunResult) {
        self.run_done(r);
    }
}

/// Progress as lines on stderr.
pub struct LineProgress;

/// "σ Pa at ε" for a reading the curve has, "none" for one it lacks (NaN).
fn reading_text(stress: f64, strain: f64, at: &str) -> String {
    if stress.is_finite() && strain.is_finite() {
        format!("{stress:.1} Pa {at} {strain:.4}")
    } else {
        "none".into()
    }
}

impl Progress for LineProgress {
    fn start(&self, runs: usize) {
        eprintln!("ept: {runs} run(s)");
    }
    fn run_done(&self, r: &RunResult) {
        eprintln!(
            "ept: σc = {:>9.1} Pa seed {:>3}: σu = {:>9.1} Pa ({}) at ε = {:.4} (first peak {}, plateau {}, \
             maximum {:.1} Pa at {:.4}), I = {:.2e}/{:.2e}, K0 = {:.2}, fill porosity {:.3}{}, {} steps, {:.1} s",
            r.sigma_c,
            r.seed,
            r.sigma_u,
            r.sigma_u_rule,
            r.strain_at_peak,
            reading_text(r.sigma_u_first_peak, r.strain_first_peak, "at"),
            reading_text(r.sigma_u_plateau, r.strain_plateau, "from"),
            r.sigma_u_max,
            r.strain_max,
            r.inertial_consolidation,
            r.inertial_unconfined,
            r.k0,
            r.fill_porosity,
            if r.fill_settled { "" } else { " (fill NOT settled)" },
            r.steps,
            r.wall_seconds
        );
        for w in &r.warnings {
            eprintln!("ept:   warning: {w}");
        }
    }
    fn run_reused(&self, r: &RunResult) {
        eprintln!(
            "ept: σc = {:>9.1} Pa seed {:>3}: finished earlier (σu = {:.1} Pa), not recomputed",
            r.sigma_c, r.seed, r.sigma_u
        );
    }
}

/// Runs the whole sweep (every σc for every seed), writing into `out` if given; never stops by
/// signal. With `out`, runs stored there by an earlier sweep of the same material are reused
/// (see [`run_sweep_until`]).
pub fn run_sweep(m: &EptMaterial, out: Option<&Path>, progress: Option<&dyn Progress>) -> anyhow::Result<Sweep> {
    run_sweep_until(m, out, progress, None)
}

/// [`run_sweep`] that stops when `signal` holds a signal number (SIGINT, SIGTERM): every
/// running run writes its checkpoint and stops; the flow-function points of the finished runs
/// are written and the state says which runs are missing. Running the sweep again into the same
/// folder continues: finished runs are read back, stopped ones resume from their checkpoints
/// (bit for bit), the rest start.
pub fn run_sweep_until(
    m: &EptMaterial,
    out: Option<&Path>,
    progress: Option<&dyn Progress>,
    signal: Option<&AtomicUsize>,
) -> anyhow::Result<Sweep> {
    run_sweep_on(m, out, progress, signal, &dem_core::comm::SerialComm)
}

/// [`run_sweep_until`] spread over the processes of `comm` (see [`super::fan_out`]); collective:
/// every rank calls it with the same material, folder and signal handling. Rank 0 decides
/// which runs are left and writes the sweep's output files; each rank computes its share of the
/// runs with its own threads and stores each finished run in `out` (a folder every rank sees,
/// as on a cluster's shared file system); every rank returns the same [`Sweep`] (or the same
/// error, a failure on another rank as a [`RemoteError`](dem_core::comm::RemoteError)). The
/// results are the same bits for any number of ranks and threads.
pub fn run_sweep_on(
    m: &EptMaterial,
    out: Option<&Path>,
    progress: Option<&dyn Progress>,
    signal: Option<&AtomicUsize>,
    comm: &dyn Comm,
) -> anyhow::Result<Sweep> {
    let t0 = Instant::now();
    let never = AtomicUsize::new(0);
    let stop = signal.unwrap_or(&never);
    let t = &m.test;
    let fp = store::fingerprint(m)?;
    // jobs in sweep order: seed-major, then σc
    let jobs: Vec<(usize, usize)> = (0..t.seeds.len())
        .flat_map(|si| (0..t.consolidation_stresses.len()).map(move |ci| (si, ci)))
        .collect();
    let sims = rayon::current_num_threads().clamp(1, jobs.len().max(1));
    dem_core::guard::check_particle_count(
        (m.particles.count * sims) as f64,
        &format!("ept: {} particles in each of {sims} simultaneous runs", m.particles.count),
    )?;
    distinct_run_names(m)?;
    // without an output folder the runs go to a temporary one, removed afterwards
    let scratch = match out {
        Some(_) => None,
        None => match ScratchDir::new() {
            Ok(d) => Some(d),
            // only this rank knows: the others would wait for it in the broadcast below
            Err(e) if comm.size() > 1 => {
                eprintln!("error: rank {}: {e:#}", comm.rank());
                comm.abort(1)
            }
            Err(e) => return Err(e),
        },
    };
    let root: &Path = match (out, &scratch) {
        (Some(o), _) => o,
        (None, Some(s)) => &s.0,
        (None, None) => unreachable!("a scratch folder exists without an output folder"),
    };
    // rank 0 reads the finished runs and tells every rank which are left
    let mut done: Vec<Option<RunResult>> = vec![None; jobs.len()];
    let mut left = Vec::new();
    if comm.is_root() {
        remove_stale_temporaries(root);
        for (j, &(si, ci)) in jobs.iter().enumerate() {
            done[j] = out.and_then(|o| store::load(o, ci, t.consolidation_stresses[ci], t.seeds[si], &fp));
        }
        let todo: Vec<usize> = (0..jobs.len()).filter(|&j| done[j].is_none()).collect();
        left = fan_out::put_jobs(&todo)?;
    }
    comm.broadcast(0, &mut left)?;
    let todo = fan_out::read_jobs(&left)?;
    let reused = jobs.len() - todo.len();
    let mine = fan_out::share(&todo, comm.rank(), comm.size());
    if let Some(pr) = progress {
        pr.start(mine.len());
        for r in done.iter().flatten() {
            pr.run_reused(r);
        }
    }
    let results: Vec<(usize, anyhow::Result<PointOutcome>)> = mine
        .par_iter()
        .map(|&j| {
            let (si, ci) = jobs[j];
            let (seed, sc) = (t.seeds[si], t.consolidation_stresses[ci]);
            let dir = root.join(run_name(sc, seed));
            let mut report = |p: &dem_io::run::Progress<'_>| {
                if let Some(pr) = progress {
                    pr.steps(sc, seed, p.step, p.planned_steps, p.stage, p.particles);
                }
            };
            let r = (|| {
                let r = run_point(m, sc, seed, &dir, stop, &mut report)?;
                if let (Some(o), PointOutcome::Done(r)) = (out, &r) {
                    store::save(o, ci, &fp, r)?;
                }
                anyhow::Ok(r)
            })()
            .with_context(|| format!("ept run σc = {sc} Pa, seed {seed}"));
            if let (Ok(PointOutcome::Done(r)), Some(pr)) = (&r, progress) {
                pr.run_done(r);
            }
            (j, r)
        })
        .collect();
    // every outcome to rank 0, then every run's record (read back or computed) to every rank
    let mut wire = Vec::new();
    for (j, r) in &results {
        fan_out::put_outcome(&mut wire, *j, &fp, r)?;
    }
    let mut all = Vec::new();
    if let Some(parts) = comm.gather(0, &wire)? {
        for (j, d) in done.iter().enumerate() {
            if let Some(r) = d {
                fan_out::put_done(&mut all, j, &fp, r)?;
            }
        }
        for p in parts {
            all.extend_from_slice(&p);
        }
    }
    comm.broadcast(0, &mut all)?;
    // this rank's own failures keep their error (and its type); the others' arrive as text
    let mut own: std::collections::BTreeMap<usize, anyhow::Error> =
        results.into_iter().filter_map(|(j, r)| r.err().map(|e| (j, e))).collect();
    let mut signal_seen = 0;
    let mut failed: Option<(usize, anyhow::Error)> = None;
    let sender = |j: usize| todo.iter().position(|&k| k == j).map_or(0, |k| k % comm.size().max(1));
    for rec in fan_out::read(&all)? {
        let j = rec.job;
        anyhow::ensure!(j < jobs.len(), "ept: a run index {j} from another rank, of {} runs", jobs.len());
        match rec.kind {
            fan_out::Kind::Done(text) => {
                let (si, ci) = jobs[j];
                let (sc, seed) = (t.consolidation_stresses[ci], t.seeds[si]);
                let r = store::decode(&text, sc, seed, &fp)
                    .map_err(|e| anyhow::anyhow!("ept: the run σc = {sc} Pa, seed {seed} from another rank: {e}"))?;
                done[j] = Some(r);
            }
            fan_out::Kind::Stopped(s) => signal_seen = s,
            fan_out::Kind::Failed(code, message) => {
                let e = own.remove(&j).unwrap_or_else(|| {
                    anyhow::Error::new(dem_core::comm::RemoteError {
                        rank: sender(j),
                        message,
                        exit_code: code,
                    })
                });
                // the first failure in sweep order, whichever rank had it
                let first = match &failed {
                    Some((k, _)) => j < *k,
                    None => true,
                };
                if first {
                    failed = Some((j, e));
                }
            }
        }
    }
    if let Some((_, e)) = failed {
        return Err(e);
    }
    let missing: Vec<(f64, u64)> = jobs
        .iter()
        .zip(&done)
        .filter(|(_, d)| d.is_none())
        .map(|(&(si, ci), _)| (t.consolidation_stresses[ci], t.seeds[si]))
        .collect();
    let state = if missing.is_empty() {
        SweepState::Complete
    } else {
        SweepState::Interrupted {
            signal: if signal_seen != 0 {
                signal_seen
            } else {
                stop.load(std::sync::atomic::Ordering::SeqCst)
            },
            missing,
        }
    };
    let runs: Vec<RunResult> = done.into_iter().flatten().collect();
    let sweep = summarise(m, runs, state, reused, t0);
    if let (Some(o), true) = (out, comm.is_root()) {
        write_outputs(&sweep, o)?;
    }
    Ok(sweep)
}

/// A temporary folder for the runs of a sweep without an output folder, removed on drop.
struct ScratchDir(std::path::PathBuf);

impl ScratchDir {
    fn new() -> anyhow::Result<Self> {
        static N: AtomicUsize = AtomicUsize::new(0);
        let k = N.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
        let p = std::env::temp_dir().join(format!("dem_ept_{}_{k}", std::process::id()));
        let _ = std::fs::remove_dir_all(&p);
        std::fs::create_dir_all(&p).with_context(|| format!("{}: cannot create a scratch folder", p.display()))?;
        Ok(Self(p))
    }
}

impl Drop for ScratchDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// Refuses (as [`BadInput`](dem_core::BadInput): exit code 2 in the `dem` command) a sweep
/// whose σc list has two stresses with the same run name ([`run_name`]: rounded to whole
/// pascals), whose CSVs and snapshot folders would overwrite each other.
fn distinct_run_names(m: &EptMaterial) -> anyhow::Result<()> {
    let sc = &m.test.consolidation_stresses;
    for (i, a) in sc.iter().enumerate() {
        if let Some(j) = sc[..i].iter().position(|b| run_name(*b, 0) == run_name(*a, 0)) {
            return Err(dem_core::BadInput(format!(
                "ept: `test.consolidation_stresses[{i}]` = {a} Pa and [{j}] = {} Pa give the same run files (`{}.csv`); \
                 allowed: stresses that differ when rounded to whole pascals",
                sc[j],
                run_name(*a, m.test.seeds.first().copied().unwrap_or(0))
            ))
            .into());
        }
    }
    Ok(())
}

/// The mean and the sample standard deviation (n − 1) of `v`; the s.d. is 0 for a single
/// value, and both are NaN for none.
pub fn mean_std(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    let mean = v.iter().sum::<f64>() / n;
    let std = if v.len() > 1 {
        (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
    } else if v.len() == 1 {
        0.0
    } else {
        f64::NAN
    };
    (mean, std)
}

/// The flow function (a point per σc with at least one finished run, mean over its seeds in
/// sweep order) and the fits.
fn summarise(m: &EptMaterial, runs: Vec<RunResult>, state: SweepState, reused: usize, t0: Instant) -> Sweep {
    let mut flow = Vec::new();
    for &sc in &m.test.consolidation_stresses {
        let su: Vec<f64> = runs.iter().filter(|r| r.sigma_c == sc).map(|r| r.sigma_u).collect();
        if su.is_empty() {
            continue;
        }
        let (mean, std) = mean_std(&su);
        flow.push(FlowPoint {
            sigma_c: sc,
            sigma_u: mean,
            ffc: sc / mean,
            sigma_u_std: std,
            sigma_u_cv: std / mean,
            n: su.len(),
        });
    }
    let (slope, intercept, _) = linear_fit(
        &flow.iter().map(|f| f.sigma_c).collect::<Vec<_>>(),
        &flow.iter().map(|f| f.sigma_u).collect::<Vec<_>>(),
    );
    // σu d²/f_atp against (1 − η_c) Z
    let d2 = {
        let mut rng = Rng::new(0);
        let d: f64 = (0..1000).map(|_| 2.0 * m.particles.distribution.sample(&mut rng)).sum::<f64>() / 1000.0;
        d * d
    };
    let xs: Vec<f64> = runs
        .iter()
        .map(|r| (1.0 - r.porosity_consolidated) * r.coordination_at_peak)
        .collect();
    let ys: Vec<f64> = runs.iter().map(|r| r.sigma_u * d2 / r.pull_off_at_peak.max(1e-300)).collect();
    let micro_fit = linear_fit(&xs, &ys);
    Sweep {
        runs,
        flow_function: flow,
        slope,
        intercept,
        micro_fit,
        wall_seconds: t0.elapsed().as_secs_f64(),
        state,
        reused,
    }
}
