//! Tangential spring with the Coulomb limit and reset on slip, and the energy-consistent
//! (rescaled) history of a spring whose stiffness changes with the overlap.
//!
//! # Total and rescaled history
//!
//! The history is the spring displacement ξ (m); the elastic force is F_el = −k_t ξ with the
//! current stiffness k_t (N/m). In the **total** form ξ is the accumulated tangential displacement
//! (ξ += v_t Δt), so F_el = −k_t(δ) ξ. With a stiffness that depends on the overlap δ this is not
//! conservative: a closed no-slip loop (shear at δ₁, compress to δ₂ > δ₁, unshear, decompress)
//! returns energy ½(k_t(δ₂) − k_t(δ₁)) ξ² (J) per cycle that nothing put in.
//!
//! The **rescaled** form (Thornton et al. 2011, 2013; LAMMPS granular `mindlin/rescale`) is the
//! incremental force update F_el ← F_el − k_t v_t Δt while the stiffness grows (loading), and
//! F_el ← F_el·k_t/k_t,old while it shrinks (unloading). Kept as a displacement this is, before
//! the usual ξ += v_t Δt and the Coulomb limit: ξ ← ξ·k_t,old/k_t on loading, ξ unchanged on
//! unloading ([`rescale_spring`]). Its tangential elastic energy ½|F_el|²/k_t never grows without
//! work put in (on the closed loop above it dissipates instead). The laws derive k_t,old from
//! history they already keep, or from the previous overlap δ + v_n Δt (see each law), so the
//! rescaled form needs no extra history.

//!
//! **Default.** The rescaled form is the default. Two procedures keep the total form on
//! purpose: radius-expansion packing, whose growth changes δ without a normal velocity (with the
//! rescaled form the concrete specimen's packing ends at interior porosity 0.382 instead of
//! 0.37), and the servo-platen hold test of `tests/walls.rs` (a platen holding 5 kPa on a
//! periodic bed fluctuates by 9.6 % with it against 0.9 % with the total form; not yet
//! understood). With the total form as the default, the small EEPA powder tester of
//! `dem-lab/tests/ept_continue.rs` blows up (overlaps of 40 %): the energy the total form
//! creates on loading-unloading cycles matters for cohesive, plastic contacts.

use dem_core::law::batch::{add4, dot4, neg4, norm2_4, scale4, select4, sub4, F4, V4};
use dem_core::Vec3;
use serde::{Deserialize, Serialize};

/// How the spring displacement of a tangential spring whose stiffness k_t (N/m) changes with the
/// overlap is carried from one step to the next (see the module docs).
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum TangentialHistory {
    /// Energy-consistent incremental update: the elastic force is kept while k_t grows and
    /// scaled by k_t,new/k_t,old while k_t shrinks (Thornton; LAMMPS `mindlin/rescale`).
    #[default]
    Rescaled,
    /// F_el = −k_t(δ) ξ on the accumulated tangential displacement ξ (m) (EDEM/LIGGGHTS form);
    /// not conservative when k_t changes.
    Total,
}

impl TangentialHistory {
    /// Name in scenario files (`"rescaled"` or `"total"`).
    pub fn as_str(self) -> &'static str {
        match self {
            TangentialHistory::Rescaled => "rescaled",
            TangentialHistory::Total => "total",
        }
    }
}

/// Rescaled history for a stiffness change from `kt_old` to `kt` (both N/m, ≥ 0): on loading
/// (`kt > kt_old`) ξ (m) is scaled by `kt_old/kt`, which keeps the elastic force −k_t ξ; on
/// unloading ξ is kept, so the force scales with the stiffness.
#[inline(always)]
pub fn rescale_spring(xi: &mut Vec3, kt_old: f64, kt: f64) {
    if kt > kt_old {
        *xi *= kt_old / kt;
    }
}

/// The loading factor k_t,old/k_t (-) of a stiffness ∝ √δ (Mindlin, 8G*√(R*δ)) at overlap
/// `delta` > 0 (m), with the previous overlap taken as δ + v_n Δt (`vn` the normal relative
/// velocity, m/s, negative approaching; `dt` in s): the positions of a step move with the
/// velocities the pair pass sees, so this is the overlap of the previous step to second order
/// in the tangential displacement per step. 1 when the contact is not being compressed.
#[inline(always)]
pub fn mindlin_loading_factor(delta: f64, vn: f64, dt: f64) -> f64 {
    // branch-free (loading and unloading contacts alternate unpredictably in a dense bed):
    // x = min(v_n, 0) Δt / δ ∈ [−1, 0], factor √(1 + x)
    let x = (vn.min(0.0) * dt / delta).max(-1.0);
    (1.0 + x).sqrt()
}

/// Rotates `v` onto the tangent plane (normal `n`) and scales its length by √(num/den)
/// (num ≥ 0, den > 0), with one division and one square root.
#[inline(always)]
pub fn rotate_scaled_onto_plane(v: Vec3, n: &Vec3, num: f64, den: f64) -> Vec3 {
    let m2 = v.norm_squared();
    if m2 == 0.0 {
        return v;
    }
    let p = v - n * v.dot(n);
    let p2 = p.norm_squared();
    if p2 == 0.0 {
        return Vec3::zeros();
    }
    p * ((m2 * num) / (p2 * den)).sqrt()
}

/// Rotates a stored tangential vector onto the current tangent plane (normal `n`), keeping its
/// length, so that a contact that rolls or rotates as a whole keeps its spring.
#[inline(always)]
pub fn rotate_onto_plane(v: Vec3, n: &Vec3) -> Vec3 {
    let m2 = v.norm_squared();
    if m2 == 0.0 {
        return v;
    }
    let p = v - n * v.dot(n);
    let p2 = p.norm_squared();
    if p2 == 0.0 {
        return Vec3::zeros();
    }
    p * (m2 / p2).sqrt()
}

/// One step of a tangential spring-dashpot with a Coulomb limit.
///
/// * `xi`: spring displacement (m), history; updated in place (for the rescaled history, call
///   [`rescale_spring`] first).
/// * `kt`: tangent stiffness (N/m), `ct`: damping coefficient (N·s/m).
/// * `vt`: tangential relative velocity (m/s), `dt` (s).
/// * `limit`: largest tangential force magnitude μ N (N), ≥ 0.
///
/// Returns the tangential force on i. When the trial force exceeds the limit the force is
/// scaled to the limit, damping is dropped and the spring is reset to `xi = −F/kt`.
#[inline(always)]
pub fn spring_coulomb(xi: &mut Vec3, n: &Vec3, kt: f64, ct: f64, vt: &Vec3, dt: f64, limit: f64) -> Vec3 {
    spring_coulomb_scaled(xi, n, kt, ct, vt, dt, limit, 1.0, 1.0)
}

/// The overlaps (m) whose ratio is the square of the Mindlin loading factor
/// ([`mindlin_loading_factor`]): `(num, den)` = (max(δ + min(v_n, 0) Δt, 0), δ), for
/// [`spring_coulomb_scaled`].
#[inline(always)]
pub fn mindlin_loading_ratio(delta: f64, vn: f64, dt: f64) -> (f64, f64) {
    ((delta + vn.min(0.0) * dt).max(0.0), delta)
}

/// [`spring_coulomb`] with the stored spring first scaled by √(num/den) (the rescaled history's
/// loading factor, e.g. from [`mindlin_loading_ratio`]), fused into the rotation onto the
/// tangent plane so that it costs no extra division or square root on the contact's critical
/// path. `num = den = 1` gives `spring_coulomb`'s bits.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub fn spring_coulomb_scaled(xi: &mut Vec3, n: &Vec3, kt: f64, ct: f64, vt: &Vec3, dt: f64, limit: f64, num: f64, den: f64) -> Vec3 {
    let mut x = rotate_scaled_onto_plane(*xi, n, num, den) + vt * dt;
    let trial = -(x * kt) - vt * ct;
    let t2 = trial.norm_squared();
    let f = if t2 > limit * limit {
        let f = trial * (limit / t2.sqrt());
        x = if kt > 0.0 { -f / kt } else { Vec3::zeros() };
        f
    } else {
        trial
    };
    *xi = x;
    f
}

/// [`mindlin_loading_ratio`] of four contacts (lane by lane, the same bits).
#[inline(always)]
pub fn mindlin_loading_ratio4(delta: F4, vn: F4, dt: F4) -> (F4, F4) {
    let zero = delta.lanes().zero();
    ((delta + vn.min(zero) * dt).max(zero), delta)
}

/// [`rotate_scaled_onto_plane`] of four vectors (lane by lane, the same bits).
#[inline(always)]
pub fn rotate_scaled_onto_plane4(v: &V4, n: &V4, num: F4, den: F4) -> V4 {
    let m2 = norm2_4(v);
    let p = sub4(v, &scale4(n, dot4(v, n)));
    let p2 = norm2_4(&p);
    let r = scale4(&p, ((m2 * num) / (p2 * den)).sqrt());
    let zero = m2.lanes().zero();
    let r = select4(p2.cmp_eq(zero), &[zero; 3], &r);
    select4(m2.cmp_eq(zero), v, &r)
}

/// [`spring_coulomb_scaled`] of four contacts (lane by lane, the same bits): the spring `xi`
/// (m) is updated in place in every lane and the tangential force on i (N) returned. Stiffness
/// `kt` (N/m), damping `ct` (N·s/m), tangential velocity `vt` (m/s), `dt` (s), Coulomb
/// `limit` (N), loading ratio `num`/`den`.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub fn spring_coulomb_scaled4(xi: &mut V4, n: &V4, kt: F4, ct: F4, vt: &V4, dt: F4, limit: F4, num: F4, den: F4) -> V4 {
    let x = add4(&rotate_scaled_onto_plane4(xi, n, num, den), &scale4(vt, dt));
    let trial = sub4(&neg4(&scale4(&x, kt)), &scale4(vt, ct));
    let t2 = norm2_4(&trial);
    let slip = t2.cmp_gt(limit * limit);
    let fs = scale4(&trial, limit / t2.sqrt());
    let nfs = neg4(&fs);
    let zero = kt.lanes().zero();
    let xs = select4(kt.cmp_gt(zero), &[nfs[0] / kt, nfs[1] / kt, nfs[2] / kt], &[zero; 3]);
    *xi = select4(slip, &xs, &x);
    select4(slip, &fs, &trial)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rescale_keeps_the_force_on_loading_and_the_spring_on_unloading() {
        let xi0 = Vec3::new(2e-7, -1e-7, 0.0);
        let mut xi = xi0;
        rescale_spring(&mut xi, 1e4, 2e4);
        assert!((xi * 2e4 - xi0 * 1e4).norm() <= 1e-15 * (xi0 * 1e4).norm());
        let mut xi = xi0;
        rescale_spring(&mut xi, 2e4, 1e4);
        assert_eq!(xi, xi0);
        // √δ stiffness: compressing from 1 µm to 4 µm halves ξ; no compression, no change
        assert!((mindlin_loading_factor(4e-6, -3e-6 / 1e-7, 1e-7) - 0.5).abs() < 1e-15);
        assert_eq!(mindlin_loading_factor(4e-6, 1.0, 1e-7), 1.0);
        assert_eq!(mindlin_loading_factor(1e-6, -20.0, 1e-7), 0.0);
    }
}
