//! # dem-geometry
//!
//! Walls for `dem-core`, their motion, and particle insertion and packing. A wall is a rigid
//! half-space for its contact law (infinite radius and mass) and uses the same laws and
//! material mixing as particle pairs (the law is chosen by the material pair).
//!
//! Registered wall types (scenario `type`): `plane`, `disc`, `rectangle`, `cylinder`, `mesh`.
//! Every wall takes a [`Motion`] (`motion = { kind = "..." }`: fixed, velocity,
//! velocity_table, position_table, rotation, servo, withdraw) and an optional `remove_at` time.
//!
//! * [`load`]: wall force/torque/stress time series; the sign convention for stress.
//! * [`insertion`]: size distributions, random sequential insertion, pouring.
//! * [`packing`]: dense packing by radius expansion (bond-model.md §5.2).
//!
//! Units are SI. A wall's `normal` always points from the wall towards the particles.

// Parameter checks write `!(x > 0.0)` on purpose: the negation also rejects NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod control;
pub mod cylinder;
pub mod drive;
pub mod insertion;
pub mod load;
pub mod mesh;
pub mod motion;
pub mod packing;
pub mod plane;
pub mod platen;

pub use cylinder::{CylinderConfig, CylinderSide, CylinderWall};
pub use insertion::{InsertionConfig, PourConfig, Pourer, Region, SizeDistribution, Sphere};
pub use load::{normal_stress, WallSeries};
pub use mesh::{MeshConfig, MeshWall};
pub use motion::{Kinematics, Motion, ServoConfig};
pub use packing::{pack, Container, PackingConfig, PackingReport, PorosityBasis};

pub use plane::{PlaneConfig, PlaneWall};
pub use platen::{DiscConfig, PlatenShape, PlatenWall, RectangleConfig};

use dem_core::Vec3;

/// Two unit vectors `(u, v)` completing the unit vector `n` to a right-handed orthonormal basis
/// `(u, v, n)`.
pub fn basis(n: &Vec3) -> (Vec3, Vec3) {
    let a = if n.x.abs() < 0.9 { Vec3::x() } else { Vec3::y() };
    let u = (a - n * a.dot(n)).normalize();
    (u, n.cross(&u))
}

/// Call once from a binary so the linker keeps this crate's wall registrations.
#[inline(never)]
pub fn link() {
    std::hint::black_box(plane::DESCRIPTOR.name);
    std::hint::black_box(platen::DISC_DESCRIPTOR.name);
    std::hint::black_box(platen::RECT_DESCRIPTOR.name);
    std::hint::black_box(cylinder::DESCRIPTOR.name);
    std::hint::black_box(mesh::DESCRIPTOR.name);
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use dem_core::wall::WallConfig;

    /// The walls of `examples/die_compaction.toml` deserialise into this crate's config structs
    /// and build (the whole scenario is loaded by the root package's `tests/scenarios.rs`).
    #[test]
    fn die_compaction_example_parses() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../examples/die_compaction.toml");
        let v: toml::Value = toml::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
        let walls = v["wall"].as_array().unwrap();
        assert_eq!(walls.len(), 3);
        for (k, w) in walls.iter().enumerate() {
            let cfg: Box<dyn WallConfig> = w.clone().try_into().unwrap();
            assert_eq!(cfg.material(), "steel");
            let built = cfg.build(1).unwrap();
            assert_eq!(built.type_name(), ["cylinder", "plane", "disc"][k]);
        }
    }
}
