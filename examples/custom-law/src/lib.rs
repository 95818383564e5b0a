//! # dem-custom-law
//!
//! An example plugin crate: it defines and registers a new contact law, with a per-contact
//! history of its own, **without touching `dem-core` or `dem-contact`**. It shows every piece a
//! law author writes (the guide is `docs/plugins.md`):
//!
//! 1. a scenario configuration ([`CustomHystereticLinearConfig`], `serde` with
//!    `deny_unknown_fields`) and its registration with [`dem_core::plugin!`]: the scenario name
//!    (`type = "custom_hysteretic_linear"`), the summary and the parameter docs (units,
//!    defaults, an example value for each required key) are written once; the macro emits the
//!    `typetag` implementation of [`ContactLawConfig`](dem_core::ContactLawConfig) around
//!    `validate` and `build` and the [`DESCRIPTOR`] listed by `dem_core::law::registered()`
//!    (and `dem models`) — this crate needs no `typetag` dependency;
//! 2. a runtime law ([`CustomHystereticLinear`]) implementing [`PairLaw`] with a `#[repr(C)]`
//!    `Pod` history struct ([`MaxOverlapHistory`], a whole number of `f64`s: checked at
//!    compile time), wrapped in [`LawAdapter`] so that the core's per-contact loop is
//!    monomorphic; its runtime name is `DESCRIPTOR.name`;
//! 3. a [`link`] function that a binary calls so that the linker keeps the registrations.
//!
//! The law is a linear spring with a maximum-overlap memory (Walton & Braun 1986 without
//! adhesion): loading F = k_load δ while δ ≥ δmax; unloading and reloading
//! F = max(k_unload (δ − δ₀), 0) with δ₀ = (1 − k_load/k_unload) δmax. Forces in N, positive
//! repulsive; no tangential force. The history is reset at separation.

use dem_core::law::{ContactModel, LawAdapter, PairLaw, ParamDoc};
use dem_core::{Contact, ContactForce, Material, Vec3};
use serde::{Deserialize, Serialize};

/// Scenario configuration of `type = "custom_hysteretic_linear"`.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct CustomHystereticLinearConfig {
    /// Loading stiffness k_load (N/m), > 0.
    pub k_load: f64,
    /// Unloading/reloading stiffness k_unload (N/m), ≥ k_load.
    pub k_unload: f64,
}

/// Call once from a binary so that the linker keeps this crate's registrations.
#[inline(never)]
pub fn link() {
    std::hint::black_box(DESCRIPTOR.name);
}

impl CustomHystereticLinearConfig {
    /// Checks the ranges; the message names the key and the allowed range.
    pub fn check(&self) -> anyhow::Result<()> {
        if !(self.k_load > 0.0 && self.k_load.is_finite()) {
            anyhow::bail!("`k_load` = {} N/m; allowed: a finite value > 0", self.k_load);
        }
        if !(self.k_unload >= self.k_load && self.k_unload.is_finite()) {
            anyhow::bail!(
                "`k_unload` = {} N/m; allowed: a finite value ≥ k_load = {} N/m",
                self.k_unload,
                self.k_load
            );
        }
        Ok(())
    }
}

dem_core::plugin! {
    /// Descriptor of `custom_hysteretic_linear`.
    pub const DESCRIPTOR = "custom_hysteretic_linear";
    summary = "Example plugin (examples/custom-law): linear hysteretic spring with a maximum-overlap memory \
                (Walton & Braun 1986, no adhesion); stability limit from k_unload";
    params = &[
        ParamDoc::required("k_load", "N/m", "1e3", "loading stiffness > 0"),
        ParamDoc::required("k_unload", "N/m", "4e3", "unloading stiffness ≥ k_load"),
    ];
    impl ContactLawConfig for CustomHystereticLinearConfig {
        fn validate(&self) -> anyhow::Result<()> {
            self.check()
        }
        fn build(&self, _a: &Material, _b: &Material) -> anyhow::Result<Box<dyn ContactModel>> {
            self.check()?;
            Ok(Box::new(LawAdapter(CustomHystereticLinear {
                k_load: self.k_load,
                k_unload: self.k_unload,
            })))
        }
    }
}

/// Runtime law.
#[derive(Clone, Copy, Debug)]
pub struct CustomHystereticLinear {
    /// Loading stiffness (N/m).
    pub k_load: f64,
    /// Unloading stiffness (N/m).
    pub k_unload: f64,
}

/// Per-contact history: the largest overlap so far.
#[derive(Clone, Copy, Debug, Default, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
pub struct MaxOverlapHistory {
    /// δmax (m), ≥ 0.
    pub delta_max: f64,
}

impl PairLaw for CustomHystereticLinear {
    type History = MaxOverlapHistory;

    fn name(&self) -> &str {
        DESCRIPTOR.name
    }

    fn interact(&self, c: &Contact, h: &mut MaxOverlapHistory) -> ContactForce {
        if c.delta <= 0.0 {
            *h = MaxOverlapHistory::default();
            return ContactForce::default();
        }
        let normal = if c.delta >= h.delta_max {
            h.delta_max = c.delta;
            self.k_load * c.delta
        } else {
            let d0 = (1.0 - self.k_load / self.k_unload) * h.delta_max;
            (self.k_unload * (c.delta - d0)).max(0.0)
        };
        ContactForce {
            normal,
            tangential: Vec3::zeros(),
            torque: Vec3::zeros(),
        }
    }

    fn max_time_step(&self, _r_min: f64, m_min: f64) -> f64 {
        0.2 * std::f64::consts::PI * (0.5 * m_min / self.k_unload).sqrt()
    }

    fn history_names(&self) -> Vec<String> {
        vec!["delta_max".to_string()]
    }
}
