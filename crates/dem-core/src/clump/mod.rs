//! Rigid multi-sphere particles (clumps), after clumps.md: a clump is one rigid body whose
//! member spheres exist for contact purposes only; they are never integrated but placed from
//! the body state after every drift.
//!
//! - [`template`]: a clump's shape, built once: the member spheres (explicit list, or the
//!   `paired`, `chain` and `tetra` templates), moved to the centre of mass and rotated into the
//!   principal frame, with the mass properties of [`mass`].
//! - [`mass`]: volume, centre of mass and inertia of the union of the members (overlaps counted
//!   once; `exact` by default), or the simple sum of the members that many codes use (`sum`,
//!   explicit), or the user's values (`user`).
//! - [`rotor`]: the rigid-body state (centre of mass, velocity, orientation, body-frame angular
//!   momentum) and its integration, kick–rotate–kick with the split free rotor (NO_SQUISH),
//!   correct for asymmetric tops.
//!
//! Units are SI: m, kg, kg m², s, N, N m.

pub mod mass;
pub mod rotor;
pub mod template;

pub use mass::{MassMode, MassProperties};
pub use rotor::{free_rotor, RigidBody};
pub use template::{ClumpError, ClumpTemplate, Member};
