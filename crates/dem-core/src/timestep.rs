//! Time-step helpers: Rayleigh time, Hertz collision time and overlap, linear-spring period.

use std::f64::consts::PI;

/// Rayleigh time T_R = π R √(ρ/G) / (0.1631 ν + 0.8766) (s) of a sphere of radius `r` (m),
/// density `rho` (kg/m³), shear modulus `g` (Pa) and Poisson ratio `nu`.
pub fn rayleigh_time(r: f64, rho: f64, g: f64, nu: f64) -> f64 {
    PI * r * (rho / g).sqrt() / (0.1631 * nu + 0.8766)
}

/// Elastic Hertz collision duration t_c = 2.868266 (m*² / (R* E*² v))^(1/5) (s) at relative
/// normal speed `v` (m/s).
pub fn hertz_collision_time(mstar: f64, rstar: f64, estar: f64, v: f64) -> f64 {
    2.868266 * (mstar * mstar / (rstar * estar * estar * v)).powf(0.2)
}

/// Maximum Hertz overlap δ_max = (15 m* v² / (16 E* √R*))^(2/5) (m) of an elastic impact.
pub fn hertz_max_overlap(mstar: f64, rstar: f64, estar: f64, v: f64) -> f64 {
    (15.0 * mstar * v * v / (16.0 * estar * rstar.sqrt())).powf(0.4)
}

/// Contact duration of a damped linear spring, t_c = π / √(k/m* − (γ/2m*)²) (s).
pub fn linear_collision_time(k: f64, mstar: f64, gamma: f64) -> f64 {
    let w2 = k / mstar - (gamma / (2.0 * mstar)).powi(2);
    PI / w2.sqrt()
}

/// Critical step of an undamped linear spring under velocity Verlet, 2 √(m*/k) (s).
pub fn linear_stability_limit(k: f64, mstar: f64) -> f64 {
    2.0 * (mstar / k).sqrt()
}
