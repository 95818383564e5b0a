//! The blade mesh: written as a closed box of triangles, read from its STL file with its
//! bounding box, and checked against the placement the program assumes.

use super::BladeTest;
use anyhow::bail;
use dem_core::Vec3;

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

/// The bounding box of the blade as read from its STL file (m).
pub(crate) struct BladeMesh {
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
        Ok(Self { lo, hi })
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
