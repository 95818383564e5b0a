//! Umbrella crate: re-exports the workspace crates and links every plugin crate, so that the
//! `inventory`/`typetag` registrations of laws and walls are present in any binary using it.

pub use dem_analysis as analysis;
pub use dem_bond as bond;
pub use dem_contact as contact;
pub use dem_core as core;
pub use dem_geometry as geometry;
pub use dem_io as io;
pub use dem_lab as lab;

/// Forces the linker to keep every plugin crate; call once before deserialising scenarios.
pub fn link() {
    dem_contact::link();
    dem_geometry::link();
    dem_bond::link();
}

pub mod bench;
