//! Tangential spring with the Coulomb limit and reset on slip.

use dem_core::Vec3;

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
/// * `xi`: spring displacement (m), history; updated in place.
/// * `kt`: tangent stiffness (N/m), `ct`: damping coefficient (N·s/m).
/// * `vt`: tangential relative velocity (m/s), `dt` (s).
/// * `limit`: largest tangential force magnitude μ N (N), ≥ 0.
///
/// Returns the tangential force on i. When the trial force exceeds the limit the force is
/// scaled to the limit, damping is dropped and the spring is reset to `xi = −F/kt`.
#[inline(always)]
pub fn spring_coulomb(xi: &mut Vec3, n: &Vec3, kt: f64, ct: f64, vt: &Vec3, dt: f64, limit: f64) -> Vec3 {
    let mut x = rotate_onto_plane(*xi, n) + vt * dt;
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
