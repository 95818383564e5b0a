//! EEPA unit tests: the reference tables of contact-models.md §1.11 (Cases A, B, B′), the
//! closed-form hysteretic restitutions of §1.10 and the single-contact oracle of
//! verification.md §2.
#![allow(clippy::unwrap_used)]

use dem_contact::eepa::{Branch, ContactRadius, Eepa, EepaConfig, EepaHistory, TangentialModel};
use dem_core::law::PairLaw;
use dem_core::{Contact, Material, Vec3};

/// A quasi-static contact (no velocity) of overlap `delta` between radii `ri`, `rj`.
fn contact(delta: f64, ri: f64, rj: f64) -> Contact {
    let wall = !rj.is_finite();
    let rstar = if wall { ri } else { ri * rj / (ri + rj) };
    Contact {
        delta,
        n: Vec3::new(1.0, 0.0, 0.0),
        ri,
        rj,
        mi: 1e-3,
        mj: if wall { f64::INFINITY } else { 1e-3 },
        rstar,
        mstar: if wall { 1e-3 } else { 5e-4 },
        vn: 0.0,
        vt: Vec3::zeros(),
        omega_rel: Vec3::zeros(),
        dt: 1e-7,
        wall,
    }
}

fn mat() -> Material {
    Material::new("m", 2500.0, 5e7, 0.25)
}

fn linear_law(k1: f64, lambda_p: f64, k_adh: f64, pull_off: f64) -> Eepa {
    EepaConfig {
        k1: Some(k1),
        plasticity_ratio: Some(lambda_p),
        n: 1.0,
        x: 1.0,
        k_adh: Some(k_adh),
        pull_off_force: pull_off,
        restitution: 1.0,
        tangential: TangentialModel::Linear,
        ..Default::default()
    }
    .law(&mat(), &mat())
    .unwrap()
}

#[test]
fn case_a_linear_thakur_table() {
    let law = linear_law(1000.0, 0.5, 500.0, 1e-3);
    let rows: [(f64, Branch, f64); 20] = [
        (25.0, Branch::Virgin, 0.024),
        (50.0, Branch::Virgin, 0.049),
        (75.0, Branch::Virgin, 0.074),
        (100.0, Branch::Virgin, 0.099),
        (75.0, Branch::Elastic, 0.049),
        (50.0, Branch::Elastic, -0.001),
        (45.0, Branch::Elastic, -0.011),
        (40.0, Branch::Adhesive, -0.021),
        (30.0, Branch::Adhesive, -0.016),
        (20.0, Branch::Adhesive, -0.011),
        (22.0, Branch::Adhesive, -0.012),
        (25.0, Branch::Elastic, -0.006),
        (30.0, Branch::Elastic, 0.004),
        (40.0, Branch::Elastic, 0.024),
        (50.0, Branch::Elastic, 0.044),
        (60.0, Branch::Virgin, 0.059),
        (50.0, Branch::Elastic, 0.039),
        (20.0, Branch::Adhesive, -0.011),
        (10.0, Branch::Adhesive, -0.006),
        (0.0, Branch::Detached, 0.0),
    ];
    let mut h = EepaHistory::default();
    for (step, &(d_um, branch, f)) in rows.iter().enumerate() {
        let c = contact(d_um * 1e-6, 1e-3, 1e-3);
        let nf = law.normal(&c, &mut h);
        if step == 7 {
            // δ = δmin: the unloading line meets the adhesive curve; either label is exact
            assert!(matches!(nf.branch, Branch::Elastic | Branch::Adhesive), "step 8: {:?}", nf.branch);
        } else {
            assert_eq!(nf.branch, branch, "step {}: δ = {d_um} µm", step + 1);
        }
        // table values are exact to 1e-3 mN; assert to 1e-12 N absolute
        assert!(
            (nf.f_hys - f).abs() < 1e-12,
            "step {}: δ = {d_um} µm, F = {} N, expected {f} N",
            step + 1,
            nf.f_hys
        );
        let full = law.interact(&c, &mut h.clone());
        assert!((full.normal - f).abs() < 1e-12, "interact agrees with normal()");
        if step == 3 {
            assert!((h.p_line - 50e-6).abs() < 1e-15, "δp after δmax = 100 µm: {}", h.p_line);
        }
        if step == 10 {
            assert!((h.p_line - 27.5e-6).abs() < 1e-15, "reset δp = 27.5 µm: {}", h.p_line);
        }
        if step == 15 {
            assert!((h.p_line - 30e-6).abs() < 1e-15, "δp after rejoining at 60 µm: {}", h.p_line);
        }
    }
    assert_eq!(h, EepaHistory::default(), "history reset at detachment");
}

fn case_b_law(radius: ContactRadius) -> Eepa {
    EepaConfig {
        k1: None,
        plasticity_ratio: Some(0.5),
        n: 1.5,
        x: 1.5,
        surface_energy: Some(5.0),
        contact_radius: radius,
        pull_off_force: 1e-4,
        restitution: 1.0,
        ..Default::default()
    }
    .law(&mat(), &mat())
    .unwrap()
}

const CASE_B_LOAD: [(f64, Branch, f64); 10] = [
    (5.0, Branch::Virgin, 8.788889e-3),
    (10.0, Branch::Virgin, 2.504157e-2),
    (15.0, Branch::Virgin, 4.608802e-2),
    (20.0, Branch::Virgin, 7.101111e-2),
    (18.0, Branch::Elastic, 5.022035e-2),
    (16.0, Branch::Elastic, 3.055483e-2),
    (14.0, Branch::Elastic, 1.208304e-2),
    (13.0, Branch::Elastic, 3.319983e-3),
    (12.6, Branch::Elastic, -9.331587e-5),
    (12.5, Branch::Elastic, -9.382742e-4),
];

fn run_case_b(radius: ContactRadius, adhesive: [f64; 4], kadh: f64, dmin: f64) {
    let law = case_b_law(radius);
    let c0 = contact(1e-6, 1e-3, 1e-3);
    assert!(
        (law.k1_of(c0.rstar) - 7.950464e5).abs() / 7.950464e5 < 1e-6,
        "k1 = {}",
        law.k1_of(c0.rstar)
    );
    let mut h = EepaHistory::default();
    let mut rows: Vec<(f64, Branch, f64)> = CASE_B_LOAD.to_vec();
    for (d, f) in [12.0, 10.0, 5.0, 2.0].into_iter().zip(adhesive) {
        rows.push((d, Branch::Adhesive, f));
    }
    rows.push((0.0, Branch::Detached, 0.0));
    for &(d_um, branch, f) in &rows {
        let nf = law.normal(&contact(d_um * 1e-6, 1e-3, 1e-3), &mut h);
        assert_eq!(nf.branch, branch, "{radius:?}: δ = {d_um} µm");
        // 7 significant digits in the table: relative 1e-6
        let tol = 1e-6 * f.abs() + 1e-15;
        assert!(
            (nf.f_hys - f).abs() <= tol,
            "{radius:?}: δ = {d_um} µm: F = {:.7e} N, expected {f:.7e} N",
            nf.f_hys
        );
        if d_um == 20.0 {
            assert!(
                (h.p_line.powf(1.0 / 1.5) - 12.59921e-6).abs() < 1e-11,
                "δp = {}",
                h.p_line.powf(1.0 / 1.5)
            );
            assert!(
                (h.k_adh - kadh).abs() / kadh < 1e-6,
                "{radius:?}: k_adh = {}, expected {kadh}",
                h.k_adh
            );
            // δmin where the unloading line meets the adhesive curve: k2(δⁿ − δpⁿ) = −k_adh δⁿ
            let k2 = 2.0 * law.k1_of(5e-4);
            let dmin_law = (k2 * h.p_line / (k2 + h.k_adh)).powf(1.0 / 1.5);
            assert!(
                (dmin_law - dmin).abs() / dmin < 1e-6,
                "{radius:?}: δmin = {dmin_law}, expected {dmin}"
            );
        }
    }
}

#[test]
fn case_b_delta_gamma_geometric_table() {
    run_case_b(
        ContactRadius::Geometric,
        [-2.649109e-3, -2.039173e-3, -7.856010e-4, -2.734449e-4],
        6.132202e4,
        12.28535e-6,
    );
}

#[test]
fn case_b_prime_delta_gamma_hertzian_table() {
    run_case_b(
        ContactRadius::Hertzian,
        [-1.885249e-3, -1.458085e-3, -5.801556e-4, -2.214708e-4],
        4.294642e4,
        12.37734e-6,
    );
}

#[test]
fn case_b_pull_off_force_is_f0_minus_delta_f_adh() {
    // f_min = f0 − Δf_adh: −2.740570e-3 N (geometric), −1.970113e-3 N (hertzian); reached at δmin
    for (radius, f_min, dmin) in [
        (ContactRadius::Geometric, -2.740570e-3, 12.28535e-6),
        (ContactRadius::Hertzian, -1.970113e-3, 12.37734e-6),
    ] {
        let law = case_b_law(radius);
        let mut h = EepaHistory::default();
        for k in 1..=200 {
            law.normal(&contact(20e-6 * k as f64 / 200.0, 1e-3, 1e-3), &mut h);
        }
        let k2 = 2.0 * law.k1_of(5e-4);
        let dmin_law = (k2 * h.p_line / (k2 + h.k_adh)).powf(1.0 / 1.5);
        assert!(
            (dmin_law - dmin).abs() / dmin < 1e-6,
            "{radius:?}: δmin = {dmin_law}, expected {dmin}"
        );
        let f = law.normal(&contact(dmin_law, 1e-3, 1e-3), &mut h.clone()).f_hys;
        assert!(
            (f - f_min).abs() / f_min.abs() < 1e-6,
            "{radius:?}: F(δmin) = {f}, expected {f_min}"
        );
        // and it is the most tensile force of the unloading path (displacement control)
        let lowest = (1..=2000)
            .map(|k| law.normal(&contact(20e-6 * k as f64 / 2000.0, 1e-3, 1e-3), &mut h.clone()).f_hys)
            .fold(f64::INFINITY, f64::min);
        assert!(
            lowest >= f - 1e-15 && (lowest - f).abs() < 2e-3 * f.abs(),
            "{radius:?}: path minimum {lowest} vs F(δmin) = {f}"
        );
    }
}

#[test]
fn wall_contact_gets_delta_gamma_adhesion() {
    // A wall is a half-space: a_p = √(2Rδp − δp²), so the Δγ adhesion is not lost (LIGGGHTS bug).
    let law = case_b_law(ContactRadius::Geometric);
    let r = 1e-3;
    let mut h = EepaHistory::default();
    for k in 1..=100 {
        law.normal(&contact(20e-6 * k as f64 / 100.0, r, f64::INFINITY), &mut h);
    }
    let k1 = law.k1_of(r);
    let k2 = 2.0 * k1;
    let p = h.p_line;
    let dp = p.powf(1.0 / 1.5);
    let a = (dp * (2.0 * r - dp)).sqrt();
    let df = 1.5 * std::f64::consts::PI * 5.0 * a;
    assert!(df < 0.5 * k2 * p, "cap inactive");
    let dmin = (p - df / k2).powf(1.0 / 1.5);
    let kadh = df / dmin.powf(1.5);
    assert!((h.k_adh - kadh).abs() / kadh < 1e-12, "wall k_adh = {}, expected {kadh}", h.k_adh);
    let f = law.normal(&contact(dmin, r, f64::INFINITY), &mut h.clone()).f_hys;
    assert!((f - (law.f0 - df)).abs() / df < 1e-9, "wall pull-off {f}, expected {}", law.f0 - df);
    assert!(df > 3e-3, "wall Δf_adh = {df} N is non-zero");
}

/// W_ret / W_load along a quasi-static path 0 → δmax → 0 (midpoint rule, N steps each way).
fn hysteretic_restitution(n: f64, lambda_p: f64) -> f64 {
    let law = EepaConfig {
        k1: Some(1e5),
        plasticity_ratio: Some(lambda_p),
        n,
        x: n,
        restitution: 1.0,
        ..Default::default()
    }
    .law(&mat(), &mat())
    .unwrap();
    let dmax = 1e-5;
    let steps = 100_000;
    let hstep = dmax / steps as f64;
    let mut h = EepaHistory::default();
    let (mut w_load, mut w_ret) = (0.0, 0.0);
    for k in 0..steps {
        w_load += law.normal(&contact((k as f64 + 0.5) * hstep, 1e-3, 1e-3), &mut h).f_hys * hstep;
    }
    law.normal(&contact(dmax, 1e-3, 1e-3), &mut h);
    for k in 0..steps {
        w_ret += law.normal(&contact(dmax - (k as f64 + 0.5) * hstep, 1e-3, 1e-3), &mut h).f_hys * hstep;
    }
    (w_ret / w_load).sqrt()
}

fn e_hys_closed_form(n: f64, lambda_p: f64) -> f64 {
    let dp = lambda_p.powf(1.0 / n);
    let k2 = 1.0 / (1.0 - lambda_p);
    let w_load = 1.0 / (n + 1.0);
    let w_ret = k2 * ((1.0 - dp.powf(n + 1.0)) / (n + 1.0) - dp.powf(n) * (1.0 - dp));
    (w_ret / w_load).sqrt()
}

#[test]
#[allow(clippy::approx_constant)] // 0.707107 is the §1.10 table value (√½ to 6 decimals)
fn closed_form_hysteretic_restitution_table() {
    let table = [(0.2, 0.894427, 0.867899), (0.5, 0.707107, 0.667039), (0.8, 0.447214, 0.413090)];
    for (lp, e1, e15) in table {
        for (n, e_tab) in [(1.0, e1), (1.5, e15)] {
            let e = hysteretic_restitution(n, lp);
            let e_cf = e_hys_closed_form(n, lp);
            eprintln!("e_hys λp = {lp}, n = {n}: path {e:.7}, closed form {e_cf:.7}, table {e_tab}");
            assert!((e - e_cf).abs() < 1e-8, "λp = {lp}, n = {n}: path {e} vs closed form {e_cf}");
            assert!((e - e_tab).abs() < 1e-6, "λp = {lp}, n = {n}: e_hys = {e:.7}, table {e_tab}");
        }
    }
}

/// Undamped 1-DOF impact m* δ̈ = −F(δ) at speed `v` (m/s) with velocity Verlet and step `dt`:
/// the rebound speed ratio, or 0 when the contact sticks (δ increases again before separating).
fn impact(law: &Eepa, mstar: f64, v: f64, dt: f64) -> f64 {
    let mut h = EepaHistory::default();
    let mut c = contact(0.0, 1e-3, 1e-3);
    c.mstar = mstar;
    let force = |d: f64, vel: f64, h: &mut EepaHistory, c: &mut Contact| {
        c.delta = d;
        c.vn = -vel;
        law.interact(c, h).normal
    };
    let (mut d, mut vel) = (0.0, v);
    let mut acc = -force(d, vel, &mut h, &mut c) / mstar;
    let mut unloading = false;
    for _ in 0..100_000_000u64 {
        d += vel * dt + 0.5 * acc * dt * dt;
        let vh = vel + 0.5 * acc * dt;
        let a1 = -force(d, vh, &mut h, &mut c) / mstar;
        vel = vh + 0.5 * a1 * dt;
        acc = a1;
        if vel < 0.0 {
            unloading = true;
        } else if unloading {
            return 0.0; // stuck: oscillates on the k2 lines
        }
        if d <= 0.0 && unloading {
            return -vel / v;
        }
    }
    f64::NAN
}

fn oracle_law() -> Eepa {
    // verification.md §2: k1 = 1e3, k2 = 5e3 (λp = 0.8), k_adh = 50 N/m, f0 = −1 mN, n = x = 1
    EepaConfig {
        k1: Some(1e3),
        k2: Some(5e3),
        n: 1.0,
        x: 1.0,
        k_adh: Some(50.0),
        pull_off_force: 1e-3,
        restitution: 1.0,
        tangential: TangentialModel::Linear,
        ..Default::default()
    }
    .law(&mat(), &mat())
    .unwrap()
}

#[test]
fn oracle_pull_off_vs_pre_load() {
    let law = oracle_law();
    assert!((law.lambda_p - 0.8).abs() < 1e-15);
    let table: [(f64, f64, f64, f64); 4] = [
        (0.02, 21.0, 16.8, -1.832e-3),
        (0.05, 51.0, 40.8, -3.020e-3),
        (0.1, 101.0, 80.8, -5.000e-3),
        (0.2, 201.0, 160.8, -8.960e-3),
    ];
    for (f_max, dmax_um, dp_um, f_min_tab) in table {
        let (k1, k2, ka, f0) = (1e3, 5e3, 50.0, -1e-3);
        let dmax = (f_max - f0) / k1;
        assert!((dmax - dmax_um * 1e-6).abs() < 1e-12, "δmax = {dmax}");
        // quasi-static load in 1000 steps to F_max
        let mut h = EepaHistory::default();
        let mut f_top = 0.0;
        for k in 1..=1000 {
            f_top = law.normal(&contact(dmax * k as f64 / 1000.0, 1e-3, 1e-3), &mut h).f_hys;
        }
        assert!((f_top - f_max).abs() / f_max < 1e-12, "F at δmax = {f_top}");
        assert!((h.p_line - dp_um * 1e-6).abs() < 1e-12, "δp = {}", h.p_line);
        // pull-off under displacement control: the minimum of F along the unloading path
        // (unimodal: down the k2 line, up the adhesive curve), found by golden-section search
        let f_of = |d: f64| law.normal(&contact(d, 1e-3, 1e-3), &mut h.clone()).f_hys;
        let (mut lo, mut hi) = (1e-9, dmax);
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
        let f_min_exact = f0 - ka * k2 * 0.8 * dmax / (k2 + ka);
        eprintln!("pull-off after F_max = {f_max} N: {f_min:.9e} N (exact {f_min_exact:.9e}, table {f_min_tab})");
        assert!(
            (f_min - f_min_exact).abs() / f_min_exact.abs() < 1e-6,
            "F_max = {f_max}: pull-off {f_min} vs {f_min_exact}"
        );
        assert!(
            (f_min - f_min_tab).abs() < 0.6e-6,
            "F_max = {f_max}: pull-off {f_min} vs table {f_min_tab} (4 digits)"
        );
    }
}

#[test]
fn oracle_impact_restitution_table() {
    let law = oracle_law();
    let table = [
        (0.02, 0.2844),
        (0.05, 0.3666),
        (0.1, 0.3893),
        (0.2, 0.3999),
        (0.5, 0.4062),
        (1.0, 0.4082),
    ];
    for (v, e_tab) in table {
        let e = impact(&law, 1e-3, v, 2e-8);
        eprintln!("oracle impact v = {v} m/s: e = {e:.5} (table {e_tab})");
        assert!((e - e_tab).abs() / e_tab < 1e-3, "v = {v} m/s: e = {e:.5}, table {e_tab}");
    }
}

#[test]
fn oracle_sticking_velocity() {
    let law = oracle_law();
    let (mut lo, mut hi) = (0.005, 0.02);
    assert_eq!(impact(&law, 1e-3, lo, 1e-7), 0.0, "sticks at {lo} m/s");
    assert!(impact(&law, 1e-3, hi, 1e-7) > 0.0, "rebounds at {hi} m/s");
    for _ in 0..24 {
        let mid = 0.5 * (lo + hi);
        if impact(&law, 1e-3, mid, 1e-7) > 0.0 {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    let v_crit = 0.5 * (lo + hi);
    eprintln!("critical sticking velocity {v_crit:.6} m/s (expected 0.01084)");
    assert!(
        (v_crit - 0.01084).abs() / 0.01084 < 1e-3,
        "critical sticking velocity {v_crit} m/s, expected 0.01084"
    );
}

#[test]
fn oracle_strong_adhesion_sticks_at_every_speed() {
    // k_adh = k1 = 1e3 N/m and f0 = −5 mN: sticks up to 10 m/s
    let law = EepaConfig {
        k1: Some(1e3),
        k2: Some(5e3),
        n: 1.0,
        x: 1.0,
        k_adh: Some(1e3),
        pull_off_force: 5e-3,
        restitution: 1.0,
        tangential: TangentialModel::Linear,
        ..Default::default()
    }
    .law(&mat(), &mat())
    .unwrap();
    for v in [0.01, 0.1, 1.0, 10.0] {
        assert_eq!(impact(&law, 1e-3, v, 1e-7 / v.max(1.0)), 0.0, "sticks at {v} m/s");
    }
    // without adhesion e → √(k1/k2) = 0.447214
    let plain = linear_law(1e3, 0.8, 0.0, 0.0);
    let e = impact(&plain, 1e-3, 0.1, 1e-8);
    assert!((e - 0.2f64.sqrt()).abs() < 1e-3, "e without adhesion {e}");
}

#[test]
fn undamped_hertzian_impact_restitution() {
    // n = 1.5, λp = 0.5: a dynamic impact restitutes e_hys = 0.667039 (closed form)
    let law = EepaConfig {
        k1: None,
        plasticity_ratio: Some(0.5),
        restitution: 1.0,
        ..Default::default()
    }
    .law(&mat(), &mat())
    .unwrap();
    let e = impact(&law, 5.235988e-6, 0.5, 2e-9);
    eprintln!("undamped Hertzian EEPA impact λp = 0.5: e = {e:.6} (closed form 0.667039)");
    assert!((e - 0.667039).abs() / 0.667039 < 1e-3, "e = {e}");
}

#[test]
fn damped_restitution_matches_input_for_lambda_zero() {
    // λp = 0, no adhesion: EEPA is Hertz with Hertzian damping; e = 0.5 is restituted (to 1 %)
    let law = EepaConfig {
        plasticity_ratio: Some(0.0),
        restitution: 0.5,
        ..Default::default()
    }
    .law(&mat(), &mat())
    .unwrap();
    let e = impact(&law, 5.235988e-6, 0.5, 2e-9);
    assert!((e - 0.5).abs() < 0.01, "e = {e}");
    // n = 1 uses the exact linear-dashpot coefficient: e = 0.5 to 0.5 %
    let lin = EepaConfig {
        k1: Some(1e4),
        plasticity_ratio: Some(0.0),
        n: 1.0,
        x: 1.0,
        restitution: 0.5,
        ..Default::default()
    }
    .law(&mat(), &mat())
    .unwrap();
    let e = impact(&lin, 5.235988e-6, 0.5, 1e-8);
    assert!((e - 0.5).abs() < 0.005, "linear e = {e}");
}

#[test]
fn friction_limit_uses_n_eff() {
    // On the adhesive branch N_eff = 0: no friction; on an unloading line N_eff = F_hys − f0 + k_adh δ.
    let law = EepaConfig {
        k1: Some(1000.0),
        plasticity_ratio: Some(0.5),
        n: 1.0,
        x: 1.0,
        k_adh: Some(500.0),
        pull_off_force: 1e-3,
        restitution: 1.0,
        friction: 0.5,
        tangential: TangentialModel::Linear,
        ..Default::default()
    }
    .law(&mat(), &mat())
    .unwrap();
    let mut h = EepaHistory::default();
    law.normal(&contact(100e-6, 1e-3, 1e-3), &mut h);
    let mut c = contact(45e-6, 1e-3, 1e-3);
    c.vt = Vec3::new(0.0, 1e3, 0.0); // large slip: the limit is reached
    let f = law.interact(&c, &mut h.clone());
    let n_eff = -0.011 + 1e-3 + 500.0 * 45e-6; // = 0.0125 N
    assert!(
        (f.tangential.norm() - 0.5 * n_eff).abs() < 1e-12,
        "F_t = {}, expected μ N_eff = {}",
        f.tangential.norm(),
        0.5 * n_eff
    );
    let mut c = contact(30e-6, 1e-3, 1e-3);
    c.vt = Vec3::new(0.0, 1e3, 0.0);
    let mut h2 = h;
    law.normal(&contact(40e-6, 1e-3, 1e-3), &mut h2);
    let f = law.interact(&c, &mut h2);
    assert!(
        f.tangential.norm() < 1e-15,
        "no friction on the adhesive branch: {}",
        f.tangential.norm()
    );
}

#[test]
fn bad_parameters_name_the_key() {
    let m = mat();
    let cases: Vec<(EepaConfig, &str)> = vec![
        (
            EepaConfig {
                k1: Some(1e3),
                k2: Some(500.0),
                ..Default::default()
            },
            "`k2`",
        ),
        (
            EepaConfig {
                k2: Some(500.0),
                ..Default::default()
            },
            "`k2`",
        ),
        (
            EepaConfig {
                plasticity_ratio: Some(1.0),
                ..Default::default()
            },
            "`plasticity_ratio`",
        ),
        (
            EepaConfig {
                k1: Some(-1.0),
                ..Default::default()
            },
            "`k1`",
        ),
        (
            EepaConfig {
                n: 0.5,
                ..Default::default()
            },
            "`n`",
        ),
        (
            EepaConfig {
                x: 4.0,
                ..Default::default()
            },
            "`x`",
        ),
        (
            EepaConfig {
                pull_off_force: -1.0,
                ..Default::default()
            },
            "`pull_off_force`",
        ),
        (
            EepaConfig {
                surface_energy: Some(-1.0),
                ..Default::default()
            },
            "`surface_energy`",
        ),
        (
            EepaConfig {
                surface_energy: Some(1.0),
                k_adh: Some(1.0),
                ..Default::default()
            },
            "`k_adh`",
        ),
        (
            EepaConfig {
                restitution: 1.5,
                ..Default::default()
            },
            "`restitution`",
        ),
        (
            EepaConfig {
                dt_reference_overlap: 0.0,
                ..Default::default()
            },
            "`dt_reference_overlap`",
        ),
    ];
    for (cfg, key) in cases {
        let e = cfg.law(&m, &m).err().map(|e| e.to_string()).unwrap_or_default();
        assert!(e.contains(key), "error for {key}: `{e}`");
        assert!(
            e.contains("allowed") || e.contains("exclusive") || e.contains("needs"),
            "error states the range: `{e}`"
        );
    }
    let rigid = Material::new("wall", 2500.0, f64::INFINITY, 0.25);
    let e = EepaConfig::default()
        .law(&rigid, &rigid)
        .err()
        .map(|e| e.to_string())
        .unwrap_or_default();
    assert!(e.contains("`k1`"), "{e}");
}

#[test]
fn stability_limit_from_the_k2_branch() {
    // n = 1: 0.2 π √(m*/k2) with m* = m_min/2
    let law = oracle_law();
    let dt = law.max_time_step(1e-3, 1e-3);
    let expected = 0.2 * std::f64::consts::PI * (0.5e-3f64 / 5e3).sqrt();
    assert!((dt - expected).abs() / expected < 1e-12, "dt = {dt}, expected {expected}");
    // n = 1.5: S_max = 1.5 k2 √(0.05 r_min), k2 = 2 k1(R* = r_min)
    let law = case_b_law(ContactRadius::Geometric);
    let dt = law.max_time_step(1e-3, 1e-5);
    let k2 = 2.0 * law.k1_of(1e-3);
    let s = 1.5 * k2 * (0.05e-3f64).sqrt();
    let expected = 0.2 * std::f64::consts::PI * (0.5e-5 / s).sqrt();
    assert!((dt - expected).abs() / expected < 1e-12, "dt = {dt}, expected {expected}");
}
