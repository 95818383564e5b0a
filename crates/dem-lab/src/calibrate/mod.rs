//! Calibration (`dem calibrate`): fitting contact parameters to a powder's measured bulk
//! readings through the virtual powder tester, with the uncertainty of the fit
//! (calibration.md).
//!
//! A **study file** ([`study`]) names the material file of the virtual test, the free
//! parameters (key paths with bounds and a linear or log scale), the measurements (flow
//! function points with their standard deviations, bulk densities, strains; each fitted or
//! only predicted), the seeds of each evaluation and the budget. The **method** ([`method`]):
//! a maximin Latin hypercube, then batches of expected-improvement proposals on a Kriging
//! surrogate (egobox), until the best objective is within the measurement noise or the budget
//! is spent; the objective is the weighted least squares of calibration.md §2
//! ([`virtual_test`]). The **study folder** is the record ([`driver`]): every evaluation's
//! parameters, readings and sweep are kept, a stopped study continues where it stopped and
//! gives the result of an uninterrupted one. The **result** ([`outcome`]) holds the best
//! point, the ranges consistent with the measurements (the acceptable set of the surrogate),
//! the sensitivity of J to each parameter, a confirmation run of the best point with fresh
//! seeds at every σc (fitted and predicted), and optionally the set carried to another
//! particle size ([`scaling`]); [`report`] writes `report.md` and its PNGs.

pub mod driver;
pub mod method;
pub mod outcome;
pub mod report;
pub mod scaling;
pub mod study;
pub mod virtual_test;

pub use driver::{run_study, Study, StudyProgress, StudyState};
pub use outcome::{Evaluation, StudyResult};
pub use study::StudyFile;
