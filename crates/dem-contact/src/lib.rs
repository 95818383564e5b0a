//! # dem-contact
//!
//! Contact laws for `dem-core`, built from composable parts as in MercuryDPM: a normal part
//! (Hertz, linear), a damping part (from the coefficient of restitution), a tangential part
//! (Mindlin or linear spring with the Coulomb limit and reset on slip) and a rolling part
//! (none, constant torque "type A", elastic-plastic spring-dashpot "type C").
//!
//! Sign conventions: the normal points from j to i; a scalar normal force is positive when
//! repulsive. SI units everywhere.
//!
//! Registered laws (scenario `type`): `hertz_mindlin`, `linear`, and the cohesive laws `eepa`,
//! `luding`, `jkr`, `dmt`.

pub mod cohesive_common;
pub mod damping;
pub mod dmt;
pub mod eepa;
pub mod hertz_mindlin;
pub mod jkr;
pub mod linear;
pub mod luding;
pub mod rolling;
pub mod tangential;

pub use dmt::{Dmt, DmtConfig};
pub use eepa::{Eepa, EepaConfig};
pub use hertz_mindlin::{HertzMindlin, HertzMindlinConfig};
pub use jkr::{Jkr, JkrConfig};
pub use linear::{LinearConfig, LinearSpringDashpot};
pub use luding::{Luding, LudingConfig};
pub use rolling::RollingConfig;
pub use tangential::TangentialHistory;

/// Call once from a binary so the linker keeps this crate's law registrations.
#[inline(never)]
pub fn link() {
    std::hint::black_box(hertz_mindlin::DESCRIPTOR.name);
    std::hint::black_box(linear::DESCRIPTOR.name);
    std::hint::black_box(eepa::DESCRIPTOR.name);
    std::hint::black_box(luding::DESCRIPTOR.name);
    std::hint::black_box(jkr::DESCRIPTOR.name);
    std::hint::black_box(dmt::DESCRIPTOR.name);
}

/// Checks that `x` lies in `[lo, hi]`; the message names the key and the range.
pub(crate) fn check_range(key: &str, x: f64, lo: f64, hi: f64, unit: &str) -> anyhow::Result<()> {
    if !(x >= lo && x <= hi) {
        anyhow::bail!("`{key}` = {x} {unit}; allowed: {lo} ≤ {key} ≤ {hi}");
    }
    Ok(())
}
