//! The sweep: every σc for every seed, in parallel, with its flow function; continued from the
//! finished runs stored in the output folder ([`super::store`]) and stoppable by a signal.

use super::fill::{fill, Fill};
use super::material::EptMaterial;
use super::output::{clear_run_folder, remove_stale_temporaries, run_name, write_outputs, write_run_pvds};
use super::stages::{run_from_fill, RunResult, Stop, Stopped};
use super::store;
use anyhow::Context;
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

/// Receives progress of a sweep (implemented by the CLI's progress bar).
pub trait Progress: Sync {
    /// Called once with the number of fills and runs.
    fn start(&self, fills: usize, runs: usize);
    /// A fill (seed) has finished (settled or not).
    fn fill_done(&self, seed: u64, steps: u64, particles: usize, seconds: f64);
    /// A fill has finished, with what was measured on it; by default [`fill_done`](Self::fill_done).
    fn fill_finished(&self, f: &Fill, seconds: f64) {
        self.fill_done(f.seed, f.steps, f.particles().len(), seconds);
    }
    /// A run has finished.
    fn run_done(&self, r: &RunResult);
    /// A run was read back from the output folder (finished by an earlier, interrupted sweep).
    fn run_reused(&self, r: &RunResult) {
        self.run_done(r);
    }
}

/// Progress as plain lines on standard error.
pub struct LineProgress;

impl Progress for LineProgress {
    fn start(&self, fills: usize, runs: usize) {
        eprintln!("ept: {fills} fill(s), {runs} run(s)");
    }
    fn fill_done(&self, seed: u64, steps: u64, particles: usize, seconds: f64) {
        eprintln!("ept: fill of seed {seed} finished: {particles} particles, {steps} steps, {seconds:.1} s");
    }
    fn fill_finished(&self, f: &Fill, seconds: f64) {
        eprintln!(
            "ept: fill of seed {} {}: {} particles, {} steps ({:.3} s simulated), porosity {:.3}, E_kin ratio {:.2e}, {seconds:.1} s",
            f.seed,
            if f.settled { "settled" } else { "NOT settled" },
            f.particles().len(),
            f.steps,
            f.time,
            f.porosity,
            f.ke_ratio
        );
    }
    fn run_done(&self, r: &RunResult) {
        eprintln!(
            "ept: σc = {:>9.1} Pa seed {:>3}: σu = {:>9.1} Pa ({}) at ε = {:.4} (first peak {:.1} Pa at {:.4}, plateau onset {:.1} Pa at {:.4}, \
             maximum {:.1} Pa at {:.4}), I = {:.2e}/{:.2e}, K0 = {:.2}, {} steps, {:.1} s",
            r.sigma_c,
            r.seed,
            r.sigma_u,
            r.sigma_u_rule,
            r.strain_at_peak,
            r.sigma_u_first_peak,
            r.strain_first_peak,
            r.sigma_u_plateau,
            r.strain_plateau,
            r.sigma_u_max,
            r.strain_max,
            r.inertial_consolidation,
            r.inertial_unconfined,
            r.k0,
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

fn is_stop(e: &anyhow::Error) -> bool {
    e.chain().any(|c| c.is::<Stopped>())
}

/// Runs the sweep, stopping when `signal` becomes non-zero (every stage polls it).
///
/// - With `out`, every run is stored in `out/runs/` the moment it finishes ([`super::store`]),
///   and runs already stored there for this material (same fingerprint, σc and seed) are read
///   back instead of computed; a fill is redone only for a seed with a missing run (fills are
///   deterministic per seed, so the recomputed runs have the uninterrupted sweep's bits). A
///   folder holding a complete sweep of the material is thus re-read, nothing recomputed, and
///   its outputs written again, byte-identical in `flow_function.csv`.
/// - On a stop, the finished runs (stored and new) are written as a partial sweep:
///   `flow_function.csv` with a point for every σc that has at least one finished seed (its
///   `n` column counts them), `summary.json` with `"state": "interrupted"` and the missing
///   runs; the result has [`SweepState::Interrupted`].
/// - On a failed run the other runs are stopped (they poll the same [`Stop`]) and the first
///   error in sweep order is returned; the runs finished before stay stored.
pub fn run_sweep_until(
    m: &EptMaterial,
    out: Option<&Path>,
    progress: Option<&dyn Progress>,
    signal: Option<&AtomicUsize>,
) -> anyhow::Result<Sweep> {
    let t0 = Instant::now();
    let stop = signal.map_or_else(Stop::never, Stop::on);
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
    if let Some(o) = out {
        distinct_run_names(m)?;
        remove_stale_temporaries(o);
    }
    let mut done: Vec<Option<RunResult>> = jobs
        .iter()
        .map(|&(si, ci)| out.and_then(|o| store::load(o, ci, t.consolidation_stresses[ci], t.seeds[si], &fp)))
        .collect();
    let reused = done.iter().filter(|d| d.is_some()).count();
    let need: Vec<usize> = (0..t.seeds.len())
        .filter(|si| jobs.iter().zip(&done).any(|(j, d)| j.0 == *si && d.is_none()))
        .collect();
    if let Some(pr) = progress {
        pr.start(need.len(), jobs.len());
        for r in done.iter().flatten() {
            pr.run_reused(r);
        }
    }
    // fills of the seeds with a missing run, in parallel
    let fills: Vec<(usize, anyhow::Result<Fill>)> = need
        .par_iter()
        .map(|&si| {
            let seed = t.seeds[si];
            let t1 = Instant::now();
            let r = fill(m, seed, &stop);
            match &r {
                Ok(f) => {
                    if let Some(pr) = progress {
                        pr.fill_finished(f, t1.elapsed().as_secs_f64());
                    }
                }
                Err(e) if !is_stop(e) => stop.abort(),
                Err(_) => {}
            }
            (si, r.with_context(|| format!("ept fill of seed {seed}")))
        })
        .collect();
    let todo: Vec<(usize, usize)> = jobs
        .iter()
        .enumerate()
        .filter(|(j, (si, _))| done[*j].is_none() && fills.iter().any(|(f, r)| f == si && r.is_ok()))
        .map(|(j, (si, _))| (j, *si))
        .collect();
    let results: Vec<(usize, anyhow::Result<RunResult>)> = todo
        .par_iter()
        .map(|&(j, si)| {
            let ci = jobs[j].1;
            let (seed, sc) = (t.seeds[si], t.consolidation_stresses[ci]);
            let r = (|| {
                let f = match fills.iter().find(|(f, _)| *f == si) {
                    Some((_, Ok(f))) => f,
                    _ => anyhow::bail!("ept: no fill for seed {seed}"),
                };
                let dir = match out {
                    Some(o) if t.snapshots => Some(o.join(run_name(sc, seed))),
                    _ => None,
                };
                if let Some(d) = &dir {
                    clear_run_folder(d)?;
                }
                let r = run_from_fill(m, f, sc, dir.as_deref(), &stop);
                // the time series of the snapshots written, also of a stopped or failed run
                // (before the run is stored: a stored run always has its PVDs)
                match (&dir, &r) {
                    (Some(d), Ok(_)) => write_run_pvds(d)?,
                    (Some(d), Err(_)) => {
                        if let Err(e) = write_run_pvds(d) {
                            tracing::warn!("{e:#}");
                        }
                    }
                    _ => {}
                }
                let r = r?;
                if let Some(o) = out {
                    store::save(o, ci, &fp, &r)?;
                }
                Ok(r)
            })()
            .with_context(|| format!("ept run σc = {sc} Pa, seed {seed}"));
            match &r {
                Ok(r) => {
                    if let Some(pr) = progress {
                        pr.run_done(r);
                    }
                }
                Err(e) if !is_stop(e) => stop.abort(),
                Err(_) => {}
            }
            (j, r)
        })
        .collect();
    for (_, r) in fills {
        if let Err(e) = r {
            if !is_stop(&e) {
                return Err(e);
            }
        }
    }
    for (j, r) in results {
        match r {
            Ok(r) => done[j] = Some(r),
            Err(e) if !is_stop(&e) => return Err(e),
            Err(_) => {}
        }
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
            signal: stop.signal(),
            missing,
        }
    };
    let runs: Vec<RunResult> = done.into_iter().flatten().collect();
    let sweep = summarise(m, runs, state, reused, t0);
    if let Some(o) = out {
        write_outputs(&sweep, o)?;
    }
    Ok(sweep)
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

/// The flow function (a point per σc with at least one finished run, mean over its seeds in
/// sweep order) and the fits.
fn summarise(m: &EptMaterial, runs: Vec<RunResult>, state: SweepState, reused: usize, t0: Instant) -> Sweep {
    let mut flow = Vec::new();
    for &sc in &m.test.consolidation_stresses {
        let su: Vec<f64> = runs.iter().filter(|r| r.sigma_c == sc).map(|r| r.sigma_u).collect();
        if su.is_empty() {
            continue;
        }
        let n = su.len() as f64;
        let mean = su.iter().sum::<f64>() / n;
        let std = if su.len() > 1 {
            (su.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
        } else {
            0.0
        };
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
