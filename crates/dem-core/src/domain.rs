//! The simulation box: bounds and periodicity per axis.

use crate::Vec3;
use serde::{Deserialize, Serialize};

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

    /// Checks that the box has positive extent on every axis.
    pub fn validate(&self) -> anyhow::Result<()> {
        for a in 0..3 {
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

    /// Wraps a position into the box on periodic axes.
    pub fn wrap(&self, x: &mut Vec3) {
        for a in 0..3 {
            if self.periodic[a] {
                let l = self.hi[a] - self.lo[a];
                let mut v = x[a];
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
