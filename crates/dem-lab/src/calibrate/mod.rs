//! Calibration (`dem calibrate`): fitting contact or bond parameters to measured bulk
//! readings through a virtual test, with the uncertainty of the fit (calibration.md): the
//! powder tester for a powder's flow function, or the bonded-concrete cylinder and Brazilian
//! disc for a concrete's UCS, σt, E and ν ([`virtual_concrete`]).
//!
//! A **study file** ([`study`]) names the virtual test and its material file, the free
//! parameters (key paths with bounds and a linear or log scale), the measurements (flow
//! function points with their standard deviations, bulk densities, strains; or the concrete's
//! strengths and elastic constants; each fitted or only predicted), the seeds of each
//! evaluation and the budget. The **method** ([`method`]):
//! a maximin Latin hypercube, then batches of expected-improvement proposals on a Kriging
//! surrogate (egobox), until the best objective is within the measurement noise or the budget
//! is spent; the objective is the weighted least squares of calibration.md §2
//! ([`virtual_test`]). The **study folder** is the record ([`driver`]): every evaluation's
//! parameters, readings and sweep are kept, a stopped study continues where it stopped and
//! gives the result of an uninterrupted one. The **result** ([`outcome`]) holds the best
//! point, the ranges consistent with the measurements (the acceptable set of the surrogate),
//! the sensitivity of J to each parameter, a confirmation run of the best point with fresh
//! seeds for every reading (fitted and predicted), and optionally the set carried to another
//! particle size ([`scaling`]); [`report`] writes `report.md` and its PNGs.

pub mod driver;
pub mod method;
pub mod outcome;
pub mod report;
pub mod scaling;
pub mod study;
pub mod virtual_concrete;
pub mod virtual_test;

pub use driver::{run_study, Study, StudyProgress, StudyState};
pub use outcome::{Evaluation, StudyResult};
pub use study::StudyFile;
