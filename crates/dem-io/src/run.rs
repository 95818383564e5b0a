//! Running a scenario: stages, output files, checkpoints, interruption and the run summary.
//!
//! The output folder holds:
//!
//! | file | content |
//! |---|---|
//! | `scenario.toml` | a copy of the scenario (identifies the folder's owner) |
//! | `particles.pvd`, `particles_NNNNNN.vtu` | particle snapshots (see [`crate::vtu`]) |
//! | `walls.pvd`, `walls_NNNNNN.vtu` | wall meshes at the same times (when there are walls) |
//! | `series.csv` | step, time (s), kinetic energy (J), contacts, coordination, per-wall force (N) |
//! | `checkpoint.ckpt` | the latest checkpoint (see [`crate::checkpoint`]) |
//! | `summary.json` | steps, times, speed, `state_hash`, per-phase timers |

use crate::checkpoint::{self, Checkpoint, RunState};
use crate::scenario::{self, Every, Scenario};
use crate::{vtu, write_atomic};
use anyhow::Context;
use dem_core::Phase;
use std::fs::{self, File, OpenOptions};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

/// Name of the scenario copy in an output folder.
pub const SCENARIO_COPY: &str = "scenario.toml";
/// Name of the checkpoint in an output folder.
pub const CHECKPOINT: &str = "checkpoint.ckpt";
/// Name of the CSV time series.
pub const SERIES: &str = "series.csv";
/// Name of the run summary.
pub const SUMMARY: &str = "summary.json";

const VTU: usize = 0;
const CSV: usize = 1;
const CKPT: usize = 2;
const NONE: u64 = u64::MAX;

/// Why the output folder cannot be used.
#[derive(Debug)]
pub struct OutDirError(pub String);

impl std::fmt::Display for OutDirError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}
impl std::error::Error for OutDirError {}

fn is_own_output(name: &str) -> bool {
    (name.starts_with("particles_") || name.starts_with("walls_")) && name.ends_with(".vtu")
        || matches!(name, "particles.pvd" | "walls.pvd" | SERIES | SUMMARY | CHECKPOINT | SCENARIO_COPY)
        || name.ends_with(".tmp")
}

/// Decides whether `dir` may receive the output of the scenario `text`, without changing
/// anything: a missing or empty folder, or one holding the output of the same scenario (its
/// `scenario.toml` equal to `text`), is accepted; any other non-empty folder only with `force`.
pub fn check_out_dir(dir: &Path, text: &str, force: bool) -> Result<(), OutDirError> {
    if !dir.exists() {
        return Ok(());
    }
    if !dir.is_dir() {
        return Err(OutDirError(format!("output folder {}: exists and is not a folder", dir.display())));
    }
    let entries: Vec<_> = fs::read_dir(dir)
        .map_err(|e| OutDirError(format!("output folder {}: cannot list it: {e}", dir.display())))?
        .filter_map(|e| e.ok())
        .collect();
    if entries.is_empty() || force {
        return Ok(());
    }
    match fs::read_to_string(dir.join(SCENARIO_COPY)) {
        Ok(t) if t == text => Ok(()),
        Ok(_) => Err(OutDirError(format!(
            "output folder {} holds the output of a different scenario (its {SCENARIO_COPY} differs); \
             choose another --out, or pass --force to overwrite",
            dir.display()
        ))),
        Err(_) => Err(OutDirError(format!(
            "output folder {} is not empty and is not a dem output folder; choose another --out, or pass --force \
             (dem then writes its own files there and leaves the others alone)",
            dir.display()
        ))),
    }
}

/// One progress report, sent every few steps.
#[derive(Clone, Debug)]
pub struct Progress<'a> {
    /// Steps taken so far (all sessions).
    pub step: u64,
    /// Steps taken when this session started.
    pub first_step: u64,
    /// Upper bound of the total steps (stages ending early lower it).
    pub planned_steps: u64,
    /// Simulated time (s).
    pub time: f64,
    /// Current stage name.
    pub stage: &'a str,
    /// Number of particles.
    pub particles: usize,
}

/// How a run ended.
#[derive(Debug)]
pub enum Outcome {
    /// Every stage finished; the summary written to `summary.json`.
    Finished(serde_json::Value),
    /// Stopped by a signal after writing a checkpoint.
    Interrupted {
        /// The signal number (2 SIGINT, 15 SIGTERM).
        signal: usize,
        /// The checkpoint written.
        checkpoint: PathBuf,
        /// The summary written to `summary.json`.
        summary: serde_json::Value,
    },
}

/// A run in progress: the scenario, its progress and its output folder.
pub struct Runner {
    /// The scenario with its simulation.
    pub scenario: Scenario,
    /// Stage and output progress.
    pub state: RunState,
    /// The output folder.
    pub out: PathBuf,
    scenario_dir: String,
    csv: Option<BufWriter<File>>,
    wall_before: f64,
    has_walls: bool,
}

fn abs_dir(p: &Path) -> String {
    let d = scenario::base_dir(p);
    let d = if d.as_os_str().is_empty() { PathBuf::from(".") } else { d };
    fs::canonicalize(&d).unwrap_or(d).display().to_string()
}

impl Runner {
    /// A fresh run of `scenario` (loaded from `scenario_path`) into `out`, which must have passed
    /// [`check_out_dir`]. Creates the folder, copies the scenario, removes stale outputs of a
    /// previous run of the same scenario and writes the step-0 outputs.
    pub fn new(scenario: Scenario, scenario_path: &Path, out: &Path) -> anyhow::Result<Self> {
        fs::create_dir_all(out).with_context(|| format!("cannot create the output folder {}", out.display()))?;
        for e in fs::read_dir(out)?.filter_map(|e| e.ok()) {
            let name = e.file_name().to_string_lossy().to_string();
            if is_own_output(&name) && e.path().is_file() {
                fs::remove_file(e.path()).with_context(|| format!("cannot remove the stale {}", e.path().display()))?;
            }
        }
        write_atomic(&out.join(SCENARIO_COPY), scenario.text.as_bytes())?;
        let has_walls = !scenario.sim.walls.is_empty();
        let t0 = scenario.sim.time;
        let mut r = Self {
            state: RunState {
                stage_start_time: t0,
                next_time: [t0; 3],
                last_step: [NONE; 3],
                ..Default::default()
            },
            scenario,
            out: out.to_path_buf(),
            scenario_dir: abs_dir(scenario_path),
            csv: None,
            wall_before: 0.0,
            has_walls,
        };
        r.open_csv(None)?;
        r.write_vtu()?;
        r.write_csv_row()?;
        r.advance_schedules();
        Ok(r)
    }

    /// Continues from a checkpoint into `out` (which must have passed [`check_out_dir`] with
    /// the checkpoint's scenario text).
    pub fn resume(ck: Checkpoint, out: &Path) -> anyhow::Result<Self> {
        let mut sc = scenario::from_text(
            &ck.scenario_name,
            &ck.scenario_text,
            Path::new(&ck.scenario_dir),
            Some(ck.particles.clone()),
        )
        .map_err(|e| anyhow::anyhow!("the scenario stored in the checkpoint no longer validates: {e}"))?;
        let state = ck.run.clone();
        let scenario_dir = ck.scenario_dir.clone();
        let wall_before = ck.wall_seconds;
        sc.rng_state = ck.rng_state;
        ck.restore(&mut sc.sim)?;
        fs::create_dir_all(out).with_context(|| format!("cannot create the output folder {}", out.display()))?;
        write_atomic(&out.join(SCENARIO_COPY), sc.text.as_bytes())?;
        let has_walls = !sc.sim.walls.is_empty();
        let mut r = Self {
            scenario: sc,
            state,
            out: out.to_path_buf(),
            scenario_dir,
            csv: None,
            wall_before,
            has_walls,
        };
        // keep only the snapshots that exist in this folder
        let o = r.out.clone();
        r.state.snapshots.retain(|(_, p, _)| o.join(p).exists());
        r.write_pvds()?;
        let step = r.scenario.sim.step_count;
        r.open_csv(Some(step))?;
        Ok(r)
    }

    fn open_csv(&mut self, resume_at: Option<u64>) -> anyhow::Result<()> {
        let path = self.out.join(SERIES);
        let header = self.csv_header();
        match resume_at {
            Some(step) if path.exists() => {
                let old = fs::read_to_string(&path)?;
                let mut kept = String::new();
                for (i, l) in old.lines().enumerate() {
                    let keep = i == 0 || l.split(',').next().and_then(|s| s.parse::<u64>().ok()).is_some_and(|s| s <= step);
                    if keep {
                        kept.push_str(l);
                        kept.push('\n');
                    }
                }
                write_atomic(&path, kept.as_bytes())?;
            }
            _ => write_atomic(&path, format!("{header}\n").as_bytes())?,
        }
        let f = OpenOptions::new()
            .append(true)
            .open(&path)
            .with_context(|| format!("cannot open {}", path.display()))?;
        self.csv = Some(BufWriter::new(f));
        Ok(())
    }

    fn csv_header(&self) -> String {
        let mut h = String::from("step,time,kinetic_energy,contacts,coordination");
        for k in 0..self.scenario.sim.walls.len() {
            h += &format!(",wall{k}_fx,wall{k}_fy,wall{k}_fz");
        }
        h
    }

    fn write_csv_row(&mut self) -> anyhow::Result<()> {
        let sim = &self.scenario.sim;
        let mut row = format!(
            "{},{:e},{:e},{},{:e}",
            sim.step_count,
            sim.time,
            sim.particles.kinetic_energy(),
            sim.n_contacts(),
            sim.coordination()
        );
        for l in &sim.wall_loads {
            row += &format!(",{:e},{:e},{:e}", l.force.x, l.force.y, l.force.z);
        }
        if let Some(w) = self.csv.as_mut() {
            writeln!(w, "{row}")?;
        }
        self.state.last_step[CSV] = sim.step_count;
        Ok(())
    }

    fn write_pvds(&self) -> anyhow::Result<()> {
        let parts: Vec<(f64, String)> = self.state.snapshots.iter().map(|(t, p, _)| (*t, p.clone())).collect();
        vtu::write_pvd(&self.out.join("particles.pvd"), &parts)?;
        if self.has_walls {
            let walls: Vec<(f64, String)> = self
                .state
                .snapshots
                .iter()
                .filter(|s| !s.2.is_empty())
                .map(|(t, _, w)| (*t, w.clone()))
                .collect();
            vtu::write_pvd(&self.out.join("walls.pvd"), &walls)?;
        }
        Ok(())
    }

    fn write_vtu(&mut self) -> anyhow::Result<()> {
        let sim = &self.scenario.sim;
        let k = self.state.snapshots.len();
        let pname = format!("particles_{k:06}.vtu");
        write_atomic(&self.out.join(&pname), &vtu::particles_vtu(sim))?;
        let wname = if self.has_walls {
            let w = format!("walls_{k:06}.vtu");
            write_atomic(&self.out.join(&w), &vtu::walls_vtu(sim))?;
            w
        } else {
            String::new()
        };
        self.state.snapshots.push((sim.time, pname, wname));
        self.state.last_step[VTU] = sim.step_count;
        self.write_pvds()
    }

    /// Writes `checkpoint.ckpt` now (atomically) and returns its path.
    pub fn write_checkpoint(&mut self, wall_seconds: f64) -> anyhow::Result<PathBuf> {
        let sc = &self.scenario;
        self.state.last_step[CKPT] = sc.sim.step_count;
        if let Some(w) = self.csv.as_mut() {
            w.flush()?;
        }
        let ck = Checkpoint::capture(
            &sc.sim,
            &sc.name,
            &self.scenario_dir,
            &sc.text,
            &self.state,
            sc.rng_state,
            wall_seconds,
        );
        let path = self.out.join(CHECKPOINT);
        checkpoint::write(&path, &ck)?;
        Ok(path)
    }

    fn every(&self, kind: usize) -> Every {
        let o = &self.scenario.output;
        [o.vtu, o.csv, o.checkpoint][kind]
    }

    /// Is output `kind` due at the current step? Advances interval schedules.
    fn due(&mut self, kind: usize) -> bool {
        let sim = &self.scenario.sim;
        match self.every(kind) {
            Every::Never => false,
            Every::Steps(n) => sim.step_count.is_multiple_of(n),
            Every::Interval(t) => {
                if sim.time >= self.state.next_time[kind] - 0.5 * sim.dt {
                    while self.state.next_time[kind] <= sim.time + 0.5 * sim.dt {
                        self.state.next_time[kind] += t;
                    }
                    true
                } else {
                    false
                }
            }
        }
    }

    fn advance_schedules(&mut self) {
        for k in 0..3 {
            let _ = self.due(k);
        }
    }

    /// Tests the current stage's end conditions after a step; returns why it ended.
    fn stage_done(&mut self) -> Option<String> {
        let st = &self.scenario.stages[self.state.stage];
        let sim = &self.scenario.sim;
        let n = sim.step_count - self.state.stage_start_step;
        let t = sim.time - self.state.stage_start_time;
        if let Some(s) = st.steps {
            if n >= s {
                return Some(format!("steps = {s} reached"));
            }
        }
        if let Some(tt) = st.time {
            if t >= tt - 0.5 * sim.dt {
                return Some(format!("time = {tt} s reached"));
            }
        }
        if (st.ke_below.is_some() || st.ke_ratio_below.is_some()) && n.is_multiple_of(st.check_every) {
            let ke = sim.particles.kinetic_energy();
            self.state.stage_peak_ke = self.state.stage_peak_ke.max(ke);
            if t >= st.min_time - 0.5 * sim.dt {
                if let Some(k) = st.ke_below {
                    if ke < k {
                        return Some(format!("kinetic energy {ke:.4e} J < {k:e} J"));
                    }
                }
                if let Some(r) = st.ke_ratio_below {
                    if ke < r * self.state.stage_peak_ke {
                        return Some(format!(
                            "kinetic energy {ke:.4e} J < {r:e} × peak {:.4e} J",
                            self.state.stage_peak_ke
                        ));
                    }
                }
            }
        }
        None
    }

    /// Upper bound of the total number of steps.
    pub fn planned_steps(&self) -> u64 {
        let sim = &self.scenario.sim;
        let st = &self.scenario.stages;
        if self.state.stage >= st.len() {
            return sim.step_count;
        }
        let cur = st[self.state.stage].max_steps(sim.dt);
        let done = sim.step_count - self.state.stage_start_step;
        sim.step_count + cur.saturating_sub(done) + st[self.state.stage + 1..].iter().map(|s| s.max_steps(sim.dt)).sum::<u64>()
    }

    /// Runs the remaining stages. `stop` is polled after every step: a non-zero value (a signal
    /// number) makes the run write a checkpoint and return [`Outcome::Interrupted`].
    pub fn run(&mut self, stop: &AtomicUsize, progress: &mut dyn FnMut(&Progress<'_>)) -> anyhow::Result<Outcome> {
        let start = Instant::now();
        let first_step = self.scenario.sim.step_count;
        let mut reported = Instant::now();
        while self.state.stage < self.scenario.stages.len() {
            self.scenario.sim.step()?;
            let t0 = Instant::now();
            let mut stage_ended = false;
            if let Some(why) = self.stage_done() {
                let sim = &self.scenario.sim;
                let name = self.scenario.stages[self.state.stage].name.clone();
                tracing::info!("stage `{name}` ended at step {} (t = {:.6} s): {why}", sim.step_count, sim.time);
                self.state.finished.push((name, sim.step_count, sim.time, why));
                self.state.stage += 1;
                self.state.stage_start_step = sim.step_count;
                self.state.stage_start_time = sim.time;
                self.state.stage_peak_ke = 0.0;
                stage_ended = true;
            }
            let finished = self.state.stage >= self.scenario.stages.len();
            if self.due(VTU)
                || (stage_ended && self.every(VTU) != Every::Never)
                || (finished && self.state.last_step[VTU] != self.scenario.sim.step_count)
            {
                self.write_vtu()?;
            }
            if self.due(CSV) || (finished && self.state.last_step[CSV] != self.scenario.sim.step_count) {
                self.write_csv_row()?;
            }
            let ck_due = self.due(CKPT);
            let signal = stop.load(Ordering::SeqCst);
            if ck_due || finished || signal != 0 {
                let ws = self.wall_before + start.elapsed().as_secs_f64();
                let path = self.write_checkpoint(ws)?;
                if signal != 0 && !finished {
                    self.scenario.sim.timers.add(Phase::Output, t0);
                    let summary = self.summary(start, first_step, true)?;
                    return Ok(Outcome::Interrupted {
                        signal,
                        checkpoint: path,
                        summary,
                    });
                }
            }
            self.scenario.sim.timers.add(Phase::Output, t0);
            if reported.elapsed().as_millis() >= 100 || finished {
                reported = Instant::now();
                let sim = &self.scenario.sim;
                let stage = self
                    .scenario
                    .stages
                    .get(self.state.stage)
                    .map(|s| s.name.as_str())
                    .unwrap_or("done");
                progress(&Progress {
                    step: sim.step_count,
                    first_step,
                    planned_steps: self.planned_steps(),
                    time: sim.time,
                    stage,
                    particles: sim.particles.len(),
                });
            }
        }
        Ok(Outcome::Finished(self.summary(start, first_step, false)?))
    }

    fn summary(&mut self, start: Instant, first_step: u64, interrupted: bool) -> anyhow::Result<serde_json::Value> {
        if let Some(w) = self.csv.as_mut() {
            w.flush()?;
        }
        let sim = &self.scenario.sim;
        let wall = start.elapsed().as_secs_f64();
        let steps_here = sim.step_count - first_step;
        let n = sim.particles.len();
        let mut timers = serde_json::Map::new();
        for p in dem_core::timers::PHASES {
            timers.insert(p.name().to_string(), serde_json::json!(sim.timers.get(p)));
        }
        timers.insert("total".into(), serde_json::json!(sim.timers.total()));
        timers.insert("rebuilds".into(), serde_json::json!(sim.timers.rebuilds));
        let stages: Vec<serde_json::Value> = self
            .state
            .finished
            .iter()
            .map(|(name, step, time, why)| serde_json::json!({"name": name, "end_step": step, "end_time": time, "reason": why}))
            .collect();
        let s = serde_json::json!({
            "scenario": self.scenario.name,
            "particles": n,
            "steps": sim.step_count,
            "steps_this_run": steps_here,
            "simulated_time": sim.time,
            "dt": sim.dt,
            "wall_time": wall,
            "wall_time_all_sessions": self.wall_before + wall,
            "particle_steps_per_second": if wall > 0.0 { n as f64 * steps_here as f64 / wall } else { 0.0 },
            "threads": rayon::current_num_threads(),
            "state_hash": format!("{:016x}", sim.state_hash()),
            "interrupted": interrupted,
            "stages": stages,
            "timers": timers,
        });
        let text = serde_json::to_string_pretty(&s)?;
        write_atomic(&self.out.join(SUMMARY), format!("{text}\n").as_bytes())?;
        Ok(s)
    }
}
