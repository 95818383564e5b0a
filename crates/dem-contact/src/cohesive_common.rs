//! Small helpers shared by the cohesive laws (`eepa`, `luding`, `jkr`, `dmt`): fast powers of
//! the overlap, parameter checks, and the Rayleigh time of a material pair.

use dem_core::material::Material;
use dem_core::timestep::rayleigh_time;

/// An exponent with fast paths for the common values 1, 3/2 and 2 (no `powf` on those), used
/// for δⁿ, δˣ and their relatives. Dimensionless.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Power {
    /// e = 1.
    One,
    /// e = 3/2.
    ThreeHalves,
    /// e = 2.
    Two,
    /// Any other e (> 0), evaluated with `powf`.
    General(f64),
}

impl Power {
    /// The fast representation of the exponent `e` (-).
    pub fn new(e: f64) -> Self {
        if e == 1.0 {
            Power::One
        } else if e == 1.5 {
            Power::ThreeHalves
        } else if e == 2.0 {
            Power::Two
        } else {
            Power::General(e)
        }
    }

    /// The exponent as a number (-).
    #[inline(always)]
    pub fn value(self) -> f64 {
        match self {
            Power::One => 1.0,
            Power::ThreeHalves => 1.5,
            Power::Two => 2.0,
            Power::General(e) => e,
        }
    }

    /// dᵉ for d ≥ 0 (same unit as d raised to e).
    #[inline(always)]
    pub fn pow(self, d: f64) -> f64 {
        match self {
            Power::One => d,
            Power::ThreeHalves => d * d.sqrt(),
            Power::Two => d * d,
            Power::General(e) => d.powf(e),
        }
    }

    /// d^(e−1) for d ≥ 0: the factor of the tangent stiffness e·k·d^(e−1).
    #[inline(always)]
    pub fn pow_minus_one(self, d: f64) -> f64 {
        match self {
            Power::One => 1.0,
            Power::ThreeHalves => d.sqrt(),
            Power::Two => d,
            Power::General(e) => d.powf(e - 1.0),
        }
    }

    /// d^(2−e) for d ≥ 0: the radius factor of k₁ = 4/3 E* R*^(2−n).
    #[inline(always)]
    pub fn pow_two_minus(self, d: f64) -> f64 {
        match self {
            Power::One => d,
            Power::ThreeHalves => d.sqrt(),
            Power::Two => 1.0,
            Power::General(e) => d.powf(2.0 - e),
        }
    }

    /// p^(1/e) for p ≥ 0, the inverse of [`pow`](Self::pow).
    #[inline(always)]
    pub fn root(self, p: f64) -> f64 {
        match self {
            Power::One => p,
            Power::ThreeHalves => {
                let c = p.cbrt();
                c * c
            }
            Power::Two => p.sqrt(),
            Power::General(e) => p.powf(1.0 / e),
        }
    }
}

/// Checks that `x` is finite and ≥ 0; the message names the key and the range.
pub(crate) fn check_nonneg(key: &str, x: f64, unit: &str) -> anyhow::Result<()> {
    if !(x >= 0.0 && x.is_finite()) {
        anyhow::bail!("`{key}` = {x} {unit}; allowed: a finite value ≥ 0");
    }
    Ok(())
}

/// Checks that `x` is finite and > 0; the message names the key and the range.
pub(crate) fn check_pos(key: &str, x: f64, unit: &str) -> anyhow::Result<()> {
    if !(x > 0.0 && x.is_finite()) {
        anyhow::bail!("`{key}` = {x} {unit}; allowed: a finite value > 0");
    }
    Ok(())
}

/// (G, ν) of the deformable materials among `a` and `b`, for the Rayleigh time (Pa, -).
pub(crate) fn deformable(a: &Material, b: &Material) -> Vec<(f64, f64)> {
    [a, b]
        .iter()
        .filter(|m| m.youngs_modulus.is_finite())
        .map(|m| (m.shear_modulus(), m.poisson_ratio))
        .collect()
}

/// Smallest Rayleigh time (s) over the materials `mats` (G in Pa, ν) for the smallest particle
/// of radius `r_min` (m) and mass `m_min` (kg); ∞ when `mats` is empty.
pub(crate) fn rayleigh_limit(mats: &[(f64, f64)], r_min: f64, m_min: f64) -> f64 {
    let rho = m_min / (4.0 / 3.0 * std::f64::consts::PI * r_min.powi(3));
    mats.iter()
        .map(|&(g, nu)| rayleigh_time(r_min, rho, g, nu))
        .fold(f64::INFINITY, f64::min)
}

/// One fifth of the undamped half period, 0.2 π √(m*/S) (s), for the stiffness `s` (N/m) and
/// effective mass `mstar` (kg): the stability limit used by the linear and plastic laws.
pub(crate) fn spring_limit(mstar: f64, s: f64) -> f64 {
    if s > 0.0 {
        0.2 * std::f64::consts::PI * (mstar / s).sqrt()
    } else {
        f64::INFINITY
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::Power;

    #[test]
    fn fast_powers_match_powf() {
        for e in [1.0f64, 1.5, 2.0, 1.3, 2.7] {
            let p = Power::new(e);
            for d in [0.0f64, 1e-300, 1e-12, 3.7e-5, 0.5, 2.0] {
                let tol = 1e-14 * d.powf(e).max(1e-300);
                assert!((p.pow(d) - d.powf(e)).abs() <= tol, "pow e={e} d={d}");
                if d > 0.0 {
                    assert!((p.pow_minus_one(d) - d.powf(e - 1.0)).abs() <= 1e-14 * d.powf(e - 1.0), "pm1");
                    assert!((p.pow_two_minus(d) - d.powf(2.0 - e)).abs() <= 1e-14 * d.powf(2.0 - e), "p2m");
                    if p.pow(d) > 1e-290 {
                        // (below, dᵉ underflows and the root cannot recover d)
                        let r = p.root(p.pow(d));
                        assert!((r - d).abs() <= 1e-13 * d, "root e={e} d={d}: {r}");
                    }
                }
            }
        }
    }
}
