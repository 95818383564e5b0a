//! Per-phase wall-clock timers of the time step, printed at the end of a run.

use serde::{Deserialize, Serialize};
use std::time::{Duration, Instant};

/// The named stages of one time step.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    /// Half-kicks, drift and orientation update.
    Integrate,
    /// Wall motion and controllers.
    WallMotion,
    /// Neighbour-list rebuilds (binning, sorting, pair search, history carry-over).
    Neighbour,
    /// Pair force evaluation (all laws).
    Pair,
    /// Packing of positions and velocities for the pair loop; accumulators reset to body forces.
    Gather,
    /// Particle-wall forces.
    Wall,
    /// Bond forces.
    Bond,
    /// Output and observers.
    Output,
}

/// Every phase, in step order.
pub const PHASES: [Phase; 8] = [
    Phase::Integrate,
    Phase::WallMotion,
    Phase::Neighbour,
    Phase::Pair,
    Phase::Gather,
    Phase::Wall,
    Phase::Bond,
    Phase::Output,
];

impl Phase {
    /// Lower-case name used in reports.
    pub fn name(self) -> &'static str {
        match self {
            Phase::Integrate => "integrate",
            Phase::WallMotion => "wall_motion",
            Phase::Neighbour => "neighbour",
            Phase::Pair => "pair",
            Phase::Gather => "gather",
            Phase::Wall => "wall",
            Phase::Bond => "bond",
            Phase::Output => "output",
        }
    }
}

/// Accumulated seconds per phase and the number of neighbour rebuilds.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct Timers {
    /// Seconds per phase, indexed like [`PHASES`].
    pub seconds: [f64; 8],
    /// Neighbour-list rebuilds so far.
    pub rebuilds: u64,
}

impl Timers {
    /// Adds the time since `start` to `phase`.
    #[inline]
    pub fn add(&mut self, phase: Phase, start: Instant) {
        self.seconds[phase as usize] += start.elapsed().as_secs_f64();
    }
    /// Adds a duration to `phase`.
    pub fn add_duration(&mut self, phase: Phase, d: Duration) {
        self.seconds[phase as usize] += d.as_secs_f64();
    }
    /// Seconds spent in `phase`.
    pub fn get(&self, phase: Phase) -> f64 {
        self.seconds[phase as usize]
    }
    /// Total seconds over all phases.
    pub fn total(&self) -> f64 {
        self.seconds.iter().sum()
    }
    /// A multi-line table: phase, seconds, percentage.
    pub fn report(&self) -> String {
        let total = self.total().max(1e-300);
        let mut s = format!("{:<12} {:>10} {:>7}\n", "phase", "seconds", "%");
        for p in PHASES {
            let t = self.get(p);
            s += &format!("{:<12} {:>10.4} {:>6.1}%\n", p.name(), t, 100.0 * t / total);
        }
        s += &format!("{:<12} {:>10.4}   (neighbour rebuilds: {})\n", "total", total, self.rebuilds);
        s
    }
}
