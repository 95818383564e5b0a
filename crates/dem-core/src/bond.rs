//! The bond-model plugin interface.
//!
//! A bond joins two particles and carries forces and moments between them until it breaks. Two
//! layers, as for contact laws:
//!
//! * [`BondModel`]: what a bond-model author writes: the reference state stored when a bond is
//!   created and the forces of one bond for the current state of its two particles. The bond
//!   runtime (a [`ForceHook`](crate::hook::ForceHook) in the implementing crate) stores every bond
//!   as arrays, loops over them in a fixed order and adds the forces to the particles; it is
//!   generic over the model, so the per-bond call is monomorphic.
//! * [`BondConfig`]: what a scenario file holds (deserialised with `typetag`, tagged by
//!   `type = "..."`); it validates itself and attaches the bonds and their runtime to a
//!   [`SimulationBuilder`](crate::SimulationBuilder).
//!
//! Conventions: particle `a` has the smaller stable id. `d = x_b − x_a` (minimum image). Forces
//! and torques are those *on the particles* (N, N·m), torques about the particle centres, so
//! `torque_a + torque_b + d × force_b = 0` for a model that conserves angular momentum.

use crate::Vec3;
use nalgebra::UnitQuaternion;

/// State of one end of a bond, read from the particle arrays.
#[derive(Clone, Copy, Debug)]
pub struct BondEnd {
    /// Velocity (m/s).
    pub vel: Vec3,
    /// Angular velocity (rad/s).
    pub omega: Vec3,
    /// Orientation (body to world).
    pub orientation: UnitQuaternion<f64>,
    /// Radius (m).
    pub radius: f64,
    /// 1/mass (1/kg); 0 for a fixed particle.
    pub inv_mass: f64,
    /// 1/moment of inertia (1/(kg·m²)); 0 for a particle fixed in rotation.
    pub inv_inertia: f64,
}

/// Current state of a bond's two particles.
#[derive(Clone, Copy, Debug)]
pub struct BondState {
    /// Separation x_b − x_a (m), minimum image on periodic axes.
    pub d: Vec3,
    /// Particle a (smaller id).
    pub a: BondEnd,
    /// Particle b.
    pub b: BondEnd,
    /// Time step (s).
    pub dt: f64,
}

/// Reference state of a bond, fixed at creation (the bond is stress-free then).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BondReference {
    /// Centre-to-centre length at creation L0 (m).
    pub length: f64,
    /// Bond (cross-section) radius (m).
    pub radius: f64,
    /// Bond frame at creation expressed in the body frame of particle a (Q_aᵀ E0).
    pub frame_a: UnitQuaternion<f64>,
    /// Bond frame at creation expressed in the body frame of particle b (Q_bᵀ E0).
    pub frame_b: UnitQuaternion<f64>,
}

/// Largest stresses at the two ends of a bond, for the failure check (Pa). Index 0 is end a.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BondStress {
    /// Largest tensile normal stress (extreme fibre, tension positive).
    pub tensile: [f64; 2],
    /// Largest compressive normal stress (extreme fibre, compression positive).
    pub compressive: [f64; 2],
    /// Largest shear stress (transverse shear plus torsion).
    pub shear: [f64; 2],
}

/// Forces and torques of one bond on its two particles, and its stresses.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BondForces {
    /// Force on a (N).
    pub force_a: Vec3,
    /// Torque on a about its centre (N·m).
    pub torque_a: Vec3,
    /// Force on b (N).
    pub force_b: Vec3,
    /// Torque on b about its centre (N·m).
    pub torque_b: Vec3,
    /// Axial force, tension positive (N).
    pub axial: f64,
    /// Stresses at both ends (elastic part, before damping).
    pub stress: BondStress,
}

/// Stiffness sums of one bond for the per-particle (Gershgorin) bound of the highest
/// eigenfrequency: ω²_trans ≤ 2·inv_mass·Σ translational, ω²_rot ≤ 2·inv_inertia·Σ rotational.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BondStiffness {
    /// Translational stiffness sum (N/m), e.g. axial + transverse.
    pub translational: f64,
    /// Rotational stiffness sum (N·m/rad).
    pub rotational: f64,
}

/// A bond model (see the module docs). Implementations must be pure functions of their inputs
/// so that results do not depend on the number of threads.
pub trait BondModel: Send + Sync + 'static {
    /// Registered name (the `type` of its [`BondConfig`]).
    fn name(&self) -> &str;
    /// The reference state of a new bond between particles of radii `ra`, `rb` (m) and
    /// orientations `qa`, `qb`, separated by `d = x_b − x_a` (m).
    fn reference(&self, d: Vec3, ra: f64, rb: f64, qa: &UnitQuaternion<f64>, qb: &UnitQuaternion<f64>) -> BondReference;
    /// Forces and torques of one intact bond.
    fn forces(&self, state: &BondState, reference: &BondReference) -> BondForces;
    /// Stiffness sums of one bond for the time-step bound.
    fn stiffness(&self, reference: &BondReference) -> BondStiffness;
    /// Damping ratio ξ of the bond's viscous damping (0 when undamped); it lowers the stable
    /// step by the factor √(1+ξ²) − ξ.
    fn damping_ratio(&self) -> f64 {
        0.0
    }
}

/// Scenario-side configuration of a bond model, deserialised through `typetag` with the tag
/// `type` (e.g. `type = "timoshenko"`).
#[typetag::serde(tag = "type")]
pub trait BondConfig: std::fmt::Debug + Send + Sync {
    /// Checks parameter ranges; the message names the key and its allowed range.
    fn validate(&self) -> anyhow::Result<()>;
    /// Creates the bonds (now, or at the configured time) and adds their runtime hook and the
    /// excluded pairs to the builder.
    fn attach(&self, builder: &mut crate::SimulationBuilder) -> anyhow::Result<()>;
}
