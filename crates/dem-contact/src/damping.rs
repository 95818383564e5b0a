//! Normal and tangential damping from the coefficient of restitution.

use std::f64::consts::PI;

/// β = ln e / √(ln² e + π²), negative for e < 1 (−1 for e = 0, 0 for e = 1).
pub fn beta(e: f64) -> f64 {
    if e <= 0.0 {
        return -1.0;
    }
    let l = e.ln();
    l / (l * l + PI * PI).sqrt()
}

/// 2√(5/6), the Hertzian (EDEM/LIGGGHTS) damping constant.
pub const TWO_SQRT_5_6: f64 = 1.825_741_858_350_553_8;

/// Hertzian damping coefficient c = −2√(5/6) β √(S m*) (N·s/m) for tangent stiffness `s` (N/m);
/// the damping force is −c v. With this form a damped Hertz impact restitutes exactly `e` when
/// the tensile part of the damped force is kept.
#[inline(always)]
pub fn hertz_coefficient(beta: f64, s: f64, mstar: f64) -> f64 {
    -TWO_SQRT_5_6 * beta * (s * mstar).sqrt()
}

/// Linear-dashpot coefficient γ = −2 β √(m* k) (N·s/m), exact restitution `e` for a linear
/// spring of stiffness `k` (N/m) with the tensile end kept.
#[inline(always)]
pub fn linear_coefficient(beta: f64, k: f64, mstar: f64) -> f64 {
    -2.0 * beta * (k * mstar).sqrt()
}
