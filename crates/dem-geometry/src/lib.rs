//! # dem-geometry
//!
//! Walls for `dem-core`. A wall is a rigid half-space for its contact law (infinite radius and
//! mass) and uses the same laws and material mixing as particle pairs.
//!
//! Registered wall types (scenario `type`): `plane`.

pub mod plane;

pub use plane::{PlaneConfig, PlaneWall};

/// Call once from a binary so the linker keeps this crate's wall registrations.
#[inline(never)]
pub fn link() {
    std::hint::black_box(plane::DESCRIPTOR.name);
}
