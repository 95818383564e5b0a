//! Running a scenario: stages, output files, checkpoints, interruption and the run summary.
//!
//! # The output folder
//!
//! | file | content |
//! |---|---|
//! | `scenario.toml` | a copy of the scenario (identifies the folder's owner) |
//! | `particles.pvd`, `particles_SSSSSSSSS.vtu` | particle snapshots (see [`crate::vtu`]), named by step `S` (9 digits, more past 10⁹) |
//! | `walls.pvd`, `walls_SSSSSSSSS.vtu` | wall meshes at the same steps (when there are walls) |
//! | `clumps_SSSSSSSSS.csv` | the clumps at the same steps, one row per clump (when the scenario has clumps; see `run/clumps.rs`) |
//! | `bonds.pvd`, `bonds_SSSSSSSSS.vtu` | the bonds, intact and broken, as lines at the same steps (when the scenario has `[[bond]]`; see `dem_bond::vtu`) |
//! | `series.csv` | step, time (s), kinetic energy (J), contacts, coordination, per wall its force (N), then per wall its torque about its reference point (N·m) and the reference point (m), then per wall its compressive normal load `wall{k}_fn` (N, summed over its contacts along the local normal: a die's radial load; [`dem_core::Simulation::wall_normal_force`]), then per wall its servo target `wall{k}_target` (N, 0 without a servo), then the `[output] series` columns by name |
//! | `events.csv` | what force hooks report (a bond breaking): step, time (s), hook, kind, the two particle ids, position (m), value (SI); only when the scenario has hooks (bonds) |
//! | `contacts.pvd`, `contacts_SSSSSSSSS.vtu`, `cg_particles_SSSSSSSSS.csv`, `cg_contacts_SSSSSSSSS.csv` | contact networks and `dem cg` dumps, with `[output] contacts_*`, or during a stage with its `contacts_every` (see `run/contacts.rs`; `contacts_history` adds the laws' history fields) |
//! | `checkpoint.ckpt` | the latest checkpoint (see [`crate::checkpoint`]) |
//! | `summary.json` | steps, times, speed, `state_hash`, `interrupted`, the stages and why each ended, the readings recorded by `record` actions, per-phase timers |
//! | `manifest.json` | every file name above that dem wrote here (see [`crate::outdir`]) |
//! | `dem.lock` | the pid of the run writing the folder, while it runs |
//!
//! # Rules (nothing is lost, nothing half-written)
//!
//! - Every file is written whole: to `NAME.tmp`, flushed, renamed over `NAME`
//!   ([`crate::write_atomic`]); `series.csv` is appended one whole row per `write` call and a
//!   resume drops any incomplete last row. After a SIGKILL the folder holds complete files, a
//!   PVD listing only existing snapshots, and at most stale `NAME.tmp` files (listed names
//!   only), which the next run or resume deletes.
//! - Dem deletes or replaces only the files listed in `manifest.json`, never a user file
//!   (whatever its name, `*.tmp` and `particles_*.vtu` included); a name is listed before its
//!   file is created.
//! - `dem run` refuses a folder holding an unfinished run's checkpoint and names the
//!   `dem resume` command ([`crate::outdir::check_run_dir`]); `--force` starts over.
//! - One run per folder: `dem.lock` ([`crate::outdir::OutLock`]).
//! - Snapshots are named by step, so a resume after a snapshot was deleted cannot overwrite
//!   another one, and the PVD lists each file once.
//! - Nothing non-finite is written: the step's blow-up guard stops the run first (the error,
//!   a [`dem_core::BlowUp`], propagates before any output of the broken state), and every
//!   writer checks again ([`crate::check_finite_state`]). The last good checkpoint and
//!   snapshots stay as they were.
//! - Every I/O error names its path.

mod clumps;
mod contacts;
mod files;
mod program;
mod rows;

use crate::checkpoint::{self, Checkpoint, RunState};
use crate::outdir::{Manifest, OutLock};
use crate::scenario::{self, Every, Scenario};
use crate::{check_finite_state, vtu, write_atomic};
use dem_core::stage::StageClock;
use dem_core::Phase;
use program::Program;
use rows::Rows;
use std::fs;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

/// Name of the scenario copy in an output folder.
pub const SCENARIO_COPY: &str = "scenario.toml";
/// Name of the checkpoint in an output folder.
pub const CHECKPOINT: &str = "checkpoint.ckpt";
/// Name of the CSV time series.
pub const SERIES: &str = "series.csv";
/// Name of the hook events (bond breaks).
pub const EVENTS: &str = "events.csv";
/// Header of [`EVENTS`].
pub const EVENTS_HEADER: &str = "step,time,hook,kind,id_a,id_b,x,y,z,value";
/// Name of the run summary.
pub const SUMMARY: &str = "summary.json";
/// Name of the particle time series.
pub const PARTICLES_PVD: &str = "particles.pvd";
/// Name of the wall time series.
pub const WALLS_PVD: &str = "walls.pvd";

/// File name of the particle snapshot at `step`.
pub fn particles_vtu_name(step: u64) -> String {
    format!("particles_{step:09}.vtu")
}

/// File name of the wall snapshot at `step`.
pub fn walls_vtu_name(step: u64) -> String {
    format!("walls_{step:09}.vtu")
}

const VTU: usize = 0;
const CSV: usize = 1;
const CKPT: usize = 2;
const CONTACTS: usize = 3;
const NONE: u64 = u64::MAX;

pub use crate::outdir::{check_out_dir, check_run_dir, OutDirError};
pub use clumps::{clump_table, clumps_csv_name, CLUMP_HEADER};
pub use contacts::{cg_dump_names, cg_dump_steps, contacts_vtu_name, history_arrays, CONTACTS_PVD};
pub use files::{bonds_name, BONDS_PVD, SPECIMEN_PVD};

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
        /// The signal number (2 SIGINT, 15 SIGTERM); 0 when the run reached the step set by
        /// [`Runner::stop_after`].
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
    csv: Option<Rows>,
    events: Option<Rows>,
    program: Program,
    stop_after: Option<u64>,
    wall_before: f64,
    has_walls: bool,
    has_bonds: bool,
    manifest: Manifest,
    // held while the runner lives; removed on drop
    _lock: OutLock,
}

/// Creates `out` and takes its lock.
fn open_out(out: &Path) -> anyhow::Result<OutLock> {
    fs::create_dir_all(out).map_err(|e| OutDirError(format!("cannot create the output folder {}: {e}", out.display())))?;
    Ok(OutLock::acquire(out)?)
}

/// Does the run write contact output (`[output] contacts_*`, or a stage's `contacts_every`)?
fn writes_contacts(sc: &Scenario) -> bool {
    sc.output.contacts.is_some() || sc.stages.iter().any(|s| s.contacts_every.is_some())
}

/// The fixed file names a run writes.
fn fixed_names(has_walls: bool, has_hooks: bool, has_contacts: bool) -> Vec<&'static str> {
    let mut v = vec![SCENARIO_COPY, SERIES, PARTICLES_PVD, CHECKPOINT, SUMMARY];
    // a scenario with hooks may draw bonds (`bonds.pvd`); claimed with the events
    if has_hooks {
        v.push(BONDS_PVD);
        v.push(SPECIMEN_PVD);
    }
    if has_contacts {
        v.push(CONTACTS_PVD);
    }
    if has_walls {
        v.push(WALLS_PVD);
    }
    if has_hooks {
        v.push(EVENTS);
    }
    v
}

/// A dem output folder written before manifests existed: a `scenario.toml`, no manifest.
fn legacy_folder(dir: &Path) -> bool {
    dir.join(SCENARIO_COPY).is_file() && !dir.join(crate::outdir::MANIFEST).exists()
}

/// Does `dir/scenario.toml` hold exactly `text`?
fn same_scenario(dir: &Path, text: &str) -> bool {
    fs::read_to_string(dir.join(SCENARIO_COPY)).is_ok_and(|t| t == text)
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
        let lock = open_out(out)?;
        let has_walls = !scenario.sim.walls.is_empty();
        let has_hooks = !scenario.sim.hooks.is_empty();
        let has_contacts = writes_contacts(&scenario);
        let mut manifest = Manifest::load(out)?;
        // refuse to replace a user's file before deleting anything; a folder written by a dem
        // without manifests (a `scenario.toml`, no `manifest.json`) is dem's: its files of the
        // fixed names are adopted (the caller checked the folder with `check_out_dir`)
        if same_scenario(out, &scenario.text) || legacy_folder(out) {
            let present: Vec<&str> = fixed_names(true, true, true)
                .into_iter()
                .filter(|n| out.join(n).is_file())
                .collect();
            manifest.adopt(&present)?;
        }
        manifest.check_free(&fixed_names(has_walls, has_hooks, has_contacts))?;
        manifest.remove_all()?;
        manifest.claim(&fixed_names(has_walls, has_hooks, has_contacts))?;
        write_atomic(&out.join(SCENARIO_COPY), scenario.text.as_bytes())?;
        let has_bonds = scenario.sim.hooks.iter().any(|h| h.has_snapshot());
        let t0 = scenario.sim.time;
        let mut r = Self {
            state: RunState {
                stage_start_time: t0,
                next_time: [t0; 4],
                last_step: [NONE; 4],
                ..Default::default()
            },
            scenario,
            out: out.to_path_buf(),
            scenario_dir: abs_dir(scenario_path),
            csv: None,
            events: None,
            program: Program::default(),
            stop_after: None,
            wall_before: 0.0,
            has_walls,
            has_bonds,
            manifest,
            _lock: lock,
        };
        r.open_rows(None)?;
        // contact output needs the pair forces of the force pass before it
        r.scenario.sim.record_pair_forces |= has_contacts;
        if let Some(st) = r.scenario.stages.first() {
            r.program = Program::start(st, &mut r.scenario.sim, &mut r.state.readings)?;
        }
        // insertion and deletion at step 0 ([[insertion]] starting at t = 0 pours at once)
        r.scenario.insert_and_delete(&mut r.state.readings)?;
        r.write_vtu()?;
        r.write_csv_row()?;
        if r.scenario.stages.first().is_some_and(|s| s.contacts_every.is_some()) {
            r.write_contacts()?;
        }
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
        let t0 = sc.sim.time;
        program::replay(&sc.stages, &state, &mut sc.sim, t0)?;
        ck.restore(&mut sc.sim)?;
        let program = match sc.stages.get(state.stage) {
            Some(st) => Program::resume(st, &sc.sim, &state.condition_state, &state.monitor_state)?,
            None => Program::default(),
        };
        let lock = open_out(out)?;
        let has_walls = !sc.sim.walls.is_empty();
        let has_hooks = !sc.sim.hooks.is_empty();
        let has_contacts = writes_contacts(&sc);
        sc.sim.record_pair_forces |= has_contacts;
        let mut manifest = Manifest::load(out)?;
        let mut names: Vec<String> = fixed_names(has_walls, has_hooks, has_contacts)
            .into_iter()
            .map(String::from)
            .collect();
        let has_bonds = sc.sim.hooks.iter().any(|h| h.has_snapshot());
        for (_, p, w) in &state.snapshots {
            names.push(p.clone());
            names.push(w.clone());
            if has_bonds {
                names.push(bonds_name(p));
            }
        }
        for &(_, step) in &state.contact_steps {
            let (p, c) = cg_dump_names(step);
            names.extend([contacts_vtu_name(step), p, c]);
        }
        let names: Vec<&str> = names.iter().map(String::as_str).collect();
        if same_scenario(out, &sc.text) {
            // the run's own folder: the files its checkpoint names are dem's (also in a
            // folder written before manifests existed)
            manifest.adopt(&names)?;
        } else {
            manifest.claim(&fixed_names(has_walls, has_hooks, has_contacts))?;
        }
        manifest.remove_stale_tmp()?;
        write_atomic(&out.join(SCENARIO_COPY), sc.text.as_bytes())?;
        let mut r = Self {
            scenario: sc,
            state,
            out: out.to_path_buf(),
            scenario_dir,
            csv: None,
            events: None,
            program,
            stop_after: None,
            wall_before,
            has_walls,
            has_bonds,
            manifest,
            _lock: lock,
        };
        // keep only the snapshots that exist in this folder
        let o = r.out.clone();
        r.state.snapshots.retain(|(_, p, _)| o.join(p).exists());
        r.state.contact_steps.retain(|(_, s)| o.join(contacts_vtu_name(*s)).exists());
        r.write_pvds()?;
        let step = r.scenario.sim.step_count;
        r.open_rows(Some(step))?;
        Ok(r)
    }

    /// Opens `series.csv` (and `events.csv` when the simulation has hooks); see [`Rows::open`].
    fn open_rows(&mut self, resume_at: Option<u64>) -> anyhow::Result<()> {
        self.csv = Some(Rows::open(&self.out.join(SERIES), &self.csv_header(), resume_at)?);
        if !self.scenario.sim.hooks.is_empty() {
            self.events = Some(Rows::open(&self.out.join(EVENTS), EVENTS_HEADER, resume_at)?);
        }
        Ok(())
    }

    fn flush_csv(&mut self) -> anyhow::Result<()> {
        for r in [self.csv.as_mut(), self.events.as_mut()].into_iter().flatten() {
            r.flush()?;
        }
        Ok(())
    }

    /// Makes [`run`](Self::run) stop after step `step` (the total step count) as if a signal
    /// had arrived: a checkpoint is written and [`Outcome::Interrupted`] returned with
    /// `signal = 0`. For splitting a long run into sessions at a chosen step, and for tests of
    /// resume at an exact step.
    pub fn stop_after(&mut self, step: u64) {
        self.stop_after = Some(step);
    }

    /// Writes `checkpoint.ckpt` now (atomically) and returns its path.
    pub fn write_checkpoint(&mut self, wall_seconds: f64) -> anyhow::Result<PathBuf> {
        check_finite_state(&self.scenario.sim, &self.out.join(CHECKPOINT).display().to_string())?;
        self.flush_csv()?;
        self.state.condition_state = self.program.states();
        self.state.monitor_state = self.program.monitor_states();
        let sc = &self.scenario;
        self.state.last_step[CKPT] = sc.sim.step_count;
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
        [o.vtu, o.csv, o.checkpoint, o.contacts.unwrap_or(Every::Never)][kind]
    }

    /// Is output `kind` due at the current step? Advances interval schedules.
    fn due(&mut self, kind: usize) -> bool {
        let sim = &self.scenario.sim;
        match self.every(kind) {
            Every::Never => false,
            Every::Steps(n) => sim.step_count.is_multiple_of(n),
            Every::Interval(t) => {
                if sim.time >= self.state.next_time[kind] - 0.5 * sim.dt {
                    let now = sim.time + 0.5 * sim.dt;
                    let next = &mut self.state.next_time[kind];
                    // one interval per step in any sane run; a step spanning many intervals
                    // (dt ≫ interval) jumps in O(1) instead of looping (never a hang)
                    let mut n = 0;
                    while *next <= now && n < 64 {
                        *next += t;
                        n += 1;
                    }
                    if *next <= now {
                        *next += ((now - *next) / t).floor().max(0.0) * t + t;
                    }
                    if *next <= now && now.is_finite() {
                        // the interval is below the resolution of the time: output every step
                        *next = f64::from_bits(now.abs().to_bits() + 1).max(now + t);
                    }
                    true
                } else {
                    false
                }
            }
        }
    }

    fn advance_schedules(&mut self) {
        for k in 0..4 {
            let _ = self.due(k);
        }
    }

    /// Tests the current stage's end conditions after a step; returns why it ended. The
    /// `until` conditions come first (a servo reaching its target in the last allowed step
    /// ends the stage for that reason), then `steps`, `time` and the kinetic-energy tests.
    fn stage_done(&mut self) -> anyhow::Result<Option<String>> {
        let sim = &self.scenario.sim;
        let n = sim.step_count - self.state.stage_start_step;
        let t = sim.time - self.state.stage_start_time;
        let clock = StageClock { steps: n, time: t };
        self.program.sample(&self.scenario.stages[self.state.stage], sim, sim.dt)?;
        if let Some(why) = self.program.check(sim, &clock)? {
            return Ok(Some(why));
        }
        Ok(self.builtin_done(n, t))
    }

    /// The built-in end conditions: `steps`, `time`, kinetic energy.
    fn builtin_done(&mut self, n: u64, t: f64) -> Option<String> {
        let st = &self.scenario.stages[self.state.stage];
        let sim = &self.scenario.sim;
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
            let ke = sim.kinetic_energy();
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
        st[self.state.stage + 1..]
            .iter()
            .fold(sim.step_count.saturating_add(cur.saturating_sub(done)), |a, s| {
                a.saturating_add(s.max_steps(sim.dt))
            })
    }

    /// Runs the remaining stages. `stop` is polled after every step: a non-zero value (a signal
    /// number) makes the run write a checkpoint and return [`Outcome::Interrupted`].
    pub fn run(&mut self, stop: &AtomicUsize, progress: &mut dyn FnMut(&Progress<'_>)) -> anyhow::Result<Outcome> {
        let start = Instant::now();
        let first_step = self.scenario.sim.step_count;
        let mut reported = Instant::now();
        while self.state.stage < self.scenario.stages.len() {
            let stepped = self.scenario.sim.step();
            if let Err(e) = stepped.and_then(|_| self.scenario.insert_and_delete(&mut self.state.readings)) {
                self.record_failure(&e);
                return Err(e);
            }
            let t0 = Instant::now();
            let mut stage_ended = false;
            let done = self.write_events().and_then(|_| self.stage_done());
            let done = match done {
                Ok(d) => d,
                Err(e) => {
                    self.record_failure(&e);
                    return Err(e);
                }
            };
            if let Some(why) = done {
                if let Err(e) = self.next_stage(why) {
                    self.record_failure(&e);
                    return Err(e);
                }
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
            let stage_dump = self
                .scenario
                .stages
                .get(self.state.stage)
                .and_then(|s| s.contacts_every)
                .is_some_and(|n| (self.scenario.sim.step_count - self.state.stage_start_step).is_multiple_of(n));
            let global_dump = self.scenario.output.contacts.is_some()
                && (self.due(CONTACTS) || (finished && self.state.last_step[CONTACTS] != self.scenario.sim.step_count));
            if (stage_dump || global_dump) && self.state.last_step[CONTACTS] != self.scenario.sim.step_count {
                self.write_contacts()?;
            }
            let ck_due = self.due(CKPT);
            let signal = stop.load(Ordering::SeqCst);
            let halt = signal != 0 || self.stop_after == Some(self.scenario.sim.step_count);
            if ck_due || finished || halt {
                let ws = self.wall_before + start.elapsed().as_secs_f64();
                let path = self.write_checkpoint(ws)?;
                if halt && !finished {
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

    /// Ends the current stage for the reason `why` (its `on_end` actions) and starts the next
    /// one (its `on_start` actions and conditions), see [`program`].
    fn next_stage(&mut self, why: String) -> anyhow::Result<()> {
        let k = self.state.stage;
        let sc = &mut self.scenario;
        self.program.finish(&sc.stages[k], &mut self.state.readings);
        program::end(&sc.stages[k], &mut sc.sim, &mut self.state.readings)?;
        let sim = &sc.sim;
        let name = sc.stages[k].name.clone();
        tracing::info!("stage `{name}` ended at step {} (t = {:.6} s): {why}", sim.step_count, sim.time);
        self.state.finished.push((name, sim.step_count, sim.time, why));
        self.state.stage += 1;
        self.state.stage_start_step = sim.step_count;
        self.state.stage_start_time = sim.time;
        self.state.stage_peak_ke = 0.0;
        self.program = match sc.stages.get(k + 1) {
            Some(st) => Program::start(st, &mut sc.sim, &mut self.state.readings)?,
            None => Program::default(),
        };
        Ok(())
    }

    /// Writes `summary.json` for a run that stopped on an error in the step (a blow-up): the
    /// message and the step, so that a later `dem run` into this folder says why instead of
    /// offering a resume that would repeat the failure. Best effort: a failure to write it is
    /// logged, the original error is what the caller reports. The checkpoint and snapshots
    /// of the last good state are left as they are.
    fn record_failure(&mut self, e: &anyhow::Error) {
        let _ = self.flush_csv();
        let sim = &self.scenario.sim;
        let s = serde_json::json!({
            "scenario": self.scenario.name,
            "failed": format!("{e:#}"),
            "failed_at_step": sim.step_count + 1,
            "last_checkpoint_step": self.state.last_step[CKPT],
            "interrupted": false,
        });
        let text = serde_json::to_string_pretty(&s).unwrap_or_default();
        if let Err(w) = write_atomic(&self.out.join(SUMMARY), format!("{text}\n").as_bytes()) {
            tracing::warn!("could not record the failure in {SUMMARY}: {w:#}");
        }
    }

    fn summary(&mut self, start: Instant, first_step: u64, interrupted: bool) -> anyhow::Result<serde_json::Value> {
        self.flush_csv()?;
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
            "readings": self.state.readings,
            "timers": timers,
        });
        let text = serde_json::to_string_pretty(&s)?;
        write_atomic(&self.out.join(SUMMARY), format!("{text}\n").as_bytes())?;
        Ok(s)
    }
}
