//! # dem-lab
//!
//! Virtual laboratory tests built from `dem-core` simulations and `dem-geometry` walls:
//! the Edinburgh Powder Tester sequence and the flow function it yields ([`ept`]), the blade
//! through a consolidated bed ([`blade`]) and the bonded concrete cylinder and Brazilian disc
//! ([`concrete`]); the calibration of contact parameters to measured bulk readings through the
//! powder tester ([`calibrate`]).

pub mod blade;
pub mod calibrate;
pub mod concrete;
pub mod ept;
pub mod plot;
pub mod program_run;
mod rig;

pub use ept::{EptMaterial, RunResult, Sweep};
