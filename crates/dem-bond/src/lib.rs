//! # dem-bond
//!
//! Bond models for `dem-core` (bond-model.md). Registered models (scenario `type`):
//! `timoshenko`, the Timoshenko-beam bond of Brown, Chen & Ooi (2014) in an exactly objective,
//! total co-rotational form.
//!
//! * [`timoshenko`]: section, the 12×12 local stiffness ([`stiffness_matrix`]) and the model;
//! * [`runtime`]: bonds as arrays, creation, failure and the force hook ([`attach`]);
//! * [`strength`]: per-bond strength distributions, reproducible for any thread count;
//! * [`config`]: the scenario configuration and its descriptor;
//! * [`damping`]: Cundall local damping for quasi-static runs;
//! * [`vtu`]: the bonds, intact and broken, as VTK line cells (crack maps) and PVD series.

pub mod config;
pub mod damping;
pub mod runtime;
pub mod strength;
pub mod timoshenko;
pub mod vtu;

pub use config::TimoshenkoBondConfig;
pub use damping::LocalDamping;
pub use runtime::{attach, lock, BondHook, BondSet, Bonds, BreakEvent, Creation, Criterion, FailureMode, Strengths};
pub use strength::Strength;
pub use timoshenko::{stiffness_matrix, Coefficients, Section, TimoshenkoBond};
pub use vtu::{bonds_vtu, write_bonds_vtu, VtuEncoding};

/// Call once from a binary so the linker keeps this crate's bond-model registrations.
#[inline(never)]
pub fn link() {
    std::hint::black_box(config::DESCRIPTOR.name);
}

/// Checks that `x` lies in `[lo, hi]`; the message names the key and the range.
pub(crate) fn check_range(key: &str, x: f64, lo: f64, hi: f64, unit: &str) -> anyhow::Result<()> {
    if !(x >= lo && x <= hi) {
        let fmt = |v: f64| {
            if v == f64::MAX {
                "∞".to_string()
            } else if v == f64::MIN_POSITIVE {
                "0 (exclusive)".to_string()
            } else {
                format!("{v}")
            }
        };
        anyhow::bail!("`{key}` = {x} {unit}; allowed: {} ≤ {key} ≤ {}", fmt(lo), fmt(hi));
    }
    Ok(())
}
