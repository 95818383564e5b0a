//! Stage programs: what ends a stage and what happens when one starts or ends.
//!
//! A run is a list of stages. Each stage has an upper bound (a time or a number of steps) and
//! may end earlier when one of its **conditions** holds ([`StageCondition`], configured in a
//! scenario by a [`StageConditionConfig`]: `until = { wall_stress = { wall = "platen", ge =
//! 20e3 } }`). When a stage starts and when it ends, its **actions** run in order
//! ([`StageAction`]: `on_start = [{ servo = { wall = "platen", target_stress = 20e3, gain =
//! 1e-6 } }, { remove_wall = "die" }]`).
//!
//! Both are plugins registered through `typetag`, *externally* tagged (the key names the
//! plugin, its value holds the parameters), so a downstream crate adds a condition or an
//! action without touching dem-core; they document themselves through a [`StageDescriptor`]
//! collected with `inventory` (`dem models` lists them).
//!
//! # Sign conventions of the wall readings ([`WallProbe`])
//!
//! Walls are named in the scenario (`[[wall]] name = "platen"`) and referred to by name. A
//! wall's *normal* `n` is the unit vector from the wall towards the particles it holds
//! ([`Wall::normal`](crate::Wall::normal), or given explicitly as `normal`). With the force
//! `F` (N) the particles exert on the wall:
//!
//! * compressive force `P = −F·n` (N): positive when the particles push the wall back;
//! * stress `σ = P / A` (Pa) over the wall's area `A` ([`Wall::area`](crate::Wall::area), or
//!   given explicitly as `area`, m²);
//! * travel: displacement of the wall's reference point since the stage started, along `n`
//!   (m, positive when the wall advances into the particles).
//!
//! # Restart rule
//!
//! Actions change the *configuration* of a simulation (a wall's motion law, a time step,
//! which walls take part); conditions may keep a little state (a running maximum, a start
//! position). A checkpoint stores the conditions' state ([`StageCondition::state`]) and the
//! readings; on resume the runner rebuilds the scenario, *replays* every action that had run
//! (with [`ActionContext::replay`] set: readings are not recorded again), and then restores the
//! dynamic state from the checkpoint, which overwrites whatever the replay changed in it (servo
//! integrals, positions, the time step). So an action must be a pure function of the
//! configuration it is applied to.

mod actions;
mod conditions;
pub mod measure;
pub mod monitor;

pub use actions::{RecordReading, RemoveWall, RestoreWall, SetTimeStep};
pub use conditions::{ParticleCount, PeakPassed, WallForceCondition, WallStrain, WallStressCondition, WallTravel};
pub use measure::{bed_height, BedSettled};
pub use monitor::{Monitor, MonitorState};

use crate::law::ParamDoc;
use crate::{Simulation, Vec3};
use anyhow::{bail, Context};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Readings recorded by actions ([`RecordReading`]), by name, in SI units; written to the run
/// summary and carried by checkpoints.
pub type Readings = BTreeMap<String, f64>;

/// Where the current stage stands: steps taken and simulated time elapsed since it started.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StageClock {
    /// Steps since the stage started.
    pub steps: u64,
    /// Simulated time since the stage started (s).
    pub time: f64,
}

/// A stage-end condition, built for one stage of one simulation. Called after every step.
/// Implementations must be deterministic functions of the simulation and their own state.
pub trait StageCondition: Send + Sync {
    /// Human-readable form, e.g. `wall `platen` stress ≥ 20000 Pa`.
    fn describe(&self) -> String;
    /// Called once when the stage starts (not again on resume): captures start values.
    fn start(&mut self, _sim: &Simulation) -> anyhow::Result<()> {
        Ok(())
    }
    /// After a step: `Some(why)` when the stage should end, with the measured value in `why`.
    fn check(&mut self, sim: &Simulation, clock: &StageClock) -> anyhow::Result<Option<String>>;
    /// State for checkpoints (start values, running maxima).
    fn state(&self) -> Vec<f64> {
        Vec::new()
    }
    /// Restores what [`state`](Self::state) returned.
    fn set_state(&mut self, s: &[f64]) -> anyhow::Result<()> {
        if !s.is_empty() {
            bail!(
                "{}: the checkpoint holds {} state values, this condition keeps none",
                self.describe(),
                s.len()
            );
        }
        Ok(())
    }
}

/// Scenario-side configuration of a stage condition, deserialised through `typetag`,
/// externally tagged (`wall_stress = { wall = "platen", ge = 2e4 }`).
#[typetag::serde]
pub trait StageConditionConfig: std::fmt::Debug + Send + Sync {
    /// Checks the parameters against the simulation (walls exist, ranges) and builds the
    /// condition; messages name the key and its allowed range.
    fn build(&self, sim: &Simulation) -> anyhow::Result<Box<dyn StageCondition>>;
}

/// What an action sees besides the simulation.
pub struct ActionContext<'a> {
    /// Readings of the run so far; [`RecordReading`] adds to them.
    pub readings: &'a mut Readings,
    /// True while the runner replays actions on resume (see the module docs): actions that
    /// only record must do nothing.
    pub replay: bool,
}

/// Something done to the simulation when a stage starts or ends (a servo target, a removed
/// die, a recorded reading), deserialised through `typetag`, externally tagged
/// (`remove_wall = "die"`, `servo = { wall = "platen", ... }`).
#[typetag::serde]
pub trait StageAction: std::fmt::Debug + Send + Sync {
    /// Checks the parameters against the freshly built simulation, when the scenario is
    /// loaded (so a typo in a wall name fails before the run starts).
    fn check(&self, sim: &Simulation) -> anyhow::Result<()>;
    /// Applies the action.
    fn apply(&self, sim: &mut Simulation, ctx: &mut ActionContext<'_>) -> anyhow::Result<()>;
}

/// Documentation of a stage condition or action, collected with `inventory` and listed by
/// `dem models`.
#[derive(Clone, Copy, Debug)]
pub struct StageDescriptor {
    /// "stage condition" or "stage action".
    pub kind: &'static str,
    /// The key that selects it in a scenario (`wall_stress`, `servo`).
    pub name: &'static str,
    /// What it does, with its sign conventions.
    pub summary: &'static str,
    /// Parameters (for an action whose value is one string, one entry named `value`).
    pub params: &'static [ParamDoc],
}

inventory::collect!(StageDescriptor);

/// Every registered stage descriptor, sorted by kind and name.
pub fn registered() -> Vec<&'static StageDescriptor> {
    let mut v: Vec<&'static StageDescriptor> = inventory::iter::<StageDescriptor>.into_iter().collect();
    v.sort_by_key(|d| (d.kind, d.name));
    v
}

/// Reads a named wall's compressive force, stress, position and travel (see the module docs
/// for the sign conventions).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct WallProbe {
    /// Name of the wall (`[[wall]] name = ...`).
    pub wall: String,
    /// Unit normal towards the particles; default the wall's own normal (flat walls).
    #[serde(default)]
    pub normal: Option<[f64; 3]>,
    /// Area for stresses (m², > 0); default the wall's own area (platens).
    #[serde(default)]
    pub area: Option<f64>,
}

impl WallProbe {
    /// A probe of wall `wall` with the wall's own normal and area.
    pub fn new(wall: &str) -> Self {
        Self {
            wall: wall.to_string(),
            normal: None,
            area: None,
        }
    }

    /// Index of the wall; the error lists the named walls.
    pub fn index(&self, sim: &Simulation) -> anyhow::Result<usize> {
        sim.wall_named(&self.wall).context("key `wall`")
    }

    /// The unit normal given with `normal`, else the wall's current normal; `None` when
    /// neither exists (a mesh wall without `normal`).
    pub fn normal_if_any(&self, sim: &Simulation) -> anyhow::Result<Option<Vec3>> {
        match self.normal {
            Some(_) => self.normal(sim).map(Some),
            None => Ok(sim.walls[self.index(sim)?].normal()),
        }
    }

    /// The unit normal used (explicit, or the wall's current normal).
    pub fn normal(&self, sim: &Simulation) -> anyhow::Result<Vec3> {
        let i = self.index(sim)?;
        match self.normal {
            Some(n) => {
                let v = Vec3::from(n);
                let l = v.norm();
                if !(l > 0.0 && l.is_finite()) {
                    bail!("key `normal` = {n:?}; allowed: a finite non-zero vector");
                }
                Ok(v / l)
            }
            None => sim.walls[i].normal().with_context(|| {
                format!(
                    "key `normal`: wall `{}` is a `{}`, which has no single normal; give `normal = [x, y, z]` (towards the particles)",
                    self.wall,
                    sim.walls[i].type_name()
                )
            }),
        }
    }

    /// The area used (m²).
    pub fn area(&self, sim: &Simulation) -> anyhow::Result<f64> {
        let i = self.index(sim)?;
        match self.area {
            Some(a) => {
                if !(a > 0.0 && a.is_finite()) {
                    bail!("key `area` = {a} m²; allowed: a finite value > 0");
                }
                Ok(a)
            }
            None => sim.walls[i].area().with_context(|| {
                format!(
                    "key `area`: wall `{}` is a `{}`, which has no finite area; give `area = ...` (m²)",
                    self.wall,
                    sim.walls[i].type_name()
                )
            }),
        }
    }

    /// Checks that every reading this probe needs can be taken (`stress`: normal and area).
    pub fn check(&self, sim: &Simulation, stress: bool) -> anyhow::Result<()> {
        self.normal(sim)?;
        if stress {
            self.area(sim)?;
        }
        Ok(())
    }

    /// Compressive force `−F·n` (N).
    pub fn force(&self, sim: &Simulation) -> anyhow::Result<f64> {
        let i = self.index(sim)?;
        let n = self.normal(sim)?;
        Ok(-sim.wall_loads[i].force.dot(&n))
    }

    /// Compressive stress `−F·n / A` (Pa).
    pub fn stress(&self, sim: &Simulation) -> anyhow::Result<f64> {
        Ok(self.force(sim)? / self.area(sim)?)
    }

    /// Reference point of the wall (m).
    pub fn position(&self, sim: &Simulation) -> anyhow::Result<Vec3> {
        let i = self.index(sim)?;
        Ok(sim.walls[i].reference_point())
    }

    /// Advance along the normal from `start` to the wall's current reference point (m).
    pub fn travel_from(&self, sim: &Simulation, start: &Vec3) -> anyhow::Result<f64> {
        let n = self.normal(sim)?;
        Ok((self.position(sim)? - start).dot(&n))
    }
}

/// Checks a pair of optional thresholds `ge` / `le`: exactly one, finite.
pub fn one_threshold(ge: Option<f64>, le: Option<f64>, unit: &str) -> anyhow::Result<()> {
    match (ge, le) {
        (Some(v), None) | (None, Some(v)) if v.is_finite() => Ok(()),
        (Some(v), None) | (None, Some(v)) => bail!("threshold = {v} {unit}; allowed: a finite number"),
        (Some(_), Some(_)) => bail!("keys `ge` and `le` are both given; allowed: one of them"),
        (None, None) => bail!("no threshold: give `ge = ...` (at least) or `le = ...` (at most), in {unit}"),
    }
}

/// Whether `value` meets the threshold checked by [`one_threshold`].
pub fn meets(value: f64, ge: Option<f64>, le: Option<f64>) -> bool {
    match (ge, le) {
        (Some(g), _) => value >= g,
        (_, Some(l)) => value <= l,
        _ => false,
    }
}

/// `≥ v` or `≤ v` as text.
pub fn threshold_text(ge: Option<f64>, le: Option<f64>, unit: &str) -> String {
    match (ge, le) {
        (Some(g), _) => format!("≥ {g} {unit}"),
        (_, Some(l)) => format!("≤ {l} {unit}"),
        _ => String::new(),
    }
}
