//! The stage program of a run: each stage's `on_start` actions, its `until` conditions
//! (tested after every step, any one ends the stage) and its `on_end` actions
//! ([`dem_core::stage`]).
//!
//! # Order at a stage boundary
//!
//! After the step that ends stage k: stage k's `on_end` actions run, then stage k+1's
//! `on_start` actions, then its conditions are built and started (capturing start values such
//! as a wall's position); only then are the step's outputs and checkpoint written. Stage 0's
//! `on_start` runs before the step-0 outputs.
//!
//! # Resume
//!
//! Actions change a simulation's configuration (a wall's motion law, a removed die, the time
//! step), which a checkpoint does not hold. A resume therefore rebuilds the simulation from
//! the scenario, replays every action applied before the checkpoint in the order it was
//! applied, with the simulated time set to the time it was originally applied and
//! `replay = true` (so `record` does nothing: the readings come from the checkpoint), and only
//! then restores the checkpoint's dynamic state (wall poses, controller integrals, time step,
//! particles), so the run continues with the same bits. The current stage's conditions are
//! rebuilt and given their saved state (not started again).

use crate::checkpoint::RunState;
use crate::scenario::Stage;
use anyhow::Context;
use dem_core::stage::{ActionContext, MonitorState, Readings, StageClock, StageCondition};
use dem_core::{Simulation, StageAction};
use std::sync::Arc;

/// The built conditions of the current stage.
#[derive(Default)]
pub(crate) struct Program {
    conditions: Vec<Box<dyn StageCondition>>,
    monitors: Vec<MonitorState>,
}

fn run_actions(
    stage: &Stage,
    which: &str,
    actions: &[Arc<dyn StageAction>],
    sim: &mut Simulation,
    readings: &mut Readings,
    replay: bool,
) -> anyhow::Result<()> {
    for (j, a) in actions.iter().enumerate() {
        let mut ctx = ActionContext { readings, replay };
        a.apply(sim, &mut ctx).with_context(|| {
            format!(
                "stage `{}`, {which}[{j}] `{}` at step {} (t = {} s)",
                stage.name,
                a.typetag_name(),
                sim.step_count,
                sim.time
            )
        })?;
    }
    Ok(())
}

fn build_conditions(stage: &Stage, sim: &Simulation) -> anyhow::Result<Vec<Box<dyn StageCondition>>> {
    stage
        .until
        .iter()
        .map(|(key, c)| c.build(sim).with_context(|| format!("stage `{}`, until `{key}`", stage.name)))
        .collect()
}

impl Program {
    /// Starts `stage`: runs its `on_start` actions, then builds and starts its conditions.
    pub(crate) fn start(stage: &Stage, sim: &mut Simulation, readings: &mut Readings) -> anyhow::Result<Self> {
        run_actions(stage, "on_start", &stage.on_start, sim, readings, false)?;
        let mut conditions = build_conditions(stage, sim)?;
        for c in &mut conditions {
            c.start(sim)
                .with_context(|| format!("stage `{}`, until: {}", stage.name, c.describe()))?;
        }
        let monitors = stage
            .monitor
            .iter()
            .map(|m| {
                m.start(sim)
                    .with_context(|| format!("stage `{}`, monitor `{}`", stage.name, m.0.name))
            })
            .collect::<anyhow::Result<_>>()?;
        Ok(Self { conditions, monitors })
    }

    /// Samples the stage's monitors after a step of length `dt` (s).
    pub(crate) fn sample(&mut self, stage: &Stage, sim: &Simulation, dt: f64) -> anyhow::Result<()> {
        for (m, st) in stage.monitor.iter().zip(&mut self.monitors) {
            m.sample(sim, st, dt)
                .with_context(|| format!("stage `{}`, monitor `{}`", stage.name, m.0.name))?;
        }
        Ok(())
    }

    /// Stores the monitors' summaries in `readings` (at the end of the stage).
    pub(crate) fn finish(&self, stage: &Stage, readings: &mut Readings) {
        for (m, st) in stage.monitor.iter().zip(&self.monitors) {
            readings.extend(m.readings(st));
        }
    }

    /// The monitors' state, for a checkpoint.
    pub(crate) fn monitor_states(&self) -> Vec<Vec<f64>> {
        self.monitors.iter().map(MonitorState::to_vec).collect()
    }

    /// The conditions of `stage` with the state a checkpoint saved ([`Program::states`]).
    pub(crate) fn resume(stage: &Stage, sim: &Simulation, states: &[Vec<f64>], monitor_states: &[Vec<f64>]) -> anyhow::Result<Self> {
        let mut conditions = build_conditions(stage, sim)?;
        if states.len() != conditions.len() {
            anyhow::bail!(
                "checkpoint: {} saved stage conditions, stage `{}` has {}",
                states.len(),
                stage.name,
                conditions.len()
            );
        }
        for (c, s) in conditions.iter_mut().zip(states) {
            c.set_state(s)
                .with_context(|| format!("checkpoint: stage `{}`, until: {}", stage.name, c.describe()))?;
        }
        if monitor_states.len() != stage.monitor.len() {
            anyhow::bail!(
                "checkpoint: {} saved monitors, stage `{}` has {}",
                monitor_states.len(),
                stage.name,
                stage.monitor.len()
            );
        }
        let monitors = monitor_states
            .iter()
            .map(|s| MonitorState::from_slice(s))
            .collect::<anyhow::Result<_>>()?;
        Ok(Self { conditions, monitors })
    }

    /// After a step: why the stage ends, if one of its conditions holds (the first in the
    /// file's order; every condition is evaluated, so running maxima stay current).
    pub(crate) fn check(&mut self, sim: &Simulation, clock: &StageClock) -> anyhow::Result<Option<String>> {
        let mut why = None;
        for c in &mut self.conditions {
            let r = c.check(sim, clock).with_context(|| c.describe())?;
            if why.is_none() {
                why = r;
            }
        }
        Ok(why)
    }

    /// The conditions' state, for a checkpoint.
    pub(crate) fn states(&self) -> Vec<Vec<f64>> {
        self.conditions.iter().map(|c| c.state()).collect()
    }
}

/// Ends `stage`: runs its `on_end` actions.
pub(crate) fn end(stage: &Stage, sim: &mut Simulation, readings: &mut Readings) -> anyhow::Result<()> {
    run_actions(stage, "on_end", &stage.on_end, sim, readings, false)
}

/// Replays, on a simulation freshly built from the scenario, every action a run with progress
/// `state` has applied (see the module docs); `t0` is the simulated time the run started at.
/// The caller restores the checkpoint afterwards.
pub(crate) fn replay(stages: &[Stage], state: &RunState, sim: &mut Simulation, t0: f64) -> anyhow::Result<()> {
    // the readings as the checkpoint holds them: an action that reads one (a strain rate
    // relative to a measured height, a servo tuned to a measured stiffness) sees the value it
    // saw when it first ran, as long as no later `record` reuses the name
    let mut scratch: Readings = state.readings.clone();
    let saved_time = sim.time;
    let mut start = t0;
    for (k, st) in stages.iter().enumerate().take(state.stage + 1) {
        sim.time = start;
        run_actions(st, "on_start", &st.on_start, sim, &mut scratch, true)?;
        if k < state.stage {
            let end = state.finished.get(k).map(|f| f.2).unwrap_or(start);
            sim.time = end;
            run_actions(st, "on_end", &st.on_end, sim, &mut scratch, true)?;
            start = end;
        }
    }
    sim.time = saved_time;
    Ok(())
}
