//! Force hooks: plugins that add forces after the contact pass (bond models, body forces,
//! coupling), called in the `bond` phase of every step.

use crate::store::Key;
use crate::{Domain, Particles};
use std::collections::BTreeSet;

/// What a hook may read and change during a step.
pub struct HookContext<'a> {
    /// Particle state; hooks add to `force` and `torque` (N, N·m).
    pub particles: &'a mut Particles,
    /// The box (for minimum-image separations on periodic axes).
    pub domain: &'a Domain,
    /// Time step (s).
    pub dt: f64,
    /// Simulated time at the end of this step (s).
    pub time: f64,
    /// Pairs (by stable ids, smaller first) that the contact laws must skip, e.g. bonded pairs.
    /// A hook that changes this set must set `request_rebuild`.
    pub excluded: &'a mut BTreeSet<Key>,
    /// Set to true to rebuild the neighbour lists at the next step.
    pub request_rebuild: &'a mut bool,
}

/// Something a hook reports to the run's output (a bond breaking), one row of `events.csv`.
/// Positions are in the simulation's frame; every quantity is in SI units.
#[derive(Clone, Debug, PartialEq)]
pub struct HookEvent {
    /// Simulated time of the event (s): the end of the step in which it happened.
    pub time: f64,
    /// Name of the hook that reports it ([`ForceHook::name`], e.g. `timoshenko bonds`).
    pub hook: String,
    /// What happened, one lower-case word without commas (a bond break: `tensile`,
    /// `compressive` or `shear`).
    pub kind: String,
    /// Stable ids of the particles concerned, smaller first (a single particle: the id twice).
    pub ids: [u64; 2],
    /// Where it happened (m); a bond break: the bond's mid-point.
    pub position: [f64; 3],
    /// The quantity that triggered it, in SI units; a bond break: the stress that reached the
    /// strength (Pa, positive).
    pub value: f64,
}

/// A plugin that adds forces once per step after the contact forces (bonds, body forces).
/// Implementations must be deterministic and independent of the number of threads.
pub trait ForceHook: Send + Sync {
    /// Name for reports.
    fn name(&self) -> &str;
    /// The concrete hook, for typed access through a [`HookId`](crate::handle::HookId).
    /// Default `None`.
    fn as_any(&self) -> Option<&dyn std::any::Any> {
        None
    }
    /// The concrete hook, mutable; default `None`.
    fn as_any_mut(&mut self) -> Option<&mut dyn std::any::Any> {
        None
    }
    /// Adds this hook's forces and torques.
    fn apply(&mut self, ctx: &mut HookContext<'_>) -> anyhow::Result<()>;
    /// Largest stable time step this hook allows (s); ∞ when it sets no limit.
    fn max_time_step(&self, _particles: &Particles) -> f64 {
        f64::INFINITY
    }
    /// Dynamic state for checkpoints.
    fn state(&self) -> Vec<f64> {
        Vec::new()
    }
    /// Restores what [`state`](Self::state) returned.
    fn set_state(&mut self, _s: &[f64]) -> anyhow::Result<()> {
        Ok(())
    }
    /// Moves the events that happened since the last call to `out`, in the order they
    /// happened; each event is reported once. The runner calls it after every step and
    /// writes the events to `events.csv`. Default: no events.
    fn drain_events(&mut self, _out: &mut Vec<HookEvent>) {}
    /// Whether the hook draws its elements (bonds as lines) in the runner's snapshots:
    /// `bonds_SSSSSSSSS.vtu` beside each `particles_SSSSSSSSS.vtu`, listed in `bonds.pvd`.
    /// Default false.
    fn has_snapshot(&self) -> bool {
        false
    }
    /// The hook's elements now as a `.vtu` file (bytes), at simulated time `time` (s); called
    /// only when [`has_snapshot`](Self::has_snapshot) is true. `domain` gives the periodic axes.
    fn snapshot_vtu(&self, _particles: &Particles, _domain: &crate::Domain, _time: f64) -> anyhow::Result<Vec<u8>> {
        anyhow::bail!("hook `{}` draws no snapshot", self.name())
    }
}
