//! The blade mesh and the box it cuts through: floor, end walls, top platen and blade as walls
//! of a [`Simulation`], with their typed handles.

use super::{BladeTest, BLADE, FLOOR, LEFT, PLATEN, RIGHT};
use crate::ept::EptMaterial;
use crate::rig::declare_materials;
use anyhow::bail;
use dem_core::{Domain, Particles, Simulation, SimulationBuilder, Vec3, WallId};
use dem_geometry::{MeshWall, PlaneWall, PlatenWall};

/// Triangles of a closed box-shaped blade: x ∈ [−thickness, 0] (front face at x = 0),
/// y ∈ [y_lo, y_hi], z ∈ [0, height] (m), outward winding, 12 triangles.
pub fn blade_triangles(thickness: f64, y_lo: f64, y_hi: f64, height: f64) -> Vec<[Vec3; 3]> {
    let lo = Vec3::new(-thickness, y_lo, 0.0);
    let hi = Vec3::new(0.0, y_hi, height);
    let v = |i: u8| {
        Vec3::new(
            if i & 1 == 0 { lo.x } else { hi.x },
            if i & 2 == 0 { lo.y } else { hi.y },
            if i & 4 == 0 { lo.z } else { hi.z },
        )
    };
    let quads = [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]];
    quads
        .iter()
        .flat_map(|q| [[v(q[0]), v(q[1]), v(q[2])], [v(q[0]), v(q[2]), v(q[3])]])
        .collect()
}

/// The blade as read from its STL file, with its bounding box (m).
pub(crate) struct BladeMesh {
    pub triangles: Vec<[Vec3; 3]>,
    pub lo: Vec3,
    pub hi: Vec3,
}

impl BladeMesh {
    /// Reads the STL file of `t`.
    pub fn read(t: &BladeTest) -> anyhow::Result<Self> {
        let triangles = dem_geometry::mesh::read_stl(&t.blade_stl.display().to_string())?;
        let (mut lo, mut hi) = (Vec3::repeat(f64::INFINITY), Vec3::repeat(f64::NEG_INFINITY));
        for p in triangles.iter().flatten() {
            lo = lo.inf(p);
            hi = hi.sup(p);
        }
        Ok(Self { triangles, lo, hi })
    }

    /// Thickness along x (m).
    pub fn thickness(&self) -> f64 {
        self.hi.x - self.lo.x
    }

    /// Checks the placement the run assumes: front face at x = 0, lower edge at z = 0, spanning
    /// y ∈ [−2 d̄, width + 2 d̄] for the mean diameter `d` (m).
    pub fn check(&self, t: &BladeTest, d: f64) -> anyhow::Result<()> {
        let (blo, bhi) = (self.lo, self.hi);
        if blo.y > -2.0 * d || bhi.y < t.width + 2.0 * d || bhi.x.abs() > 1e-6 * d || blo.z.abs() > 1e-6 * d {
            bail!(
                "blade: {}: the blade must have its front face at x = 0 and lower edge at z = 0 and span y ∈ [{:.2e}, {:.2e}] m; it spans {blo:?} .. {bhi:?}",
                t.blade_stl.display(),
                -2.0 * d,
                t.width + 2.0 * d
            );
        }
        Ok(())
    }
}

/// The walls of the box, as [`build`] added them (indices [`FLOOR`] … [`BLADE`]).
#[derive(Clone, Copy, Debug)]
pub(crate) struct BladeWalls {
    pub right: WallId<PlaneWall>,
    pub platen: WallId<PlatenWall>,
    pub blade: WallId<MeshWall>,
}

/// Builds the box: floor, end walls, top platen at `platen_z`, blade (front at x = −0.1 d̄ for
/// the mean diameter `d`, lower edge at z = 0, clear of the bed behind the left wall); the
/// domain reaches up to `top` (m).
pub(crate) fn build(
    m: &EptMaterial,
    t: &BladeTest,
    blade: &BladeMesh,
    d: f64,
    particles: Particles,
    platen_z: f64,
    top: f64,
) -> anyhow::Result<(Simulation, BladeWalls)> {
    let domain = Domain::new(
        Vec3::new(-4.0 * d, 0.0, -d),
        Vec3::new(t.length + 2.0 * d, t.width, top),
        [false, true, false],
    );
    let mut b = SimulationBuilder::new(domain);
    declare_materials(&mut b, m, "side")?;
    let floor = b.add_wall(PlaneWall::new(Vec3::zeros(), Vec3::z(), Vec3::zeros(), 1)?);
    let left = b.add_wall(PlaneWall::new(Vec3::zeros(), Vec3::x(), Vec3::zeros(), 2)?);
    let right = b.add_wall(PlaneWall::new(Vec3::new(t.length, 0.0, 0.0), -Vec3::x(), Vec3::zeros(), 2)?);
    let platen = b.add_wall(PlatenWall::rectangle(
        Vec3::new(0.5 * t.length, 0.5 * t.width, platen_z),
        -Vec3::z(),
        Vec3::x(),
        [t.length + 2.0 * d, t.width + 4.0 * d],
        1,
    )?);
    let shifted: Vec<[Vec3; 3]> = blade
        .triangles
        .iter()
        .map(|tr| tr.map(|p| p + Vec3::new(-0.1 * d, 0.0, 0.0)))
        .collect();
    let blade = b.add_wall(MeshWall::new(shifted, 1)?);
    debug_assert_eq!(
        [floor.index(), left.index(), right.index(), platen.index(), blade.index()],
        [FLOOR, LEFT, RIGHT, PLATEN, BLADE]
    );
    b.set_particles(particles).gravity(Vec3::new(0.0, 0.0, -m.test.gravity));
    if let Some(dt) = m.test.dt {
        b.dt(dt);
    }
    b.skin(m.test.skin.unwrap_or(0.1 * d));
    Ok((b.build()?, BladeWalls { right, platen, blade }))
}
