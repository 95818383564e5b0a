//! # dem-lab
//!
//! Virtual laboratory tests built from `dem-core` simulations and `dem-geometry` walls:
//! the Edinburgh Powder Tester sequence and the flow function it yields ([`ept`]).

pub mod blade;
pub mod ept;
pub mod plot;

pub use ept::{EptMaterial, RunResult, Sweep};
