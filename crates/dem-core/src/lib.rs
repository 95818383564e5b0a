//! # dem-core
//!
//! The core of the DEM framework: structure-of-arrays particle state, the cell-list neighbour
//! search with a Verlet skin, contact-history bookkeeping that survives every rebuild, velocity
//! Verlet time stepping for translation and rotation, and the plugin interfaces through which
//! contact laws ([`law`]) and walls ([`wall`]) are added by other crates.
//!
//! Units are SI throughout (m, kg, s, N, N·m). The normal of a pair contact points from particle
//! `j` to particle `i`; a scalar normal force is positive when repulsive.
//!
//! The time step is a fixed pipeline of named, timed stages (see [`Simulation::step`]):
//! half-kick and drift, wall motion, neighbour list (only when the skin demands it), pair forces
//! (one monomorphic loop per law), reduction to particles without atomics, wall forces, gravity,
//! second half-kick. Results are bit-identical for any number of threads.

pub mod body_force;
pub mod bond;
pub mod clump;
pub mod comm;
pub mod damping;
pub mod domain;
pub mod guard;
pub mod handle;
pub mod hash;
pub mod hook;
pub mod law;
pub mod material;
pub mod neighbour;
pub mod particles;
pub mod plugin;
#[allow(unsafe_code)] // the one module with unsafe code: see its safety argument
pub(crate) mod scatter;
pub mod simulation;
pub mod stage;
pub mod store;
pub mod timers;
pub mod timestep;
pub mod wall;

pub use bond::{BondConfig, BondModel, FailureRule};
pub use domain::Domain;
pub use guard::{BadInput, BlowUp, BlowUpKind, MemoryLimit};
pub use handle::{DynWallMut, HookId, WallId, WallMut};
pub use hook::{ForceHook, HookContext, HookEvent};
pub use law::{Contact, ContactForce, ContactLawConfig, ContactModel, LawAdapter, LawDescriptor, PairLaw, ParamDoc};
pub use material::Material;
pub use nalgebra::{UnitQuaternion, Vector3};
pub use particles::Particles;
pub use scatter::{first_pairs, ForceSink, NO_PAIR};
pub use simulation::{Clump, ClumpId, LostParticles, LostPolicy, Simulation, SimulationBuilder};
pub use stage::{ActionContext, Readings, StageAction, StageClock, StageCondition, StageConditionConfig};
pub use timers::{Phase, Timers};
pub use wall::{Wall, WallConfig, WallLoad, WallPoint};

/// 3-vector of f64, the type of every position, velocity, force and torque.
pub type Vec3 = Vector3<f64>;

/// Re-exports used by the registration macros of plugin crates.
#[doc(hidden)]
pub mod __private {
    pub use inventory;
    pub use typetag;
}
