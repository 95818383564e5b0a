//! The neighbour state a checkpoint holds for a bit-exact resume.

use crate::store::ContactStore;
use crate::Vec3;

/// Saved neighbour lists of one law.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct LawSnapshot {
    /// Range in the global pair list.
    pub pair_range: (usize, usize),
    /// Pair keys and history.
    pub pairs: ContactStore,
    /// Wall contacts (wall index, particle index).
    pub wall_contacts: Vec<(u32, u32)>,
    /// Wall-contact keys and history.
    pub walls: ContactStore,
}

/// Everything of the neighbour state that a bit-exact resume needs.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct NeighbourSnapshot {
    /// Positions at the last build (m).
    pub x_build: Vec<Vec3>,
    /// Wall motion since the last build (m).
    pub wall_moved: f64,
    /// Global pair list (particle indices).
    pub pairs: Vec<[u32; 2]>,
    /// Per-law lists and history.
    pub laws: Vec<LawSnapshot>,
}
