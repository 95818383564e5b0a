//! The wall interface: rigid surfaces that particles touch through the same contact laws.
//!
//! A wall acts as a half-space of infinite radius and mass for its contact law; its material
//! enters the same mixing rules as a particle's. Wall types live in `dem-geometry`.

use crate::Vec3;

/// The point of a wall nearest to a particle centre.
#[derive(Clone, Copy, Debug, Default)]
pub struct WallPoint {
    /// Distance from the particle centre to the surface along `normal` (m); the overlap is
    /// `r − distance`.
    pub distance: f64,
    /// Unit normal from the wall towards the particle centre.
    pub normal: Vec3,
    /// Velocity of the wall surface at the contact point (m/s).
    pub velocity: Vec3,
}

/// Load a wall received from the particles in the last force pass.
#[derive(Clone, Copy, Debug, Default)]
pub struct WallLoad {
    /// Total force on the wall (N).
    pub force: Vec3,
    /// Total torque on the wall about its reference point (N·m).
    pub torque: Vec3,
}

/// A rigid wall. Implementations must be deterministic functions of their state.
pub trait Wall: Send + Sync {
    /// Registered type name (e.g. `plane`).
    fn type_name(&self) -> &str;
    /// Index of the wall's material in the simulation's material table.
    fn material(&self) -> u16;
    /// Nearest surface point seen from the particle centre `x` (m).
    fn query(&self, x: &Vec3) -> WallPoint;
    /// Reference point for the wall torque (m).
    fn reference_point(&self) -> Vec3;
    /// Advances the wall's motion from `time` by `dt` (s), given last step's load. Returns the
    /// largest distance any point of its surface moved in this step (m), which the neighbour
    /// skin criterion accumulates.
    fn advance(&mut self, _time: f64, _dt: f64, _load: &WallLoad) -> f64 {
        0.0
    }
    /// Called by the simulation builder once the neighbour skin (m) and the time step (s) are
    /// known, and again by [`Simulation::add_particles`](crate::Simulation::add_particles) and
    /// whenever the caller changes either; a controlled wall uses it to cap its speed so that
    /// it moves at most a fraction of the skin per step. Default: nothing.
    fn prepare(&mut self, _skin: f64, _dt: f64) {}
    /// True while the wall takes part in contacts (a removed die returns false).
    fn active(&self) -> bool {
        true
    }
    /// Takes the wall out of contact (`false`) or back in (`true`): a removed die. Stage
    /// programs use it through [`Simulation::wall_dyn_mut`](crate::Simulation::wall_dyn_mut).
    /// The default refuses, naming the wall type.
    fn set_active(&mut self, _active: bool) -> anyhow::Result<()> {
        anyhow::bail!("a `{}` wall cannot be removed or restored", self.type_name())
    }
    /// Unit normal of a flat wall, pointing from the wall towards the particles it holds,
    /// in its current pose; `None` for curved walls. Stage conditions and records measure the
    /// compressive normal force `−F·n` (N) and stress `−F·n / area` (Pa) with it.
    fn normal(&self) -> Option<Vec3> {
        None
    }
    /// Area of a finite flat wall (m²), over which its normal stress is measured; `None` for
    /// unbounded or curved walls (a stage condition then needs an explicit `area`).
    fn area(&self) -> Option<f64> {
        None
    }
    /// The load (N) a servo-controlled wall drives its force towards (its target force, or its
    /// target stress times its area); `None` when the wall's motion is no servo. `series.csv`
    /// writes it as `wallk_target` (0 for `None`).
    fn servo_target(&self) -> Option<f64> {
        None
    }
    /// Dynamic state (position, controller integrals) for checkpoints.
    fn state(&self) -> Vec<f64> {
        Vec::new()
    }
    /// Restores what [`state`](Self::state) returned.
    fn set_state(&mut self, _s: &[f64]) -> anyhow::Result<()> {
        Ok(())
    }
    /// The concrete wall, for typed read access through a [`WallId`](crate::handle::WallId).
    /// Wall types return `Some(self)`; the default is `None`.
    fn as_any(&self) -> Option<&dyn std::any::Any> {
        None
    }
    /// The concrete wall, for drivers that change its motion between stages; use
    /// [`Simulation::wall_mut`](crate::Simulation::wall_mut), which keeps the neighbour
    /// bookkeeping right. Wall types return `Some(self)`; the default is `None`.
    fn as_any_mut(&mut self) -> Option<&mut dyn std::any::Any> {
        None
    }
    /// A triangle mesh of the wall for output, clipped to the box `[lo, hi]` where unbounded.
    fn mesh(&self, lo: &Vec3, hi: &Vec3) -> (Vec<Vec3>, Vec<[u32; 3]>);
}

/// Scenario-side configuration of a wall, deserialised through `typetag` with the tag `type`.
#[typetag::serde(tag = "type")]
pub trait WallConfig: std::fmt::Debug + Send + Sync {
    /// Name of the wall's material.
    fn material(&self) -> &str;
    /// The wall's `name` key, by which stage conditions and actions refer to it; `None` when
    /// the wall type has no such key or it was not given.
    fn name(&self) -> Option<&str> {
        None
    }
    /// Builds the wall; `material` is the index of [`material`](Self::material).
    fn build(&self, material: u16) -> anyhow::Result<Box<dyn Wall>>;
}
