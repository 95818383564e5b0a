//! The simulation box: bounds and periodicity per axis.

use crate::Vec3;
use serde::{Deserialize, Serialize};

/// Largest coordinate of a box corner (m): far beyond any DEM specimen, small enough that box
/// lengths, wall meshes clipped to the box and cell indices stay finite and exact.
pub const MAX_COORDINATE: f64 = 1e9;

/// An axis-aligned simulation box `[lo, hi]` (m) with optional periodicity per axis.
///
/// On a periodic axis, particle coordinates are wrapped into `[lo, hi)` at each neighbour
/// rebuild and pair separations use the minimum image. On a non-periodic axis the bounds only
/// size the cell grid: particles outside them are binned into the edge cells and never lost.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Domain {
    /// Lower corner (m).
    pub lo: Vec3,
    /// Upper corner (m).
    pub hi: Vec3,
    /// Periodicity of x, y and z.
    pub periodic: [bool; 3],
}

impl Domain {
    /// A box from its corners and periodic flags.
    pub fn new(lo: Vec3, hi: Vec3, periodic: [bool; 3]) -> Self {
        Self { lo, hi, periodic }
    }

    /// Edge lengths (m).
    pub fn lengths(&self) -> Vec3 {
        self.hi - self.lo
    }

    /// Checks that the box has positive extent on every axis and corners within
    /// ±[`MAX_COORDINATE`].
    pub fn validate(&self) -> anyhow::Result<()> {
        for a in 0..3 {
            for (name, c) in [("lo", self.lo[a]), ("hi", self.hi[a])] {
                if c.is_nan() || c.abs() > MAX_COORDINATE {
                    anyhow::bail!(
                        "domain: {name} on axis {} is {c} m; allowed: within ±{MAX_COORDINATE:e} m",
                        ["x", "y", "z"][a]
                    );
                }
            }
            let l = self.hi[a] - self.lo[a];
            if !(l.is_finite() && l > 0.0) {
                anyhow::bail!("domain: axis {} has length {l} m; hi must be greater than lo", ["x", "y", "z"][a]);
            }
        }
        Ok(())
    }

    /// Minimum-image separation vector `d` (applied only on periodic axes).
    #[inline(always)]
    pub fn min_image(&self, mut d: Vec3, len: &Vec3, inv_len: &Vec3) -> Vec3 {
        for a in 0..3 {
            if self.periodic[a] {
                d[a] -= len[a] * (d[a] * inv_len[a]).round();
            }
        }
        d
    }

    /// Wraps a position into the box on periodic axes. Bounded work for any input: a
    /// coordinate more than a few periods outside is reduced with one remainder, and a
    /// non-finite coordinate is left as it is (the step's blow-up guard reports it).
    pub fn wrap(&self, x: &mut Vec3) {
        for a in 0..3 {
            if self.periodic[a] {
                let l = self.hi[a] - self.lo[a];
                let mut v = x[a];
                if !v.is_finite() {
                    continue;
                }
                if v < self.lo[a] - 4.0 * l || v >= self.hi[a] + 4.0 * l {
                    v = self.lo[a] + (v - self.lo[a]).rem_euclid(l);
                }
                while v < self.lo[a] {
                    v += l;
                }
                while v >= self.hi[a] {
                    v -= l;
                }
                x[a] = v;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn wrap_terminates_for_huge_and_non_finite_coordinates() {
        let d = Domain::new(Vec3::zeros(), Vec3::new(1e-2, 1e-2, 1e-2), [true, true, false]);
        let mut x = Vec3::new(1e300, -1e200, 5.0);
        d.wrap(&mut x);
        assert!((0.0..1e-2).contains(&x.x) && (0.0..1e-2).contains(&x.y), "{x:?}");
        assert_eq!(x.z, 5.0, "non-periodic axis untouched");
        let mut y = Vec3::new(f64::INFINITY, f64::NAN, 0.0);
        d.wrap(&mut y);
        assert!(y.x.is_infinite() && y.y.is_nan());
        // one period outside: the same bits as subtracting the period
        let mut z = Vec3::new(1.25e-2, -0.25e-2, 0.0);
        d.wrap(&mut z);
        assert_eq!(z.x, 1.25e-2 - 1e-2);
        assert_eq!(z.y, -0.25e-2 + 1e-2);
    }
}
