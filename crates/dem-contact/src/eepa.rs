//! Edinburgh Elasto-Plastic Adhesion model, EEPA (Thakur et al. 2014; Morrissey 2013),
//! contact-models.md §1.
//!
//! # Normal force
//!
//! With the plastic overlap δp (history), compression positive:
//!
//! F_hys − f0 = clamp(k₂(δⁿ − δpⁿ), −k_adh δˣ, k₁δⁿ)
//!
//! i.e. virgin loading k₁δⁿ, unloading/reloading along a k₂ line, and the adhesive branch
//! −k_adh δˣ. On virgin loading δpⁿ = λp δⁿ (λp = 1 − k₁/k₂, continuity at the turning point).
//!
//! # Sign of the constant pull-off force
//!
//! The scenario key `pull_off_force` is the **magnitude** |f0| ≥ 0 (N). Internally, as in the
//! specification, f0 = −`pull_off_force` ≤ 0 is added to every branch (attraction). The force is
//! f0 at first touch (δ → 0⁺) and jumps to 0 at separation (δ ≤ 0), where all history is reset.
//!
//! # History: the robust two-variable form (§1.4, §1.5)
//!
//! * `p_line` = δpⁿ of the active k₂ line (branch selection, unload/reload force);
//! * `p_hist` = max δpⁿ since the contact formed; k_adh (Δγ form) is recomputed from it only when
//!   it grows, so the adhesive curve stays fixed between virgin-loading events;
//! * reload from the adhesive branch (rule 6): when δ increases on the adhesive branch, a new k₂
//!   line is put through the current point, p_line ← δⁿ + (k_adh/k₂) δˣ. No iteration; the force
//!   is continuous (the adhesive curve is never changed while the contact sits on it).
//!
//! The LIGGGHTS-like mode in which adhesion follows the reset line is not offered.
//!
//! # Load-dependent adhesion
//!
//! Either a constant `k_adh` (Thakur 2014 form, N/m^x) or a surface energy Δγ
//! (`surface_energy`, J/m²; it enters like the JKR work of adhesion, with R* replaced by a_p):
//! Δf_adh = 3/2 π Δγ a_p, capped at ½ k₂ δpⁿ (LIGGGHTS cap, guarantees δ_min > 0),
//! δ_min = (δpⁿ − Δf_adh/k₂)^(1/n), k_adh = Δf_adh / δ_minˣ, so f_min = f0 − Δf_adh.
//! The contact radius a_p of the plastic overlap is selectable (`contact_radius`):
//! `"geometric"` (the circle where two spheres at distance Rᵢ + Rⱼ − δp intersect, written in a
//! cancellation-free form) or `"hertzian"` (a_p = √(R* δp)). **A wall is a half-space**
//! (Rⱼ → ∞): the geometric formula tends to a_p = √(2Rᵢδp − δp²), so walls get Δγ adhesion too
//! (LIGGGHTS uses Rⱼ = 0 there and loses it, §7).
//!
//! # Stiffness
//!
//! `k1` (N/mⁿ) directly, or, when absent, k₁ = 4/3 E* R*^(2−n) from the materials, per contact
//! (the Hertz prefactor for n = 3/2; dimensionally consistent for any n, as in LAMMPS; for
//! n ≠ 3/2 treat it as a calibration). k₂ from `plasticity_ratio` λp (k₂ = k₁/(1−λp)) or from
//! `k2` directly (only with `k1`; k₂ ≥ k₁).
//!
//! # Damping, friction, rolling
//!
//! * Normal damping −γₙvₙ from the tangent stiffness of the active branch (§1.6, recommended
//!   form): Sₙ = n k δ^(n−1), k = k₁ on virgin loading and k₂ otherwise (also on the adhesive
//!   branch, keeping Sₙ > 0). γₙ = 2√(5/6)(−β)√(Sₙm*), or 2(−β)√(Sₙm*) for n = 1 (exact e for a
//!   linear spring). Never from F/δ. The damped force may be tensile.
//! * Tangential: Mindlin S_t = κt 8G*√(R*δ) or linear S_t = κt n k₁ δ^(n−1) (κt = 2/7 and n = 1
//!   is Thakur's k_t = 2/7 k₁), damping of the same form as the normal one, Coulomb limit
//!   μ N_eff with N_eff = (F_hys − f0) + k_adh δˣ ≥ 0 (§1.7, the normal force measured from the
//!   adhesive limit curve, no damping), reset on slip. History `tangential_history`: `"rescaled"`
//!   (default; the elastic force is kept while S_t grows and scaled by S_t/S_t,old while it
//!   shrinks, S_t,old from the overlap of the previous step `delta_prev`, already in the history)
//!   or `"total"` (F_t = −S_t(δ) ξ on the accumulated displacement, not conservative).
//! * Rolling: [`rolling_torque`](crate::rolling::rolling_torque) with F_N = N_eff and Sₙ of the active branch (§1.8).
//!
//! # Time step
//!
//! From the stiffest branch (§8.4): 0.2 π √(m*/S_max) with m* = m_min/2, R* = r_min and
//! S_max = max(n, x)·k₂·δ_ref^(n−1) (and x k_adh δ_ref^(x−1) for a constant k_adh), with the
//! reference overlap δ_ref = `dt_reference_overlap`·r_min (only matters for n ≠ 1).

mod batch;

use crate::cohesive_common::{check_nonneg, check_pos, Power};
use crate::damping::{beta, TWO_SQRT_5_6};
use crate::rolling::{rolling_torque_hist, RollingConfig};
use crate::tangential::{rescale_spring, spring_coulomb, TangentialHistory};
use dem_core::law::{Contact4, ContactForce4, ContactModel, LawAdapter, PairLaw, ParamDoc};
use dem_core::material::{effective_shear, effective_youngs, Material};
use dem_core::{Contact, ContactForce, Vec3};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// How the contact radius a_p (m) of the plastic overlap δp is computed for the Δγ adhesion.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum ContactRadius {
    /// Radius of the intersection circle of the two spheres at centre distance Rᵢ + Rⱼ − δp
    /// (≈ √(2R*δp)); for a wall (half-space) a_p = √(2Rᵢδp − δp²). LIGGGHTS form.
    #[default]
    Geometric,
    /// Hertzian a_p = √(R* δp) (LAMMPS EPA form).
    Hertzian,
}

/// Tangential spring of the EEPA law.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum TangentialModel {
    /// Mindlin S_t = κt·8G*√(R*δ) (N/m); needs a finite G* from the materials.
    #[default]
    Mindlin,
    /// Linear in the virgin normal stiffness: S_t = κt·n k₁ δ^(n−1) (N/m); κt k₁ for n = 1.
    Linear,
}

/// Scenario configuration of `type = "eepa"` (see the module docs for every equation).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct EepaConfig {
    /// Virgin-loading stiffness k₁ (N/mⁿ), > 0. Absent: k₁ = 4/3 E* R*^(2−n) per contact.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub k1: Option<f64>,
    /// Contact plasticity ratio λp = 1 − k₁/k₂ (-), 0 ≤ λp < 1; default 0.5 when `k2` is absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub plasticity_ratio: Option<f64>,
    /// Unloading/reloading stiffness k₂ (N/mⁿ), k₂ ≥ k₁; only with `k1`, exclusive with
    /// `plasticity_ratio`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub k2: Option<f64>,
    /// Load/unload exponent n (-), 1 ≤ n ≤ 3; default 1.5.
    #[serde(default = "default_exponent")]
    pub n: f64,
    /// Adhesive-branch exponent x (-), 1 ≤ x ≤ 3; default 1.5.
    #[serde(default = "default_exponent")]
    pub x: f64,
    /// Magnitude of the constant pull-off force |f0| (N), ≥ 0; the law uses f0 = −|f0| ≤ 0
    /// (attractive) on every branch.
    #[serde(default)]
    pub pull_off_force: f64,
    /// Surface energy Δγ (J/m²), ≥ 0, setting k_adh from the plastic contact radius; exclusive
    /// with `k_adh`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub surface_energy: Option<f64>,
    /// Constant adhesive-branch stiffness k_adh (N/mˣ), ≥ 0; exclusive with `surface_energy`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub k_adh: Option<f64>,
    /// Contact radius of δp for the Δγ form: geometric (default) or hertzian.
    #[serde(default)]
    pub contact_radius: ContactRadius,
    /// Coefficient of restitution e (-), 0 ≤ e ≤ 1, of the viscous damping (the hysteresis
    /// dissipates on top of it).
    pub restitution: f64,
    /// Sliding friction coefficient μ (-), ≥ 0.
    #[serde(default)]
    pub friction: f64,
    /// Tangential spring: mindlin (default) or linear.
    #[serde(default)]
    pub tangential: TangentialModel,
    /// Tangential stiffness multiplier κt (-), ≥ 0; default 1 for mindlin, 2/7 for linear.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tangential_stiffness_multiplier: Option<f64>,
    /// Tangential spring history: rescaled (default, energy-consistent) or total.
    #[serde(default)]
    pub tangential_history: TangentialHistory,
    /// Rolling resistance (limited by N_eff).
    #[serde(default)]
    pub rolling: RollingConfig,
    /// Reference overlap δ_ref / r_min (-) for the stability limit when n ≠ 1, in (0, 1];
    /// default 0.05.
    #[serde(default = "default_ref_overlap")]
    pub dt_reference_overlap: f64,
}

fn default_exponent() -> f64 {
    1.5
}

fn default_ref_overlap() -> f64 {
    0.05
}

impl Default for EepaConfig {
    /// EDEM-like defaults: k₁ from the materials, λp = 0.5, n = x = 1.5, no adhesion, e = 1.
    fn default() -> Self {
        Self {
            k1: None,
            plasticity_ratio: None,
            k2: None,
            n: 1.5,
            x: 1.5,
            pull_off_force: 0.0,
            surface_energy: None,
            k_adh: None,
            contact_radius: ContactRadius::Geometric,
            restitution: 1.0,
            friction: 0.0,
            tangential: TangentialModel::Mindlin,
            tangential_stiffness_multiplier: None,
            tangential_history: TangentialHistory::Rescaled,
            rolling: RollingConfig::None,
            dt_reference_overlap: 0.05,
        }
    }
}

/// Where the virgin-loading stiffness comes from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum K1Source {
    /// Given k₁ (N/mⁿ).
    Constant(f64),
    /// k₁ = c·R*^(2−n) per contact with c = 4/3 E* (Pa).
    FromModulus(f64),
}

/// Load-dependent adhesion of the runtime law.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Adhesion {
    /// k_adh = 0: only f0.
    None,
    /// Constant k_adh (N/mˣ).
    Constant(f64),
    /// Surface energy Δγ (J/m²) with the contact-radius mode.
    SurfaceEnergy {
        /// Δγ (J/m²).
        dgamma: f64,
        /// a_p mode.
        radius: ContactRadius,
    },
}

impl EepaConfig {
    /// The plasticity ratio λp (-) implied by the configuration (k₂ given: 1 − k₁/k₂).
    fn lambda_p(&self) -> f64 {
        match (self.plasticity_ratio, self.k2, self.k1) {
            (Some(l), _, _) => l,
            (None, Some(k2), Some(k1)) => 1.0 - k1 / k2,
            _ => 0.5,
        }
    }

    /// Checks every range; the message names the key and the allowed range.
    pub fn check(&self) -> anyhow::Result<()> {
        if let Some(k1) = self.k1 {
            check_pos("k1", k1, "N/m^n")?;
        }
        match (self.plasticity_ratio, self.k2) {
            (Some(_), Some(_)) => anyhow::bail!("`plasticity_ratio` and `k2` are exclusive; give one of them"),
            (Some(l), None) => {
                if !(0.0..1.0).contains(&l) {
                    anyhow::bail!("`plasticity_ratio` = {l}; allowed: 0 ≤ plasticity_ratio < 1");
                }
            }
            (None, Some(k2)) => {
                let Some(k1) = self.k1 else {
                    anyhow::bail!(
                        "`k2` = {k2} N/m^n needs an explicit `k1`; with k1 from the materials give `plasticity_ratio` (0 ≤ λp < 1)"
                    );
                };
                if !(k2 >= k1 && k2.is_finite()) {
                    anyhow::bail!("`k2` = {k2} N/m^n; allowed: a finite k2 ≥ k1 = {k1} N/m^n");
                }
            }
            (None, None) => {}
        }
        crate::check_range("n", self.n, 1.0, 3.0, "-")?;
        crate::check_range("x", self.x, 1.0, 3.0, "-")?;
        check_nonneg("pull_off_force", self.pull_off_force, "N")?;
        match (self.surface_energy, self.k_adh) {
            (Some(_), Some(_)) => anyhow::bail!("`surface_energy` and `k_adh` are exclusive; give one of them"),
            (Some(g), None) => check_nonneg("surface_energy", g, "J/m^2")?,
            (None, Some(k)) => check_nonneg("k_adh", k, "N/m^x")?,
            (None, None) => {}
        }
        crate::check_range("restitution", self.restitution, 0.0, 1.0, "-")?;
        crate::check_range("friction", self.friction, 0.0, 100.0, "-")?;
        if let Some(k) = self.tangential_stiffness_multiplier {
            crate::check_range("tangential_stiffness_multiplier", k, 0.0, 100.0, "-")?;
        }
        if !(self.dt_reference_overlap > 0.0 && self.dt_reference_overlap <= 1.0) {
            anyhow::bail!(
                "`dt_reference_overlap` = {}; allowed: 0 < dt_reference_overlap ≤ 1",
                self.dt_reference_overlap
            );
        }
        self.rolling.validate()
    }

    /// Runtime law for the material pair (a, b).
    pub fn law(&self, a: &Material, b: &Material) -> anyhow::Result<Eepa> {
        self.check()?;
        let n = Power::new(self.n);
        let k1 = match self.k1 {
            Some(k) => K1Source::Constant(k),
            None => {
                let estar = effective_youngs(a, b);
                if !(estar > 0.0 && estar.is_finite()) {
                    anyhow::bail!(
                        "eepa: `k1` is absent and both materials are rigid (E* = {estar} Pa); give `k1` (N/m^n) or a finite youngs_modulus"
                    );
                }
                K1Source::FromModulus(4.0 / 3.0 * estar)
            }
        };
        let gstar = effective_shear(a, b);
        if self.tangential == TangentialModel::Mindlin && self.friction > 0.0 && !(gstar > 0.0 && gstar.is_finite()) {
            anyhow::bail!("eepa: `tangential` = \"mindlin\" needs a finite shear modulus (G* = {gstar} Pa); use \"linear\" or a finite youngs_modulus");
        }
        let lambda_p = self.lambda_p();
        let adhesion = match (self.surface_energy, self.k_adh) {
            (Some(g), _) if g > 0.0 => Adhesion::SurfaceEnergy {
                dgamma: g,
                radius: self.contact_radius,
            },
            (_, Some(k)) if k > 0.0 => Adhesion::Constant(k),
            _ => Adhesion::None,
        };
        let kt_mult = self.tangential_stiffness_multiplier.unwrap_or(match self.tangential {
            TangentialModel::Mindlin => 1.0,
            TangentialModel::Linear => 2.0 / 7.0,
        });
        let factor = if n == Power::One { 2.0 } else { TWO_SQRT_5_6 };
        Ok(Eepa {
            k1,
            lambda_p,
            k2_ratio: 1.0 / (1.0 - lambda_p),
            n,
            x: Power::new(self.x),
            x_is_n: self.x == self.n,
            f0: -self.pull_off_force,
            adhesion,
            damping: -beta(self.restitution) * factor,
            friction: self.friction,
            tangential: self.tangential,
            kt_mult,
            tangential_history: self.tangential_history,
            gstar: if gstar.is_finite() { gstar } else { 0.0 },
            rolling: self.rolling,
            dt_reference_overlap: self.dt_reference_overlap,
        })
    }
}

dem_core::plugin! {
    /// Descriptor of `eepa`.
    pub const DESCRIPTOR = "eepa";
    summary = "Edinburgh Elasto-Plastic Adhesion (Thakur et al. 2014, Morrissey 2013): hysteretic k1/k2 power-law \
                spring with constant pull-off f0 and load-dependent adhesion (constant k_adh or surface energy Δγ \
                through the plastic contact radius); two-variable plastic history; friction and rolling limited by \
                the adhesion-shifted normal force; stability limit from the k2 branch";
    params = &[
        ParamDoc::optional("k1", "N/m^n", "4/3 E* R*^(2-n)", "virgin-loading stiffness k1 > 0; absent: from the materials, per contact").with_example("1e5"),
        ParamDoc::optional("plasticity_ratio", "-", "0.5", "contact plasticity ratio λp = 1 − k1/k2, 0 ≤ λp < 1 (exclusive with k2)"),
        ParamDoc::optional("k2", "N/m^n", "none", "unloading stiffness k2 ≥ k1 (only with k1; exclusive with plasticity_ratio)").with_example("2e5"),
        ParamDoc::optional("n", "-", "1.5", "load/unload exponent, 1 ≤ n ≤ 3"),
        ParamDoc::optional("x", "-", "1.5", "adhesive-branch exponent, 1 ≤ x ≤ 3"),
        ParamDoc::optional("pull_off_force", "N", "0", "magnitude |f0| ≥ 0 of the constant pull-off force; the law adds f0 = −|f0| (attraction)"),
        ParamDoc::optional("surface_energy", "J/m^2", "none", "surface energy Δγ ≥ 0: Δf_adh = 3/2 π Δγ a_p (exclusive with k_adh)").with_example("0.05"),
        ParamDoc::optional("k_adh", "N/m^x", "0", "constant adhesive stiffness k_adh ≥ 0 (exclusive with surface_energy)").with_example("1e3"),
        ParamDoc::optional("contact_radius", "-", "\"geometric\"", "a_p of δp for Δγ: \"geometric\" (walls as half-spaces) | \"hertzian\" (√(R* δp))"),
        ParamDoc::required("restitution", "-", "0.5", "coefficient of restitution e of the viscous damping, 0 ≤ e ≤ 1"),
        ParamDoc::optional("friction", "-", "0", "sliding friction μ ≥ 0; limit μ N_eff, N_eff = F_hys − f0 + k_adh δ^x"),
        ParamDoc::optional("tangential", "-", "\"mindlin\"", "\"mindlin\" (κt 8G*√(R*δ)) | \"linear\" (κt n k1 δ^(n−1))"),
        ParamDoc::optional("tangential_stiffness_multiplier", "-", "1 (mindlin), 2/7 (linear)", "κt ≥ 0").with_example("0.5"),
        ParamDoc::optional("tangential_history", "-", "\"rescaled\"", "\"rescaled\" (force kept while S_t grows, scaled with S_t while it shrinks: energy-consistent) | \"total\" (−S_t(δ) ξ)"),
        ParamDoc::optional("rolling", "-", "{ model = \"none\" }", "rolling resistance limited by N_eff: none | constant { mu_r } | epsd { mu_r, eta_r = 0.3 }"),
        ParamDoc::optional("dt_reference_overlap", "-", "0.05", "δ_ref / r_min for the stability limit (n ≠ 1), 0 < value ≤ 1"),
    ];
    impl ContactLawConfig for EepaConfig {
        fn validate(&self) -> anyhow::Result<()> {
            self.check()
        }
        fn build(&self, a: &Material, b: &Material) -> anyhow::Result<Box<dyn ContactModel>> {
            Ok(Box::new(LawAdapter(self.law(a, b)?)))
        }
    }
}

/// Runtime EEPA law for one material pair (see the module docs).
#[derive(Clone, Debug)]
pub struct Eepa {
    /// Virgin-loading stiffness k₁ (N/mⁿ) or its modulus prefactor.
    pub k1: K1Source,
    /// Plasticity ratio λp = 1 − k₁/k₂ (-).
    pub lambda_p: f64,
    /// k₂/k₁ = 1/(1 − λp) (-).
    pub k2_ratio: f64,
    /// Load/unload exponent n.
    pub n: Power,
    /// Adhesive exponent x.
    pub x: Power,
    /// True when x = n (δˣ is not recomputed).
    pub x_is_n: bool,
    /// Constant pull-off force f0 (N), ≤ 0 (attractive).
    pub f0: f64,
    /// Load-dependent adhesion.
    pub adhesion: Adhesion,
    /// Damping factor (−β)·2√(5/6), or (−β)·2 for n = 1 (-); γ = factor·√(S m*).
    pub damping: f64,
    /// Sliding friction μ (-).
    pub friction: f64,
    /// Tangential spring model.
    pub tangential: TangentialModel,
    /// Tangential stiffness multiplier κt (-).
    pub kt_mult: f64,
    /// Tangential spring history: rescaled (energy-consistent) or total.
    pub tangential_history: TangentialHistory,
    /// Effective shear modulus G* (Pa), 0 when both materials are rigid.
    pub gstar: f64,
    /// Rolling resistance.
    pub rolling: RollingConfig,
    /// δ_ref / r_min for the stability limit (-).
    pub dt_reference_overlap: f64,
}

/// History of an EEPA contact (all reset at separation).
#[derive(Clone, Copy, Debug, Default, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
pub struct EepaHistory {
    /// δpⁿ of the active k₂ line (mⁿ).
    pub p_line: f64,
    /// Largest δpⁿ since the contact formed (mⁿ); sets a_p and k_adh in the Δγ form.
    pub p_hist: f64,
    /// Adhesive-branch stiffness k_adh (N/mˣ) in force.
    pub k_adh: f64,
    /// Overlap of the previous step (m), to detect reversal on the adhesive branch.
    pub delta_prev: f64,
    /// Tangential spring displacement ξ (m).
    pub xi: [f64; 3],
    /// EPSD rolling spring torque (N·m).
    pub m_roll: [f64; 3],
}

/// Branch of the EEPA normal law at one step.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Branch {
    /// No contact (δ ≤ 0).
    Detached,
    /// Virgin loading, F = f0 + k₁δⁿ.
    Virgin,
    /// Unloading/reloading on a k₂ line.
    Elastic,
    /// Adhesive branch, F = f0 − k_adh δˣ.
    Adhesive,
}

/// The normal part of one EEPA step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EepaNormal {
    /// Hysteretic normal force F_hys (N), f0 included, no damping; positive repulsive.
    pub f_hys: f64,
    /// Tangent stiffness of the active branch Sₙ (N/m), ≥ 0.
    pub s_n: f64,
    /// Adhesion-shifted normal force N_eff = F_hys − f0 + k_adh δˣ (N), ≥ 0.
    pub n_eff: f64,
    /// k_adh in force (N/mˣ).
    pub k_adh: f64,
    /// Active branch.
    pub branch: Branch,
}

/// Radius a (m) of the intersection circle of two spheres of radii `ri`, `rj` (m) overlapping by
/// `dp` (m); `rj = ∞` is a half-space, a = √(2rᵢdp − dp²). Written as
/// a² = dp(2rⱼ−dp)(2rᵢ−dp)(2rᵢ+2rⱼ−dp)/(4d²), d = rᵢ+rⱼ−dp, free of cancellation.
#[inline]
pub fn geometric_contact_radius(dp: f64, ri: f64, rj: f64) -> f64 {
    if !rj.is_finite() {
        return (dp * (2.0 * ri - dp)).max(0.0).sqrt();
    }
    let d = ri + rj - dp;
    if d <= 0.0 {
        return 0.0;
    }
    let a2 = dp * ((2.0 * rj - dp) / (2.0 * d)) * (2.0 * ri - dp) * ((2.0 * ri + 2.0 * rj - dp) / (2.0 * d));
    a2.max(0.0).sqrt()
}

impl Eepa {
    /// k₁ (N/mⁿ) of a contact of effective radius `rstar` (m).
    #[inline(always)]
    pub fn k1_of(&self, rstar: f64) -> f64 {
        match self.k1 {
            K1Source::Constant(k) => k,
            K1Source::FromModulus(c) => c * self.n.pow_two_minus(rstar),
        }
    }

    /// k_adh (N/mˣ) of the Δγ form for the plastic history `p` = δpⁿ (mⁿ) and unloading
    /// stiffness `k2` (N/mⁿ), with the LIGGGHTS cap; 0 for δp → 0.
    pub fn k_adh_energy(&self, dgamma: f64, radius: ContactRadius, p: f64, k2: f64, c: &Contact) -> f64 {
        let dp = self.n.root(p);
        if dp.is_nan() || dp <= 1e-30 {
            return 0.0;
        }
        let a = match radius {
            ContactRadius::Hertzian => (c.rstar * dp).sqrt(),
            ContactRadius::Geometric => geometric_contact_radius(dp, c.ri, c.rj),
        };
        let df = (1.5 * PI * dgamma * a).min(0.5 * k2 * p);
        let dmin = self.n.root(p - df / k2);
        let k = df / self.x.pow(dmin);
        if k.is_finite() {
            k
        } else {
            0.0
        }
    }

    /// Tangential stiffness S_t (N/m) at overlap `delta` ≥ 0 (m) of a contact of effective
    /// radius `rstar` (m): κt 8G*√(R*δ) (mindlin) or κt n k₁ δ^(n−1) (linear).
    #[inline(always)]
    pub fn tangential_stiffness(&self, rstar: f64, delta: f64) -> f64 {
        self.kt_mult
            * match self.tangential {
                TangentialModel::Mindlin => 8.0 * self.gstar * (rstar * delta).sqrt(),
                TangentialModel::Linear => self.n.value() * self.k1_of(rstar) * self.n.pow_minus_one(delta),
            }
    }

    /// The normal part of one step: updates the plastic history (not ξ or the rolling torque)
    /// and returns F_hys, Sₙ, N_eff, k_adh and the branch.
    #[inline(always)]
    pub fn normal(&self, c: &Contact, h: &mut EepaHistory) -> EepaNormal {
        let d = c.delta;
        if d <= 0.0 {
            *h = EepaHistory::default();
            return EepaNormal {
                f_hys: 0.0,
                s_n: 0.0,
                n_eff: 0.0,
                k_adh: 0.0,
                branch: Branch::Detached,
            };
        }
        let k1 = self.k1_of(c.rstar);
        let k2 = k1 * self.k2_ratio;
        let dn = self.n.pow(d);
        let dx = if self.x_is_n { dn } else { self.x.pow(d) };
        let lp = self.lambda_p * dn;
        let (f_el, k_branch, branch);
        if lp >= h.p_line {
            // virgin loading: δpⁿ = λp δⁿ
            h.p_line = lp;
            if lp > h.p_hist {
                // the adhesive curve changes only when the plastic history grows
                h.p_hist = lp;
                if let Adhesion::SurfaceEnergy { dgamma, radius } = self.adhesion {
                    h.k_adh = self.k_adh_energy(dgamma, radius, lp, k2, c);
                }
            }
            if let Adhesion::Constant(k) = self.adhesion {
                h.k_adh = k;
            }
            f_el = k1 * dn;
            k_branch = k1;
            branch = Branch::Virgin;
        } else {
            let f2 = k2 * (dn - h.p_line);
            let fa = -h.k_adh * dx;
            if f2 > fa {
                f_el = f2;
                branch = Branch::Elastic;
            } else {
                if d > h.delta_prev {
                    // rule 6: a new k₂ line through the current point of the adhesive curve
                    h.p_line = dn + h.k_adh / k2 * dx;
                }
                f_el = fa;
                branch = Branch::Adhesive;
            }
            k_branch = k2;
        }
        h.delta_prev = d;
        EepaNormal {
            f_hys: self.f0 + f_el,
            s_n: self.n.value() * k_branch * self.n.pow_minus_one(d),
            n_eff: (f_el + h.k_adh * dx).max(0.0),
            k_adh: h.k_adh,
            branch,
        }
    }
}

impl PairLaw for Eepa {
    type History = EepaHistory;

    fn name(&self) -> &str {
        DESCRIPTOR.name
    }

    #[inline(always)]
    fn interact(&self, c: &Contact, h: &mut EepaHistory) -> ContactForce {
        if c.delta <= 0.0 {
            *h = EepaHistory::default();
            return ContactForce::default();
        }
        let delta_prev = h.delta_prev;
        let nf = self.normal(c, h);
        let f_n = nf.f_hys - self.damping * (nf.s_n * c.mstar).sqrt() * c.vn;
        let st = self.tangential_stiffness(c.rstar, c.delta);
        let ct = self.damping * (st * c.mstar).sqrt();
        let mut xi = Vec3::from(h.xi);
        if self.tangential_history == TangentialHistory::Rescaled && delta_prev < c.delta {
            // loading (S_t grows with δ): keep the elastic force
            rescale_spring(&mut xi, self.tangential_stiffness(c.rstar, delta_prev), st);
        }
        let ft = spring_coulomb(&mut xi, &c.n, st, ct, &c.vt, c.dt, self.friction * nf.n_eff);
        h.xi = xi.into();
        let torque = rolling_torque_hist(&self.rolling, c, nf.n_eff, nf.s_n, &mut h.m_roll);
        ContactForce {
            normal: f_n,
            tangential: ft,
            torque,
        }
    }

    const BATCHED: bool = true;

    /// Four contacts at once, each active lane the bits of [`interact`](PairLaw::interact):
    /// lane code for n = x = 3/2 with no or constant k_adh, the scalar law lane by lane
    /// otherwise (see the `batch` module).
    #[inline(always)]
    fn interact4(&self, c: &Contact4, h: &mut [EepaHistory; 4]) -> ContactForce4 {
        batch::interact4(self, c, h)
    }

    fn max_time_step(&self, r_min: f64, m_min: f64) -> f64 {
        let k2 = self.k1_of(r_min) * self.k2_ratio;
        let d_ref = self.dt_reference_overlap * r_min;
        let (n, x) = (self.n.value(), self.x.value());
        let mut s = n.max(x) * k2 * self.n.pow_minus_one(d_ref);
        if let Adhesion::Constant(k) = self.adhesion {
            s = s.max(x * k * self.x.pow_minus_one(d_ref));
        }
        crate::cohesive_common::spring_limit(0.5 * m_min, s)
    }

    fn history_names(&self) -> Vec<String> {
        [
            "p_line",
            "p_hist",
            "k_adh",
            "delta_prev",
            "xi_x",
            "xi_y",
            "xi_z",
            "m_roll_x",
            "m_roll_y",
            "m_roll_z",
        ]
        .map(String::from)
        .to_vec()
    }
}
