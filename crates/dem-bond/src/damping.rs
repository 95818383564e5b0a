//! Cundall's local (non-viscous) damping (bond-model.md §1.6), for quasi-static relaxation and
//! loading of bonded specimens: the core's one implementation, re-exported here.

pub use dem_core::damping::LocalDamping;
