//! Per-bond strengths drawn once at creation (bond-model.md §1.9), reproducible for any number
//! of threads: every bond's draws come from a counter-based generator seeded by
//! `(seed, id_a, id_b, channel)` (SplitMix64), so they do not depend on the order in which
//! bonds are created.

use serde::{Deserialize, Serialize};

/// Distribution of one strength (Pa).
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq)]
#[serde(tag = "law", rename_all = "snake_case", deny_unknown_fields)]
pub enum Strength {
    /// Never breaks in this mode.
    #[default]
    Unbreakable,
    /// The same strength for every bond.
    Constant {
        /// Strength (Pa), > 0.
        value: f64,
    },
    /// Normal `S (1 + c_v ξ)`, ξ ~ N(0, 1), truncated: redrawn while ≤ 0.
    Normal {
        /// Mean S (Pa), > 0.
        mean: f64,
        /// Coefficient of variation c_v (-), 0 ≤ c_v ≤ 1.
        cov: f64,
    },
    /// Weibull `P_f(σ) = 1 − exp(−(σ/σ0)^m)`; mean σ0 Γ(1 + 1/m).
    Weibull {
        /// Scale σ0 (Pa), > 0.
        scale: f64,
        /// Weibull modulus m (-), 0.5 ≤ m ≤ 100.
        modulus: f64,
    },
}

impl Strength {
    /// Checks the parameters; `key` names this strength in messages.
    pub fn validate(&self, key: &str) -> anyhow::Result<()> {
        match *self {
            Strength::Unbreakable => Ok(()),
            Strength::Constant { value } => crate::check_range(&format!("{key}.value"), value, f64::MIN_POSITIVE, f64::MAX, "Pa"),
            Strength::Normal { mean, cov } => {
                crate::check_range(&format!("{key}.mean"), mean, f64::MIN_POSITIVE, f64::MAX, "Pa")?;
                crate::check_range(&format!("{key}.cov"), cov, 0.0, 1.0, "-")
            }
            Strength::Weibull { scale, modulus } => {
                crate::check_range(&format!("{key}.scale"), scale, f64::MIN_POSITIVE, f64::MAX, "Pa")?;
                crate::check_range(&format!("{key}.modulus"), modulus, 0.5, 100.0, "-")
            }
        }
    }

    /// One draw from the generator `rng` (∞ for [`Strength::Unbreakable`]).
    pub fn sample(&self, rng: &mut SplitMix64) -> f64 {
        match *self {
            Strength::Unbreakable => f64::INFINITY,
            Strength::Constant { value } => value,
            Strength::Normal { mean, cov } => {
                for _ in 0..1000 {
                    let s = mean * (1.0 + cov * rng.normal());
                    if s > 0.0 {
                        return s;
                    }
                }
                mean * f64::EPSILON
            }
            Strength::Weibull { scale, modulus } => {
                // inverse transform; 1 − u in (0, 1]
                let u = 1.0 - rng.uniform();
                scale * (-u.ln()).powf(1.0 / modulus)
            }
        }
    }
}

/// SplitMix64 (Steele, Lea & Flood 2014): a tiny counter-based generator, good enough to draw a
/// few numbers per bond.
#[derive(Clone, Debug)]
pub struct SplitMix64(u64);

impl SplitMix64 {
    /// A generator for `(seed, id_a, id_b, channel)`, independent of creation order.
    pub fn for_bond(seed: u64, id_a: u64, id_b: u64, channel: u64) -> Self {
        let mut s = SplitMix64(seed ^ 0x5851_F42D_4C95_7F2D);
        let mut h = s.next_u64();
        for w in [id_a.min(id_b), id_a.max(id_b), channel] {
            s.0 = h ^ w.wrapping_mul(0x9E37_79B9_7F4A_7C15);
            h = s.next_u64();
        }
        SplitMix64(h)
    }

    /// Next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Standard normal (Box-Muller).
    pub fn normal(&mut self) -> f64 {
        let u1 = 1.0 - self.uniform();
        let u2 = self.uniform();
        (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
    }
}
