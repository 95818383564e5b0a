//! Coarse-graining kernels φ (1/m³ in 3-D), normalised to unit integral, with their exact
//! marginals for fields averaged over one or two directions.
//!
//! | kernel | 3-D form | support |
//! | --- | --- | --- |
//! | [`Kernel::Gaussian`] | product of three 1-D Gaussians of standard deviation `width`, each truncated at ±`cutoff_factor`·`width` and renormalised on the truncated interval | the cube \|xₐ\| ≤ c |
//! | [`Kernel::Lucy`] | radial, φ(r) = 105/(16π c³)(1 − 6s² + 8s³ − 3s⁴), s = r/c (Lucy 1977; MercuryDPM coefficients {1, 0, −6, 8, −3}) | the ball r ≤ c |
//! | [`Kernel::Heaviside`] | box, φ = 1/(2c)³ | the cube \|xₐ\| ≤ c |
//!
//! The truncated Gaussian is truncated per coordinate (a cube), not on a sphere, so that it stays
//! separable: its marginals over any directions are again truncated Gaussians, normalised
//! exactly, and its integral over any box is a product of error-function differences.
//!
//! Marginals ("1-D / 2-D spatial integral" fields): [`Kernel::value_1d`] is φ integrated over
//! two directions (1/m), [`Kernel::value_2d`] over one direction (1/m²). For the Lucy kernel
//! both are closed forms of the radial polynomial.

use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

fn default_cutoff_factor() -> f64 {
    3.0
}

/// A coarse-graining kernel (see the module docs). Lengths in m.
///
/// In a config file: `kernel = { type = "gaussian", width = 5e-4 }` (optional `cutoff_factor`,
/// default 3), `{ type = "lucy", cutoff = 1.5e-3 }`, `{ type = "heaviside", half_width = 1e-3 }`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum Kernel {
    /// Truncated Gaussian: standard deviation `width` (m) per coordinate, truncated at
    /// `cutoff_factor` × `width` (default 3) in each coordinate and renormalised.
    Gaussian {
        /// Standard deviation w (m), in [1e-12, 1e12] m.
        width: f64,
        /// Cutoff c = `cutoff_factor` · w, `cutoff_factor` in [0.5, 10] (default 3).
        #[serde(default = "default_cutoff_factor")]
        cutoff_factor: f64,
    },
    /// Lucy's quartic polynomial, radial, vanishing with its first two derivatives at r = c.
    Lucy {
        /// Support radius c (m), in [1e-12, 1e12] m.
        cutoff: f64,
    },
    /// Box (Heaviside) kernel: uniform inside the cube of half-width c.
    Heaviside {
        /// Half-width c of the cube (m), in [1e-12, 1e12] m.
        half_width: f64,
    },
}

/// Smallest kernel length accepted by [`Kernel::validate`] (m).
pub const MIN_LENGTH: f64 = 1e-12;
/// Largest kernel length accepted by [`Kernel::validate`] (m).
pub const MAX_LENGTH: f64 = 1e12;
/// Smallest Gaussian `cutoff_factor` accepted by [`Kernel::validate`].
pub const MIN_CUTOFF_FACTOR: f64 = 0.5;
/// Largest Gaussian `cutoff_factor` accepted by [`Kernel::validate`].
pub const MAX_CUTOFF_FACTOR: f64 = 10.0;

/// 105/(16π) of the Lucy kernel.
const LUCY_3D: f64 = 105.0 / (16.0 * PI);

impl Kernel {
    /// Checks the parameters; the message names the parameter and its allowed range.
    ///
    /// Allowed: every length finite, between [`MIN_LENGTH`] and [`MAX_LENGTH`] m (a Lucy
    /// kernel of 1e-300 m would divide by c³ = 0); `cutoff_factor` between
    /// [`MIN_CUTOFF_FACTOR`] and [`MAX_CUTOFF_FACTOR`].
    pub fn validate(&self) -> anyhow::Result<()> {
        let length = |kind: &str, key: &str, x: f64| -> anyhow::Result<()> {
            if !(x.is_finite() && (MIN_LENGTH..=MAX_LENGTH).contains(&x)) {
                anyhow::bail!(
                    "kernel.{key} = {x:?} m ({kind} kernel); allowed: a finite length between {MIN_LENGTH:e} and {MAX_LENGTH:e} m"
                );
            }
            Ok(())
        };
        match *self {
            Kernel::Gaussian { width, cutoff_factor } => {
                length("gaussian", "width", width)?;
                if !(cutoff_factor.is_finite() && (MIN_CUTOFF_FACTOR..=MAX_CUTOFF_FACTOR).contains(&cutoff_factor)) {
                    anyhow::bail!(
                        "kernel.cutoff_factor = {cutoff_factor:?} (gaussian kernel); allowed: {MIN_CUTOFF_FACTOR} to {MAX_CUTOFF_FACTOR} (usually 3)"
                    );
                }
                if !(width * cutoff_factor).is_finite() {
                    anyhow::bail!("kernel.width × kernel.cutoff_factor = {width:?} × {cutoff_factor:?} overflows");
                }
            }
            Kernel::Lucy { cutoff } => length("lucy", "cutoff", cutoff)?,
            Kernel::Heaviside { half_width } => length("heaviside", "half_width", half_width)?,
        }
        Ok(())
    }

    /// Support half-width c (m): φ vanishes where any coordinate exceeds c in magnitude (the
    /// Lucy kernel: where r > c).
    pub fn support(&self) -> f64 {
        match *self {
            Kernel::Gaussian { width, cutoff_factor } => width * cutoff_factor,
            Kernel::Lucy { cutoff } => cutoff,
            Kernel::Heaviside { half_width } => half_width,
        }
    }

    /// True for kernels that are a product of 1-D factors (Gaussian, Heaviside).
    pub fn separable(&self) -> bool {
        !matches!(self, Kernel::Lucy { .. })
    }

    /// Length over which the kernel varies (m): w for the Gaussian, c/2 for Lucy, c/4 for the
    /// box (its cell integrals have kinks). Sets the quadrature density along contact branches.
    pub fn resolution(&self) -> f64 {
        match *self {
            Kernel::Gaussian { width, .. } => width,
            Kernel::Lucy { cutoff } => 0.5 * cutoff,
            Kernel::Heaviside { half_width } => 0.25 * half_width,
        }
    }

    /// The 1-D factor of a separable kernel (1/m); for Lucy, the same as [`value_1d`](Self::value_1d).
    fn factor(&self, x: f64) -> f64 {
        match *self {
            Kernel::Gaussian { width, cutoff_factor } => {
                let c = width * cutoff_factor;
                if x.abs() > c {
                    return 0.0;
                }
                let norm = 1.0 / (width * (2.0 * PI).sqrt() * libm::erf(cutoff_factor / std::f64::consts::SQRT_2));
                norm * (-0.5 * (x / width).powi(2)).exp()
            }
            Kernel::Heaviside { half_width } => {
                if x.abs() > half_width {
                    0.0
                } else {
                    0.5 / half_width
                }
            }
            Kernel::Lucy { .. } => self.value_1d(x),
        }
    }

    /// The 3-D kernel φ(x, y, z) (1/m³) at offset (x, y, z) (m) from the particle.
    pub fn value_3d(&self, x: f64, y: f64, z: f64) -> f64 {
        match *self {
            Kernel::Lucy { cutoff } => {
                let s = (x * x + y * y + z * z).sqrt() / cutoff;
                if s >= 1.0 {
                    return 0.0;
                }
                let s2 = s * s;
                LUCY_3D / cutoff.powi(3) * (1.0 - 6.0 * s2 + 8.0 * s2 * s - 3.0 * s2 * s2)
            }
            _ => self.factor(x) * self.factor(y) * self.factor(z),
        }
    }

    /// The kernel integrated over one direction (1/m²), at in-plane offset (x, y) (m).
    pub fn value_2d(&self, x: f64, y: f64) -> f64 {
        match *self {
            Kernel::Lucy { cutoff } => {
                let r = (x * x + y * y).sqrt() / cutoff;
                if r >= 1.0 {
                    return 0.0;
                }
                let h = (1.0 - r * r).sqrt();
                let (r2, h2) = (r * r, h * h);
                // ∫ (r² + t²)^{3/2} dt over |t| ≤ h, with r² + h² = 1.
                let log = if r > 0.0 { 0.375 * r2 * r2 * ((1.0 + h) / r).ln() } else { 0.0 };
                let i32_ = 2.0 * (h * (2.0 * h2 + 5.0 * r2) / 8.0 + log);
                let i0 = 2.0 * h;
                let i1 = 2.0 * (r2 * h + h2 * h / 3.0);
                let i2 = 2.0 * (r2 * r2 * h + 2.0 * r2 * h2 * h / 3.0 + h2 * h2 * h / 5.0);
                LUCY_3D / (cutoff * cutoff) * (i0 - 6.0 * i1 + 8.0 * i32_ - 3.0 * i2)
            }
            _ => self.factor(x) * self.factor(y),
        }
    }

    /// The kernel integrated over two directions (1/m), at offset x (m) along the third.
    pub fn value_1d(&self, x: f64) -> f64 {
        match *self {
            Kernel::Lucy { cutoff } => {
                let t = x.abs() / cutoff;
                if t >= 1.0 {
                    return 0.0;
                }
                let t2 = t * t;
                let p = 0.5 * t2 - 1.5 * t2 * t2 + 1.6 * t2 * t2 * t - 0.5 * t2 * t2 * t2;
                105.0 / (8.0 * cutoff) * (0.1 - p)
            }
            _ => self.factor(x),
        }
    }

    /// Cumulative distribution of [`value_1d`](Self::value_1d): ∫ from −∞ to x (dimensionless,
    /// 0 below −c, 1 above c). Exact closed forms, so sums of cell integrals telescope.
    pub fn cdf_1d(&self, x: f64) -> f64 {
        let c = self.support();
        if x <= -c {
            return 0.0;
        }
        if x >= c {
            return 1.0;
        }
        match *self {
            Kernel::Gaussian { width, cutoff_factor } => {
                0.5 + 0.5 * libm::erf(x / (width * std::f64::consts::SQRT_2)) / libm::erf(cutoff_factor / std::f64::consts::SQRT_2)
            }
            Kernel::Heaviside { half_width } => (x + half_width) / (2.0 * half_width),
            Kernel::Lucy { cutoff } => {
                let t = x.abs() / cutoff;
                let t2 = t * t;
                let t3 = t2 * t;
                let half = 105.0 / 8.0 * (0.1 * t - (t3 / 6.0 - 0.3 * t3 * t2 + 4.0 / 15.0 * t3 * t3 - t3 * t3 * t / 14.0));
                0.5 + half.copysign(x)
            }
        }
    }
}

/// Gauss-Legendre nodes and weights on [0, 1] (weights sum to 1), for n ≥ 1 points.
pub fn gauss_legendre_01(n: usize) -> Vec<(f64, f64)> {
    let n = n.max(1);
    let mut out = Vec::with_capacity(n);
    for i in 0..n {
        // Newton on P_n from the Chebyshev-like initial guess.
        let mut x = (PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
        let mut dp = 1.0;
        for _ in 0..100 {
            let (mut p0, mut p1) = (1.0, x);
            for k in 2..=n {
                let p2 = ((2 * k - 1) as f64 * x * p1 - (k - 1) as f64 * p0) / k as f64;
                p0 = p1;
                p1 = p2;
            }
            let p = if n == 1 { x } else { p1 };
            let pm1 = if n == 1 { 1.0 } else { p0 };
            dp = n as f64 * (x * p - pm1) / (x * x - 1.0);
            let dx = p / dp;
            x -= dx;
            if dx.abs() < 1e-16 {
                break;
            }
        }
        let w = 2.0 / ((1.0 - x * x) * dp * dp);
        out.push((0.5 * (1.0 - x), 0.5 * w));
    }
    out.sort_by(|a, b| a.0.total_cmp(&b.0));
    // Exact symmetric partition of unity: rescale the weights to sum to 1 to the last bit.
    let s: f64 = out.iter().map(|p| p.1).sum();
    for p in out.iter_mut() {
        p.1 /= s;
    }
    out
}
