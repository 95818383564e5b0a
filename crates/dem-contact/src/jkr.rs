//! Johnson-Kendall-Roberts adhesive elastic contact, contact-models.md §4.
//!
//! # Work of adhesion, not surface energy
//!
//! The input is the **work of adhesion** w (J/m², key `work_of_adhesion`), the energy per unit
//! area needed to separate the two surfaces; for two identical surfaces w = 2γ with γ the surface
//! energy of one surface. (LAMMPS and EDEM write JKR with γ = w/2: their "surface energy" γ
//! corresponds to w/2 here.)
//!
//! # Equations (compression positive)
//!
//! * F = 4E*a³/(3R*) − √(8π w E* a³) (N) and δ = a²/R* − √(2π w a/E*) (m);
//! * pull-off under force control F_c = −3/2 π w R*; zero-load radius a₀ = (9π w R*²/(2E*))^(1/3);
//! * under displacement control the contact breaks at the negative overlap
//!   δc = −3/4 (π² w² R*/E*²)^(1/3), where a_c³ = π w R*²/(8E*) and F = −5/6 π w R*.
//!
//! a(δ) is found by Newton's method on f(a) = a²/R* − √(2πw/E*)·√a − δ, started right of the
//! stable root (a_s = a₁ + √(R*δ⁺) with a₁ = (R*√(2πw/E*))^(2/3), the radius at δ = 0): f is convex
//! and increasing on the stable branch, so the iterates decrease monotonically onto the root (no
//! overshoot onto the unstable branch). The previous step's radius (history `a`) is used as the
//! start instead when it lies right of the root, which makes a slowly evolving contact cost one
//! or two iterations. The result is clamped at a ≥ a_c.
//!
//! # Contact hysteresis
//!
//! A contact forms when δ first becomes positive (snap-in, F jumps to −4/3 π w R*) and persists
//! while δ > δc, also at negative δ. The persistent flag `in_contact` is kept in the history, and
//! [`PairLaw::range`] returns |δc| for the radius `range_radius` so that the core keeps calling
//! the law at small negative δ. Contacts with a smaller R* break at their own δc (the law resets
//! the flag); contacts with R* > `range_radius` are cut at −range, i.e. slightly early.
//!
//! # Damping, friction, rolling
//!
//! Sₙ = 2E*a (N/m); damping −2√(5/6)(−β)√(Sₙm*) vₙ; Mindlin tangential S_t = 8G*a with the
//! same damping form and the Coulomb limit μ N_eff, N_eff = F + 3π w R* = F + 2|F_c| (LAMMPS
//! critical force, > 0 on the stable branch); rolling resistance limited by N_eff. The spring
//! history is rescaled by default ([`TangentialHistory`]: force kept while a grows, scaled with
//! S_t while a shrinks; S_t,old = 8G*a from the radius of the previous step kept in the history).
//!
//! # Time step
//!
//! The Rayleigh time of the smallest particle, as for Hertz-Mindlin.

use crate::cohesive_common::{check_nonneg, check_pos, deformable, rayleigh_limit};
use crate::damping::{beta, TWO_SQRT_5_6};
use crate::rolling::{rolling_torque_hist, RollingConfig};
use crate::tangential::{rescale_spring, spring_coulomb, TangentialHistory};
use dem_core::law::{ContactModel, LawAdapter, PairLaw, ParamDoc};
use dem_core::material::{effective_shear, effective_youngs, Material};
use dem_core::{Contact, ContactForce, Vec3};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Scenario configuration of `type = "jkr"`. E and ν come from the materials.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct JkrConfig {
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
    /// Largest effective radius R* (m) for which the interaction range covers the break-off
    /// overlap, > 0; default 1 m.
    #[serde(default = "default_range_radius")]
    pub range_radius: f64,
    /// Form of the tangential spring's history (default: energy-consistent `rescaled`).
    #[serde(default)]
    pub tangential_history: TangentialHistory,
}

fn default_range_radius() -> f64 {
    1.0
}

impl JkrConfig {
    /// Checks every range; the message names the key and the allowed range.
    pub fn check(&self) -> anyhow::Result<()> {
        check_nonneg("work_of_adhesion", self.work_of_adhesion, "J/m^2")?;
        crate::check_range("restitution", self.restitution, 0.0, 1.0, "-")?;
        crate::check_range("friction", self.friction, 0.0, 100.0, "-")?;
        check_pos("range_radius", self.range_radius, "m")?;
        self.rolling.validate()
    }

    /// Runtime law for the material pair (a, b).
    pub fn law(&self, a: &Material, b: &Material) -> anyhow::Result<Jkr> {
        self.check()?;
        let estar = effective_youngs(a, b);
        if !(estar > 0.0 && estar.is_finite()) {
            anyhow::bail!("jkr: both materials are rigid (E* = {estar} Pa); one must have a finite youngs_modulus");
        }
        let gstar = effective_shear(a, b);
        let w = self.work_of_adhesion;
        Ok(Jkr {
            estar,
            gstar,
            w,
            k: (2.0 * PI * w / estar).sqrt(),
            damping: -beta(self.restitution) * TWO_SQRT_5_6,
            friction: self.friction,
            rolling: self.rolling,
            range: -jkr_break_off_overlap(w, estar, self.range_radius),
            rayleigh_mats: deformable(a, b),
            tangential_history: self.tangential_history,
        })
    }
}

dem_core::plugin! {
    /// Descriptor of `jkr`.
    pub const DESCRIPTOR = "jkr";
    summary = "JKR adhesive elastic contact (Johnson, Kendall & Roberts 1971) with the work of adhesion w; contact \
                persists to the negative break-off overlap δc; Mindlin tangential with the LAMMPS critical force; \
                E and ν from the materials; stability limit: the Rayleigh time";
    params = &[
        ParamDoc::required("work_of_adhesion", "J/m^2", "0.05", "work of adhesion w ≥ 0 (= 2γ for identical surfaces; not the surface energy γ)"),
        ParamDoc::required("restitution", "-", "0.5", "coefficient of restitution e of the viscous damping, 0 ≤ e ≤ 1"),
        ParamDoc::optional("friction", "-", "0", "sliding friction μ ≥ 0; limit μ (F + 3π w R*)"),
        ParamDoc::optional("rolling", "-", "{ model = \"none\" }", "rolling resistance limited by N_eff: none | constant { mu_r } | epsd { mu_r, eta_r = 0.3 }"),
        ParamDoc::optional("tangential_history", "-", "\"rescaled\"", "\"rescaled\" (force kept while S_t grows, scaled with S_t while it shrinks: energy-consistent) | \"total\" (−S_t(δ) ξ)"),
        ParamDoc::optional("range_radius", "m", "1", "largest R* whose break-off overlap δc the interaction range covers, > 0"),
    ];
    impl ContactLawConfig for JkrConfig {
        fn validate(&self) -> anyhow::Result<()> {
            self.check()
        }
        fn build(&self, a: &Material, b: &Material) -> anyhow::Result<Box<dyn ContactModel>> {
            Ok(Box::new(LawAdapter(self.law(a, b)?)))
        }
    }
}

/// Break-off overlap δc = −3/4 (π² w² R*/E*²)^(1/3) (m, ≤ 0) for work of adhesion `w` (J/m²),
/// E* (Pa) and R* (m).
pub fn jkr_break_off_overlap(w: f64, estar: f64, rstar: f64) -> f64 {
    -0.75 * (PI * PI * w * w * rstar / (estar * estar)).cbrt()
}

/// JKR pull-off force under force control, F_c = −3/2 π w R* (N, negative = tensile).
pub fn jkr_pull_off_force(w: f64, rstar: f64) -> f64 {
    -1.5 * PI * w * rstar
}

/// JKR force F = 4E*a³/(3R*) − √(8π w E* a³) (N, positive repulsive) at contact radius `a` (m).
#[inline(always)]
pub fn jkr_force(estar: f64, w: f64, rstar: f64, a: f64) -> f64 {
    let a3 = a * a * a;
    4.0 * estar * a3 / (3.0 * rstar) - (8.0 * PI * w * estar * a3).sqrt()
}

/// JKR overlap δ = a²/R* − √(2π w a/E*) (m) at contact radius `a` (m).
pub fn jkr_overlap(estar: f64, w: f64, rstar: f64, a: f64) -> f64 {
    a * a / rstar - (2.0 * PI * w * a / estar).sqrt()
}

/// Contact radius a (m) on the stable JKR branch for overlap `delta` (m, > δc), effective
/// radius `rstar` (m) and k = √(2πw/E*) (√m); Newton's method from the right (module docs).
#[inline]
pub fn jkr_contact_radius(delta: f64, rstar: f64, k: f64) -> f64 {
    jkr_contact_radius_from(delta, rstar, k, 0.0)
}

/// As [`jkr_contact_radius`], starting Newton's method from `guess` (m, e.g. the previous
/// step's radius) when it lies right of the root on the stable branch, else from a₁ + √(R*δ⁺).
#[inline]
pub fn jkr_contact_radius_from(delta: f64, rstar: f64, k: f64, guess: f64) -> f64 {
    if k == 0.0 {
        return (rstar * delta.max(0.0)).sqrt();
    }
    let c1 = (rstar * k).cbrt();
    let a1 = c1 * c1;
    // a_c = a₁ / 16^(1/3)
    let ac = a1 * 0.396_850_262_992_049_9;
    let inv_r = 1.0 / rstar;
    let right_of_root = |a: f64| a > ac && a * a * inv_r - k * a.sqrt() - delta >= 0.0;
    let mut a = if guess.is_finite() && right_of_root(guess) {
        guess
    } else {
        a1 + (rstar * delta.max(0.0)).sqrt()
    };
    for _ in 0..100 {
        let s = a.sqrt();
        let f = a * a * inv_r - k * s - delta;
        let fp = 2.0 * a * inv_r - 0.5 * k / s;
        if fp.is_nan() || fp <= 0.0 || f <= 0.0 {
            break;
        }
        let da = f / fp;
        a -= da;
        if da <= 1e-15 * a {
            break;
        }
    }
    a.max(ac)
}

/// Runtime JKR law for one material pair.
#[derive(Clone, Debug)]
pub struct Jkr {
    /// Effective Young's modulus E* (Pa).
    pub estar: f64,
    /// Effective shear modulus G* (Pa).
    pub gstar: f64,
    /// Work of adhesion w (J/m²).
    pub w: f64,
    /// k = √(2πw/E*) (√m).
    pub k: f64,
    /// Damping factor 2√(5/6)(−β) (-).
    pub damping: f64,
    /// Sliding friction μ (-).
    pub friction: f64,
    /// Rolling resistance.
    pub rolling: RollingConfig,
    /// Interaction range |δc(range_radius)| (m).
    pub range: f64,
    /// (G, ν) of the deformable materials, for the Rayleigh time.
    pub rayleigh_mats: Vec<(f64, f64)>,
    /// Tangential spring history: rescaled (default, energy-consistent) or total.
    pub tangential_history: TangentialHistory,
}

/// History of a JKR contact.
#[derive(Clone, Copy, Debug, Default, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
pub struct JkrHistory {
    /// 1 while the contact exists (from the first δ > 0 until δ ≤ δc), else 0.
    pub in_contact: f64,
    /// Contact radius a of the last step (m): the Newton start and S_t,old = 8G*a of the
    /// rescaled tangential history; also for output.
    pub a: f64,
    /// Tangential spring displacement ξ (m).
    pub xi: [f64; 3],
    /// EPSD rolling spring torque (N·m).
    pub m_roll: [f64; 3],
}

impl PairLaw for Jkr {
    type History = JkrHistory;

    fn name(&self) -> &str {
        DESCRIPTOR.name
    }

    #[inline(always)]
    fn interact(&self, c: &Contact, h: &mut JkrHistory) -> ContactForce {
        let d = c.delta;
        if (d.is_nan() || d <= 0.0) && h.in_contact == 0.0 {
            *h = JkrHistory::default();
            return ContactForce::default();
        }
        if d <= 0.0 && d <= jkr_break_off_overlap(self.w, self.estar, c.rstar) {
            *h = JkrHistory::default();
            return ContactForce::default();
        }
        h.in_contact = 1.0;
        let a_old = h.a;
        let a = jkr_contact_radius_from(d, c.rstar, self.k, a_old);
        h.a = a;
        let f = jkr_force(self.estar, self.w, c.rstar, a);
        let sn = 2.0 * self.estar * a;
        let f_n = f - self.damping * (sn * c.mstar).sqrt() * c.vn;
        let n_eff = (f + 3.0 * PI * self.w * c.rstar).max(0.0);
        let st = 8.0 * self.gstar * a;
        let ct = self.damping * (st * c.mstar).sqrt();
        let mut xi = Vec3::from(h.xi);
        if self.tangential_history == TangentialHistory::Rescaled {
            // S_t = 8G*a: the ratio of the radii is the ratio of the stiffnesses
            rescale_spring(&mut xi, a_old, a);
        }
        let ft = spring_coulomb(&mut xi, &c.n, st, ct, &c.vt, c.dt, self.friction * n_eff);
        h.xi = xi.into();
        let torque = rolling_torque_hist(&self.rolling, c, n_eff, sn, &mut h.m_roll);
        ContactForce {
            normal: f_n,
            tangential: ft,
            torque,
        }
    }

    fn range(&self) -> f64 {
        self.range
    }

    fn max_time_step(&self, r_min: f64, m_min: f64) -> f64 {
        rayleigh_limit(&self.rayleigh_mats, r_min, m_min)
    }

    fn history_names(&self) -> Vec<String> {
        ["in_contact", "a", "xi_x", "xi_y", "xi_z", "m_roll_x", "m_roll_y", "m_roll_z"]
            .map(String::from)
            .to_vec()
    }
}
