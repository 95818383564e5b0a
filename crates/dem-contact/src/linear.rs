//! Linear spring-dashpot (contact-models.md §3.2): F_n = k_n δ − γ_n v_n with
//! γ_n = 2√(m* k_n)(−ln e)/√(π² + ln² e), tangential spring k_t = κ k_n (κ = 2/7 by default,
//! equal normal and tangential periods for solid spheres) with the same damping form, Coulomb
//! limit μ k_n δ (the elastic normal force, as for Hertz-Mindlin) with reset on slip, optional
//! rolling resistance.

use crate::damping::{beta, linear_coefficient};
use crate::rolling::{rolling_torque_hist, RollingConfig};
use crate::tangential::spring_coulomb;
use dem_core::law::{ContactModel, LawAdapter, PairLaw, ParamDoc};
use dem_core::material::Material;
use dem_core::{Contact, ContactForce, Vec3};
use serde::{Deserialize, Serialize};

/// Scenario configuration of `type = "linear"`.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct LinearConfig {
    /// Normal stiffness k_n (N/m), > 0.
    pub kn: f64,
    /// Tangential-to-normal stiffness ratio κ = k_t/k_n (-), default 2/7.
    #[serde(default = "default_kt_ratio")]
    pub kt_ratio: f64,
    /// Coefficient of restitution e (-), 0 ≤ e ≤ 1.
    pub restitution: f64,
    /// Sliding friction coefficient μ (-), ≥ 0.
    #[serde(default)]
    pub friction: f64,
    /// Rolling resistance.
    #[serde(default)]
    pub rolling: RollingConfig,
}

fn default_kt_ratio() -> f64 {
    2.0 / 7.0
}

impl LinearConfig {
    /// Checks ranges.
    pub fn check(&self) -> anyhow::Result<()> {
        if !(self.kn > 0.0 && self.kn.is_finite()) {
            anyhow::bail!("`kn` = {} N/m; allowed: a finite value > 0", self.kn);
        }
        crate::check_range("kt_ratio", self.kt_ratio, 0.0, 10.0, "-")?;
        crate::check_range("restitution", self.restitution, 0.0, 1.0, "-")?;
        crate::check_range("friction", self.friction, 0.0, 100.0, "-")?;
        self.rolling.validate()
    }
}

dem_core::plugin! {
    /// Descriptor of `linear`.
    pub const DESCRIPTOR = "linear";
    summary = "Linear spring-dashpot with tangential spring and Coulomb limit; damping from e (exact for the \
                unclipped force); stability limit: one fifth of the undamped contact duration π√(m*/k_n)";
    params = &[
        ParamDoc::required("kn", "N/m", "1e5", "normal stiffness k_n > 0"),
        ParamDoc::optional("kt_ratio", "-", "0.285714", "k_t / k_n, ≥ 0 (2/7 gives equal periods)"),
        ParamDoc::required("restitution", "-", "0.5", "coefficient of restitution e, 0 ≤ e ≤ 1"),
        ParamDoc::optional("friction", "-", "0", "sliding friction coefficient μ ≥ 0"),
        ParamDoc::optional("rolling", "-", "{ model = \"none\" }", "rolling resistance: none | constant { mu_r } | epsd { mu_r, eta_r = 0.3 }"),
    ];
    impl ContactLawConfig for LinearConfig {
        fn validate(&self) -> anyhow::Result<()> {
            self.check()
        }
        fn build(&self, _a: &Material, _b: &Material) -> anyhow::Result<Box<dyn ContactModel>> {
            self.check()?;
            Ok(Box::new(LawAdapter(LinearSpringDashpot {
                kn: self.kn,
                kt: self.kn * self.kt_ratio,
                beta: beta(self.restitution),
                friction: self.friction,
                rolling: self.rolling,
            })))
        }
    }
}

/// Runtime linear spring-dashpot law.
#[derive(Clone, Debug)]
pub struct LinearSpringDashpot {
    /// Normal stiffness (N/m).
    pub kn: f64,
    /// Tangential stiffness (N/m).
    pub kt: f64,
    /// β from the restitution.
    pub beta: f64,
    /// Sliding friction.
    pub friction: f64,
    /// Rolling resistance.
    pub rolling: RollingConfig,
}

/// History of a linear contact: tangential spring (m) and EPSD rolling torque (N·m).
pub type LinearHistory = crate::hertz_mindlin::HertzMindlinHistory;

impl PairLaw for LinearSpringDashpot {
    type History = LinearHistory;

    fn name(&self) -> &str {
        DESCRIPTOR.name
    }

    #[inline(always)]
    fn interact(&self, c: &Contact, h: &mut LinearHistory) -> ContactForce {
        if c.delta <= 0.0 {
            *h = LinearHistory::default();
            return ContactForce::default();
        }
        let f_el = self.kn * c.delta;
        let f_n = f_el - linear_coefficient(self.beta, self.kn, c.mstar) * c.vn;
        let ct = linear_coefficient(self.beta, self.kt, c.mstar);
        let mut xi = Vec3::from(h.xi);
        let ft = spring_coulomb(&mut xi, &c.n, self.kt, ct, &c.vt, c.dt, self.friction * f_el);
        h.xi = xi.into();
        let torque = rolling_torque_hist(&self.rolling, c, f_el, self.kn, &mut h.m_roll);
        ContactForce {
            normal: f_n,
            tangential: ft,
            torque,
        }
    }

    fn max_time_step(&self, _r_min: f64, m_min: f64) -> f64 {
        // Two of the smallest particles: m* = m_min / 2.
        std::f64::consts::PI * (0.5 * m_min / self.kn).sqrt() / 5.0
    }

    fn history_names(&self) -> Vec<String> {
        ["xi_x", "xi_y", "xi_z", "m_roll_x", "m_roll_y", "m_roll_z"]
            .map(String::from)
            .to_vec()
    }
}
