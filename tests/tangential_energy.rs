//! Energy of the shared tangential spring on closed no-slip loops (powder-tester fidelity issue).
//!
//! Two spheres r = 1 mm (R* = 0.5 mm), E = 1e9 Pa, ν = 0.3, e = 1 (no damping), μ = 100 (no
//! slip; checked every step), driven through `PairLaw::interact` with hand-made [`Contact`]s
//! whose velocities move the state exactly as the core's velocity-Verlet drift does
//! (δ_{k+1} = δ_k − v_n Δt, u_{k+1} = u_k + v_t Δt). Loop of the issue, 20 000 steps a leg:
//! shear by ξ = 0.5 µm at δ₁ = 1 µm, compress to δ₂ = 3 µm at fixed tangential position, unshear,
//! decompress to δ₁; and an elliptical loop in (u, δ) with shear and compression together.
//!
//! Energy created in one cycle: C = W_out + E_t(end) − E_t(start), with W_out = Σ ½(F_k +
//! F_{k+1}) Δu the work of the tangential force on the moving sphere (trapezoid, exact for a
//! force linear over the step) and E_t = ½F²/S_t the elastic energy the spring holds.
//!
//! * rescaled history (default): C ≤ 1e-12 J every cycle, for Hertz-Mindlin and EEPA (it is
//!   negative: the rescaling on unloading dissipates);
//! * total history (old form): C = ½(S_t(δ₂) − S_t(δ₁)) ξ² per cycle, 1.8e-9 J here (1.8 % of the
//!   Hertz energy at δ₂). EEPA (λp = 0.1, Δγ = 0.5 J/m², |f0| = 0.1 mN) is first loaded to 1.05 δ₂
//!   so that its loops stay on one k₂ line.
#![allow(clippy::unwrap_used)]

use dem::contact::tangential::TangentialHistory;
use dem::contact::{EepaConfig, HertzMindlinConfig, RollingConfig};
use dem::core::material::effective_shear;
use dem::core::{Contact, Material, PairLaw, Vec3};
use std::f64::consts::PI;

const R: f64 = 1e-3;
const D1: f64 = 1e-6;
const D2: f64 = 3e-6;
const XI: f64 = 5e-7;
const DT: f64 = 1e-7;
const LEG: usize = 20_000;
const CYCLES: usize = 3;
const MU: f64 = 100.0;

fn mat() -> Material {
    Material::new("powder", 1500.0, 1e9, 0.3)
}

fn mass() -> f64 {
    1500.0 * 4.0 / 3.0 * PI * R.powi(3)
}

/// Mindlin stiffness 8G*√(R*δ) (N/m) of the pair.
fn mindlin(delta: f64) -> f64 {
    8.0 * effective_shear(&mat(), &mat()) * (0.5 * R * delta).sqrt()
}

/// The contact at overlap `delta` (m) reached with normal velocity `vn` and tangential velocity
/// `vt` along x (m/s); normal +z.
fn contact(delta: f64, vn: f64, vt: f64) -> Contact {
    let m = mass();
    Contact {
        delta,
        n: Vec3::z(),
        ri: R,
        rj: R,
        mi: m,
        mj: m,
        rstar: 0.5 * R,
        mstar: 0.5 * m,
        vn,
        vt: Vec3::new(vt, 0.0, 0.0),
        omega_rel: Vec3::zeros(),
        dt: DT,
        wall: false,
    }
}

/// A closed path (u(s), δ(s)) for s in [0, 1] (m, m).
type Path = dyn Fn(f64) -> (f64, f64);

/// The issue's loop: shear at δ₁, compress, unshear at δ₂, decompress.
fn box_loop(s: f64) -> (f64, f64) {
    let t = 4.0 * s;
    match t {
        t if t < 1.0 => (XI * t, D1),
        t if t < 2.0 => (XI, D1 + (D2 - D1) * (t - 1.0)),
        t if t < 3.0 => (XI * (3.0 - t), D2),
        t => (0.0, D2 - (D2 - D1) * (t - 3.0)),
    }
}

/// An ellipse through (0, (δ₁+δ₂)/2): shear while δ < (δ₁+δ₂)/2, unshear while δ is larger.
fn ellipse(s: f64) -> (f64, f64) {
    let th = 2.0 * PI * s;
    (0.5 * XI * (1.0 - th.cos()), 0.5 * (D1 + D2) - 0.5 * (D2 - D1) * th.sin())
}

/// Drives `law` from first touch to the start of `path` at u = 0 (after `prelude`, a list of
/// overlaps visited first), then `CYCLES` times around the path; returns the energy created in
/// each cycle (J).
fn cycles<L: PairLaw>(law: &L, path: &Path, prelude: &[f64], stiffness: &dyn Fn(f64) -> f64) -> Vec<f64> {
    let mut h = L::History::default();
    let (u0, d0) = path(0.0);
    assert_eq!(u0, 0.0);
    // normal approach at u = 0: no tangential displacement
    let mut d_prev = 0.0;
    for &target in prelude.iter().chain([d0].iter()) {
        for k in 1..=LEG {
            let d = d_prev + (target - d_prev) * (k as f64 / LEG as f64);
            let f = law.interact(&contact(d, -(d - d_prev) / DT, 0.0), &mut h);
            assert_eq!(f.tangential, Vec3::zeros());
            d_prev = d;
        }
        d_prev = target;
    }
    let (mut u, mut d, mut f_t) = (0.0, d0, 0.0);
    let mut out = Vec::new();
    let steps = 4 * LEG;
    for _ in 0..CYCLES {
        let e_start = 0.5 * f_t * f_t / stiffness(d);
        let mut w_out = 0.0;
        for k in 1..=steps {
            let (u1, d1) = path(k as f64 / steps as f64);
            let c = contact(d1, -(d1 - d) / DT, (u1 - u) / DT);
            let f = law.interact(&c, &mut h);
            assert!(f.tangential.y == 0.0 && f.tangential.z == 0.0);
            let f1 = f.tangential.x;
            // no slip: |F_t| well below μ times the normal force (≤ μ N_eff for EEPA)
            assert!(
                f1.abs() < 0.5 * MU * f.normal,
                "slip at u = {u1:e}, δ = {d1:e}: F_t = {f1:e}, F_n = {:e}",
                f.normal
            );
            w_out += 0.5 * (f_t + f1) * (u1 - u);
            (u, d, f_t) = (u1, d1, f1);
        }
        let e_end = 0.5 * f_t * f_t / stiffness(d);
        out.push(w_out + e_end - e_start);
    }
    out
}

fn hertz_mindlin(mode: TangentialHistory) -> dem::contact::HertzMindlin {
    let cfg = HertzMindlinConfig {
        restitution: 1.0,
        friction: MU,
        rolling: RollingConfig::None,
        tangential_history: Default::default(),
    };
    let mut law = cfg.law(&mat(), &mat()).unwrap();
    assert_eq!(law.tangential_history, TangentialHistory::Rescaled, "rescaled is the default");
    law.tangential_history = mode;
    law
}

fn eepa(mode: TangentialHistory) -> dem::contact::Eepa {
    EepaConfig {
        plasticity_ratio: Some(0.1),
        surface_energy: Some(0.5),
        pull_off_force: 1e-4,
        restitution: 1.0,
        friction: MU,
        tangential_history: mode,
        ..Default::default()
    }
    .law(&mat(), &mat())
    .unwrap()
}

/// Energy created per cycle by the old (total) form on the issue's loop: ½(S_t(δ₂) − S_t(δ₁)) ξ².
fn total_form_creation() -> f64 {
    0.5 * (mindlin(D2) - mindlin(D1)) * XI * XI
}

fn report(what: &str, c: &[f64]) {
    println!(
        "{what:<34} created per cycle (J): {}",
        c.iter().map(|x| format!("{x:+.3e}")).collect::<Vec<_>>().join("  ")
    );
}

#[test]
fn rescaled_spring_creates_no_energy_on_closed_loops() {
    let hertz_energy = 8.0 / 15.0 * dem::core::material::effective_youngs(&mat(), &mat()) * (0.5 * R).sqrt() * D2.powf(2.5);
    println!(
        "S_t(δ1) = {:.4e} N/m, S_t(δ2) = {:.4e} N/m, Hertz energy at δ2 {hertz_energy:.3e} J, old-form creation {:.3e} J",
        mindlin(D1),
        mindlin(D2),
        total_form_creation()
    );
    // EEPA: virgin loading to 1.05 δ₂ first, so that the loops stay on one k₂ line
    let eepa_prelude = [1.05 * D2];
    let cases: [(&str, &Path); 2] = [("box", &box_loop), ("ellipse", &ellipse)];
    for (name, path) in cases {
        let hm = cycles(&hertz_mindlin(TangentialHistory::Rescaled), path, &[], &mindlin);
        let ee = cycles(&eepa(TangentialHistory::Rescaled), path, &eepa_prelude, &mindlin);
        report(&format!("hertz_mindlin rescaled, {name}"), &hm);
        report(&format!("eepa rescaled, {name}"), &ee);
        for (law, c) in [("hertz_mindlin", &hm), ("eepa", &ee)] {
            for (k, x) in c.iter().enumerate() {
                assert!(*x <= 1e-12, "{law}, {name} loop, cycle {k}: {x:e} J created");
            }
        }
    }
}

/// JKR and DMT share the rescaled spring (JKR's S_t,old from the stored contact radius, DMT's from
/// δ + v_n Δt): the same bound on both loops.
#[test]
fn rescaled_spring_jkr_dmt() {
    let w = 0.05;
    let jkr = dem::contact::JkrConfig {
        work_of_adhesion: w,
        restitution: 1.0,
        friction: MU,
        rolling: RollingConfig::None,
        range_radius: 1e-3,
        tangential_history: Default::default(),
    }
    .law(&mat(), &mat())
    .unwrap();
    let dmt = dem::contact::DmtConfig {
        work_of_adhesion: w,
        restitution: 1.0,
        friction: MU,
        rolling: RollingConfig::None,
        tangential_history: Default::default(),
    }
    .law(&mat(), &mat())
    .unwrap();
    assert_eq!(jkr.tangential_history, TangentialHistory::Rescaled);
    assert_eq!(dmt.tangential_history, TangentialHistory::Rescaled);
    let (mut jkr, mut dmt) = (jkr, dmt);
    jkr.tangential_history = TangentialHistory::Rescaled;
    dmt.tangential_history = TangentialHistory::Rescaled;
    let gstar = effective_shear(&mat(), &mat());
    let jkr_st = |d: f64| 8.0 * gstar * dem::contact::jkr::jkr_contact_radius(d, 0.5 * R, jkr.k);
    let cases: [(&str, &Path); 2] = [("box", &box_loop), ("ellipse", &ellipse)];
    for (name, path) in cases {
        let cj = cycles(&jkr, path, &[], &jkr_st);
        let cd = cycles(&dmt, path, &[], &mindlin);
        report(&format!("jkr rescaled, {name}"), &cj);
        report(&format!("dmt rescaled, {name}"), &cd);
        for x in cj.iter().chain(&cd) {
            assert!(*x <= 1e-12, "{name} loop: {x:e} J created");
        }
    }
}

#[test]
fn total_spring_creates_energy_on_the_issue_loop() {
    let want = total_form_creation();
    assert!(want > 1e-9, "the loop is sized like the issue's: {want:e} J");
    let hm = cycles(&hertz_mindlin(TangentialHistory::Total), &box_loop, &[], &mindlin);
    let ee = cycles(&eepa(TangentialHistory::Total), &box_loop, &[1.05 * D2], &mindlin);
    report("hertz_mindlin total, box", &hm);
    report("eepa total, box", &ee);
    for c in [&hm, &ee] {
        for x in c {
            assert!((x - want).abs() <= 1e-6 * want, "{x:e} J vs ½(S_t(δ₂) − S_t(δ₁))ξ² = {want:e} J");
        }
    }
    let el = cycles(&hertz_mindlin(TangentialHistory::Total), &ellipse, &[], &mindlin);
    report("hertz_mindlin total, ellipse", &el);
    assert!(el.iter().all(|x| *x > 1e-10));
}

/// The same box loop with the core's own contact geometry: sphere i is drifted along straight
/// legs in space (x ← x + vΔt, `v` the velocity the pair pass sees), j is fixed, and the contact
/// comes from `dem_core::law::pair_contact`, so the previous overlap δ + v_n Δt that the rescaled
/// Hertz-Mindlin spring derives is the core's (the normal also turns by up to ξ/2R). Energy:
/// the work of the whole contact force on i against the Hertz potential 8/15 E*√R* δ^(5/2) and
/// the spring's ½|F_t|²/S_t.
#[test]
fn rescaled_spring_with_core_geometry() {
    let estar = dem::core::material::effective_youngs(&mat(), &mat());
    let hertz_energy = |d: f64| 8.0 / 15.0 * estar * (0.5 * R).sqrt() * d.powf(2.5);
    let m = mass();
    let mut p = dem::core::Particles::default();
    let centre = |u: f64, d: f64| Vec3::new(u, 0.0, 2.0 * R - d);
    p.push(0, centre(0.0, D1), Vec3::zeros(), Vec3::zeros(), R, m, 0.4 * m * R * R, 0);
    p.push(1, Vec3::zeros(), Vec3::zeros(), Vec3::zeros(), R, m, 0.4 * m * R * R, 0);
    let len = Vec3::repeat(1.0);
    for (mode, bound) in [
        (TangentialHistory::Rescaled, None),
        (TangentialHistory::Total, Some(total_form_creation())),
    ] {
        let law = hertz_mindlin(mode);
        let mut h = <dem::contact::HertzMindlin as PairLaw>::History::default();
        p.pos[0] = centre(0.0, D1);
        let c0 = dem::core::law::pair_contact(&p, &len, [false; 3], 0, 1, 0.0, DT).unwrap();
        let mut f_prev = law.interact(&c0, &mut h);
        let force = |c: &Contact, f: &dem::core::ContactForce| c.n * f.normal + f.tangential;
        let mut x_prev = p.pos[0];
        let mut c_prev = c0;
        let energy =
            |c: &Contact, f: &dem::core::ContactForce| hertz_energy(c.delta) + 0.5 * f.tangential.norm_squared() / mindlin(c.delta);
        let mut created = Vec::new();
        for _ in 0..CYCLES {
            let e_start = energy(&c_prev, &f_prev);
            let mut w_out = 0.0;
            for k in 1..=4 * LEG {
                let (u, d) = box_loop(k as f64 / (4 * LEG) as f64);
                let x = centre(u, d);
                p.vel[0] = (x - x_prev) / DT;
                p.pos[0] = x_prev + p.vel[0] * DT;
                let c = dem::core::law::pair_contact(&p, &len, [false; 3], 0, 1, 0.0, DT).unwrap();
                let f = law.interact(&c, &mut h);
                assert!(f.tangential.norm() < 0.5 * MU * f.normal, "slip");
                w_out += 0.5 * (force(&c_prev, &f_prev) + force(&c, &f)).dot(&(p.pos[0] - x_prev));
                (x_prev, c_prev, f_prev) = (p.pos[0], c, f);
            }
            created.push(w_out + energy(&c_prev, &f_prev) - e_start);
        }
        report(&format!("hertz_mindlin {}, core geometry", mode.as_str()), &created);
        for x in &created {
            match bound {
                None => assert!(*x <= 1e-12, "{x:e} J created"),
                Some(want) => assert!((x - want).abs() <= 1e-2 * want, "{x:e} J vs {want:e} J"),
            }
        }
    }
}

/// The EEPA scenario key `tangential_history`: "rescaled" by default, "total" on request, any
/// other value refused.
#[test]
fn eepa_tangential_history_key() {
    let parse = |extra: &str| toml::from_str::<EepaConfig>(&format!("restitution = 0.5\nfriction = 0.3\n{extra}"));
    assert_eq!(parse("").unwrap().tangential_history, TangentialHistory::Rescaled);
    let total = parse("tangential_history = \"total\"").unwrap();
    assert_eq!(total.law(&mat(), &mat()).unwrap().tangential_history, TangentialHistory::Total);
    assert_eq!(
        parse("tangential_history = \"rescaled\"").unwrap().tangential_history,
        TangentialHistory::Rescaled
    );
    assert!(parse("tangential_history = \"incremental\"").is_err());
}

/// The same key on Hertz-Mindlin, JKR and DMT: "rescaled" by default, "total" on request and
/// carried into the built law, anything else refused.
#[test]
fn tangential_history_key_of_the_other_laws() {
    let hm = |extra: &str| toml::from_str::<HertzMindlinConfig>(&format!("restitution = 0.5\nfriction = 0.3\n{extra}"));
    let jkr = |extra: &str| {
        toml::from_str::<dem::contact::JkrConfig>(&format!("work_of_adhesion = 0.05\nrestitution = 0.5\nfriction = 0.3\n{extra}"))
    };
    let dmt = |extra: &str| {
        toml::from_str::<dem::contact::DmtConfig>(&format!("work_of_adhesion = 0.05\nrestitution = 0.5\nfriction = 0.3\n{extra}"))
    };
    let total = "tangential_history = \"total\"";
    assert_eq!(
        hm("").unwrap().law(&mat(), &mat()).unwrap().tangential_history,
        TangentialHistory::Rescaled
    );
    assert_eq!(
        hm(total).unwrap().law(&mat(), &mat()).unwrap().tangential_history,
        TangentialHistory::Total
    );
    assert_eq!(
        jkr("").unwrap().law(&mat(), &mat()).unwrap().tangential_history,
        TangentialHistory::Rescaled
    );
    assert_eq!(
        jkr(total).unwrap().law(&mat(), &mat()).unwrap().tangential_history,
        TangentialHistory::Total
    );
    assert_eq!(
        dmt("").unwrap().law(&mat(), &mat()).unwrap().tangential_history,
        TangentialHistory::Rescaled
    );
    assert_eq!(
        dmt(total).unwrap().law(&mat(), &mat()).unwrap().tangential_history,
        TangentialHistory::Total
    );
    for bad in [
        hm("tangential_history = 1").is_err(),
        jkr("tangential_history = \"x\"").is_err(),
        dmt("tangential_history = \"\"").is_err(),
    ] {
        assert!(bad);
    }
}
