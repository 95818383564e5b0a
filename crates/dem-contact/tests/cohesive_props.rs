//! Property tests of the cohesive laws on random overlap paths (contact-models.md §1.11):
//! no NaN or infinity (δp → 0, δ → 0⁺, walls included), the EEPA force between the adhesive and
//! virgin curves, continuity except at detachment, and the pure power law for λp → 0.
#![allow(clippy::unwrap_used)]

use dem_contact::eepa::{ContactRadius, Eepa, EepaConfig, EepaHistory, TangentialModel};
use dem_contact::jkr::{JkrConfig, JkrHistory};
use dem_contact::luding::{AdhesiveUpdate, LudingConfig, LudingHistory};
use dem_contact::rolling::RollingConfig;
use dem_core::law::PairLaw;
use dem_core::{Contact, Material, Vec3};
use proptest::prelude::*;

fn contact(delta: f64, wall: bool, vn: f64) -> Contact {
    let (ri, rj) = (1e-3, if wall { f64::INFINITY } else { 0.7e-3 });
    Contact {
        delta,
        n: Vec3::new(0.0, 0.0, 1.0),
        ri,
        rj,
        mi: 1e-5,
        mj: if wall { f64::INFINITY } else { 0.4e-5 },
        rstar: if wall { ri } else { ri * rj / (ri + rj) },
        mstar: if wall { 1e-5 } else { 1e-5 * 0.4e-5 / 1.4e-5 },
        vn,
        vt: Vec3::new(vn * 0.3, -vn, 0.0),
        omega_rel: Vec3::new(10.0 * vn, 0.0, 1.0),
        dt: 1e-7,
        wall,
    }
}

fn mat() -> Material {
    Material::new("m", 2500.0, 5e7, 0.25)
}

/// A random EEPA configuration: exponents, λp, f0, adhesion form, contact radius, k1 source.
fn eepa_config() -> impl Strategy<Value = EepaConfig> {
    (
        prop_oneof![Just(1.0), Just(1.5), 1.0..2.5f64],
        prop_oneof![Just(None), (1.0..2.5f64).prop_map(Some)],
        prop_oneof![Just(0.0), Just(1e-12), 0.0..0.95f64],
        prop_oneof![Just(0.0), 0.0..1e-3f64],
        0..3u8,
        0.0..20.0f64,
        0.0..5e5f64,
        any::<bool>(),
        prop_oneof![Just(None), (1e3..1e6f64).prop_map(Some)],
        0.0..1.0f64,
    )
        .prop_map(|(n, x, lp, f0, adh, dg, ka, geo, k1, e)| EepaConfig {
            k1,
            plasticity_ratio: Some(lp),
            n,
            x: x.unwrap_or(n),
            pull_off_force: f0,
            surface_energy: if adh == 1 { Some(dg) } else { None },
            k_adh: if adh == 2 { Some(ka) } else { None },
            contact_radius: if geo { ContactRadius::Geometric } else { ContactRadius::Hertzian },
            restitution: e,
            friction: 0.5,
            tangential: if geo { TangentialModel::Mindlin } else { TangentialModel::Linear },
            rolling: RollingConfig::Epsd { mu_r: 0.1, eta_r: 0.3 },
            ..Default::default()
        })
}

/// Overlap paths: fractions of δmax, with exact zeros and tiny values mixed in.
fn path() -> impl Strategy<Value = (f64, Vec<f64>)> {
    (
        prop_oneof![Just(1e-12), 1e-9..1e-4f64],
        prop::collection::vec(
            prop_oneof![4 => 0.0..1.0f64, 1 => Just(0.0), 1 => Just(1e-300), 1 => Just(1e-15)],
            1..120,
        ),
    )
}

fn k2_of(law: &Eepa, c: &Contact) -> f64 {
    law.k1_of(c.rstar) * law.k2_ratio
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 400, ..ProptestConfig::default() })]

    #[test]
    fn eepa_finite_and_between_adhesive_and_virgin_curves(cfg in eepa_config(), (dmax, fr) in path(), wall in any::<bool>(), vn in -1.0..1.0f64) {
        let law = cfg.law(&mat(), &mat()).unwrap();
        let mut h = EepaHistory::default();
        for &f in &fr {
            let d = f * dmax;
            let c = contact(d, wall, vn);
            let mut h2 = h;
            let nf = law.normal(&c, &mut h2);
            let out = law.interact(&c, &mut h);
            prop_assert_eq!([h.p_line, h.p_hist, h.k_adh, h.delta_prev], [h2.p_line, h2.p_hist, h2.k_adh, h2.delta_prev],
                "normal() and interact() update the plastic history alike");
            prop_assert!(out.normal.is_finite() && out.tangential.iter().all(|v| v.is_finite()) && out.torque.iter().all(|v| v.is_finite()),
                "non-finite output at δ = {}: {:?}, history {:?}", d, out, h);
            prop_assert!(h.p_line.is_finite() && h.p_hist.is_finite() && h.k_adh.is_finite() && h.k_adh >= 0.0, "history {:?}", h);
            prop_assert!(nf.s_n.is_finite() && nf.s_n >= 0.0 && nf.n_eff >= 0.0);
            if d <= 0.0 {
                prop_assert_eq!(out.normal, 0.0);
                prop_assert_eq!(h, EepaHistory::default());
                continue;
            }
            let dn = law.n.pow(d);
            let dx = law.x.pow(d);
            let upper = law.f0 + law.k1_of(c.rstar) * dn;
            let lower = law.f0 - h.k_adh * dx;
            let tol = 1e-12 * (upper.abs() + lower.abs()) + 1e-300;
            prop_assert!(nf.f_hys <= upper + tol && nf.f_hys >= lower - tol,
                "δ = {}: F = {} outside [{}, {}]", d, nf.f_hys, lower, upper);
        }
    }

    #[test]
    fn eepa_continuous_except_at_detachment(cfg in eepa_config(), dmax in 1e-8..1e-4f64, steps in prop::collection::vec(-1.0..1.0f64, 10..400), wall in any::<bool>()) {
        let law = cfg.law(&mat(), &mat()).unwrap();
        let c0 = contact(dmax, wall, 0.0);
        let (n, x) = (law.n.value(), law.x.value());
        let k2 = k2_of(&law, &c0);
        let hstep = 0.02 * dmax;
        let mut h = EepaHistory::default();
        let mut d = 0.5 * dmax;
        // first touch: F = f0 + k1 δⁿ (the only jump is from 0 at δ ≤ 0)
        let mut f = law.normal(&contact(d, wall, 0.0), &mut h).f_hys;
        prop_assert!((f - law.f0 - law.k1_of(c0.rstar) * law.n.pow(d)).abs() <= 1e-12 * f.abs().max(1e-300));
        let mut ka_max = h.k_adh;
        for s in steps {
            let d_new = (d + s * hstep).clamp(1e-3 * dmax, 2.0 * dmax);
            let f_new = law.normal(&contact(d_new, wall, 0.0), &mut h).f_hys;
            ka_max = ka_max.max(h.k_adh);
            let dtop = 2.0 * dmax;
            let lip = (n * k2 * dtop.powf(n - 1.0)).max(x * ka_max * dtop.powf(x - 1.0));
            let bound = lip * (d_new - d).abs() * (1.0 + 1e-9) + 1e-12 * f.abs().max(f_new.abs()) + 1e-300;
            prop_assert!((f_new - f).abs() <= bound, "jump {} > {} from δ = {} to {}", (f_new - f).abs(), bound, d, d_new);
            d = d_new;
            f = f_new;
        }
        // detachment: F jumps from near f0 to exactly 0
        prop_assert_eq!(law.normal(&contact(0.0, wall, 0.0), &mut h).f_hys, 0.0);
    }

    #[test]
    fn eepa_pure_power_law_for_vanishing_plasticity(n in prop_oneof![Just(1.0), Just(1.5), 1.0..2.5f64], lp in prop_oneof![Just(0.0), 1e-14..1e-10f64],
            k_adh in prop_oneof![Just(None), (0.0..1e5f64).prop_map(Some)], (dmax, fr) in path(), wall in any::<bool>()) {
        let law = EepaConfig { k1: None, plasticity_ratio: Some(lp), n, x: n, k_adh, surface_energy: if k_adh.is_none() { Some(0.0) } else { None }, restitution: 1.0, ..Default::default() }
            .law(&mat(), &mat()).unwrap();
        let mut h = EepaHistory::default();
        for &f in &fr {
            let d = f * dmax;
            let c = contact(d, wall, 0.0);
            let got = law.normal(&c, &mut h).f_hys;
            let k1 = law.k1_of(c.rstar);
            let expected = if d > 0.0 { k1 * law.n.pow(d) } else { 0.0 };
            if lp == 0.0 {
                prop_assert!((got - expected).abs() <= 1e-15 * expected, "λp = 0: F = {} vs k1 δⁿ = {}", got, expected);
            } else {
                prop_assert!((got - expected).abs() <= 1e-9 * k1 * law.n.pow(dmax), "λp = {}: F = {} vs {}", lp, got, expected);
            }
        }
    }

    #[test]
    fn luding_finite_and_bounded(k1 in 1e2..1e5f64, ratio in 1.0..10.0f64, kc_ratio in 0.0..2.0f64, phi_f in 0.0..1.0f64, f0 in 0.0..1e-3f64,
            consistent in any::<bool>(), (dmax, fr) in path(), wall in any::<bool>(), vn in -1.0..1.0f64) {
        let law = LudingConfig { k1, k2_max: k1 * ratio, kc: k1 * kc_ratio, phi_f, pull_off_force: f0,
            adhesive_update: if consistent { AdhesiveUpdate::Consistent } else { AdhesiveUpdate::ConstantK2 },
            restitution: 0.5, friction: 0.5, kt_ratio: 2.0 / 7.0, rolling: RollingConfig::Constant { mu_r: 0.1 } }.law().unwrap();
        let mut h = LudingHistory::default();
        for &f in &fr {
            let d = f * dmax;
            let c = contact(d, wall, vn);
            let nf = law.normal(&c, &mut h.clone());
            let out = law.interact(&c, &mut h);
            prop_assert!(out.normal.is_finite() && out.tangential.iter().all(|v| v.is_finite()) && out.torque.iter().all(|v| v.is_finite()));
            prop_assert!(h.delta_max.is_finite() && h.delta_max >= 0.0 && h.delta_max <= law.delta_star(c.rstar));
            if d > 0.0 {
                let tol = 1e-12 * law.k2_max * d + 1e-300;
                prop_assert!(nf.f_hys >= law.f0 - law.kc * d - tol, "below the adhesive line");
                prop_assert!(nf.f_hys <= law.f0 + law.k2_max * d + tol, "above k̂2 δ");
            }
        }
    }

    #[test]
    fn jkr_finite_on_paths_through_negative_overlap(w in 0.0..1.0f64, fr in prop::collection::vec(-1.5..1.0f64, 1..100), scale in 1e-9..1e-5f64, wall in any::<bool>(), vn in -1.0..1.0f64) {
        let law = JkrConfig { work_of_adhesion: w, restitution: 0.3, friction: 0.4, rolling: RollingConfig::Epsd { mu_r: 0.1, eta_r: 0.3 }, range_radius: 1e-3, tangential_history: Default::default() }
            .law(&mat(), &mat()).unwrap();
        let mut h = JkrHistory::default();
        for &f in &fr {
            let d = f * scale;
            if d <= -law.range() {
                h = JkrHistory::default(); // the core resets history out of range
                continue;
            }
            let out = law.interact(&contact(d, wall, vn), &mut h);
            prop_assert!(out.normal.is_finite() && out.tangential.iter().all(|v| v.is_finite()) && out.torque.iter().all(|v| v.is_finite()), "δ = {}: {:?}", d, out);
            prop_assert!(h.a.is_finite() && h.a >= 0.0);
        }
    }
}
