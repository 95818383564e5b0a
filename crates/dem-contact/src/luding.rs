//! Luding (2008) linear elasto-plastic adhesive contact, contact-models.md §2.
//!
//! # Normal force (compression positive)
//!
//! With the history δmax (largest overlap, moved on the adhesive branch):
//!
//! * δ*max = k̂₂/(k̂₂ − k₁) φf 2R* (m), the overlap at which k̂₂ is reached;
//! * k₂(δmax) = k₁ + (k̂₂ − k₁) δmax/δ*max, or k̂₂ for δmax ≥ δ*max;
//! * δ₀ = (1 − k₁/k₂) δmax, the force-free overlap;
//! * F_hys − f0 = clamp(k₂(δ − δ₀), −k_c δ, k₁δ): virgin k₁δ, unload/reload k₂(δ − δ₀), adhesive
//!   −k_c δ. Beyond δ*max the contact is elastic with k̂₂ about the fixed δ₀ = φf 2R*
//!   (δmax is clamped at δ*max, and the upper clamp k₁δ no longer applies).
//!
//! `pull_off_force` is the **magnitude** |f0| ≥ 0 (N) of an optional constant attraction
//! (LAMMPS `epa_linear`); the law adds f0 = −|f0| ≤ 0 to every branch. The force is f0 at first
//! touch and 0 at separation, where the history is reset.
//!
//! # Adhesive-branch update (§2.2)
//!
//! While the contact is on the adhesive branch, δmax is moved every step so that the k₂ line
//! passes through the current point. Because k₂ depends on δmax, the **consistent** update
//! (default, `adhesive_update = "consistent"`, LIGGGHTS `hooke/hysteresis`) solves
//! k₂(δmax)(δ − δ₀(δmax)) = −k_c δ exactly: with c = (k̂₂ − k₁)/δ*max,
//! δmax = ½[δ + √(δ² + 4(k₁ + k_c)δ/c)] (clamped at δ*max). The compatibility option
//! `"constant_k2"` uses δmax ← (k₂ + k_c)/(k₂ − k₁) δ with the current k₂ (MercuryDPM, Yade,
//! LIGGGHTS `luding`), which leaves the state off the line and makes the force jump on reloading.
//!
//! # Damping, friction, rolling
//!
//! * Normal damping −2(−β)√(Sₙ m*) vₙ with Sₙ the stiffness of the active branch (k₁ on virgin
//!   loading, k₂ otherwise), as recommended for EEPA (§1.6); the damped force may be tensile.
//! * Tangential linear spring k_t = `kt_ratio`·k₁ with damping 2(−β)√(k_t m*), Coulomb limit
//!   μ N_eff with N_eff = F_hys − f0 + k_c δ ≥ 0 (Luding's adhesion-shifted limit, §2.4).
//! * Rolling: [`rolling_torque`](crate::rolling::rolling_torque) with F_N = N_eff and Sₙ.
//!
//! # Time step
//!
//! From the stiffest branch: 0.2 π √(m*/max(k̂₂, k_c)) with m* = m_min/2.

use crate::cohesive_common::{check_nonneg, check_pos, spring_limit};
use crate::damping::beta;
use crate::rolling::{rolling_torque_hist, RollingConfig};
use crate::tangential::spring_coulomb;
use dem_core::law::{ContactModel, LawAdapter, PairLaw, ParamDoc};
use dem_core::material::Material;
use dem_core::{Contact, ContactForce, Vec3};
use serde::{Deserialize, Serialize};

/// How δmax is moved on the adhesive branch.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum AdhesiveUpdate {
    /// Exact solution of k₂(δmax)(δ − δ₀(δmax)) = −k_c δ (no force jump on reloading).
    #[default]
    Consistent,
    /// δmax ← (k₂ + k_c)/(k₂ − k₁) δ with the current k₂ (MercuryDPM/Yade compatibility).
    ConstantK2,
}

/// Scenario configuration of `type = "luding"`.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct LudingConfig {
    /// Loading stiffness k₁ (N/m), > 0.
    pub k1: f64,
    /// Maximum unloading stiffness k̂₂ (N/m), ≥ k₁.
    pub k2_max: f64,
    /// Adhesive stiffness k_c (N/m), ≥ 0.
    #[serde(default)]
    pub kc: f64,
    /// Dimensionless plastic-overlap depth φf (-), 0 ≤ φf ≤ 1.
    pub phi_f: f64,
    /// Magnitude |f0| (N) ≥ 0 of an optional constant pull-off force; f0 = −|f0| is added.
    #[serde(default)]
    pub pull_off_force: f64,
    /// Adhesive-branch update: consistent (default) or constant_k2.
    #[serde(default)]
    pub adhesive_update: AdhesiveUpdate,
    /// Coefficient of restitution e (-) of the viscous damping, 0 ≤ e ≤ 1.
    pub restitution: f64,
    /// Sliding friction coefficient μ (-), ≥ 0.
    #[serde(default)]
    pub friction: f64,
    /// Tangential-to-loading stiffness ratio k_t/k₁ (-), ≥ 0; default 2/7.
    #[serde(default = "default_kt_ratio")]
    pub kt_ratio: f64,
    /// Rolling resistance (limited by N_eff).
    #[serde(default)]
    pub rolling: RollingConfig,
}

fn default_kt_ratio() -> f64 {
    2.0 / 7.0
}

impl LudingConfig {
    /// Checks every range; the message names the key and the allowed range.
    pub fn check(&self) -> anyhow::Result<()> {
        check_pos("k1", self.k1, "N/m")?;
        if !(self.k2_max >= self.k1 && self.k2_max.is_finite()) {
            anyhow::bail!("`k2_max` = {} N/m; allowed: a finite k2_max ≥ k1 = {} N/m", self.k2_max, self.k1);
        }
        check_nonneg("kc", self.kc, "N/m")?;
        crate::check_range("phi_f", self.phi_f, 0.0, 1.0, "-")?;
        check_nonneg("pull_off_force", self.pull_off_force, "N")?;
        crate::check_range("restitution", self.restitution, 0.0, 1.0, "-")?;
        crate::check_range("friction", self.friction, 0.0, 100.0, "-")?;
        crate::check_range("kt_ratio", self.kt_ratio, 0.0, 10.0, "-")?;
        self.rolling.validate()
    }

    /// Runtime law (materials are not used: the stiffnesses are given).
    pub fn law(&self) -> anyhow::Result<Luding> {
        self.check()?;
        Ok(Luding {
            k1: self.k1,
            k2_max: self.k2_max,
            kc: self.kc,
            phi_f: self.phi_f,
            f0: -self.pull_off_force,
            update: self.adhesive_update,
            damping: -2.0 * beta(self.restitution),
            friction: self.friction,
            kt: self.kt_ratio * self.k1,
            rolling: self.rolling,
        })
    }
}

dem_core::plugin! {
    /// Descriptor of `luding`.
    pub const DESCRIPTOR = "luding";
    summary = "Luding (2008) linear elasto-plastic adhesive contact: k1 loading, history-dependent k2 up to k̂2, \
                adhesive branch −kc δ with the consistent adhesive update, optional f0; friction and rolling limited \
                by the adhesion-shifted force; stability limit from k̂2";
    params = &[
        ParamDoc::required("k1", "N/m", "1e4", "loading stiffness k1 > 0"),
        ParamDoc::required("k2_max", "N/m", "5e4", "maximum unloading stiffness k̂2 ≥ k1"),
        ParamDoc::optional("kc", "N/m", "0", "adhesive stiffness kc ≥ 0"),
        ParamDoc::required("phi_f", "-", "0.05", "plastic-overlap depth φf, 0 ≤ φf ≤ 1 (δ*max = k̂2/(k̂2−k1) φf 2R*)"),
        ParamDoc::optional("pull_off_force", "N", "0", "magnitude |f0| ≥ 0 of a constant pull-off force; the law adds f0 = −|f0|"),
        ParamDoc::optional("adhesive_update", "-", "\"consistent\"", "\"consistent\" (quadratic, no jump) | \"constant_k2\" (MercuryDPM/Yade)"),
        ParamDoc::required("restitution", "-", "0.5", "coefficient of restitution e of the viscous damping, 0 ≤ e ≤ 1"),
        ParamDoc::optional("friction", "-", "0", "sliding friction μ ≥ 0; limit μ (F_hys − f0 + kc δ)"),
        ParamDoc::optional("kt_ratio", "-", "0.285714", "k_t / k1 ≥ 0"),
        ParamDoc::optional("rolling", "-", "{ model = \"none\" }", "rolling resistance limited by N_eff: none | constant { mu_r } | epsd { mu_r, eta_r = 0.3 }"),
    ];
    impl ContactLawConfig for LudingConfig {
        fn validate(&self) -> anyhow::Result<()> {
            self.check()
        }
        fn build(&self, _a: &Material, _b: &Material) -> anyhow::Result<Box<dyn ContactModel>> {
            Ok(Box::new(LawAdapter(self.law()?)))
        }
    }
}

/// Runtime Luding law.
#[derive(Clone, Debug)]
pub struct Luding {
    /// Loading stiffness k₁ (N/m).
    pub k1: f64,
    /// Maximum unloading stiffness k̂₂ (N/m).
    pub k2_max: f64,
    /// Adhesive stiffness k_c (N/m).
    pub kc: f64,
    /// Plastic-overlap depth φf (-).
    pub phi_f: f64,
    /// Constant pull-off force f0 (N), ≤ 0.
    pub f0: f64,
    /// Adhesive-branch update rule.
    pub update: AdhesiveUpdate,
    /// Damping factor 2(−β) (-); γ = factor·√(S m*).
    pub damping: f64,
    /// Sliding friction μ (-).
    pub friction: f64,
    /// Tangential stiffness k_t (N/m).
    pub kt: f64,
    /// Rolling resistance.
    pub rolling: RollingConfig,
}

/// History of a Luding contact (reset at separation).
#[derive(Clone, Copy, Debug, Default, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
pub struct LudingHistory {
    /// δmax (m): largest overlap, moved on the adhesive branch, ≤ δ*max.
    pub delta_max: f64,
    /// Tangential spring displacement ξ (m).
    pub xi: [f64; 3],
    /// EPSD rolling spring torque (N·m).
    pub m_roll: [f64; 3],
}

/// The normal part of one Luding step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LudingNormal {
    /// Hysteretic normal force F_hys (N), f0 included, no damping; positive repulsive.
    pub f_hys: f64,
    /// Stiffness of the active branch (N/m).
    pub s_n: f64,
    /// N_eff = F_hys − f0 + k_c δ (N), ≥ 0.
    pub n_eff: f64,
}

impl Luding {
    /// δ*max (m) for the effective radius `rstar` (m).
    #[inline(always)]
    pub fn delta_star(&self, rstar: f64) -> f64 {
        if self.k2_max > self.k1 {
            self.k2_max / (self.k2_max - self.k1) * self.phi_f * 2.0 * rstar
        } else {
            f64::INFINITY
        }
    }

    /// k₂ (N/m) after the history δmax (m), for δ*max = `dstar` (m).
    #[inline(always)]
    pub fn k2_of(&self, dmax: f64, dstar: f64) -> f64 {
        if dmax >= dstar {
            self.k2_max
        } else {
            self.k1 + (self.k2_max - self.k1) * dmax / dstar
        }
    }

    /// Normal part of one step; updates δmax.
    #[inline(always)]
    pub fn normal(&self, c: &Contact, h: &mut LudingHistory) -> LudingNormal {
        let d = c.delta;
        let dstar = self.delta_star(c.rstar);
        let k2 = self.k2_of(h.delta_max, dstar);
        let d0 = (1.0 - self.k1 / k2) * h.delta_max;
        let f2 = k2 * (d - d0);
        let (f_el, s);
        if f2 >= self.k1 * d {
            // virgin loading (or elastic k̂₂ beyond δ*max)
            h.delta_max = d.min(dstar);
            if d <= dstar {
                f_el = self.k1 * d;
                s = self.k1;
            } else {
                let d0s = (1.0 - self.k1 / self.k2_max) * h.delta_max;
                f_el = self.k2_max * (d - d0s);
                s = self.k2_max;
            }
        } else if f2 > -self.kc * d {
            f_el = f2;
            s = k2;
        } else {
            f_el = -self.kc * d;
            s = k2;
            // move δmax so that the k₂ line passes through (δ, −k_c δ)
            let new = match self.update {
                AdhesiveUpdate::Consistent if dstar.is_finite() && dstar > 0.0 => {
                    let cc = (self.k2_max - self.k1) / dstar;
                    0.5 * (d + (d * d + 4.0 * (self.k1 + self.kc) * d / cc).sqrt())
                }
                _ if k2 > self.k1 => (k2 + self.kc) / (k2 - self.k1) * d,
                _ => h.delta_max,
            };
            h.delta_max = new.min(dstar);
        }
        LudingNormal {
            f_hys: self.f0 + f_el,
            s_n: s,
            n_eff: (f_el + self.kc * d).max(0.0),
        }
    }
}

impl PairLaw for Luding {
    type History = LudingHistory;

    fn name(&self) -> &str {
        DESCRIPTOR.name
    }

    #[inline(always)]
    fn interact(&self, c: &Contact, h: &mut LudingHistory) -> ContactForce {
        if c.delta <= 0.0 {
            *h = LudingHistory::default();
            return ContactForce::default();
        }
        let nf = self.normal(c, h);
        let f_n = nf.f_hys - self.damping * (nf.s_n * c.mstar).sqrt() * c.vn;
        let ct = self.damping * (self.kt * c.mstar).sqrt();
        let mut xi = Vec3::from(h.xi);
        let ft = spring_coulomb(&mut xi, &c.n, self.kt, ct, &c.vt, c.dt, self.friction * nf.n_eff);
        h.xi = xi.into();
        let torque = rolling_torque_hist(&self.rolling, c, nf.n_eff, nf.s_n, &mut h.m_roll);
        ContactForce {
            normal: f_n,
            tangential: ft,
            torque,
        }
    }

    fn max_time_step(&self, _r_min: f64, m_min: f64) -> f64 {
        spring_limit(0.5 * m_min, self.k2_max.max(self.kc))
    }

    fn history_names(&self) -> Vec<String> {
        ["delta_max", "xi_x", "xi_y", "xi_z", "m_roll_x", "m_roll_y", "m_roll_z"]
            .map(String::from)
            .to_vec()
    }
}
