//! Cundall's local (non-viscous) damping as a force hook (bond-model.md §1.6): for quasi-static
//! relaxation and loading of bonded specimens.

use dem_core::hook::{ForceHook, HookContext};

/// `F_i ← F_i − α |F_i| sgn(v_i)` per component, and the same on torques with ω. Add it after
/// every other hook so that it sees the total force.
#[derive(Clone, Debug, PartialEq)]
pub struct LocalDamping {
    /// Damping coefficient α, 0 ≤ α < 1 (PFC default 0.7 for relaxation).
    pub alpha: f64,
}

impl LocalDamping {
    /// Local damping with coefficient `alpha`; error unless 0 ≤ α < 1.
    pub fn new(alpha: f64) -> anyhow::Result<Self> {
        if !(0.0..1.0).contains(&alpha) {
            anyhow::bail!("local damping `alpha` = {alpha}; allowed: 0 ≤ alpha < 1");
        }
        Ok(Self { alpha })
    }
}

#[inline]
fn damp(f: &mut dem_core::Vec3, v: &dem_core::Vec3, alpha: f64) {
    for a in 0..3 {
        if v[a] != 0.0 {
            f[a] -= alpha * f[a].abs() * v[a].signum();
        }
    }
}

impl ForceHook for LocalDamping {
    fn name(&self) -> &str {
        "local damping"
    }
    fn apply(&mut self, ctx: &mut HookContext<'_>) -> anyhow::Result<()> {
        let p = &mut *ctx.particles;
        for k in 0..p.len() {
            damp(&mut p.force[k], &p.vel[k], self.alpha);
            damp(&mut p.torque[k], &p.omega[k], self.alpha);
        }
        Ok(())
    }
}
