//! Kolmogorov–Smirnov tests of weighted samples: is the mass-weighted size distribution of
//! inserted particles the target one?
//!
//! With masses as weights the empirical CDF is F_m(d) = Σ_{dᵢ ≤ d} mᵢ / Σ mᵢ, and the statistic
//! D = sup_d |F_m(d) − F(d)|. Its null distribution is not Kolmogorov's: for equal weights
//! √n (F_n − F) tends to a Brownian bridge in F whatever F is, but with mass weights the limit
//! depends on how the mass varies with the size (the heavy particles carry more of the
//! variance). Two critical values are offered:
//! - [`weighted_ks`]'s `critical`, Kolmogorov's asymptotic c(α)/√n_eff with Kish's effective
//!   sample size n_eff = (Σm)²/Σm²: quick, but anti-conservative for mass weights on a wide
//!   distribution (a sample of the target itself fails it about 9 % of the time at α = 0.05 for
//!   sizes spanning a factor 2, see the tests);
//! - [`monte_carlo_critical`]: the (1 − α) quantile of D over many samples of the same size
//!   drawn from the target by an independent sampler: exact up to the Monte Carlo error.

/// A Kolmogorov–Smirnov comparison of a weighted sample with a target distribution.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct KsTest {
    /// The statistic D = sup |F_w(x) − F(x)| (-).
    pub d: f64,
    /// Kish's effective sample size (Σw)² / Σw² (-): the number of equal weights with the
    /// same variance of the weighted empirical CDF.
    pub n_eff: f64,
    /// Kolmogorov's asymptotic critical value at the significance level asked for,
    /// √(−ln(α/2)/2) / √n_eff (1.358/√n_eff at α = 0.05); approximate for unequal weights
    /// (see the module docs and [`monte_carlo_critical`]).
    pub critical: f64,
}

impl KsTest {
    /// Does the sample pass the approximate test (D ≤ critical)?
    pub fn passes(&self) -> bool {
        self.d <= self.critical
    }
}

/// Kolmogorov–Smirnov test of `(x, w)` samples (a size and its weight, e.g. diameter and mass)
/// against the target cumulative distribution `target(x)` at significance level `alpha` in
/// (0, 1): the weighted empirical CDF F_w(x) = Σ_{xᵢ ≤ x} wᵢ / Σ wᵢ is compared with the
/// target at every sample (both one-sided limits; ties are taken together). With masses as
/// weights this tests a mass-based particle size distribution. Empty input: D = 1.
pub fn weighted_ks(samples: &[(f64, f64)], target: &dyn Fn(f64) -> f64, alpha: f64) -> KsTest {
    let mut s: Vec<(f64, f64)> = samples.to_vec();
    s.sort_by(|a, b| a.0.total_cmp(&b.0));
    let total: f64 = s.iter().map(|x| x.1).sum();
    let sq: f64 = s.iter().map(|x| x.1 * x.1).sum();
    let n_eff = if sq > 0.0 { total * total / sq } else { 0.0 };
    let c = (-(0.5 * alpha).ln() / 2.0).sqrt();
    let critical = if n_eff > 0.0 { c / n_eff.sqrt() } else { f64::INFINITY };
    if !(total > 0.0) {
        return KsTest { d: 1.0, n_eff, critical };
    }
    let mut d: f64 = 0.0;
    let mut acc = 0.0;
    let mut k = 0;
    while k < s.len() {
        let x = s[k].0;
        let f = target(x);
        d = d.max((acc / total - f).abs());
        while k < s.len() && s[k].0 == x {
            acc += s[k].1;
            k += 1;
        }
        d = d.max((acc / total - f).abs());
    }
    KsTest { d, n_eff, critical }
}

/// The statistic D of [`weighted_ks`] alone.
fn statistic(samples: &[(f64, f64)], target: &dyn Fn(f64) -> f64) -> f64 {
    weighted_ks(samples, target, 0.05).d
}

/// The Monte Carlo critical value of [`weighted_ks`]'s D at significance level `alpha` in (0, 1)
/// for samples of `n` weighted draws: the ⌈(1 − α)·reps⌉-th smallest D of `reps` samples
/// drawn with `draw` (which must sample the target distribution, with its weights, e.g. a
/// particle diameter and its mass). Costs `reps × n` draws.
pub fn monte_carlo_critical(n: usize, draw: &mut dyn FnMut() -> (f64, f64), target: &dyn Fn(f64) -> f64, alpha: f64, reps: usize) -> f64 {
    if reps == 0 || n == 0 {
        return f64::INFINITY;
    }
    let mut ds: Vec<f64> = (0..reps)
        .map(|_| {
            let s: Vec<(f64, f64)> = (0..n).map(|_| draw()).collect();
            statistic(&s, target)
        })
        .collect();
    ds.sort_by(f64::total_cmp);
    let k = (((1.0 - alpha) * reps as f64).ceil() as usize).clamp(1, reps);
    ds[k - 1]
}
