//! Particle insertion: size distributions sampled with a seeded, portable RNG (PCG64 "Mcg"),
//! random sequential insertion without overlaps in a box or a cylinder (a cell grid makes it
//! O(n)), and pouring at a rate between steps.
//!
//! Radii are in m, masses in kg, densities in kg/m³, rates in particles/s. Every sample is a
//! deterministic function of the seed.

use dem_core::{Particles, Simulation, Vec3};
use rand_core::{Rng as _, SeedableRng};
use serde::{Deserialize, Serialize};

/// A seeded deterministic random number generator (PCG64 MCG, `rand_pcg::Pcg64Mcg`).
#[derive(Clone, Debug)]
pub struct Rng(rand_pcg::Pcg64Mcg);

impl Rng {
    /// A generator from a seed.
    pub fn new(seed: u64) -> Self {
        Self(rand_pcg::Pcg64Mcg::seed_from_u64(seed))
    }
    /// Uniform in [0, 1) with 53 random bits.
    pub fn uniform(&mut self) -> f64 {
        (self.0.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
    /// Uniform in the open interval (0, 1).
    pub fn open01(&mut self) -> f64 {
        ((self.0.next_u64() >> 11) as f64 + 0.5) * (1.0 / (1u64 << 53) as f64)
    }
}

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

/// Where particles are inserted; a particle of radius r is placed with its whole sphere inside.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(tag = "shape", rename_all = "snake_case", deny_unknown_fields)]
pub enum Region {
    /// Axis-aligned box [lo, hi] (m).
    Box {
        /// Lower corner (m).
        lo: [f64; 3],
        /// Upper corner (m).
        hi: [f64; 3],
    },
    /// Cylinder from the base centre `centre` along `axis` for `height`, of `radius` (m).
    Cylinder {
        /// Base centre (m).
        centre: [f64; 3],
        /// Axis direction (normalised; non-zero).
        axis: [f64; 3],
        /// Radius (m), > 0.
        radius: f64,
        /// Height (m), > 0.
        height: f64,
    },
}

impl Region {
    /// Checks the parameters.
    pub fn validate(&self) -> anyhow::Result<()> {
        match self {
            Region::Box { lo, hi } => {
                if !(0..3).all(|a| hi[a] > lo[a] && lo[a].is_finite() && hi[a].is_finite()) {
                    anyhow::bail!("region box: `lo` = {lo:?}, `hi` = {hi:?}; allowed: finite with hi > lo on every axis");
                }
            }
            Region::Cylinder {
                centre,
                axis,
                radius,
                height,
            } => {
                if !centre.iter().all(|c| c.is_finite()) {
                    anyhow::bail!("region cylinder: `centre` = {centre:?}; allowed: finite numbers");
                }
                let a = Vec3::from(*axis);
                if !(a.norm() > 0.0 && a.norm().is_finite()) {
                    anyhow::bail!("region cylinder: `axis` = {axis:?}; allowed: a non-zero finite vector");
                }
                if !(*radius > 0.0 && radius.is_finite()) {
                    anyhow::bail!("region cylinder: `radius` = {radius} m; allowed: a finite value > 0");
                }
                if !(*height > 0.0 && height.is_finite()) {
                    anyhow::bail!("region cylinder: `height` = {height} m; allowed: a finite value > 0");
                }
            }
        }
        Ok(())
    }

    /// Volume (m³).
    pub fn volume(&self) -> f64 {
        match self {
            Region::Box { lo, hi } => (0..3).map(|a| hi[a] - lo[a]).product(),
            Region::Cylinder { radius, height, .. } => std::f64::consts::PI * radius * radius * height,
        }
    }

    /// Axis-aligned bounding box (m).
    pub fn bounds(&self) -> (Vec3, Vec3) {
        match self {
            Region::Box { lo, hi } => (Vec3::from(*lo), Vec3::from(*hi)),
            Region::Cylinder {
                centre,
                axis,
                radius,
                height,
            } => {
                let a = Vec3::from(*axis).normalize();
                let c0 = Vec3::from(*centre);
                let c1 = c0 + a * *height;
                let e = Vec3::from_fn(|i, _| radius * (1.0 - a[i] * a[i]).max(0.0).sqrt());
                (c0.inf(&c1) - e, c0.sup(&c1) + e)
            }
        }
    }

    /// A uniformly random centre for a sphere of radius `r` fully inside, or `None` when it
    /// does not fit.
    pub fn sample_centre(&self, r: f64, rng: &mut Rng) -> Option<Vec3> {
        match self {
            Region::Box { lo, hi } => {
                let mut x = Vec3::zeros();
                for a in 0..3 {
                    let (l, h) = (lo[a] + r, hi[a] - r);
                    if h < l {
                        return None;
                    }
                    x[a] = l + rng.uniform() * (h - l);
                }
                Some(x)
            }
            Region::Cylinder {
                centre,
                axis,
                radius,
                height,
            } => {
                let (rr, hh) = (radius - r, height - 2.0 * r);
                if rr < 0.0 || hh < 0.0 {
                    return None;
                }
                let a = Vec3::from(*axis).normalize();
                let (u, v) = crate::basis(&a);
                let rho = rr * rng.uniform().sqrt();
                let phi = std::f64::consts::TAU * rng.uniform();
                let z = r + hh * rng.uniform();
                Some(Vec3::from(*centre) + a * z + (u * phi.cos() + v * phi.sin()) * rho)
            }
        }
    }
}

/// An inserted sphere: centre (m) and radius (m).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sphere {
    /// Centre (m).
    pub pos: Vec3,
    /// Radius (m).
    pub radius: f64,
}

/// Scenario configuration of a random sequential insertion (`[particles] generate`).
/// Exactly one of `count` and `mass` is given.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct InsertionConfig {
    /// Where to insert.
    pub region: Region,
    /// Radius distribution.
    pub distribution: SizeDistribution,
    /// Number of particles.
    #[serde(default)]
    pub count: Option<usize>,
    /// Total mass (kg): radii are drawn until it is reached (the last one crossing it).
    #[serde(default)]
    pub mass: Option<f64>,
    /// Particle density (kg/m³) for `mass`, > 0. Default 2500.
    #[serde(default = "default_density")]
    pub density: f64,
    /// Seed of the RNG.
    #[serde(default)]
    pub seed: u64,
    /// Placement attempts per particle before giving up, ≥ 1. Default 10 000.
    #[serde(default = "default_attempts")]
    pub max_attempts: usize,
}

fn default_density() -> f64 {
    2500.0
}
fn default_attempts() -> usize {
    10_000
}

/// Volume of a sphere of radius `r` (m³).
pub fn sphere_volume(r: f64) -> f64 {
    4.0 / 3.0 * std::f64::consts::PI * r * r * r
}

impl InsertionConfig {
    /// Checks every key.
    pub fn validate(&self) -> anyhow::Result<()> {
        self.region.validate()?;
        self.distribution.validate()?;
        match (self.count, self.mass) {
            (Some(_), None) => {}
            (None, Some(m)) => {
                if !(m > 0.0 && m.is_finite()) {
                    anyhow::bail!("insertion: `mass` = {m} kg; allowed: a finite value > 0");
                }
            }
            _ => anyhow::bail!("insertion: give exactly one of `count` and `mass` (kg)"),
        }
        if !(self.density > 0.0 && self.density.is_finite()) {
            anyhow::bail!("insertion: `density` = {} kg/m³; allowed: a finite value > 0", self.density);
        }
        if self.max_attempts == 0 {
            anyhow::bail!("insertion: `max_attempts` = 0; allowed: ≥ 1");
        }
        Ok(())
    }

    /// The radii to insert, in sampling order.
    pub fn radii(&self, rng: &mut Rng) -> Vec<f64> {
        if let Some(n) = self.count {
            return (0..n).map(|_| self.distribution.sample(rng)).collect();
        }
        let target = self.mass.unwrap_or(0.0) / self.density;
        let mut v = Vec::new();
        let mut vol = 0.0;
        while vol < target {
            let r = self.distribution.sample(rng);
            vol += sphere_volume(r);
            v.push(r);
        }
        v
    }

    /// Runs the insertion; `existing` spheres are avoided too.
    pub fn insert(&self, existing: &[Sphere]) -> anyhow::Result<Vec<Sphere>> {
        self.validate()?;
        let mut rng = Rng::new(self.seed);
        let radii = self.radii(&mut rng);
        let (placed, failed) = place_spheres(&self.region, &radii, existing, &mut rng, self.max_attempts)?;
        if !failed.is_empty() {
            anyhow::bail!(
                "insertion: placed {} of {} particles; {} found no free place in {} attempts each (solid fraction {:.3}); \
                 allowed: fewer particles, a larger region or more `max_attempts`",
                placed.len(),
                radii.len(),
                failed.len(),
                self.max_attempts,
                radii.iter().map(|r| sphere_volume(*r)).sum::<f64>() / self.region.volume()
            );
        }
        Ok(placed)
    }
}

/// Uniform cell grid over a box for overlap checks (cell edge ≥ the largest diameter).
struct Grid {
    lo: Vec3,
    h: f64,
    n: [usize; 3],
    cells: Vec<Vec<u32>>,
}

impl Grid {
    fn new(lo: Vec3, hi: Vec3, h: f64) -> anyhow::Result<Self> {
        let n = [0, 1, 2].map(|a| (((hi[a] - lo[a]) / h).ceil() as usize).max(1));
        let total = n[0].saturating_mul(n[1]).saturating_mul(n[2]);
        if total > 1 << 26 {
            anyhow::bail!(
                "insertion: the region needs {total} grid cells of {h:.3e} m; allowed: ≤ 2^26 (use a smaller region or larger particles)"
            );
        }
        Ok(Self {
            lo,
            h,
            n,
            cells: vec![Vec::new(); total],
        })
    }
    fn cell(&self, x: &Vec3) -> [usize; 3] {
        [0, 1, 2].map(|a| (((x[a] - self.lo[a]) / self.h).floor().max(0.0) as usize).min(self.n[a] - 1))
    }
    fn index(&self, c: [usize; 3]) -> usize {
        (c[2] * self.n[1] + c[1]) * self.n[0] + c[0]
    }
    fn insert(&mut self, x: &Vec3, k: u32) {
        let i = self.index(self.cell(x));
        self.cells[i].push(k);
    }
    fn overlaps(&self, x: &Vec3, r: f64, all: &[Sphere]) -> bool {
        let c = self.cell(x);
        for dz in -1i64..=1 {
            for dy in -1i64..=1 {
                for dx in -1i64..=1 {
                    let q = [c[0] as i64 + dx, c[1] as i64 + dy, c[2] as i64 + dz];
                    if (0..3).any(|a| q[a] < 0 || q[a] >= self.n[a] as i64) {
                        continue;
                    }
                    let i = self.index([q[0] as usize, q[1] as usize, q[2] as usize]);
                    for &k in &self.cells[i] {
                        let s = &all[k as usize];
                        let rr = r + s.radius;
                        if (s.pos - x).norm_squared() < rr * rr {
                            return true;
                        }
                    }
                }
            }
        }
        false
    }
}

/// Random sequential placement of spheres of the given radii in `region`, without overlaps
/// among themselves or with `existing`, largest first. Returns the placed spheres and the radii
/// that found no place in `max_attempts` tries. Expected cost O(n) for moderate densities.
/// Periodic images are not checked.
pub fn place_spheres(
    region: &Region,
    radii: &[f64],
    existing: &[Sphere],
    rng: &mut Rng,
    max_attempts: usize,
) -> anyhow::Result<(Vec<Sphere>, Vec<f64>)> {
    region.validate()?;
    if let Some(r) = radii.iter().find(|r| !(**r > 0.0 && r.is_finite())) {
        anyhow::bail!("insertion: radius {r} m; allowed: finite values > 0");
    }
    if radii.is_empty() {
        return Ok((Vec::new(), Vec::new()));
    }
    let (lo, hi) = region.bounds();
    let r_new = radii.iter().copied().fold(0.0, f64::max);
    let near: Vec<Sphere> = existing
        .iter()
        .filter(|s| (0..3).all(|a| s.pos[a] + s.radius > lo[a] && s.pos[a] - s.radius < hi[a]))
        .copied()
        .collect();
    let r_old = near.iter().map(|s| s.radius).fold(0.0, f64::max);
    let h = 2.0 * r_new.max(r_old);
    let margin = Vec3::repeat(h);
    let mut grid = Grid::new(lo - margin, hi + margin, h)?;
    let mut all: Vec<Sphere> = near;
    for (k, s) in all.iter().enumerate() {
        grid.insert(&s.pos, k as u32);
    }
    let n_old = all.len();
    let mut order: Vec<usize> = (0..radii.len()).collect();
    order.sort_by(|&a, &b| radii[b].total_cmp(&radii[a]).then(a.cmp(&b)));
    let mut failed = Vec::new();
    for k in order {
        let r = radii[k];
        let mut ok = false;
        for _ in 0..max_attempts {
            let Some(x) = region.sample_centre(r, rng) else { break };
            if !grid.overlaps(&x, r, &all) {
                grid.insert(&x, all.len() as u32);
                all.push(Sphere { pos: x, radius: r });
                ok = true;
                break;
            }
        }
        if !ok {
            failed.push(r);
        }
    }
    Ok((all.split_off(n_old), failed))
}

/// Appends spheres as particles at rest with velocity `velocity` (m/s), density `density`
/// (kg/m³), material index `material` and ids from `first_id` on; returns the next free id.
pub fn push_spheres(p: &mut Particles, spheres: &[Sphere], first_id: u64, density: f64, material: u16, velocity: Vec3) -> u64 {
    let mut id = first_id;
    for s in spheres {
        let m = density * sphere_volume(s.radius);
        p.push(
            id,
            s.pos,
            velocity,
            Vec3::zeros(),
            s.radius,
            m,
            0.4 * m * s.radius * s.radius,
            material,
        );
        id += 1;
    }
    id
}

/// The spheres of a particle set.
pub fn spheres_of(p: &Particles) -> Vec<Sphere> {
    p.pos.iter().zip(&p.radius).map(|(x, r)| Sphere { pos: *x, radius: *r }).collect()
}

/// Configuration of pouring: particles appear in `region` (a zone above the bed) at `rate`
/// particles per second from `start` until `count` are in.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PourConfig {
    /// Insertion zone.
    pub region: Region,
    /// Radius distribution.
    pub distribution: SizeDistribution,
    /// Insertion rate (particles/s), > 0.
    pub rate: f64,
    /// Total number of particles to pour.
    pub count: usize,
    /// Start time (s). Default 0.
    #[serde(default)]
    pub start: f64,
    /// Particle density (kg/m³), > 0. Default 2500.
    #[serde(default = "default_density")]
    pub density: f64,
    /// Initial velocity (m/s).
    #[serde(default)]
    pub velocity: [f64; 3],
    /// Seed of the RNG.
    #[serde(default)]
    pub seed: u64,
    /// Placement attempts per particle per call, ≥ 1. Default 200.
    #[serde(default = "default_pour_attempts")]
    pub max_attempts: usize,
}

fn default_pour_attempts() -> usize {
    200
}

/// A pourer: call [`due`](Self::due) (or [`pour`](Self::pour)) between steps; it returns the
/// particles whose time has come. Particles that find no free place in the zone now are kept
/// and retried at the next call, so none is lost.
#[derive(Clone, Debug)]
pub struct Pourer {
    /// The configuration.
    pub config: PourConfig,
    rng: Rng,
    drawn: usize,
    placed: usize,
    pending: Vec<f64>,
}

impl Pourer {
    /// A pourer; checks the configuration.
    pub fn new(config: PourConfig) -> anyhow::Result<Self> {
        config.region.validate()?;
        config.distribution.validate()?;
        if !(config.rate > 0.0 && config.rate.is_finite()) {
            anyhow::bail!("pour: `rate` = {} 1/s; allowed: a finite value > 0", config.rate);
        }
        if !(config.density > 0.0 && config.density.is_finite()) {
            anyhow::bail!("pour: `density` = {} kg/m³; allowed: a finite value > 0", config.density);
        }
        if config.max_attempts == 0 {
            anyhow::bail!("pour: `max_attempts` = 0; allowed: ≥ 1");
        }
        let rng = Rng::new(config.seed);
        Ok(Self {
            config,
            rng,
            drawn: 0,
            placed: 0,
            pending: Vec::new(),
        })
    }

    /// Particles placed so far.
    pub fn placed(&self) -> usize {
        self.placed
    }

    /// True when all `count` particles are in.
    pub fn finished(&self) -> bool {
        self.placed >= self.config.count
    }

    /// The spheres due at `time` (s), placed without overlap with each other and `existing`.
    pub fn due(&mut self, time: f64, existing: &[Sphere]) -> anyhow::Result<Vec<Sphere>> {
        let c = &self.config;
        let target = (((time - c.start) * c.rate).floor().max(0.0) as usize).min(c.count);
        while self.drawn < target {
            self.pending.push(c.distribution.sample(&mut self.rng));
            self.drawn += 1;
        }
        if self.pending.is_empty() {
            return Ok(Vec::new());
        }
        let radii = std::mem::take(&mut self.pending);
        let (placed, failed) = place_spheres(&c.region, &radii, existing, &mut self.rng, c.max_attempts)?;
        self.pending = failed;
        self.placed += placed.len();
        Ok(placed)
    }

    /// Adds the particles due at the simulation's time to it (material index `material`, ids
    /// after the largest present); returns how many were added.
    pub fn pour(&mut self, sim: &mut Simulation, material: u16) -> anyhow::Result<usize> {
        let existing = spheres_of(&sim.particles);
        let s = self.due(sim.time, &existing)?;
        if s.is_empty() {
            return Ok(0);
        }
        let first = sim.particles.id.iter().copied().max().map_or(0, |m| m + 1);
        let mut p = Particles::default();
        push_spheres(&mut p, &s, first, self.config.density, material, Vec3::from(self.config.velocity));
        sim.add_particles(p)?;
        Ok(s.len())
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn quantile_inverts_cdf() {
        let ds = [
            SizeDistribution::Uniform { min: 1.0, max: 2.0 },
            SizeDistribution::Normal {
                mean: 1.5,
                std: 0.2,
                min: 1.0,
                max: 1.8,
            },
            SizeDistribution::LogNormal {
                median: 1.0,
                sigma: 0.3,
                min: Some(0.5),
                max: None,
            },
            SizeDistribution::CumulativePassing {
                radii: vec![1.0, 2.0, 3.0],
                passing: vec![0.0, 0.3, 1.0],
                basis: Basis::Mass,
            },
            SizeDistribution::CumulativePassing {
                radii: vec![1.0, 2.0, 3.0],
                passing: vec![0.0, 0.3, 1.0],
                basis: Basis::Number,
            },
        ];
        for d in &ds {
            d.validate().unwrap();
            for k in 1..100 {
                let u = k as f64 / 100.0;
                let r = d.quantile(u);
                assert!((d.cdf(r) - u).abs() < 1e-6, "{d:?} u={u} r={r} F={}", d.cdf(r));
            }
        }
    }

    #[test]
    fn mass_basis_table_gives_mass_fractions() {
        // 30 % of the mass at radius ≤ 2 m
        let d = SizeDistribution::CumulativePassing {
            radii: vec![1.0, 2.0, 3.0],
            passing: vec![0.0, 0.3, 1.0],
            basis: Basis::Mass,
        };
        let mut rng = Rng::new(7);
        let (mut small, mut all) = (0.0, 0.0);
        for _ in 0..200_000 {
            let r = d.sample(&mut rng);
            let v = r * r * r;
            all += v;
            if r <= 2.0 {
                small += v;
            }
        }
        assert!((small / all - 0.3).abs() < 0.005, "{}", small / all);
        let d = SizeDistribution::Discrete {
            radii: vec![1.0, 2.0],
            weights: vec![1.0, 8.0],
            basis: Basis::Mass,
        };
        // equal numbers
        assert!((d.cdf(1.5) - 0.5).abs() < 1e-12);
    }

    #[test]
    fn errors_name_keys() {
        let e = SizeDistribution::Uniform { min: 2.0, max: 1.0 }.validate().unwrap_err();
        assert!(format!("{e}").contains("`max`"));
        let c = InsertionConfig {
            region: Region::Box {
                lo: [0.0; 3],
                hi: [1.0; 3],
            },
            distribution: SizeDistribution::Constant { radius: 0.1 },
            count: Some(3),
            mass: Some(1.0),
            density: 1.0,
            seed: 0,
            max_attempts: 10,
        };
        assert!(format!("{}", c.validate().unwrap_err()).contains("`count`"));
    }
}
