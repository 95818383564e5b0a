//! Reference values of the Hertz-Mindlin, linear spring-dashpot and EPSD rolling parts.
//!
//! Expected numbers: `/work/shared/physics/contact-models.md` §3.1 (Hertz-Mindlin: two spheres
//! R = 1 mm, ρ = 2500 kg/m³, E = 5e7 Pa, ν = 0.25, e = 0.5; F_n, S_n, S_t, c_n, c_t at δ = 1 µm
//! and 10 µm; E*, G*, R*, m, m*, β, T_R, δ_max and t_c at v = 0.5 m/s), §3.2 (linear: k_n = 1e4
//! N/m, γ_n, t_c) and §3.3 (EPSD: k_r, I_r, C_r). Tolerance: 1e-6 relative, or half a unit of the
//! last printed digit where the document prints fewer than 7 significant digits (then stated).
//!
//! Also: the full `HertzMindlin` law through `PairLaw::interact` returns F = F_el − c_n v_n and the
//! first-step Mindlin force; rolling type A gives |M| = μr R* F_N against the tangential relative
//! rotation; type C grows with k_r, is damped by C_r, and saturates at μr R* F_N.
#![allow(clippy::unwrap_used)]

use dem_contact::damping::{beta, hertz_coefficient, linear_coefficient, TWO_SQRT_5_6};
use dem_contact::hertz_mindlin::{hertz_force, hertz_normal_stiffness, mindlin_stiffness, HertzMindlinHistory};
use dem_contact::rolling::{epsd_damping, epsd_inertia, epsd_stiffness, rolling_torque};
use dem_contact::{HertzMindlinConfig, RollingConfig};
use dem_core::material::{effective_shear, effective_youngs};
use dem_core::timestep::{hertz_collision_time, hertz_max_overlap, linear_collision_time, rayleigh_time};
use dem_core::{Contact, Material, PairLaw, Vec3};
use std::f64::consts::PI;

const R: f64 = 1e-3;
const RHO: f64 = 2500.0;

fn mat() -> Material {
    Material::new("ref", RHO, 5e7, 0.25)
}

fn mass() -> f64 {
    RHO * 4.0 / 3.0 * PI * R.powi(3)
}

/// |got − want| ≤ 1e-6 |want|.
fn close(what: &str, got: f64, want: f64) {
    close_tol(what, got, want, 1e-6);
}

fn close_tol(what: &str, got: f64, want: f64, tol: f64) {
    let e = (got - want).abs() / want.abs();
    assert!(e <= tol, "{what}: got {got:.9e}, want {want:.9e} (rel. error {e:.2e} > {tol:e})");
}

/// Effective properties of §3.1.
fn effective() -> (f64, f64, f64, f64) {
    let (a, b) = (mat(), mat());
    let estar = effective_youngs(&a, &b);
    let gstar = effective_shear(&a, &b);
    let rstar = R * R / (R + R);
    let m = mass();
    (estar, gstar, rstar, m * m / (m + m))
}

#[test]
fn hertz_mindlin_effective_properties() {
    let (estar, gstar, rstar, mstar) = effective();
    close("E*", estar, 2.666667e7);
    close("G*", gstar, 5.714286e6);
    close("R*", rstar, 5e-4);
    close("m", mass(), 1.047198e-5);
    close("m*", mstar, 5.235988e-6);
    // β is printed with 6 significant digits: ±5e-7 absolute = 2.3e-6 relative.
    close_tol("β(0.5)", beta(0.5), -0.215454, 2.4e-6);
    assert_eq!(beta(1.0), 0.0);
    assert_eq!(beta(0.0), -1.0);
    close("2√(5/6)", TWO_SQRT_5_6, 2.0 * (5.0_f64 / 6.0).sqrt());
}

#[test]
fn hertz_mindlin_force_stiffness_damping_table() {
    let (estar, gstar, rstar, mstar) = effective();
    let b = beta(0.5);
    // δ, F_n, S_n, S_t, c_n, c_t (§3.1 table)
    let table = [
        (1e-6, 7.950464e-4, 1.192570e3, 1.022203e3, 3.108384e-2, 2.877804e-2),
        (10e-6, 2.514157e-2, 3.771236e3, 3.232488e3, 5.527575e-2, 5.117540e-2),
    ];
    for (d, f, sn, st, cn, ct) in table {
        let tag = format!("δ = {d:e}");
        close(&format!("{tag} F_n"), hertz_force(estar, rstar, d), f);
        let s_n = hertz_normal_stiffness(estar, rstar, d);
        let s_t = mindlin_stiffness(gstar, rstar, d);
        close(&format!("{tag} S_n"), s_n, sn);
        close(&format!("{tag} S_t"), s_t, st);
        close(&format!("{tag} c_n"), hertz_coefficient(b, s_n, mstar), cn);
        close(&format!("{tag} c_t"), hertz_coefficient(b, s_t, mstar), ct);
        // S_n is the derivative of F_n (central difference)
        let h = d * 1e-5;
        let dfdd = (hertz_force(estar, rstar, d + h) - hertz_force(estar, rstar, d - h)) / (2.0 * h);
        close_tol(&format!("{tag} dF/dδ = S_n"), dfdd, s_n, 1e-8);
    }
}

#[test]
fn hertz_time_scales() {
    let (estar, _, rstar, mstar) = effective();
    let g = mat().shear_modulus();
    close("T_R", rayleigh_time(R, RHO, g, 0.25), 3.828759e-5);
    let dmax = hertz_max_overlap(mstar, rstar, estar, 0.5);
    close("δ_max(v = 0.5)", dmax, 2.115351e-5);
    let tc = hertz_collision_time(mstar, rstar, estar, 0.5);
    // §3.1 prints t_c = 1.245965e-4 s, which is the formula with the rounded constant 2.87
    // (§3.1 writes "t_c = 2.87 (...)^{1/5}"); `hertz_collision_time` uses the exact 2.868266 of
    // verification.md §1.2, so the spec value is matched after rescaling the constant, and the
    // function is checked against the independent form t_c = 2.943275 δ_max / v.
    close("t_c(v = 0.5) × 2.87/2.868266", tc * 2.87 / 2.868266, 1.245965e-4);
    close("t_c = 2.943275 δ_max / v", tc, 2.943275 * dmax / 0.5);
}

#[test]
fn linear_spring_dashpot_reference() {
    let (kn, mstar, e) = (1e4, 5.235988e-6, 0.5);
    let gamma = linear_coefficient(beta(e), kn, mstar);
    close("γ_n", gamma, 9.860147e-2);
    let tc = linear_collision_time(kn, mstar, gamma);
    close("t_c", tc, 7.361574e-5);
    close("exp(−γ t_c / 2m*) = e", (-gamma * tc / (2.0 * mstar)).exp(), e);
}

#[test]
fn epsd_rolling_reference() {
    let (_, _, rstar, _) = effective();
    let kr = epsd_stiffness(3771.236, 0.1, rstar);
    close("k_r", kr, 2.121320e-5);
    let m = mass();
    let ir = epsd_inertia(m, R, m, R);
    close("I_r", ir, 7.330383e-12);
    // C_r is printed with 4 significant digits: ±5e-13 absolute = 6.7e-5 relative.
    let cr = epsd_damping(0.3, ir, kr);
    close_tol("C_r", cr, 7.482e-9, 6.7e-5);
    close("C_r (full precision)", cr, 0.3 * 2.0 * (ir * kr).sqrt());
    // a wall (m_j = ∞) contributes nothing to I_r
    close("I_r wall", epsd_inertia(m, R, f64::INFINITY, f64::INFINITY), 1.4 * m * R * R);
}

/// A hand-made pair contact of two reference spheres along n = x̂.
fn contact(delta: f64, vn: f64, vt: Vec3, omega_rel: Vec3, dt: f64) -> Contact {
    let m = mass();
    Contact {
        delta,
        n: Vec3::x(),
        ri: R,
        rj: R,
        mi: m,
        mj: m,
        rstar: R / 2.0,
        mstar: m / 2.0,
        vn,
        vt,
        omega_rel,
        dt,
        wall: false,
    }
}

#[test]
fn full_law_normal_force_is_elastic_minus_damping() {
    let law = HertzMindlinConfig {
        restitution: 0.5,
        friction: 0.5,
        rolling: RollingConfig::None,
        tangential_history: Default::default(),
    }
    .law(&mat(), &mat())
    .unwrap();
    let (estar, gstar, rstar, mstar) = effective();
    for (d, vn) in [(1e-6, -0.3), (10e-6, -0.1), (10e-6, 0.2), (1e-6, 0.0)] {
        let mut h = HertzMindlinHistory::default();
        let f = law.interact(&contact(d, vn, Vec3::zeros(), Vec3::zeros(), 1e-7), &mut h);
        let f_el = hertz_force(estar, rstar, d);
        let c_n = hertz_coefficient(beta(0.5), hertz_normal_stiffness(estar, rstar, d), mstar);
        close(&format!("F_n(δ={d:e}, v_n={vn})"), f.normal, f_el - c_n * vn);
        assert_eq!(f.tangential, Vec3::zeros());
        assert_eq!(f.torque, Vec3::zeros());
    }
    // out of contact: no force, history reset
    let mut h = HertzMindlinHistory {
        xi: [1.0, 2.0, 3.0],
        m_roll: [4.0, 5.0, 6.0],
    };
    let f = law.interact(&contact(-1e-9, -0.1, Vec3::y(), Vec3::z(), 1e-7), &mut h);
    assert_eq!((f.normal, f.tangential, f.torque), (0.0, Vec3::zeros(), Vec3::zeros()));
    assert_eq!((h.xi, h.m_roll), ([0.0; 3], [0.0; 3]));
    // first step of a sticking tangential contact: F_t = −S_t v_t dt − c_t v_t (below μ F_n)
    let (d, dt) = (10e-6, 1e-7);
    let vt = Vec3::new(0.0, 1e-3, -2e-3);
    let mut h = HertzMindlinHistory::default();
    let f = law.interact(&contact(d, 0.0, vt, Vec3::zeros(), dt), &mut h);
    let s_t = mindlin_stiffness(gstar, rstar, d);
    let c_t = hertz_coefficient(beta(0.5), s_t, mstar);
    let want = -(vt * (s_t * dt)) - vt * c_t;
    assert!(want.norm() < 0.5 * hertz_force(estar, rstar, d));
    assert!(
        (f.tangential - want).norm() <= 1e-9 * want.norm(),
        "F_t {:?} vs {want:?}",
        f.tangential
    );
    close("ξ after one step", Vec3::from(h.xi).norm(), (vt * dt).norm());
    // sliding: |F_t| = μ F_el (Coulomb limit on the elastic normal force), spring reset to −F_t/S_t
    let fast = Vec3::new(0.0, 10.0, 0.0);
    let mut h = HertzMindlinHistory::default();
    let f = law.interact(&contact(d, -0.1, fast, Vec3::zeros(), dt), &mut h);
    close("|F_t| sliding = μ F_el", f.tangential.norm(), 0.5 * hertz_force(estar, rstar, d));
    assert!(f.tangential.dot(&fast) < 0.0, "friction opposes the slip");
    close("ξ reset = |F_t|/S_t", Vec3::from(h.xi).norm(), f.tangential.norm() / s_t);
}

#[test]
fn rolling_type_a_constant_torque() {
    let (mu_r, f_n, s_n) = (0.1, 0.02514157, 3771.236);
    let cfg = RollingConfig::Constant { mu_r };
    // ω_rel has a twist part along n = x̂ that must not count: tangential part (0, 3, 4)
    let w = Vec3::new(5.0, 3.0, 4.0);
    let c = contact(10e-6, 0.0, Vec3::zeros(), w, 1e-7);
    let mut mk = Vec3::zeros();
    let m = rolling_torque(&cfg, &c, f_n, s_n, &mut mk);
    close("|M| type A = μr R* F_N", m.norm(), mu_r * (R / 2.0) * f_n);
    let dir = Vec3::new(0.0, -0.6, -0.8);
    assert!(
        (m.normalize() - dir).norm() < 1e-12,
        "M {m:?} must oppose the tangential relative rotation"
    );
    assert_eq!(mk, Vec3::zeros(), "type A keeps no history");
    // independent of the rotation rate
    let m2 = rolling_torque(&cfg, &contact(10e-6, 0.0, Vec3::zeros(), w * 1e-3, 1e-7), f_n, s_n, &mut mk);
    close("|M| at ω/1000", m2.norm(), m.norm());
    // no rotation, no torque; tension (F_N ≤ 0), no torque
    assert_eq!(
        rolling_torque(&cfg, &contact(10e-6, 0.0, Vec3::zeros(), Vec3::zeros(), 1e-7), f_n, s_n, &mut mk),
        Vec3::zeros()
    );
    assert_eq!(rolling_torque(&cfg, &c, -1.0, s_n, &mut mk), Vec3::zeros());
    // through the full law: limited by the elastic normal force
    let law = HertzMindlinConfig {
        restitution: 0.5,
        friction: 0.5,
        rolling: cfg,
        tangential_history: Default::default(),
    }
    .law(&mat(), &mat())
    .unwrap();
    let mut h = HertzMindlinHistory::default();
    let f = law.interact(&contact(10e-6, -0.2, Vec3::zeros(), w, 1e-7), &mut h);
    let (estar, _, rstar, _) = effective();
    close(
        "full law |M| = μr R* F_el",
        f.torque.norm(),
        mu_r * rstar * hertz_force(estar, rstar, 10e-6),
    );
    assert!(f.torque.dot(&w) < 0.0);
}

#[test]
fn rolling_type_c_epsd_spring_damper_and_saturation() {
    let (mu_r, eta_r, f_n, s_n, dt) = (0.1, 0.3, 0.02514157, 3771.236, 1e-6);
    let cfg = RollingConfig::Epsd { mu_r, eta_r };
    let rstar = R / 2.0;
    let kr = epsd_stiffness(s_n, mu_r, rstar);
    let m = mass();
    let cr = epsd_damping(eta_r, epsd_inertia(m, R, m, R), kr);
    let mmax = mu_r * rstar * f_n;
    let w = Vec3::new(0.0, 0.0, 2.0); // tangential (n = x̂)
    let c = contact(10e-6, 0.0, Vec3::zeros(), w, dt);
    let mut mk = Vec3::zeros();
    // first step: spring −k_r ω dt plus dashpot −C_r ω
    let t1 = rolling_torque(&cfg, &c, f_n, s_n, &mut mk);
    close("EPSD spring after one step", mk.norm(), kr * w.norm() * dt);
    close("EPSD first-step torque", t1.z, -kr * w.z * dt - cr * w.z);
    // keep rolling: the spring grows linearly until μr R* F_N, then stays there, undamped
    let steps_to_full = (mmax / (kr * w.norm() * dt)).ceil() as usize;
    let mut last = Vec3::zeros();
    for k in 1..steps_to_full + 10 {
        last = rolling_torque(&cfg, &c, f_n, s_n, &mut mk);
        if k + 1 < steps_to_full {
            close_tol("EPSD spring grows with k_r", mk.norm(), kr * w.norm() * dt * (k + 1) as f64, 1e-9);
        }
    }
    close("EPSD saturated |M| = μr R* F_N", last.norm(), mmax);
    close("EPSD saturated spring", mk.norm(), mmax);
    assert!(last.dot(&w) < 0.0, "saturated torque opposes the rotation");
    // reversing the rotation unloads elastically with k_r (dashpot back on)
    let back = contact(10e-6, 0.0, Vec3::zeros(), -w, dt);
    let t = rolling_torque(&cfg, &back, f_n, s_n, &mut mk);
    close("EPSD unloading spring", mk.norm(), mmax - kr * w.norm() * dt);
    close("EPSD unloading torque", t.z, -(mmax - kr * w.norm() * dt) + cr * w.z);
    // a smaller normal force caps the stored torque at once
    let t = rolling_torque(&cfg, &back, 0.5 * f_n, s_n, &mut mk);
    assert!(t.norm() <= 0.5 * mmax * (1.0 + 1e-12) && mk.norm() <= 0.5 * mmax * (1.0 + 1e-12));
}

/// `hertz_mindlin` without rolling builds the 24-byte-history variant; it must give exactly the
/// forces of the full law with `rolling = none`, step after step (same bits), while its
/// tangential spring loads, slides and unloads.
#[test]
fn hertz_mindlin_sliding_equals_full_law_without_rolling() {
    use dem_contact::hertz_mindlin::{HertzMindlinSliding, HertzMindlinSlidingHistory};
    let full = HertzMindlinConfig {
        restitution: 0.5,
        friction: 0.5,
        rolling: RollingConfig::None,
        tangential_history: Default::default(),
    }
    .law(&mat(), &mat())
    .unwrap();
    let slim = HertzMindlinSliding(full.clone());
    let (mut hf, mut hs) = (HertzMindlinHistory::default(), HertzMindlinSlidingHistory::default());
    for k in 0..400 {
        let t = k as f64 / 400.0;
        let d = 10e-6 * (std::f64::consts::PI * t).sin() - 1e-7;
        let vt = Vec3::new(0.0, 0.5 * (7.0 * t).cos(), 0.2);
        let c = contact(d, -0.01 * (3.0 * t).cos(), vt, Vec3::new(1.0, 0.0, 0.0), 1e-7);
        let a = full.interact(&c, &mut hf);
        let b = slim.interact(&c, &mut hs);
        assert_eq!(a.normal.to_bits(), b.normal.to_bits(), "step {k}: normal force");
        assert_eq!(a.tangential, b.tangential, "step {k}: tangential force");
        assert_eq!(a.torque, b.torque, "step {k}: torque");
        assert_eq!(hf.xi, hs.xi, "step {k}: spring");
    }
    assert_eq!(hf.m_roll, [0.0; 3]);
}
