//! Hertz-Mindlin (no-slip), EDEM/LIGGGHTS form (contact-models.md §3.1).
//!
//! * Normal: F = 4/3 E* √R* δ^{3/2}, tangent stiffness S_n = 2 E* √(R* δ).
//! * Damping: F_d = −2√(5/6) β √(S_n m*) v_n, the tensile part of the damped force kept (so the
//!   restitution equals the input `e`, Chung & Ooi Test 3).
//! * Tangential: Mindlin spring S_t = 8 G* √(R* δ), damping −2√(5/6) β √(S_t m*) v_t, Coulomb
//!   limit μ F_el on the elastic (Hertz) normal force, with reset on slip. The spring history is
//!   rescaled by default ([`TangentialHistory::Rescaled`]: the elastic force is kept while δ
//!   grows and scales with S_t while δ shrinks; S_t,old/S_t = √(δ_prev/δ) with the previous
//!   overlap δ_prev = δ + v_n Δt, so the 24-byte history stays); `tangential_history = "total"`
//!   gives the accumulated-displacement form F_t = −S_t(δ) ξ of EDEM/LIGGGHTS, which creates
//!   energy on closed no-slip loops. Radius growth changes δ without a normal velocity, which the
//!   rescaled form does not see: the dense packing of the concrete specimen keeps the total form
//!   (see [`crate::tangential`]).
//! * Rolling: none, constant torque or EPSD ([`RollingConfig`]), limited by the elastic normal force.

mod batch;

use crate::damping::{beta, hertz_coefficient};
use crate::rolling::{rolling_torque_hist, RollingConfig};
use crate::tangential::{mindlin_loading_ratio, spring_coulomb_scaled, TangentialHistory};
use dem_core::law::{Contact4, ContactForce4, ContactModel, LawAdapter, PairLaw, ParamDoc};
use dem_core::material::{effective_shear, effective_youngs, Material};
use dem_core::{Contact, ContactForce, Vec3};
use serde::{Deserialize, Serialize};

/// Scenario configuration of `type = "hertz_mindlin"`. E and ν come from the two materials.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct HertzMindlinConfig {
    /// Coefficient of restitution e (-), 0 ≤ e ≤ 1.
    pub restitution: f64,
    /// Sliding friction coefficient μ (-), ≥ 0.
    #[serde(default)]
    pub friction: f64,
    /// Rolling resistance.
    #[serde(default)]
    pub rolling: RollingConfig,
    /// Form of the tangential spring's history (default: energy-consistent `rescaled`).
    #[serde(default)]
    pub tangential_history: TangentialHistory,
}

impl HertzMindlinConfig {
    /// Checks ranges (e in [0, 1], μ ≥ 0, rolling parameters).
    pub fn check(&self) -> anyhow::Result<()> {
        crate::check_range("restitution", self.restitution, 0.0, 1.0, "-")?;
        crate::check_range("friction", self.friction, 0.0, 100.0, "-")?;
        self.rolling.validate()
    }

    /// Runtime law for the material pair (a, b).
    pub fn law(&self, a: &Material, b: &Material) -> anyhow::Result<HertzMindlin> {
        self.check()?;
        let estar = effective_youngs(a, b);
        let gstar = effective_shear(a, b);
        if !(estar > 0.0 && estar.is_finite()) {
            anyhow::bail!("hertz_mindlin: both materials are rigid (E* = {estar}); one must have a finite youngs_modulus");
        }
        let mats: Vec<(f64, f64)> = [a, b]
            .iter()
            .filter(|m| m.youngs_modulus.is_finite())
            .map(|m| (m.shear_modulus(), m.poisson_ratio))
            .collect();
        Ok(HertzMindlin {
            estar,
            gstar,
            beta: beta(self.restitution),
            friction: self.friction,
            rolling: self.rolling,
            rayleigh_mats: mats,
            ct_over_cn: (4.0 * gstar / estar).sqrt(),
            tangential_history: self.tangential_history,
        })
    }
}

dem_core::plugin! {
    /// Descriptor of `hertz_mindlin`.
    pub const DESCRIPTOR = "hertz_mindlin";
    summary = "Hertz normal force with Mindlin no-slip tangential spring (EDEM/LIGGGHTS form) whose force is kept \
                on loading and rescaled with the stiffness on unloading (energy-consistent, Thornton / LAMMPS \
                mindlin/rescale); damping from e; E and ν from the materials; stability limit: the Rayleigh time of \
                the smallest particle";
    params = &[
        ParamDoc::required("restitution", "-", "0.5", "coefficient of restitution e, 0 ≤ e ≤ 1"),
        ParamDoc::optional("friction", "-", "0", "sliding friction coefficient μ ≥ 0"),
        ParamDoc::optional("rolling", "-", "{ model = \"none\" }", "rolling resistance: none | constant { mu_r } | epsd { mu_r, eta_r = 0.3 }"),
        ParamDoc::optional("tangential_history", "-", "\"rescaled\"", "\"rescaled\" (force kept while S_t grows, scaled with S_t while it shrinks: energy-consistent) | \"total\" (−S_t(δ) ξ)"),
    ];
    impl ContactLawConfig for HertzMindlinConfig {
        fn validate(&self) -> anyhow::Result<()> {
            self.check()
        }
        fn build(&self, a: &Material, b: &Material) -> anyhow::Result<Box<dyn ContactModel>> {
            let law = self.law(a, b)?;
            // Without rolling resistance the rolling spring is never used: the 24-byte history
            // of `HertzMindlinSliding` halves the history memory and its traffic per step.
            Ok(if matches!(law.rolling, RollingConfig::None) {
                Box::new(LawAdapter(HertzMindlinSliding(law)))
            } else {
                Box::new(LawAdapter(law))
            })
        }
    }
}

/// Runtime Hertz-Mindlin law for one material pair.
#[derive(Clone, Debug)]
pub struct HertzMindlin {
    /// Effective Young's modulus E* (Pa).
    pub estar: f64,
    /// Effective shear modulus G* (Pa).
    pub gstar: f64,
    /// β from the restitution (negative).
    pub beta: f64,
    /// Sliding friction μ.
    pub friction: f64,
    /// Rolling resistance.
    pub rolling: RollingConfig,
    /// (G, ν) of the deformable materials, for the Rayleigh time.
    pub rayleigh_mats: Vec<(f64, f64)>,
    /// √(4G*/E*) = c_t/c_n, precomputed.
    pub ct_over_cn: f64,
    /// Tangential spring history: rescaled (default, energy-consistent) or total.
    pub tangential_history: TangentialHistory,
}

/// History of a Hertz-Mindlin contact.
#[derive(Clone, Copy, Debug, Default, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
pub struct HertzMindlinHistory {
    /// Tangential spring displacement ξ (m).
    pub xi: [f64; 3],
    /// EPSD rolling spring torque (N·m).
    pub m_roll: [f64; 3],
}

/// Hertz normal force 4/3 E* √R* δ^{3/2} (N).
#[inline(always)]
pub fn hertz_force(estar: f64, rstar: f64, delta: f64) -> f64 {
    4.0 / 3.0 * estar * (rstar * delta).sqrt() * delta
}

/// Hertz normal tangent stiffness S_n = 2 E* √(R* δ) (N/m).
#[inline(always)]
pub fn hertz_normal_stiffness(estar: f64, rstar: f64, delta: f64) -> f64 {
    2.0 * estar * (rstar * delta).sqrt()
}

/// Mindlin tangential stiffness S_t = 8 G* √(R* δ) (N/m).
#[inline(always)]
pub fn mindlin_stiffness(gstar: f64, rstar: f64, delta: f64) -> f64 {
    8.0 * gstar * (rstar * delta).sqrt()
}

impl HertzMindlin {
    /// Normal force (N, damping included), tangential force (N), elastic Hertz force (N) and
    /// normal tangent stiffness S_n (N/m) of a touching contact (δ > 0); updates the
    /// tangential spring `xi` (m).
    #[inline(always)]
    fn normal_and_tangential(&self, c: &Contact, xi: &mut [f64; 3]) -> (f64, Vec3, f64, f64) {
        let sqrt_rd = (c.rstar * c.delta).sqrt();
        let sn = 2.0 * self.estar * sqrt_rd;
        let f_el = sn * c.delta * (2.0 / 3.0);
        let cn = hertz_coefficient(self.beta, sn, c.mstar);
        let f_n = f_el - cn * c.vn;
        let st = 8.0 * self.gstar * sqrt_rd;
        // c_t = −2√(5/6) β √(S_t m*) = c_n √(S_t/S_n), and S_t/S_n = 4G*/E* is constant.
        let ct = cn * self.ct_over_cn;
        let mut x = Vec3::from(*xi);
        // S_t ∝ √δ: on loading keep the elastic force (ξ scaled by √(δ_prev/δ)), on unloading
        // keep ξ; the scale is fused into the spring's rotation (no extra division or root)
        let (num, den) = match self.tangential_history {
            TangentialHistory::Rescaled => mindlin_loading_ratio(c.delta, c.vn, c.dt),
            TangentialHistory::Total => (1.0, 1.0),
        };
        // Coulomb limit on the elastic normal force (contact-models.md §3.1: |F_t| ≤ μ F_n with F_n
        // the Hertz force). Since c_n depends on δ only, the damping impulse over a collision is
        // −∮c_n dδ = 0, so the friction impulse of a sliding impact is exactly μ × the normal
        // impulse (Chung & Ooi Tests 4-8); limiting on the damped force, clipped at 0, would add
        // μ × the tensile impulse of the rebound (3.3 % at e = 0.5).
        let ft = spring_coulomb_scaled(&mut x, &c.n, st, ct, &c.vt, c.dt, self.friction * f_el, num, den);
        *xi = x.into();
        (f_n, ft, f_el, sn)
    }
}

/// Hertz-Mindlin without rolling resistance: the same forces as [`HertzMindlin`] with
/// `rolling = none`, with a history of the tangential spring only (24 bytes instead of 48).
/// Built by `hertz_mindlin` when no rolling model is configured.
#[derive(Clone, Debug)]
pub struct HertzMindlinSliding(pub HertzMindlin);

/// History of a [`HertzMindlinSliding`] contact.
#[derive(Clone, Copy, Debug, Default, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
pub struct HertzMindlinSlidingHistory {
    /// Tangential spring displacement ξ (m).
    pub xi: [f64; 3],
}

impl PairLaw for HertzMindlinSliding {
    type History = HertzMindlinSlidingHistory;

    fn name(&self) -> &str {
        DESCRIPTOR.name
    }

    #[inline(always)]
    fn interact(&self, c: &Contact, h: &mut HertzMindlinSlidingHistory) -> ContactForce {
        if c.delta <= 0.0 {
            *h = HertzMindlinSlidingHistory::default();
            return ContactForce::default();
        }
        let (normal, tangential, _, _) = self.0.normal_and_tangential(c, &mut h.xi);
        ContactForce {
            normal,
            tangential,
            torque: Vec3::zeros(),
        }
    }

    const BATCHED: bool = true;

    #[inline(always)]
    fn interact4(&self, c: &Contact4, h: &mut [HertzMindlinSlidingHistory; 4]) -> ContactForce4 {
        batch::sliding4(&self.0, c, h)
    }

    fn max_time_step(&self, r_min: f64, m_min: f64) -> f64 {
        self.0.max_time_step(r_min, m_min)
    }

    fn history_names(&self) -> Vec<String> {
        ["xi_x", "xi_y", "xi_z"].map(String::from).to_vec()
    }
}

impl PairLaw for HertzMindlin {
    type History = HertzMindlinHistory;

    fn name(&self) -> &str {
        DESCRIPTOR.name
    }

    #[inline(always)]
    fn interact(&self, c: &Contact, h: &mut HertzMindlinHistory) -> ContactForce {
        if c.delta <= 0.0 {
            *h = HertzMindlinHistory::default();
            return ContactForce::default();
        }
        let (normal, tangential, f_el, sn) = self.normal_and_tangential(c, &mut h.xi);
        let torque = rolling_torque_hist(&self.rolling, c, f_el, sn, &mut h.m_roll);
        ContactForce {
            normal,
            tangential,
            torque,
        }
    }

    const BATCHED: bool = true;

    #[inline(always)]
    fn interact4(&self, c: &Contact4, h: &mut [HertzMindlinHistory; 4]) -> ContactForce4 {
        batch::rolling4(self, c, h)
    }

    fn max_time_step(&self, r_min: f64, m_min: f64) -> f64 {
        crate::cohesive_common::rayleigh_limit(&self.rayleigh_mats, r_min, m_min)
    }

    fn history_names(&self) -> Vec<String> {
        ["xi_x", "xi_y", "xi_z", "m_roll_x", "m_roll_y", "m_roll_z"]
            .map(String::from)
            .to_vec()
    }
}
