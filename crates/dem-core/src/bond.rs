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
//! Two more pieces are open to plugins without changing any core type:
//!
//! * per-bond **history**: a model declares its own `bytemuck::Pod` type
//!   ([`BondModel::History`]); the runtime stores one value per bond in its arrays, passes it
//!   `&mut` to [`BondModel::forces`] every step and writes it into checkpoints. Its layout is
//!   checked at compile time ([`HistoryLayout`]);
//! * the **failure rule** ([`FailureRule`]): draws each bond's strengths at creation and
//!   decides after every force pass whether an intact bond breaks, and how.
//!
//! Conventions: particle `a` has the smaller stable id. `d = x_b − x_a` (minimum image). Forces
//! and torques are those *on the particles* (N, N·m), torques about the particle centres, so
//! `torque_a + torque_b + d × force_b = 0` for a model that conserves angular momentum.

use crate::Vec3;
use nalgebra::UnitQuaternion;
use std::marker::PhantomData;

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
    /// Per-bond history (damage, plastic rotation, slip, ...): a plain `#[repr(C)]` struct of
    /// `f64`s (size a multiple of 8 bytes, alignment ≤ 8: checked at compile time by
    /// [`HistoryLayout`]); `Default` is the state of a new bond. Models without history use
    /// `()`.
    type History: bytemuck::Pod + Default + Send + Sync;
    /// Forces and torques of one intact bond; `history` is this bond's history, updated in
    /// place (it is the value the previous step left, or `Default` for a new bond).
    fn forces(&self, state: &BondState, reference: &BondReference, history: &mut Self::History) -> BondForces;
    /// Stiffness sums of one bond for the time-step bound.
    fn stiffness(&self, reference: &BondReference) -> BondStiffness;
    /// Damping ratio ξ of the bond's viscous damping (0 when undamped); it lowers the stable
    /// step by the factor √(1+ξ²) − ξ.
    fn damping_ratio(&self) -> f64 {
        0.0
    }
}

/// Compile-time layout check of a bond history type `H` (see [`BondModel::History`]): reading
/// [`WORDS`](Self::WORDS) fails to compile unless `size_of::<H>()` is a multiple of 8 and
/// `align_of::<H>() ≤ 8`, so that a history is a whole number of `f64` checkpoint words.
pub struct HistoryLayout<H>(PhantomData<H>);

impl<H: bytemuck::Pod> HistoryLayout<H> {
    /// Number of `f64` words of one history value (0 for `()`).
    pub const WORDS: usize = {
        assert!(
            std::mem::size_of::<H>() / 8 * 8 == std::mem::size_of::<H>(),
            "a bond history must be a whole number of f64 words (size a multiple of 8 bytes)"
        );
        assert!(
            std::mem::align_of::<H>() <= 8,
            "a bond history must have an alignment of at most 8 bytes"
        );
        std::mem::size_of::<H>() / 8
    };
}

/// How a bond failed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum FailureMode {
    /// Tension (the default rule: extreme-fibre tension N/A + M r_b/I reached σ_t).
    Tensile = 0,
    /// Compression (the default rule: extreme-fibre compression −N/A + M r_b/I reached σ_c).
    Compressive = 1,
    /// Shear (the default rule: c_V V/A + T r_b/J reached τ).
    Shear = 2,
}

impl FailureMode {
    /// The three modes, in the order of their index.
    pub const ALL: [FailureMode; 3] = [FailureMode::Tensile, FailureMode::Compressive, FailureMode::Shear];

    /// Lower-case name, as written to `events.csv`: `tensile`, `compressive` or `shear`.
    pub fn name(self) -> &'static str {
        match self {
            FailureMode::Tensile => "tensile",
            FailureMode::Compressive => "compressive",
            FailureMode::Shear => "shear",
        }
    }
}

/// A failure found by a [`FailureRule`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Failure {
    /// How the bond failed.
    pub mode: FailureMode,
    /// End where the criterion was met: 0 = a (smaller id), 1 = b.
    pub end: u8,
    /// The stress that reached the strength (Pa, positive; for the default rule the tensile,
    /// compressive or shear stress of [`BondStress`] at that end).
    pub stress: f64,
}

/// When an intact bond breaks. The rule draws three strengths per bond when the bond is
/// created (stored with the bond and in checkpoints) and is asked after every force pass,
/// serially in bond order. Implementations must be pure functions of their inputs, so that
/// results do not depend on the number of threads or on the order of creation.
pub trait FailureRule<M: BondModel>: Send + Sync + 'static {
    /// The strengths of a new bond between the particles of stable ids `a < b` (Pa; their
    /// meaning is the rule's, the default rule uses (σ_t, σ_c, τ); ∞ never breaks).
    fn draw(&self, a: u64, b: u64) -> [f64; 3];
    /// The failure of an intact bond with forces `forces` (stresses included), strengths
    /// `strength` and history `history` (after this step's update), or `None` if it holds.
    fn check(&self, forces: &BondForces, strength: &[f64; 3], history: &M::History) -> Option<Failure>;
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
