//! Per-bond strengths drawn once at creation (bond-model.md §1.9), reproducible for any number
//! of threads: every bond's draws come from a counter-based generator seeded by
//! `(seed, id_a, id_b, channel)` (SplitMix64), so they do not depend on the order in which
//! bonds are created. [`Strengths`] is also the default [`FailureRule`] of the bond runtime
//! (bond-model.md §1.8): a bond breaks when a stress of [`BondStress`] reaches its strength.

use dem_core::bond::{BondForces, BondModel, BondStress, Failure, FailureMode, FailureRule};
use serde::{Deserialize, Serialize};

/// How the three strengths (σ_t, σ_c, τ) of each bond are drawn; the default failure rule.
///
/// As a [`FailureRule`]: an intact bond fails when, at either end, its extreme-fibre tensile
/// stress reaches σ_t ([`FailureMode::Tensile`]), its extreme-fibre compressive stress reaches
/// σ_c ([`FailureMode::Compressive`]) or its shear stress reaches τ ([`FailureMode::Shear`])
/// (stresses of [`BondStress`], Pa). When several are reached in one step, the one with the
/// largest stress/strength ratio wins (ties: the first in the order tensile, compressive, shear,
/// end a before end b). The model's history is not used.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Strengths {
    /// Tensile strength σ_t.
    pub tensile: Strength,
    /// Compressive strength σ_c.
    pub compressive: Strength,
    /// Shear strength τ.
    pub shear: Strength,
    /// Draw the three from one random number (fully correlated) instead of independently.
    pub correlated: bool,
    /// Seed of the per-bond generators.
    pub seed: u64,
}

impl Strengths {
    /// The strengths (σ_t, σ_c, τ) of the bond between ids `a` and `b` (Pa).
    pub fn draw(&self, a: u64, b: u64) -> [f64; 3] {
        let mut out = [0.0; 3];
        for (ch, (s, o)) in [self.tensile, self.compressive, self.shear].iter().zip(out.iter_mut()).enumerate() {
            let channel = if self.correlated { 0 } else { ch as u64 };
            *o = s.sample(&mut SplitMix64::for_bond(self.seed, a, b, channel));
        }
        out
    }

    /// The failure of a bond with stresses `stress` and strengths `strength` (σ_t, σ_c, τ; Pa),
    /// or `None` if it holds (see the type's documentation).
    pub fn failure(stress: &BondStress, strength: &[f64; 3]) -> Option<Failure> {
        let mut fail: Option<(f64, Failure)> = None;
        for (mode, stress, strength) in [
            (FailureMode::Tensile, stress.tensile, strength[0]),
            (FailureMode::Compressive, stress.compressive, strength[1]),
            (FailureMode::Shear, stress.shear, strength[2]),
        ] {
            for (end, s) in stress.iter().enumerate() {
                let ratio = s / strength;
                if ratio >= 1.0 && !matches!(fail, Some(x) if x.0 >= ratio) {
                    let f = Failure {
                        mode,
                        end: end as u8,
                        stress: *s,
                    };
                    fail = Some((ratio, f));
                }
            }
        }
        fail.map(|x| x.1)
    }
}

impl<M: BondModel> FailureRule<M> for Strengths {
    fn draw(&self, a: u64, b: u64) -> [f64; 3] {
        Strengths::draw(self, a, b)
    }
    fn check(&self, forces: &BondForces, strength: &[f64; 3], _history: &M::History) -> Option<Failure> {
        Strengths::failure(&forces.stress, strength)
    }
}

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
    /// Normal truncated to positive strengths, with `mean` and `cov` the mean and the
    /// coefficient of variation **of the drawn strengths** (not of the parent normal): the
    /// parent N(μ, σ²) is solved for so that its truncation to (0, ∞) has exactly these
    /// moments ([`truncated_normal_parent`]). At small CoV this is the plain normal
    /// `S (1 + c_v ξ)`; at c_v = 0.9 the parent mean is negative (μ ≈ −1.9 σ), and a naive
    /// `S (1 + c_v ξ)` redrawn while ≤ 0 would average 1.22 S.
    Normal {
        /// Mean S of the drawn strengths (Pa), > 0.
        mean: f64,
        /// Coefficient of variation c_v of the drawn strengths (-), 0 ≤ c_v ≤ 0.95 (a normal
        /// truncated at zero cannot reach a CoV of 1; near it the law is an exponential tail).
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
                crate::check_range(&format!("{key}.cov"), cov, 0.0, MAX_NORMAL_COV, "-")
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
                if cov <= 0.0 {
                    return mean;
                }
                let (mu, sigma) = truncated_normal_parent(mean, cov);
                sigma * (mu / sigma + rng.normal_above(-mu / sigma))
            }
            Strength::Weibull { scale, modulus } => {
                // inverse transform; 1 − u in (0, 1]
                let u = 1.0 - rng.uniform();
                scale * (-u.ln()).powf(1.0 / modulus)
            }
        }
    }

    /// Mean (Pa) and coefficient of variation (-) of the strengths this law draws; an
    /// unbreakable law gives (∞, 0).
    pub fn moments(&self) -> (f64, f64) {
        match *self {
            Strength::Unbreakable => (f64::INFINITY, 0.0),
            Strength::Constant { value } => (value, 0.0),
            Strength::Normal { mean, cov } => (mean, cov),
            Strength::Weibull { scale, modulus } => {
                let g1 = gamma(1.0 + 1.0 / modulus);
                let g2 = gamma(1.0 + 2.0 / modulus);
                (scale * g1, (g2 / (g1 * g1) - 1.0).max(0.0).sqrt())
            }
        }
    }
}

/// Largest CoV accepted for [`Strength::Normal`].
pub const MAX_NORMAL_COV: f64 = 0.95;

fn std_pdf(x: f64) -> f64 {
    (-0.5 * x * x).exp() / (2.0 * std::f64::consts::PI).sqrt()
}

fn std_cdf(x: f64) -> f64 {
    0.5 * libm::erfc(-x / std::f64::consts::SQRT_2)
}

/// Mean and CoV of N(k, 1) truncated to (0, ∞), both divided by the parent's σ = 1:
/// mean = k + λ, var = 1 − kλ − λ², with λ = φ(k)/Φ(k).
fn truncated_moments(k: f64) -> (f64, f64) {
    let lam = std_pdf(k) / std_cdf(k);
    let mean = k + lam;
    let var = (1.0 - k * lam - lam * lam).max(0.0);
    (mean, var.sqrt() / mean)
}

/// The parent normal (μ, σ) (Pa) whose truncation to (0, ∞) has mean `mean` and coefficient
/// of variation `cov` (0 < cov ≤ [`MAX_NORMAL_COV`]): the ratio k = μ/σ solves
/// CoV(k) = cov by bisection (CoV falls monotonically from 1 at k → −∞ to 0 at k → ∞), then
/// σ = mean / (k + λ(k)).
pub fn truncated_normal_parent(mean: f64, cov: f64) -> (f64, f64) {
    let (mut lo, mut hi) = (-8.0f64, (10.0 / cov).max(10.0));
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if truncated_moments(mid).1 > cov {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let k = 0.5 * (lo + hi);
    let sigma = mean / truncated_moments(k).0;
    (k * sigma, sigma)
}

/// Γ(x) for x > 0 (Lanczos, g = 7, 9 terms; relative error below 1e-13).
fn gamma(x: f64) -> f64 {
    const G: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        return std::f64::consts::PI / ((std::f64::consts::PI * x).sin() * gamma(1.0 - x));
    }
    let x = x - 1.0;
    let mut a = G[0];
    let t = x + 7.5;
    for (i, g) in G.iter().enumerate().skip(1) {
        a += g / (x + i as f64);
    }
    (2.0 * std::f64::consts::PI).sqrt() * t.powf(x + 0.5) * (-t).exp() * a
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

    /// Standard normal conditioned on being > `a`: plain rejection for a ≤ 0.5 (acceptance
    /// ≥ 69 %), else Robert's (1995) exponential proposal with rate (a + √(a² + 4))/2
    /// (acceptance above 75 % for any a).
    pub fn normal_above(&mut self, a: f64) -> f64 {
        if a <= 0.5 {
            loop {
                let z = self.normal();
                if z > a {
                    return z;
                }
            }
        }
        let rate = 0.5 * (a + (a * a + 4.0).sqrt());
        loop {
            let z = a - (1.0 - self.uniform()).ln() / rate;
            if self.uniform() <= (-0.5 * (z - rate) * (z - rate)).exp() {
                return z;
            }
        }
    }
}
