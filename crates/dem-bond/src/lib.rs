//! # dem-bond
//!
//! Bond models for `dem-core` (bond-model.md). Registered models (scenario `type`):
//! `timoshenko`, the Timoshenko-beam bond of Brown, Chen & Ooi (2014) in an exactly objective,
//! total co-rotational form.
//!
//! * [`timoshenko`]: section, the 12×12 local stiffness ([`stiffness_matrix`]) and the model;
//! * [`runtime`]: bonds as arrays (with per-bond history), creation, failure (a pluggable
//!   [`FailureRule`](dem_core::FailureRule)), checkpoints, break events and the force hook
//!   ([`attach`]);
//! * [`strength`]: per-bond strength distributions, reproducible for any thread count, and the
//!   default failure rule ([`Strengths`]);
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
pub use runtime::{attach, bond_hook, BondHook, BondSet, BreakEvent, Creation, Criterion, FailureMode, Strengths};
pub use strength::Strength;
pub use timoshenko::{stiffness_matrix, Coefficients, Section, TimoshenkoBond};
pub use vtu::{bonds_vtu, write_bonds_vtu, VtuEncoding};

/// Handle of the Timoshenko bond hook in a simulation, as returned by
/// [`TimoshenkoBondConfig::attach_to`]: `sim.hook(id)?.bonds()`.
pub type TimoshenkoBonds = dem_core::HookId<BondHook<TimoshenkoBond>>;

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
