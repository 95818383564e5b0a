//! # dem-analysis
//!
//! Coarse-graining of DEM results into continuum fields (Goldhirsch 2010; Weinhart et al.
//! 2012): density, volume fraction, momentum density and velocity, kinetic stress, contact
//! stress with the particle-wall branch terms, and the interaction force density of the walls,
//! with Gaussian, Lucy and Heaviside kernels ([`kernel`]), on 3-D grids or averaged over one or
//! two directions, with periodic images, in a frame that follows a wall, averaged over time
//! ([`fields`]).
//!
//! **Units are SI; stresses are in Pa and compressive stress is positive** (the MercuryCG
//! convention): σ = Σ f_ij ⊗ (rᵢ − rⱼ) ψ with f_ij the force on i from j, so a repulsive contact
//! contributes positive normal stress.
//!
//! Input is a [`Snapshot`], taken from a live [`dem_core::Simulation`] or read back from CSV
//! dumps, so fields can be computed during a run or afterwards from files with identical
//! results ([`files::cg_from_files`], the library side of `dem cg`). Output: VTK ImageData
//! and the contact network as VTK lines ([`vtk`]), CSV tables and PNG profiles ([`output`]), drawn
//! with the font embedded in the library ([`plot`], shared with dem-lab's plots).
//!
//! Bulk readings of a poured bed or heap from a run's final snapshot: the solid fraction in a
//! sampling region (clumps counted with their union volume) and the angle of repose of a heap on
//! a plate with free edges ([`heap`], the library side of `dem heap`).

pub mod fields;
pub mod files;
pub mod heap;
pub mod kernel;
pub mod output;
pub mod plot;
pub mod snapshot;
pub mod validate;
pub mod vtk;

pub use fields::{compute_fields, fields_from_simulation, time_averaged_fields, CgConfig, Fields, Grid, Tensor, TimeAverage};
pub use files::{cg_from_config_file, cg_from_files, load_config, CgFilesConfig, CgOutput, SnapshotFiles};
pub use heap::{angle_of_repose, heap_core_region, solid_fraction, Bed, Region, Repose, ReposeConfig, SolidFraction};
pub use kernel::Kernel;
pub use output::{profile_canvas, write_fields_csv, write_fields_profile_png, write_profile_png, ProfileCurve};
pub use snapshot::{PairRecord, ParticleRecord, Snapshot, WallRecord};
pub use validate::{check_fields_finite, validate_config, CgInputError};
pub use vtk::{write_contact_network, write_contact_network_vtu, write_contact_network_with, write_fields_vti, VtkFormat};
