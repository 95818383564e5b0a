//! What a calibration study produces: its evaluations ([`Evaluation`]), the acceptable set and
//! ranges, the best point, its confirmation run with fresh seeds and the prediction error on
//! the readings it was not fitted to ([`StudyResult`], written as `result.json`).
//!
//! Every value is in the units of its reading or parameter (SI: Pa, kg/m³, N, N/m^1.5, −).

use serde::{Deserialize, Serialize};

/// A reading of the virtual test beside its measurement: one line of the objective.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct ReadingValue {
    /// The reading's label, e.g. `sigma_u@20000` (the reading and its σc in Pa).
    pub label: String,
    /// The reading kind (`sigma_u`, `fill_bulk_density`, `bulk_density`, `strain`,
    /// `bulk_plasticity`).
    pub reading: String,
    /// Consolidation stress of the reading (Pa); absent for `fill_bulk_density`.
    pub sigma_c: Option<f64>,
    /// Mean of the reading over the evaluation's seeds (unit of the reading).
    pub mean: f64,
    /// Standard error of that mean over the seeds, s.d./√n (0 with one seed).
    pub std_error: f64,
    /// Sample standard deviation over the seeds (0 with one seed).
    pub std: f64,
    /// The measured value (unit of the reading).
    pub measured: f64,
    /// The measurement's standard deviation (unit of the reading).
    pub measured_std: f64,
    /// Whether the reading is fitted (in the objective) or only predicted.
    pub fit: bool,
    /// This reading's term w ((y − ŷ)/s)² of the objective, s² = s_meas² + s_sim² (−).
    pub term: f64,
}

/// One evaluation of the virtual test at one parameter vector.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Evaluation {
    /// Index in the study (from 0), also its folder `evals/eNNNN`.
    pub index: usize,
    /// The batch it was proposed in (0: the initial design).
    pub batch: usize,
    /// Its coordinates in the unit cube of the design (log-scaled parameters are linear in log).
    pub unit: Vec<f64>,
    /// The parameter values, in the order of the study's `[[parameter]]` tables.
    pub params: Vec<f64>,
    /// The fitted readings beside their measurements (empty when the evaluation failed).
    pub readings: Vec<ReadingValue>,
    /// The objective J = Σ w ((y − ŷ)/s)² over the fitted readings (−); NaN when it failed.
    pub objective: f64,
    /// Why it failed (a virtual test that could not be run or read), if it did.
    pub failure: Option<String>,
}

/// One free parameter in the result.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct ParameterResult {
    /// The key path in the material file, e.g. `law.pull_off_force`.
    pub key: String,
    /// Lower and upper bound of the study.
    pub bounds: [f64; 2],
    /// `linear` or `log`.
    pub scale: String,
    /// The best value.
    pub best: f64,
    /// The smallest and largest value of the acceptable set.
    pub range: [f64; 2],
    /// Sensitivity: the change of J across the parameter's bounds with the others at the best
    /// point, from the surrogate (−): larger moves J more.
    pub sensitivity: f64,
}

/// The point of a parameter set carried to another meso particle size (calibration.md §4).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct ScaledParameter {
    /// The key path.
    pub key: String,
    /// The calibrated value.
    pub value: f64,
    /// The rule: `stiffness` (∝ s), `adhesion` (∝ s²) or `unchanged`.
    pub rule: String,
    /// The value at the new size.
    pub scaled: f64,
}

/// The whole result of a study (`result.json`).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct StudyResult {
    /// The virtual test (`ept`).
    pub test: String,
    /// Why the study stopped: `within_noise` (best J ≤ the number of fitted readings) or
    /// `budget` (every evaluation of the budget spent).
    pub stop: String,
    /// Evaluations run (finished or failed).
    pub evaluations: usize,
    /// The number of fitted readings (the noise level of J).
    pub fitted_readings: usize,
    /// Index of the best evaluation.
    pub best_index: usize,
    /// Its objective (−).
    pub best_objective: f64,
    /// The acceptable threshold: J ≤ best J + Δχ²(95 %, number of parameters) (−).
    pub acceptable_threshold: f64,
    /// How many surrogate samples (and evaluations) are in the acceptable set.
    pub acceptable_points: usize,
    /// Per parameter: best value, range, sensitivity.
    pub parameters: Vec<ParameterResult>,
    /// Confirmation of the best point with fresh seeds: every measurement (fitted and predicted)
    /// beside its reading.
    pub confirmation: Vec<ReadingValue>,
    /// The seeds of the confirmation run.
    pub confirmation_seeds: Vec<u64>,
    /// Mean relative error |y − ŷ|/ŷ of the confirmation on the fitted readings (−).
    pub fit_error: f64,
    /// The same on the readings not fitted (predicted), NaN when all were fitted (−).
    pub prediction_error: f64,
    /// The parameter set carried to another particle size, when the study asks for it.
    pub scaling: Option<ScalingResult>,
}

/// The scaled set of a study (`[scaling]` of the study file).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct ScalingResult {
    /// The size factor s = new mean radius / calibrated mean radius (−).
    pub factor: f64,
    /// Every free parameter and the rule applied to it.
    pub parameters: Vec<ScaledParameter>,
}

/// The 95 % quantile of the χ² distribution with `k` degrees of freedom (k = 1 … 10; beyond,
/// the Wilson–Hilferty approximation), the Δχ² of a joint 95 % confidence region of k
/// parameters.
pub fn chi2_95(k: usize) -> f64 {
    const T: [f64; 10] = [3.841, 5.991, 7.815, 9.488, 11.070, 12.592, 14.067, 15.507, 16.919, 18.307];
    match k {
        0 => 0.0,
        1..=10 => T[k - 1],
        _ => {
            let k = k as f64;
            let z = 1.6449;
            k * (1.0 - 2.0 / (9.0 * k) + z * (2.0 / (9.0 * k)).sqrt()).powi(3)
        }
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::chi2_95;

    #[test]
    fn chi2_quantiles_match_the_tables() {
        assert_eq!(chi2_95(2), 5.991);
        // Wilson–Hilferty at k = 11 against the table value 19.675
        assert!((chi2_95(11) - 19.675).abs() < 0.05, "{}", chi2_95(11));
    }
}
