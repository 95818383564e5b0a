//! The method of calibration.md §3, with the egobox crates, in the unit cube of the design
//! (each parameter mapped to [0, 1], linearly or in its logarithm):
//!
//! 1. **Initial design**: a maximin Latin hypercube of `budget.initial` points
//!    (`egobox_doe::Lhs`, `LhsKind::Maximin`), seeded by the study's seed.
//! 2. **Infill**: expected improvement on a Kriging surrogate of ln(1 + J)
//!    (`egobox_ego::EgorService`, `InfillStrategy::EI`), `batch` points at a time by the kriging
//!    believer (q-EI), so that every core is busy. The log keeps the surrogate smooth where J
//!    spans decades; its minimum is J's. The service is seeded with the study's seed plus the
//!    batch number, so proposals depend only on the evaluations before them.
//! 3. **Acceptable set**: one Kriging surrogate per fitted reading ([`ReadingSurrogate`];
//!    `egobox_gp::Kriging` on the reading's logarithm when every value is positive, nugget 1e-6
//!    for the seed noise). A reading is a smooth function of the parameters where J, a sum of
//!    squares of readings, has a narrow valley that a surrogate of J itself resolves only with
//!    many points near the minimum. The predicted objective is
//!    J(θ) = Σ w (μ_k(θ) − ŷ_k)² / (s_meas,k² + s_sim,k² + σ_k²(θ)), with μ_k and σ_k² the
//!    surrogate's mean and variance (so that a region the evaluations have not explored is
//!    not excluded by a guess) and s_sim,k the mean standard error of the seed mean of the
//!    evaluations. The surrogate is sampled at a Latin hypercube of [`SURROGATE_SAMPLES`]
//!    points; those whose predicted J is within Δχ²(95 %, parameters) of the best evaluated J
//!    form the acceptable set, with every evaluation that is within it.
//! 4. **Sensitivity** of each parameter: the range of the predicted ln(1 + J) along the
//!    parameter's bounds with the other parameters at the best point.
//!
//! A failed evaluation (a parameter vector the virtual test cannot run or read) enters the
//! surrogates with the worst J of the study, so the search moves away from it.

use anyhow::Context;
use egobox_doe::{Lhs, LhsKind, SamplingMethod};
use egobox_ego::{EgorServiceBuilder, InfillStrategy};
use egobox_gp::correlation_models::SquaredExponentialCorr;
use egobox_gp::mean_models::ConstantMean;
use egobox_gp::{GaussianProcess, Kriging};
use linfa::prelude::*;
use ndarray::{Array1, Array2};
use rand_xoshiro::rand_core::SeedableRng;
use rand_xoshiro::Xoshiro256Plus;

/// Points of the Latin hypercube on which the surrogate is sampled for the acceptable set.
pub const SURROGATE_SAMPLES: usize = 4000;

fn unit_limits(dim: usize) -> Array2<f64> {
    let mut l = Array2::zeros((dim, 2));
    for i in 0..dim {
        l[[i, 1]] = 1.0;
    }
    l
}

fn rows(a: &Array2<f64>) -> Vec<Vec<f64>> {
    a.rows()
        .into_iter()
        .map(|r| r.iter().map(|v| v.clamp(0.0, 1.0)).collect())
        .collect()
}

fn matrix(x: &[Vec<f64>]) -> anyhow::Result<Array2<f64>> {
    let dim = x.first().map_or(0, Vec::len);
    Array2::from_shape_vec((x.len(), dim), x.iter().flatten().copied().collect()).context("calibration: ragged design")
}

/// The maximin Latin hypercube of `n` points in the unit cube of `dim` parameters.
pub fn initial_design(dim: usize, n: usize, seed: u64) -> Vec<Vec<f64>> {
    let lhs = Lhs::new(&unit_limits(dim))
        .kind(LhsKind::Maximin)
        .with_rng(Xoshiro256Plus::seed_from_u64(seed));
    rows(&lhs.sample(n))
}

/// J as the surrogates see it: ln(1 + J), failed evaluations (NaN) at the worst J.
pub fn surrogate_values(j: &[f64]) -> Vec<f64> {
    let worst = j.iter().copied().filter(|v| v.is_finite()).fold(1.0, f64::max);
    j.iter()
        .map(|&v| if v.is_finite() { v } else { worst })
        .map(|v| v.max(0.0).ln_1p())
        .collect()
}

/// The next `q` points (unit cube) by expected improvement, from the evaluated points `x`
/// and their objectives `j`.
pub fn propose(x: &[Vec<f64>], j: &[f64], q: usize, seed: u64) -> anyhow::Result<Vec<Vec<f64>>> {
    let dim = x.first().map_or(0, Vec::len);
    let xd = matrix(x)?;
    let y = Array2::from_shape_vec((j.len(), 1), surrogate_values(j)).context("calibration: objectives")?;
    let ego = EgorServiceBuilder::optimize()
        .configure(|c| {
            c.infill_strategy(InfillStrategy::EI)
                .configure_qei(|e| e.batch(q.max(1)))
                .seed(seed)
        })
        .min_within(&unit_limits(dim))
        .map_err(|e| anyhow::anyhow!("calibration: the infill cannot be configured: {e}"))?;
    let mut p = rows(&ego.suggest(&xd, &y));
    p.truncate(q);
    Ok(p)
}

/// One fitted reading's surrogate and its place in the objective.
struct ReadingModel {
    gp: GaussianProcess<f64, ConstantMean, SquaredExponentialCorr>,
    log: bool,
    measured: f64,
    /// s_meas² + s_sim² (the reading's unit squared).
    var0: f64,
    weight: f64,
}

/// The surrogate of the objective built from one Kriging surrogate per fitted reading (see the
/// module docs).
pub struct ReadingSurrogate {
    models: Vec<ReadingModel>,
}

/// A fitted reading as the surrogate needs it: the value at each evaluated point (NaN where the
/// evaluation failed), the measured value, s_meas² + s_sim² and the weight.
pub struct ReadingData {
    /// The reading's mean at each evaluated point.
    pub values: Vec<f64>,
    /// The measured value.
    pub measured: f64,
    /// s_meas² + s_sim².
    pub variance: f64,
    /// The weight in J.
    pub weight: f64,
}

impl ReadingSurrogate {
    /// Fitted at the evaluated points `x` (unit cube) to each reading of `data`.
    pub fn fit(x: &[Vec<f64>], data: &[ReadingData]) -> anyhow::Result<Self> {
        let mut models = Vec::new();
        for d in data {
            let keep: Vec<usize> = (0..x.len()).filter(|&i| d.values[i].is_finite()).collect();
            let log = keep.iter().all(|&i| d.values[i] > 0.0);
            let xs: Vec<Vec<f64>> = keep.iter().map(|&i| x[i].clone()).collect();
            let ys: Vec<f64> = keep.iter().map(|&i| if log { d.values[i].ln() } else { d.values[i] }).collect();
            let gp = Kriging::params()
                .nugget(1e-6)
                .fit(&Dataset::new(matrix(&xs)?, Array1::from(ys)))
                .map_err(|e| anyhow::anyhow!("calibration: a reading's surrogate cannot be fitted: {e}"))?;
            models.push(ReadingModel {
                gp,
                log,
                measured: d.measured,
                var0: d.variance,
                weight: d.weight,
            });
        }
        Ok(Self { models })
    }

    /// Predicted J at the points `u` (unit cube).
    pub fn predict(&self, u: &[Vec<f64>]) -> anyhow::Result<Vec<f64>> {
        let xu = matrix(u)?;
        let mut j = vec![0.0; u.len()];
        for m in &self.models {
            let (mu, var) =
                m.gp.predict_valvar(&xu)
                    .map_err(|e| anyhow::anyhow!("calibration: a reading's surrogate cannot predict: {e}"))?;
            for (k, jk) in j.iter_mut().enumerate() {
                // back from the log: the mean and, to first order, the variance
                let (y, v) = if m.log {
                    let y = mu[k].exp();
                    (y, y * y * var[k].max(0.0))
                } else {
                    (mu[k], var[k].max(0.0))
                };
                *jk += m.weight * (y - m.measured).powi(2) / (m.var0 + v);
            }
        }
        Ok(j)
    }

    /// The surrogate samples (unit cube) whose predicted J is at most `threshold`, from a
    /// Latin hypercube of `n` points seeded by `seed`.
    pub fn acceptable(&self, dim: usize, n: usize, threshold: f64, seed: u64) -> anyhow::Result<Vec<Vec<f64>>> {
        let u = rows(&Lhs::new(&unit_limits(dim)).with_rng(Xoshiro256Plus::seed_from_u64(seed)).sample(n));
        let j = self.predict(&u)?;
        Ok(u.into_iter().zip(j).filter(|(_, j)| *j <= threshold).map(|(u, _)| u).collect())
    }

    /// Per parameter: the range of predicted ln(1 + J) along its bounds, the other parameters
    /// at `best` (unit cube).
    pub fn sensitivity(&self, best: &[f64]) -> anyhow::Result<Vec<f64>> {
        let mut out = Vec::new();
        for i in 0..best.len() {
            let line: Vec<Vec<f64>> = (0..=20)
                .map(|k| {
                    let mut p = best.to_vec();
                    p[i] = k as f64 / 20.0;
                    p
                })
                .collect();
            let l: Vec<f64> = self.predict(&line)?.iter().map(|j| j.ln_1p()).collect();
            let (lo, hi) = l.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |a, &v| (a.0.min(v), a.1.max(v)));
            out.push(hi - lo);
        }
        Ok(out)
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    fn bowl(u: &[f64]) -> f64 {
        100.0 * ((u[0] - 0.3).powi(2) + (u[1] - 0.7).powi(2))
    }

    #[test]
    fn the_design_fills_the_cube_and_is_seeded() {
        let a = initial_design(2, 10, 7);
        assert_eq!(a, initial_design(2, 10, 7));
        assert_ne!(a, initial_design(2, 10, 8));
        // a Latin hypercube: one point in each tenth of every axis
        for d in 0..2 {
            let mut bins: Vec<usize> = a.iter().map(|p| ((p[d] * 10.0).floor() as usize).min(9)).collect();
            bins.sort();
            assert_eq!(bins, (0..10).collect::<Vec<_>>());
        }
    }

    #[test]
    fn infill_finds_the_minimum_of_a_bowl_and_repeats_itself() {
        let mut x = initial_design(2, 10, 3);
        let mut j: Vec<f64> = x.iter().map(|u| bowl(u)).collect();
        for b in 0..6 {
            let p = propose(&x, &j, 2, 100 + b).unwrap();
            assert_eq!(p.len(), 2);
            assert_eq!(
                p,
                propose(&x, &j, 2, 100 + b).unwrap(),
                "proposals depend on the data and the seed only"
            );
            for u in p {
                j.push(bowl(&u));
                x.push(u);
            }
        }
        let best = j.iter().copied().fold(f64::INFINITY, f64::min);
        assert!(best < 0.5, "best J {best}");
        // the surrogate of the readings: two "readings" u0 and u1 measured at 0.3, 0.7 with s.d. 0.1
        let data: Vec<ReadingData> = [0.3, 0.7]
            .iter()
            .enumerate()
            .map(|(k, &m)| ReadingData {
                values: x.iter().map(|u| u[k]).collect(),
                measured: m,
                variance: 0.01,
                weight: 1.0,
            })
            .collect();
        let r = ReadingSurrogate::fit(&x, &data).unwrap();
        let racc = r.acceptable(2, 2000, 5.991, 1).unwrap();
        // J = bowl exactly: the disc of radius 0.245 around (0.3, 0.7), area 0.188 of the square
        let frac = racc.len() as f64 / 2000.0;
        assert!((frac - 0.188).abs() < 0.03, "acceptable fraction {frac}");
        for u in &racc {
            assert!(bowl(u) < 6.5, "{u:?} J = {}", bowl(u));
        }
        let sens = r.sensitivity(&[0.3, 0.7]).unwrap();
        assert!(sens.iter().all(|v| *v > 1.0), "{sens:?}");
    }
}
