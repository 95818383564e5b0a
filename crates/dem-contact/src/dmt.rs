//! Derjaguin-Muller-Toporov adhesive elastic contact, contact-models.md §4.
//!
//! The input is the **work of adhesion** w (J/m², key `work_of_adhesion`); for two identical
//! surfaces w = 2γ with γ the surface energy of one surface (LAMMPS writes the DMT pull-off as
//! 4πγR, i.e. γ = w/2).
//!
//! * Normal (compression positive): F = 4/3 E* √R* δ^(3/2) − 2π w R* for δ > 0, 0 otherwise:
//!   the constant pull-off force 2π w R* acts from first touch to separation (no range beyond
//!   contact; F jumps from −2πwR* to 0 at δ = 0).
//! * Damping from the Hertz tangent stiffness Sₙ = 2E*√(R*δ): −2√(5/6)(−β)√(Sₙm*) vₙ.
//! * Mindlin tangential S_t = 8G*√(R*δ) with the Coulomb limit μ N_eff, N_eff = F + 2·2πwR*
//!   (the LAMMPS critical force |F + 2F_pulloff|, equal to the Hertz force plus 2πwR*). The spring
//!   history is rescaled by default ([`TangentialHistory`], as in `hertz_mindlin`: force kept on
//!   loading, scaled with S_t on unloading, S_t,old from δ_prev = δ + v_n Δt).
//! * Rolling resistance limited by N_eff. Time step: the Rayleigh time.

use crate::cohesive_common::{check_nonneg, deformable, rayleigh_limit};
use crate::damping::{beta, TWO_SQRT_5_6};
use crate::rolling::{rolling_torque_hist, RollingConfig};
use crate::tangential::{mindlin_loading_ratio, spring_coulomb_scaled, TangentialHistory};
use dem_core::law::{ContactModel, LawAdapter, PairLaw, ParamDoc};
use dem_core::material::{effective_shear, effective_youngs, Material};
use dem_core::{Contact, ContactForce, Vec3};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Scenario configuration of `type = "dmt"`. E and ν come from the materials.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct DmtConfig {
    /// Work of adhesion w (J/m²), ≥ 0 (w = 2γ for identical surfaces).
    pub work_of_adhesion: f64,
    /// Coefficient of restitution e (-), 0 ≤ e ≤ 1, of the viscous damping.
    pub restitution: f64,
    /// Sliding friction coefficient μ (-), ≥ 0.
    #[serde(default)]
    pub friction: f64,
    /// Rolling resistance (limited by N_eff).
    #[serde(default)]
    pub rolling: RollingConfig,
    /// Form of the tangential spring's history (default: energy-consistent `rescaled`).
    #[serde(default)]
    pub tangential_history: TangentialHistory,
}

impl DmtConfig {
    /// Checks every range; the message names the key and the allowed range.
    pub fn check(&self) -> anyhow::Result<()> {
        check_nonneg("work_of_adhesion", self.work_of_adhesion, "J/m^2")?;
        crate::check_range("restitution", self.restitution, 0.0, 1.0, "-")?;
        crate::check_range("friction", self.friction, 0.0, 100.0, "-")?;
        self.rolling.validate()
    }

    /// Runtime law for the material pair (a, b).
    pub fn law(&self, a: &Material, b: &Material) -> anyhow::Result<Dmt> {
        self.check()?;
        let estar = effective_youngs(a, b);
        if !(estar > 0.0 && estar.is_finite()) {
            anyhow::bail!("dmt: both materials are rigid (E* = {estar} Pa); one must have a finite youngs_modulus");
        }
        Ok(Dmt {
            estar,
            gstar: effective_shear(a, b),
            w: self.work_of_adhesion,
            damping: -beta(self.restitution) * TWO_SQRT_5_6,
            friction: self.friction,
            rolling: self.rolling,
            rayleigh_mats: deformable(a, b),
            tangential_history: self.tangential_history,
        })
    }
}

dem_core::plugin! {
    /// Descriptor of `dmt`.
    pub const DESCRIPTOR = "dmt";
    summary = "DMT adhesive elastic contact (Derjaguin, Muller & Toporov 1975): Hertz force minus the constant \
                pull-off 2π w R* (w the work of adhesion); Mindlin tangential with the LAMMPS critical force; E and ν \
                from the materials; stability limit: the Rayleigh time";
    params = &[
        ParamDoc::required("work_of_adhesion", "J/m^2", "0.05", "work of adhesion w ≥ 0 (= 2γ for identical surfaces; not the surface energy γ)"),
        ParamDoc::required("restitution", "-", "0.5", "coefficient of restitution e of the viscous damping, 0 ≤ e ≤ 1"),
        ParamDoc::optional("friction", "-", "0", "sliding friction μ ≥ 0; limit μ (F + 4π w R*)"),
        ParamDoc::optional("rolling", "-", "{ model = \"none\" }", "rolling resistance limited by N_eff: none | constant { mu_r } | epsd { mu_r, eta_r = 0.3 }"),
        ParamDoc::optional("tangential_history", "-", "\"rescaled\"", "\"rescaled\" (force kept while S_t grows, scaled with S_t while it shrinks: energy-consistent) | \"total\" (−S_t(δ) ξ)"),
    ];
    impl ContactLawConfig for DmtConfig {
        fn validate(&self) -> anyhow::Result<()> {
            self.check()
        }
        fn build(&self, a: &Material, b: &Material) -> anyhow::Result<Box<dyn ContactModel>> {
            Ok(Box::new(LawAdapter(self.law(a, b)?)))
        }
    }
}

/// DMT pull-off force magnitude 2π w R* (N) for work of adhesion `w` (J/m²) and R* (m).
pub fn dmt_pull_off_force(w: f64, rstar: f64) -> f64 {
    2.0 * PI * w * rstar
}

/// Runtime DMT law for one material pair.
#[derive(Clone, Debug)]
pub struct Dmt {
    /// Effective Young's modulus E* (Pa).
    pub estar: f64,
    /// Effective shear modulus G* (Pa).
    pub gstar: f64,
    /// Work of adhesion w (J/m²).
    pub w: f64,
    /// Damping factor 2√(5/6)(−β) (-).
    pub damping: f64,
    /// Sliding friction μ (-).
    pub friction: f64,
    /// Rolling resistance.
    pub rolling: RollingConfig,
    /// (G, ν) of the deformable materials, for the Rayleigh time.
    pub rayleigh_mats: Vec<(f64, f64)>,
    /// Tangential spring history: rescaled (default, energy-consistent) or total.
    pub tangential_history: TangentialHistory,
}

/// History of a DMT contact (reset at separation).
#[derive(Clone, Copy, Debug, Default, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
pub struct DmtHistory {
    /// Tangential spring displacement ξ (m).
    pub xi: [f64; 3],
    /// EPSD rolling spring torque (N·m).
    pub m_roll: [f64; 3],
}

impl PairLaw for Dmt {
    type History = DmtHistory;

    fn name(&self) -> &str {
        DESCRIPTOR.name
    }

    #[inline(always)]
    fn interact(&self, c: &Contact, h: &mut DmtHistory) -> ContactForce {
        if c.delta <= 0.0 {
            *h = DmtHistory::default();
            return ContactForce::default();
        }
        let sqrt_rd = (c.rstar * c.delta).sqrt();
        let sn = 2.0 * self.estar * sqrt_rd;
        let f_hertz = sn * c.delta * (2.0 / 3.0);
        let fc = 2.0 * PI * self.w * c.rstar;
        let f = f_hertz - fc;
        let f_n = f - self.damping * (sn * c.mstar).sqrt() * c.vn;
        let n_eff = f_hertz + fc;
        let st = 8.0 * self.gstar * sqrt_rd;
        let ct = self.damping * (st * c.mstar).sqrt();
        let mut xi = Vec3::from(h.xi);
        let (num, den) = match self.tangential_history {
            TangentialHistory::Rescaled => mindlin_loading_ratio(c.delta, c.vn, c.dt),
            TangentialHistory::Total => (1.0, 1.0),
        };
        let ft = spring_coulomb_scaled(&mut xi, &c.n, st, ct, &c.vt, c.dt, self.friction * n_eff, num, den);
        h.xi = xi.into();
        let torque = rolling_torque_hist(&self.rolling, c, n_eff, sn, &mut h.m_roll);
        ContactForce {
            normal: f_n,
            tangential: ft,
            torque,
        }
    }

    fn max_time_step(&self, r_min: f64, m_min: f64) -> f64 {
        rayleigh_limit(&self.rayleigh_mats, r_min, m_min)
    }

    fn history_names(&self) -> Vec<String> {
        ["xi_x", "xi_y", "xi_z", "m_roll_x", "m_roll_y", "m_roll_z"]
            .map(String::from)
            .to_vec()
    }
}
