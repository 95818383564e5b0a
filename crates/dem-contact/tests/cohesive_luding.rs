//! Luding (2008) unit tests: Case C of contact-models.md §2.2, both adhesive updates.
#![allow(clippy::unwrap_used)]

use dem_contact::luding::{AdhesiveUpdate, Luding, LudingConfig, LudingHistory};
use dem_core::law::PairLaw;
use dem_core::{Contact, Vec3};

fn contact(delta: f64) -> Contact {
    Contact {
        delta,
        n: Vec3::new(0.0, 0.0, 1.0),
        ri: 1e-3,
        rj: 1e-3,
        mi: 1e-5,
        mj: 1e-5,
        rstar: 5e-4,
        mstar: 5e-6,
        vn: 0.0,
        vt: Vec3::zeros(),
        omega_rel: Vec3::zeros(),
        dt: 1e-7,
        wall: false,
    }
}

fn case_c(update: AdhesiveUpdate) -> Luding {
    LudingConfig {
        k1: 1000.0,
        k2_max: 5000.0,
        kc: 1000.0,
        phi_f: 0.05,
        pull_off_force: 0.0,
        adhesive_update: update,
        restitution: 1.0,
        friction: 0.0,
        kt_ratio: 2.0 / 7.0,
        rolling: Default::default(),
    }
    .law()
    .unwrap()
}

/// Case C path (µm) and forces (N): (δ, constant-k2 update, consistent update, abs tolerance =
/// half a unit of the table's last digit for the 4-digit rows).
const CASE_C: [(f64, f64, f64, f64); 13] = [
    (10.0, 0.01, 0.01, 1e-12),
    (20.0, 0.02, 0.02, 1e-12),
    (30.0, 0.03, 0.03, 1e-12),
    (40.0, 0.04, 0.04, 1e-12),
    (35.0, 0.0222, 0.0222, 1e-9),
    (30.0, 0.0044, 0.0044, 1e-9),
    (25.0, -0.0134, -0.0134, 1e-9),
    (22.456, -0.022456, -0.022456, 1e-9),
    (20.0, -0.020, -0.020, 1e-12),
    (10.0, -0.010, -0.010, 1e-12),
    (12.0, 3.864e-3, -5.008e-3, 1e-6),
    (15.0, 1.047e-2, 2.479e-3, 5e-6),
    (20.0, 0.020, 1.496e-2, 5e-6),
];

fn run(update: AdhesiveUpdate) -> Vec<(f64, f64)> {
    let law = case_c(update);
    let mut h = LudingHistory::default();
    let mut out = Vec::new();
    for (k, &(d, f_const, f_cons, tol)) in CASE_C.iter().enumerate() {
        let f = law.normal(&contact(d * 1e-6), &mut h).f_hys;
        let expected = if update == AdhesiveUpdate::Consistent { f_cons } else { f_const };
        assert!(
            (f - expected).abs() <= tol,
            "{update:?} row {}: δ = {d} µm, F = {f:.6e} N, expected {expected:.6e} ± {tol:e}",
            k + 1
        );
        if k == 3 {
            // after δmax = 40 µm: k2 = 3560 N/m, δmin = 22.456 µm
            let k2 = law.k2_of(h.delta_max, law.delta_star(5e-4));
            assert!((k2 - 3560.0).abs() < 1e-9, "k2 = {k2}");
        }
        if k == 9 {
            let expected_dmax = if update == AdhesiveUpdate::Consistent { 23.37e-6 } else { 18.77e-6 };
            assert!(
                (h.delta_max - expected_dmax).abs() < 0.006e-6,
                "{update:?}: δmax → {} µm",
                h.delta_max * 1e6
            );
        }
        out.push((d, f));
    }
    out
}

#[test]
fn case_c_consistent_update_table() {
    let law = case_c(AdhesiveUpdate::Consistent);
    assert!((law.delta_star(5e-4) - 62.5e-6).abs() < 1e-15, "δ*max = {}", law.delta_star(5e-4));
    let rows = run(AdhesiveUpdate::Consistent);
    for (d, f) in rows {
        eprintln!("luding consistent δ = {d} µm: F = {f:.6e} N");
    }
}

#[test]
fn case_c_constant_k2_update_table() {
    let rows = run(AdhesiveUpdate::ConstantK2);
    for (d, f) in rows {
        eprintln!("luding constant-k2 δ = {d} µm: F = {f:.6e} N");
    }
}

#[test]
fn consistent_update_leaves_the_state_on_the_k2_line() {
    // Reversing at any point of the adhesive branch: the force is continuous (no jump).
    for update in [AdhesiveUpdate::Consistent, AdhesiveUpdate::ConstantK2] {
        let law = case_c(update);
        let mut h = LudingHistory::default();
        for d in [10.0, 20.0, 30.0, 40.0, 30.0, 22.0, 15.0, 10.0] {
            law.normal(&contact(d * 1e-6), &mut h);
        }
        let f_back = law.normal(&contact(10.0001e-6), &mut h).f_hys;
        let jump = (f_back + 0.010).abs();
        if update == AdhesiveUpdate::Consistent {
            assert!(jump < 1e-6, "consistent: jump {jump} N");
        } else {
            assert!(jump > 1e-3, "constant-k2: jump {jump} N (known defect of that update)");
        }
    }
}

#[test]
fn beyond_delta_star_the_contact_is_elastic_with_k2_max() {
    let law = case_c(AdhesiveUpdate::Consistent);
    let mut h = LudingHistory::default();
    for k in 1..=100 {
        law.normal(&contact(100e-6 * k as f64 / 100.0), &mut h);
    }
    // δ0 = φf 2R* = 50 µm; F = k̂2 (δ − δ0) on loading and unloading beyond δ*
    let f = law.normal(&contact(100e-6), &mut h).f_hys;
    assert!((f - 5000.0 * 50e-6).abs() < 1e-12, "F(100 µm) = {f}");
    let f = law.normal(&contact(80e-6), &mut h).f_hys;
    assert!((f - 5000.0 * 30e-6).abs() < 1e-12, "F(80 µm) = {f}");
    assert!((h.delta_max - 62.5e-6).abs() < 1e-15, "δmax clamped at δ* : {}", h.delta_max);
}

#[test]
fn pull_off_force_and_friction_limit() {
    let law = LudingConfig {
        k1: 1000.0,
        k2_max: 5000.0,
        kc: 1000.0,
        phi_f: 0.05,
        pull_off_force: 2e-3,
        adhesive_update: AdhesiveUpdate::Consistent,
        restitution: 1.0,
        friction: 0.4,
        kt_ratio: 2.0 / 7.0,
        rolling: Default::default(),
    }
    .law()
    .unwrap();
    let mut h = LudingHistory::default();
    let f = law.normal(&contact(1e-9), &mut h).f_hys;
    assert!((f - (-2e-3 + 1e-6)).abs() < 1e-15, "F at first touch = f0 + k1 δ: {f}");
    law.normal(&contact(40e-6), &mut h);
    let mut c = contact(30e-6);
    c.vt = Vec3::new(1e4, 0.0, 0.0);
    let out = law.interact(&c, &mut h);
    // unloading: F_hys − f0 = 0.0044 (±5e-5), N_eff = 0.0044 + kc δ = 0.0344
    let f_el = out.normal + 2e-3;
    let n_eff = f_el + 1000.0 * 30e-6;
    assert!(
        (out.tangential.norm() - 0.4 * n_eff).abs() < 1e-12,
        "F_t = {}, μ N_eff = {}",
        out.tangential.norm(),
        0.4 * n_eff
    );
    assert!(
        law.interact(&contact(0.0), &mut h).normal == 0.0 && h == LudingHistory::default(),
        "reset at separation"
    );
}

#[test]
fn bad_parameters_name_the_key() {
    let ok = LudingConfig {
        k1: 1000.0,
        k2_max: 5000.0,
        kc: 1000.0,
        phi_f: 0.05,
        pull_off_force: 0.0,
        adhesive_update: AdhesiveUpdate::Consistent,
        restitution: 0.5,
        friction: 0.3,
        kt_ratio: 2.0 / 7.0,
        rolling: Default::default(),
    };
    assert!(ok.law().is_ok());
    let cases = [
        (LudingConfig { k1: 0.0, ..ok.clone() }, "`k1`"),
        (
            LudingConfig {
                k2_max: 500.0,
                ..ok.clone()
            },
            "`k2_max`",
        ),
        (LudingConfig { kc: -1.0, ..ok.clone() }, "`kc`"),
        (LudingConfig { phi_f: 1.5, ..ok.clone() }, "`phi_f`"),
        (
            LudingConfig {
                pull_off_force: -1.0,
                ..ok.clone()
            },
            "`pull_off_force`",
        ),
        (
            LudingConfig {
                restitution: -0.1,
                ..ok.clone()
            },
            "`restitution`",
        ),
    ];
    for (cfg, key) in cases {
        let e = cfg.law().err().map(|e| e.to_string()).unwrap_or_default();
        assert!(e.contains(key) && e.contains("allowed"), "error for {key}: `{e}`");
    }
    // stability limit from k̂2: 0.2 π √(m*/k̂2), m* = m_min/2
    let dt = ok.law().unwrap().max_time_step(1e-3, 1e-5);
    let expected = 0.2 * std::f64::consts::PI * (0.5e-5f64 / 5000.0).sqrt();
    assert!((dt - expected).abs() / expected < 1e-12, "dt = {dt}");
}
