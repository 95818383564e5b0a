//! Rolling resistance: none, type A (constant directional torque) and type C (elastic-plastic
//! spring-dashpot, EPSD), after Ai, Chen, Rotter & Ooi (2011).

use dem_core::{Contact, Vec3};
use serde::{Deserialize, Serialize};

/// Rolling-resistance model of a law (scenario key `rolling`, tagged by `model`).
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq)]
#[serde(tag = "model", rename_all = "snake_case", deny_unknown_fields)]
pub enum RollingConfig {
    /// No rolling resistance.
    #[default]
    None,
    /// Type A: M = −μr R* F_N ω̂ (N·m), ω̂ the unit tangential relative rotation rate.
    Constant {
        /// Rolling friction coefficient μr (-), ≥ 0.
        mu_r: f64,
    },
    /// Type C (EPSD): spring k_r = 2.25 S_n μr² R*², limit μr R* F_N, dashpot
    /// C_r = η_r 2√(I_r k_r) switched off at full mobilisation.
    Epsd {
        /// Rolling friction coefficient μr (-), ≥ 0.
        mu_r: f64,
        /// Rolling damping ratio η_r (-), ≥ 0.
        #[serde(default = "default_eta")]
        eta_r: f64,
    },
}

fn default_eta() -> f64 {
    0.3
}

impl RollingConfig {
    /// Checks ranges.
    pub fn validate(&self) -> anyhow::Result<()> {
        match *self {
            RollingConfig::None => Ok(()),
            RollingConfig::Constant { mu_r } => crate::check_range("rolling.mu_r", mu_r, 0.0, 10.0, "-"),
            RollingConfig::Epsd { mu_r, eta_r } => {
                crate::check_range("rolling.mu_r", mu_r, 0.0, 10.0, "-")?;
                crate::check_range("rolling.eta_r", eta_r, 0.0, 10.0, "-")
            }
        }
    }
    /// True when the model keeps a spring torque in the contact history.
    pub fn has_history(&self) -> bool {
        matches!(self, RollingConfig::Epsd { .. })
    }
}

/// EPSD rolling stiffness k_r = 2.25 S_n μr² R*² (N·m/rad), S_n the normal tangent stiffness (N/m).
#[inline(always)]
pub fn epsd_stiffness(s_n: f64, mu_r: f64, rstar: f64) -> f64 {
    2.25 * s_n * mu_r * mu_r * rstar * rstar
}

/// EPSD rolling inertia I_r = [(1.4 mᵢrᵢ²)⁻¹ + (1.4 mⱼrⱼ²)⁻¹]⁻¹ (kg·m²) for solid spheres
/// (I + m r² = 1.4 m r²); a wall (mⱼ = ∞) contributes nothing.
#[inline(always)]
pub fn epsd_inertia(mi: f64, ri: f64, mj: f64, rj: f64) -> f64 {
    let a = 1.0 / (1.4 * mi * ri * ri);
    let b = if mj.is_finite() && rj.is_finite() {
        1.0 / (1.4 * mj * rj * rj)
    } else {
        0.0
    };
    1.0 / (a + b)
}

/// EPSD rolling damping C_r = η_r 2√(I_r k_r) (N·m·s).
#[inline(always)]
pub fn epsd_damping(eta_r: f64, i_r: f64, k_r: f64) -> f64 {
    eta_r * 2.0 * (i_r * k_r).sqrt()
}

/// Rolling torque on i (N·m) for normal force `f_n` (N, the part that limits rolling: elastic or
/// adhesion-shifted) and normal tangent stiffness `s_n` (N/m). `m_k` is the EPSD spring torque
/// history (N·m), untouched by the other models.
#[inline(always)]
pub fn rolling_torque(cfg: &RollingConfig, c: &Contact, f_n: f64, s_n: f64, m_k: &mut Vec3) -> Vec3 {
    match *cfg {
        RollingConfig::None => Vec3::zeros(),
        RollingConfig::Constant { mu_r } => {
            let w = c.omega_rel - c.n * c.omega_rel.dot(&c.n);
            let wn = w.norm();
            if wn <= 1e-300 || f_n <= 0.0 {
                return Vec3::zeros();
            }
            -(w * (mu_r * c.rstar * f_n / wn))
        }
        RollingConfig::Epsd { mu_r, eta_r } => {
            let w = c.omega_rel - c.n * c.omega_rel.dot(&c.n);
            let kr = epsd_stiffness(s_n, mu_r, c.rstar);
            let mut m = crate::tangential::rotate_onto_plane(*m_k, &c.n) - w * (kr * c.dt);
            let mmax = mu_r * c.rstar * f_n.max(0.0);
            let m2 = m.norm_squared();
            let total = if m2 > mmax * mmax {
                m = if m2 > 0.0 { m * (mmax / m2.sqrt()) } else { m };
                m
            } else {
                let ir = epsd_inertia(c.mi, c.ri, c.mj, c.rj);
                m - w * epsd_damping(eta_r, ir, kr)
            };
            *m_k = m;
            total
        }
    }
}

/// [`rolling_torque`] on a spring torque stored in a law's history as `[f64; 3]` (N·m): what
/// every law calls. With no rolling model it returns zero without touching the history.
#[inline(always)]
pub fn rolling_torque_hist(cfg: &RollingConfig, c: &Contact, f_n: f64, s_n: f64, m_roll: &mut [f64; 3]) -> Vec3 {
    if matches!(cfg, RollingConfig::None) {
        return Vec3::zeros();
    }
    let mut mk = Vec3::from(*m_roll);
    let t = rolling_torque(cfg, c, f_n, s_n, &mut mk);
    *m_roll = mk.into();
    t
}

/// The EPSD branch of [`rolling_torque`] for four contacts (lane by lane, the same bits):
/// rolling friction `mu_r` (-) and damping ratio `eta_r` (-), limiting normal force `f_n` (N)
/// and normal tangent stiffness `s_n` (N/m) per lane. Updates the spring torques `m_k` (N·m)
/// of every lane and returns the rolling torques on i (N·m); the caller keeps the lanes it
/// needs (e.g. resets the detached ones).
#[inline(always)]
pub fn epsd_torque4(
    mu_r: f64,
    eta_r: f64,
    c: &dem_core::law::Contact4,
    f_n: dem_core::law::batch::F4,
    s_n: dem_core::law::batch::F4,
    m_k: &mut dem_core::law::batch::V4,
) -> dem_core::law::batch::V4 {
    use dem_core::law::batch::{dot4, norm2_4, scale4, select4, sub4, F4};
    let lanes = c.lanes();
    let zero = lanes.zero();
    let w = sub4(&c.omega_rel, &scale4(&c.n, dot4(&c.omega_rel, &c.n)));
    // epsd_stiffness
    let kr = 2.25 * s_n * mu_r * mu_r * c.rstar * c.rstar;
    // rotate_onto_plane is rotate_scaled_onto_plane with num = den = 1 (x·1 = x exactly)
    let one = lanes.splat(1.0);
    let rot = crate::tangential::rotate_scaled_onto_plane4(m_k, &c.n, one, one);
    let m = sub4(&rot, &scale4(&w, kr * c.dt));
    let mmax = mu_r * c.rstar * f_n.max(zero);
    let m2 = norm2_4(&m);
    let full = m2.cmp_gt(mmax * mmax);
    let m_full = select4(m2.cmp_gt(zero), &scale4(&m, mmax / m2.sqrt()), &m);
    // epsd_inertia: a wall (mⱼ or rⱼ not finite) contributes nothing
    let (inf, ninf) = (lanes.splat(f64::INFINITY), lanes.splat(f64::NEG_INFINITY));
    let j_finite = c.mj.cmp_lt(inf) & c.mj.cmp_gt(ninf) & c.rj.cmp_lt(inf) & c.rj.cmp_gt(ninf);
    let a = 1.0 / (1.4 * c.mi * c.ri * c.ri);
    let b = F4::select(j_finite, 1.0 / (1.4 * c.mj * c.rj * c.rj), zero);
    let ir = 1.0 / (a + b);
    // epsd_damping
    let cr = eta_r * 2.0 * (ir * kr).sqrt();
    let damped = sub4(&m, &scale4(&w, cr));
    *m_k = select4(full, &m_full, &m);
    select4(full, &m_full, &damped)
}
