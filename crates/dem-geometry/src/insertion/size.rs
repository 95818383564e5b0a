//! Size distributions of inserted particles (radii in m): uniform, normal and log-normal
//! (truncated), discrete fractions and cumulative-passing tables, by number or by mass.

use super::Rng;
use serde::{Deserialize, Serialize};

/// Whether table weights are fractions by number of particles or by mass (volume).
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum Basis {
    /// Fractions by number.
    #[default]
    Number,
    /// Fractions by mass (equal density: by volume).
    Mass,
}

/// A particle radius distribution (radii in m). All sampling is by the inverse of the
/// number-weighted cumulative distribution, one uniform number per radius.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum SizeDistribution {
    /// Every radius equal (m).
    Constant {
        /// Radius (m), > 0.
        radius: f64,
    },
    /// Uniform by number on [min, max] (m).
    Uniform {
        /// Smallest radius (m), > 0.
        min: f64,
        /// Largest radius (m), ≥ min.
        max: f64,
    },
    /// Normal by number with `mean` and `std` (m), truncated to [min, max].
    Normal {
        /// Mean of the untruncated normal (m).
        mean: f64,
        /// Standard deviation (m), > 0.
        std: f64,
        /// Lower truncation (m), > 0.
        min: f64,
        /// Upper truncation (m), > min.
        max: f64,
    },
    /// Log-normal by number: ln r is normal with mean ln(`median`) and standard deviation
    /// `sigma`; truncated to [min, max] (defaults: none, i.e. 0 and ∞).
    LogNormal {
        /// Median radius (m), > 0.
        median: f64,
        /// Standard deviation of ln r (-), > 0.
        sigma: f64,
        /// Lower truncation (m), ≥ 0.
        #[serde(default)]
        min: Option<f64>,
        /// Upper truncation (m), > min.
        #[serde(default)]
        max: Option<f64>,
    },
    /// A discrete table of radii with weights (fractions by `basis`; normalised).
    Discrete {
        /// Radii (m), > 0.
        radii: Vec<f64>,
        /// Weights, ≥ 0, not all zero.
        weights: Vec<f64>,
        /// Number (default) or mass fractions.
        #[serde(default)]
        basis: Basis,
    },
    /// A cumulative passing curve: `passing[k]` is the fraction (by `basis`) with radius ≤
    /// `radii[k]`; linear between the points; starts at 0 and ends at 1.
    CumulativePassing {
        /// Strictly increasing radii (m), > 0.
        radii: Vec<f64>,
        /// Non-decreasing fractions from 0 to 1.
        passing: Vec<f64>,
        /// Number (default) or mass fractions.
        #[serde(default)]
        basis: Basis,
    },
}

/// Standard normal CDF Φ(x); |error| < 1.2e-7 (erfc after Numerical Recipes §6.2).
pub fn normal_cdf(x: f64) -> f64 {
    let z = x.abs() / std::f64::consts::SQRT_2;
    let t = 1.0 / (1.0 + 0.5 * z);
    let r = t
        * (-z * z - 1.26551223
            + t * (1.00002368
                + t * (0.37409196
                    + t * (0.09678418
                        + t * (-0.18628806
                            + t * (0.27886807 + t * (-1.13520398 + t * (1.48851587 + t * (-0.82215223 + t * 0.17087277)))))))))
            .exp();
    if x >= 0.0 {
        1.0 - 0.5 * r
    } else {
        0.5 * r
    }
}

/// Inverse standard normal CDF Φ⁻¹(p) for p in (0, 1) (Acklam's rational approximation with
/// one Newton step on [`normal_cdf`], consistent with it to ~1e-9).
pub fn normal_quantile(p: f64) -> f64 {
    const A: [f64; 6] = [
        -3.969683028665376e1,
        2.209460984245205e2,
        -2.759285104469687e2,
        1.38357751867269e2,
        -3.066479806614716e1,
        2.506628277459239,
    ];
    const B: [f64; 5] = [
        -5.447609879822406e1,
        1.615858368580409e2,
        -1.556989798598866e2,
        6.680131188771972e1,
        -1.328068155288572e1,
    ];
    const C: [f64; 6] = [
        -7.784894002430293e-3,
        -3.223964580411365e-1,
        -2.400758277161838,
        -2.549732539343734,
        4.374664141464968,
        2.938163982698783,
    ];
    const D: [f64; 4] = [7.784695709041462e-3, 3.224671290700398e-1, 2.445134137142996, 3.754408661907416];
    let p = p.clamp(1e-300, 1.0 - 1e-16);
    let pl = 0.02425;
    let x = if p < pl {
        let q = (-2.0 * p.ln()).sqrt();
        (((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5]) / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    } else if p <= 1.0 - pl {
        let q = p - 0.5;
        let r = q * q;
        (((((A[0] * r + A[1]) * r + A[2]) * r + A[3]) * r + A[4]) * r + A[5]) * q
            / (((((B[0] * r + B[1]) * r + B[2]) * r + B[3]) * r + B[4]) * r + 1.0)
    } else {
        let q = (-2.0 * (1.0 - p).ln()).sqrt();
        -(((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5]) / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    };
    // one Newton step on the CDF used for testing, so that cdf(quantile(p)) ≈ p
    let e = normal_cdf(x) - p;
    let pdf = (-0.5 * x * x).exp() / (2.0 * std::f64::consts::PI).sqrt();
    if pdf > 1e-300 {
        x - e / pdf
    } else {
        x
    }
}

/// One piece of a tabulated distribution: number weight and shape on [lo, hi].
#[derive(Clone, Copy, Debug)]
struct Piece {
    lo: f64,
    hi: f64,
    /// Number fraction of the piece (normalised over all pieces).
    w: f64,
    /// Number density ∝ r⁻³ within the piece (mass-uniform) instead of uniform.
    inv_cube: bool,
}

fn piece_cdf(p: &Piece, r: f64) -> f64 {
    if r <= p.lo {
        return 0.0;
    }
    if r >= p.hi {
        return 1.0;
    }
    if p.inv_cube {
        (p.lo.powi(-2) - r.powi(-2)) / (p.lo.powi(-2) - p.hi.powi(-2))
    } else {
        (r - p.lo) / (p.hi - p.lo)
    }
}

fn piece_quantile(p: &Piece, u: f64) -> f64 {
    if p.hi == p.lo {
        return p.lo;
    }
    if p.inv_cube {
        let a = p.lo.powi(-2);
        (a - u * (a - p.hi.powi(-2))).powf(-0.5).clamp(p.lo, p.hi)
    } else {
        p.lo + u * (p.hi - p.lo)
    }
}

fn bad(key: &str, v: impl std::fmt::Debug, allowed: &str) -> anyhow::Error {
    anyhow::anyhow!("size distribution: `{key}` = {v:?}; allowed: {allowed}")
}

impl SizeDistribution {
    /// Checks the parameters; the message names the key and its allowed range.
    pub fn validate(&self) -> anyhow::Result<()> {
        let pos = |k: &str, x: f64| {
            if x > 0.0 && x.is_finite() {
                Ok(())
            } else {
                Err(bad(k, x, "a finite value > 0"))
            }
        };
        match self {
            Self::Constant { radius } => pos("radius", *radius)?,
            Self::Uniform { min, max } => {
                pos("min", *min)?;
                if !(max >= min && max.is_finite()) {
                    return Err(bad("max", max, "a finite value ≥ min"));
                }
            }
            Self::Normal { mean, std, min, max } => {
                if !mean.is_finite() {
                    return Err(bad("mean", mean, "a finite value"));
                }
                pos("std", *std)?;
                pos("min", *min)?;
                if !(max > min && max.is_finite()) {
                    return Err(bad("max", max, "a finite value > min"));
                }
                if normal_cdf((max - mean) / std) - normal_cdf((min - mean) / std) < 1e-6 {
                    return Err(bad("min/max", (min, max), "a window holding some of the normal's probability"));
                }
            }
            Self::LogNormal { median, sigma, min, max } => {
                pos("median", *median)?;
                pos("sigma", *sigma)?;
                let lo = min.unwrap_or(0.0);
                if !(lo >= 0.0 && lo.is_finite()) {
                    return Err(bad("min", lo, "a finite value ≥ 0"));
                }
                if let Some(h) = max {
                    if !(*h > lo) {
                        return Err(bad("max", h, "a value > min"));
                    }
                }
            }
            Self::Discrete { radii, weights, .. } => {
                if radii.is_empty() || radii.len() != weights.len() {
                    return Err(bad("radii/weights", (radii.len(), weights.len()), "equal, non-zero lengths"));
                }
                for r in radii {
                    pos("radii", *r)?;
                }
                if weights.iter().any(|w| !(*w >= 0.0 && w.is_finite())) || weights.iter().sum::<f64>() <= 0.0 {
                    return Err(bad("weights", weights, "finite values ≥ 0, not all zero"));
                }
            }
            Self::CumulativePassing { radii, passing, .. } => {
                if radii.len() < 2 || radii.len() != passing.len() {
                    return Err(bad("radii/passing", (radii.len(), passing.len()), "equal lengths ≥ 2"));
                }
                for r in radii {
                    pos("radii", *r)?;
                }
                if radii.windows(2).any(|w| w[1] <= w[0]) {
                    return Err(bad("radii", radii, "strictly increasing"));
                }
                if passing.windows(2).any(|w| w[1] < w[0]) || passing[0] != 0.0 || (passing[passing.len() - 1] - 1.0).abs() > 1e-9 {
                    return Err(bad("passing", passing, "non-decreasing from 0 to 1"));
                }
            }
        }
        Ok(())
    }

    fn pieces(&self) -> Vec<Piece> {
        match self {
            Self::Discrete { radii, weights, basis } => {
                let w: Vec<f64> = radii
                    .iter()
                    .zip(weights)
                    .map(|(r, w)| if *basis == Basis::Mass { w / r.powi(3) } else { *w })
                    .collect();
                let s: f64 = w.iter().sum();
                radii
                    .iter()
                    .zip(w)
                    .map(|(r, w)| Piece {
                        lo: *r,
                        hi: *r,
                        w: w / s,
                        inv_cube: false,
                    })
                    .collect()
            }
            Self::CumulativePassing { radii, passing, basis } => {
                let mut v: Vec<Piece> = radii
                    .windows(2)
                    .zip(passing.windows(2))
                    .map(|(r, p)| {
                        let dp = p[1] - p[0];
                        let w = match basis {
                            Basis::Number => dp,
                            Basis::Mass => dp / (r[1] - r[0]) * 0.5 * (r[0].powi(-2) - r[1].powi(-2)),
                        };
                        Piece {
                            lo: r[0],
                            hi: r[1],
                            w,
                            inv_cube: *basis == Basis::Mass,
                        }
                    })
                    .collect();
                let s: f64 = v.iter().map(|p| p.w).sum();
                for p in &mut v {
                    p.w /= s;
                }
                v
            }
            _ => Vec::new(),
        }
    }

    fn lognormal_window(median: f64, sigma: f64, min: Option<f64>, max: Option<f64>) -> (f64, f64) {
        let z = |r: f64| (r / median).ln() / sigma;
        let a = min.filter(|m| *m > 0.0).map_or(0.0, |m| normal_cdf(z(m)));
        let b = max.map_or(1.0, |m| normal_cdf(z(m)));
        (a, b)
    }

    /// Number-weighted cumulative distribution F(r) = P(R ≤ r).
    pub fn cdf(&self, r: f64) -> f64 {
        match self {
            Self::Constant { radius } => (r >= *radius) as u8 as f64,
            Self::Uniform { min, max } => {
                if max == min {
                    (r >= *min) as u8 as f64
                } else {
                    ((r - min) / (max - min)).clamp(0.0, 1.0)
                }
            }
            Self::Normal { mean, std, min, max } => {
                let (a, b) = (normal_cdf((min - mean) / std), normal_cdf((max - mean) / std));
                ((normal_cdf((r.clamp(*min, *max) - mean) / std) - a) / (b - a)).clamp(0.0, 1.0)
            }
            Self::LogNormal { median, sigma, min, max } => {
                if r <= 0.0 {
                    return 0.0;
                }
                let (a, b) = Self::lognormal_window(*median, *sigma, *min, *max);
                ((normal_cdf((r / median).ln() / sigma) - a) / (b - a)).clamp(0.0, 1.0)
            }
            Self::Discrete { .. } | Self::CumulativePassing { .. } => {
                let mut acc = 0.0;
                for p in self.pieces() {
                    if r >= p.hi {
                        acc += p.w;
                    } else if r > p.lo {
                        acc += p.w * piece_cdf(&p, r);
                    }
                }
                acc.min(1.0)
            }
        }
    }

    /// Inverse of [`cdf`](Self::cdf) for `u` in [0, 1).
    pub fn quantile(&self, u: f64) -> f64 {
        match self {
            Self::Constant { radius } => *radius,
            Self::Uniform { min, max } => min + u * (max - min),
            Self::Normal { mean, std, min, max } => {
                let (a, b) = (normal_cdf((min - mean) / std), normal_cdf((max - mean) / std));
                (mean + std * normal_quantile(a + u * (b - a))).clamp(*min, *max)
            }
            Self::LogNormal { median, sigma, min, max } => {
                let (a, b) = Self::lognormal_window(*median, *sigma, *min, *max);
                let r = median * (sigma * normal_quantile(a + u * (b - a))).exp();
                r.clamp(min.unwrap_or(0.0), max.unwrap_or(f64::INFINITY))
            }
            Self::Discrete { .. } | Self::CumulativePassing { .. } => {
                let ps = self.pieces();
                let mut acc = 0.0;
                for p in &ps {
                    if u < acc + p.w && p.w > 0.0 {
                        return piece_quantile(p, ((u - acc) / p.w).clamp(0.0, 1.0));
                    }
                    acc += p.w;
                }
                ps.iter().rev().find(|p| p.w > 0.0).map_or(0.0, |p| p.hi)
            }
        }
    }

    /// One radius (m).
    pub fn sample(&self, rng: &mut Rng) -> f64 {
        self.quantile(rng.open01())
    }

    /// Smallest possible radius (m); 0 for a log-normal without `min`.
    pub fn min_radius(&self) -> f64 {
        match self {
            Self::Constant { radius } => *radius,
            Self::Uniform { min, .. } | Self::Normal { min, .. } => *min,
            Self::LogNormal { min, .. } => min.unwrap_or(0.0),
            Self::Discrete { radii, .. } | Self::CumulativePassing { radii, .. } => radii.iter().copied().fold(f64::INFINITY, f64::min),
        }
    }

    /// Mean radius by number (m). Midpoint rule on the quantile function with 4096
    /// points, as [`Self::mean_volume`] (exact for one size).
    pub fn mean_radius(&self) -> f64 {
        if let Self::Constant { radius } = self {
            return *radius;
        }
        const N: usize = 4096;
        (0..N).map(|k| self.quantile((k as f64 + 0.5) / N as f64)).sum::<f64>() / N as f64
    }

    /// Mean sphere volume by number, E[4/3 π R³] (m³): the mean particle mass divided by the
    /// density. Midpoint rule on the quantile function with 4096 points (exact for one size).
    pub fn mean_volume(&self) -> f64 {
        if let Self::Constant { radius } = self {
            return super::sphere_volume(*radius);
        }
        const N: usize = 4096;
        (0..N)
            .map(|k| super::sphere_volume(self.quantile((k as f64 + 0.5) / N as f64)))
            .sum::<f64>()
            / N as f64
    }

    /// Largest possible radius (m), `∞` for an untruncated log-normal.
    pub fn max_radius(&self) -> f64 {
        match self {
            Self::Constant { radius } => *radius,
            Self::Uniform { max, .. } | Self::Normal { max, .. } => *max,
            Self::LogNormal { max, .. } => max.unwrap_or(f64::INFINITY),
            Self::Discrete { radii, .. } | Self::CumulativePassing { radii, .. } => radii.iter().copied().fold(0.0, f64::max),
        }
    }
}
