//! JKR and DMT unit tests (contact-models.md §4): pull-off forces, break-off overlap, zero-load
//! radius, contact hysteresis.
#![allow(clippy::unwrap_used)]

use dem_contact::dmt::{dmt_pull_off_force, DmtConfig, DmtHistory};
use dem_contact::jkr::{jkr_break_off_overlap, jkr_contact_radius, jkr_overlap, jkr_pull_off_force, JkrConfig, JkrHistory};
use dem_core::law::PairLaw;
use dem_core::material::effective_youngs;
use dem_core::{Contact, Material, Vec3};
use std::f64::consts::PI;

fn contact(delta: f64, ri: f64, rj: f64) -> Contact {
    let wall = !rj.is_finite();
    Contact {
        delta,
        n: Vec3::new(0.0, 1.0, 0.0),
        ri,
        rj,
        mi: 1e-5,
        mj: if wall { f64::INFINITY } else { 1e-5 },
        rstar: if wall { ri } else { ri * rj / (ri + rj) },
        mstar: if wall { 1e-5 } else { 5e-6 },
        vn: 0.0,
        vt: Vec3::zeros(),
        omega_rel: Vec3::zeros(),
        dt: 1e-8,
        wall,
    }
}

fn soft() -> Material {
    Material::new("soft", 1000.0, 1e7, 0.3)
}

const W: f64 = 0.05;

fn jkr() -> dem_contact::Jkr {
    JkrConfig {
        work_of_adhesion: W,
        restitution: 1.0,
        friction: 0.0,
        rolling: Default::default(),
        range_radius: 1e-3,
        tangential_history: Default::default(),
    }
    .law(&soft(), &soft())
    .unwrap()
}

#[test]
fn jkr_pull_off_under_force_control() {
    let law = jkr();
    let estar = effective_youngs(&soft(), &soft());
    let r = 5e-4;
    let fc = jkr_pull_off_force(W, r);
    assert!((fc + 1.5 * PI * W * r).abs() < 1e-18);
    // minimum of F(δ) on the stable branch: scan, then golden-section refine
    let f_of = |d: f64| {
        let mut h = JkrHistory {
            in_contact: 1.0,
            ..Default::default()
        };
        law.interact(&contact(d, 1e-3, 1e-3), &mut h).normal
    };
    let dc = jkr_break_off_overlap(W, estar, r);
    let (mut lo, mut hi) = (dc * 0.999, 5e-6);
    let g = 0.5 * (5f64.sqrt() - 1.0);
    for _ in 0..200 {
        let (a, b) = (hi - g * (hi - lo), lo + g * (hi - lo));
        if f_of(a) < f_of(b) {
            hi = b;
        } else {
            lo = a;
        }
    }
    let f_min = f_of(0.5 * (lo + hi));
    eprintln!("JKR pull-off (force control) {f_min:.9e} N, expected −3/2 π w R* = {fc:.9e} N");
    assert!((f_min - fc).abs() / fc.abs() < 1e-6, "JKR pull-off {f_min} vs {fc}");
    // at the analytical pull-off radius a³ = 9π w R*²/(8E*) the force is exactly F_c
    let a_p = (9.0 * PI * W * r * r / (8.0 * estar)).cbrt();
    let f = f_of(jkr_overlap(estar, W, r, a_p));
    assert!((f - fc).abs() / fc.abs() < 1e-9, "F(a_pull-off) = {f} vs {fc}");
}

#[test]
fn jkr_zero_load_radius_and_newton_inverse() {
    let estar = effective_youngs(&soft(), &soft());
    let r = 5e-4;
    let k = (2.0 * PI * W / estar).sqrt();
    let a0 = (9.0 * PI * W * r * r / (2.0 * estar)).cbrt();
    let d0 = jkr_overlap(estar, W, r, a0);
    let a = jkr_contact_radius(d0, r, k);
    assert!((a - a0).abs() / a0 < 1e-12, "a(δ0) = {a}, a0 = {a0}");
    let mut h = JkrHistory {
        in_contact: 1.0,
        ..Default::default()
    };
    let f = jkr().interact(&contact(d0, 1e-3, 1e-3), &mut h).normal;
    assert!(f.abs() < 1e-9 * 1.5 * PI * W * r, "F at zero-load radius = {f}");
    // inverse over the whole stable branch
    let ac = (PI * W * r * r / (8.0 * estar)).cbrt();
    for s in [1.0001, 1.01, 1.5, 3.0, 10.0, 100.0] {
        let a_true = ac * s;
        let d = jkr_overlap(estar, W, r, a_true);
        let a = jkr_contact_radius(d, r, k);
        assert!((a - a_true).abs() / a_true < 1e-9 * s.max(10.0), "a/ac = {s}: {a} vs {a_true}");
    }
}

#[test]
fn jkr_contact_persists_to_break_off_overlap() {
    let law = jkr();
    let estar = effective_youngs(&soft(), &soft());
    let r = 5e-4;
    let dc = jkr_break_off_overlap(W, estar, r);
    let dc_formula = -0.75 * (PI * PI * W * W * r / (estar * estar)).powf(1.0 / 3.0);
    assert!((dc - dc_formula).abs() < 1e-18);
    // range for range_radius = 1 mm (the largest R*)
    let range_expected = 0.75 * (PI * PI * W * W * 1e-3 / (estar * estar)).cbrt();
    assert!(
        (law.range() - range_expected).abs() / range_expected < 1e-12,
        "range {}",
        law.range()
    );
    // approach: no force at negative overlap before touching
    let mut h = JkrHistory::default();
    assert_eq!(law.interact(&contact(0.5 * dc, 1e-3, 1e-3), &mut h).normal, 0.0);
    assert_eq!(h.in_contact, 0.0);
    // snap-in at δ = 0⁺: F = −4/3 π w R*
    let f = law.interact(&contact(1e-15, 1e-3, 1e-3), &mut h).normal;
    assert!((f + 4.0 / 3.0 * PI * W * r).abs() / (PI * W * r) < 1e-6, "snap-in force {f}");
    assert_eq!(h.in_contact, 1.0);
    // separation: still in contact just above δc, with F → −5/6 π w R*
    let f = law.interact(&contact(dc * (1.0 - 1e-10), 1e-3, 1e-3), &mut h).normal;
    eprintln!(
        "JKR δc = {dc:.9e} m; F just above δc = {f:.6e} N (−5/6 π w R* = {:.6e})",
        -5.0 / 6.0 * PI * W * r
    );
    assert!((f + 5.0 / 6.0 * PI * W * r).abs() / (PI * W * r) < 1e-3, "F near δc = {f}");
    assert_eq!(h.in_contact, 1.0);
    // and breaks just below it
    let f = law.interact(&contact(dc * (1.0 + 1e-6), 1e-3, 1e-3), &mut h).normal;
    assert_eq!(f, 0.0);
    assert_eq!(h, JkrHistory::default(), "history reset at break-off");
}

#[test]
fn jkr_wall_contact_and_zero_adhesion_is_hertz() {
    let law = jkr();
    let mut h = JkrHistory::default();
    let f = law.interact(&contact(1e-6, 1e-3, f64::INFINITY), &mut h).normal;
    assert!(f.is_finite() && h.in_contact == 1.0, "wall: {f}");
    let hertz = JkrConfig {
        work_of_adhesion: 0.0,
        restitution: 1.0,
        friction: 0.0,
        rolling: Default::default(),
        range_radius: 1e-3,
        tangential_history: Default::default(),
    }
    .law(&soft(), &soft())
    .unwrap();
    assert_eq!(hertz.range(), 0.0);
    let estar = effective_youngs(&soft(), &soft());
    let d = 2e-6;
    let f = hertz.interact(&contact(d, 1e-3, 1e-3), &mut JkrHistory::default()).normal;
    let fh = 4.0 / 3.0 * estar * (5e-4f64).sqrt() * d.powf(1.5);
    assert!((f - fh).abs() / fh < 1e-12, "w = 0: {f} vs Hertz {fh}");
    assert_eq!(hertz.interact(&contact(-1e-9, 1e-3, 1e-3), &mut JkrHistory::default()).normal, 0.0);
}

#[test]
fn dmt_pull_off() {
    let law = DmtConfig {
        work_of_adhesion: W,
        restitution: 1.0,
        friction: 0.0,
        rolling: Default::default(),
        tangential_history: Default::default(),
    }
    .law(&soft(), &soft())
    .unwrap();
    let r = 5e-4;
    let fc = dmt_pull_off_force(W, r);
    assert!((fc - 2.0 * PI * W * r).abs() < 1e-18);
    // the most tensile force, at δ → 0⁺, is −2π w R*; zero force at separation
    let f0 = law.interact(&contact(1e-18, 1e-3, 1e-3), &mut DmtHistory::default()).normal;
    eprintln!("DMT pull-off {f0:.9e} N, expected −2π w R* = {:.9e} N", -fc);
    assert!((f0 + fc).abs() / fc < 1e-9, "DMT F(0⁺) = {f0}, expected {}", -fc);
    let f_min = (1..=1000)
        .map(|k| {
            law.interact(&contact(1e-9 * k as f64, 1e-3, 1e-3), &mut DmtHistory::default())
                .normal
        })
        .fold(f64::INFINITY, f64::min);
    assert!(f_min > -fc && f_min + fc < 1e-3 * fc, "min over δ > 0: {f_min}");
    assert_eq!(law.interact(&contact(0.0, 1e-3, 1e-3), &mut DmtHistory::default()).normal, 0.0);
    // Hertz part
    let estar = effective_youngs(&soft(), &soft());
    let d = 3e-6;
    let f = law.interact(&contact(d, 1e-3, 1e-3), &mut DmtHistory::default()).normal;
    let expected = 4.0 / 3.0 * estar * r.sqrt() * d.powf(1.5) - fc;
    assert!(
        (f - expected).abs() / expected.abs() < 1e-12,
        "DMT F({d}) = {f}, expected {expected}"
    );
}

#[test]
fn bad_parameters_and_time_steps() {
    let e = JkrConfig {
        work_of_adhesion: -1.0,
        restitution: 1.0,
        friction: 0.0,
        rolling: Default::default(),
        range_radius: 1.0,
        tangential_history: Default::default(),
    }
    .law(&soft(), &soft())
    .err()
    .map(|e| e.to_string())
    .unwrap_or_default();
    assert!(e.contains("`work_of_adhesion`") && e.contains("allowed"), "{e}");
    let e = JkrConfig {
        work_of_adhesion: 0.1,
        restitution: 1.0,
        friction: 0.0,
        rolling: Default::default(),
        range_radius: 0.0,
        tangential_history: Default::default(),
    }
    .law(&soft(), &soft())
    .err()
    .map(|e| e.to_string())
    .unwrap_or_default();
    assert!(e.contains("`range_radius`") && e.contains("allowed"), "{e}");
    let e = DmtConfig {
        work_of_adhesion: f64::NAN,
        restitution: 1.0,
        friction: 0.0,
        rolling: Default::default(),
        tangential_history: Default::default(),
    }
    .law(&soft(), &soft())
    .err()
    .map(|e| e.to_string())
    .unwrap_or_default();
    assert!(e.contains("`work_of_adhesion`"), "{e}");
    // Rayleigh time of the smallest particle (as Hertz-Mindlin)
    let rho = 1000.0;
    let r = 1e-3;
    let m = rho * 4.0 / 3.0 * PI * r * r * r;
    let g = 1e7 / (2.0 * 1.3);
    let tr = PI * r * (rho / g).sqrt() / (0.1631 * 0.3 + 0.8766);
    assert!((jkr().max_time_step(r, m) - tr).abs() / tr < 1e-12);
}
