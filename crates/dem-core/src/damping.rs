//! Cundall's local (non-viscous) damping as a force hook (bond-model.md §1.6; PFC's local
//! damping, Yade's `NewtonIntegrator.damping`): for quasi-static relaxation and loading. The
//! one implementation of the workspace: bonded specimens, packing and the scenario key
//! `local_damping` use it.

use crate::hook::{ForceHook, HookContext};
use crate::Vec3;

/// `F_i ← F_i − α |F_i| sgn(v_i)` per component, and (unless built by
/// [`forces_only`](Self::forces_only)) the same on torques with ω. Add it after every other
/// hook so that it sees the total force.
#[derive(Clone, Debug, PartialEq)]
pub struct LocalDamping {
    alpha: f64,
    torques: bool,
}

impl LocalDamping {
    /// Local damping of forces and torques with coefficient `alpha`; error unless
    /// 0 ≤ α < 1 (PFC's default for relaxation is 0.7).
    pub fn new(alpha: f64) -> anyhow::Result<Self> {
        if !(0.0..1.0).contains(&alpha) {
            anyhow::bail!("local damping `alpha` = {alpha}; allowed: 0 ≤ alpha < 1");
        }
        Ok(Self { alpha, torques: true })
    }

    /// As [`new`](Self::new), damping the forces only (rotations stay free).
    pub fn forces_only(alpha: f64) -> anyhow::Result<Self> {
        Ok(Self {
            torques: false,
            ..Self::new(alpha)?
        })
    }

    /// The coefficient α.
    pub fn alpha(&self) -> f64 {
        self.alpha
    }
}

#[inline]
fn damp(f: &mut Vec3, v: &Vec3, alpha: f64) {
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
    fn as_any(&self) -> Option<&dyn std::any::Any> {
        Some(self)
    }
    fn as_any_mut(&mut self) -> Option<&mut dyn std::any::Any> {
        Some(self)
    }
    fn apply(&mut self, ctx: &mut HookContext<'_>) -> anyhow::Result<()> {
        let p = &mut *ctx.particles;
        for k in 0..p.len() {
            damp(&mut p.force[k], &p.vel[k], self.alpha);
            if self.torques {
                damp(&mut p.torque[k], &p.omega[k], self.alpha);
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn coefficient_outside_0_1_is_refused() {
        assert!(LocalDamping::new(1.0).is_err());
        assert!(LocalDamping::new(-0.1).is_err());
        assert!(LocalDamping::new(f64::NAN).is_err());
        assert_eq!(LocalDamping::new(0.7).unwrap().alpha(), 0.7);
    }

    /// A force along the velocity loses α of its size, against it gains α; a component with
    /// zero velocity is left alone.
    #[test]
    fn each_component_is_damped_against_its_velocity() {
        let mut f = Vec3::new(2.0, 2.0, 2.0);
        damp(&mut f, &Vec3::new(1.0, -1.0, 0.0), 0.25);
        assert_eq!(f, Vec3::new(1.5, 2.5, 2.0));
    }
}
