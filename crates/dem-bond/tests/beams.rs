//! Bonded chains of bond-model.md §4.1, §4.2, §4.4 and §4.5: static cantilevers S1-S3, the
//! simply supported beam, axial and torsion, through an assembled linear solve and through the
//! full simulation pipeline (damped dynamic relaxation), and the critical time step.
#![allow(clippy::unwrap_used)]

mod common;
use common::*;
use dem_core::Vec3;

struct Case {
    name: &'static str,
    n: usize,
    lambda: f64,
    p: f64,
    delta: f64,
    theta: f64,
}

const CANTILEVERS: [Case; 3] = [
    Case {
        name: "S1",
        n: 11,
        lambda: 0.5,
        p: 0.1,
        delta: 7.770399e-5,
        theta: 2.910262e-3,
    },
    Case {
        name: "S2",
        n: 3,
        lambda: 1.0,
        p: 1.0,
        delta: 4.365393e-7,
        theta: 7.275655e-5,
    },
    Case {
        name: "S3",
        n: 21,
        lambda: 1.0,
        p: 1.0,
        delta: 3.885200e-4,
        theta: 7.275655e-3,
    },
];

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

/// Runs a chain with particle 0 clamped and a tip load/torque to rest; returns the tip
/// displacement and rotation vector.
fn relaxed_tip(n: usize, lambda: f64, force: Vec3, torque: Vec3) -> (Vec3, Vec3, u64) {
    let (mut b, _bonds) = chain(n, &bond(lambda), true);
    let tip = (n - 1) as u64;
    b.hook(Box::new(PointLoad { id: tip, force, torque }));
    damping(&mut b);
    let limit = {
        let (b2, _) = chain(n, &bond(lambda), true);
        let sim = b2.build().unwrap();
        sim.hooks[0].max_time_step(&sim.particles)
    };
    b.dt(0.5 * limit);
    let mut sim = b.build().unwrap();
    let x0 = Vec3::new(2.0 * R * (n - 1) as f64, 0.0, 0.0);
    let steps = relax(&mut sim, tip, x0, 2000, 2_000_000, 1e-7);
    let (u, th) = displacement(&sim, tip, x0);
    (u, th, steps)
}

#[test]
fn cantilevers_assembled_solve() {
    for c in &CANTILEVERS {
        let model = bond(c.lambda).model();
        let tip = 6 * (c.n - 1);
        let u = assembled_solve(c.n, &model, &[0, 1, 2, 3, 4, 5], &[(tip + 1, c.p)]);
        println!(
            "{} assembled: δ = {:.6e} (expected {:.6e}), θ = {:.6e} (expected {:.6e})",
            c.name,
            u[tip + 1],
            c.delta,
            u[tip + 5],
            c.theta
        );
        assert!(rel(u[tip + 1], c.delta) < 1e-6, "{}: δ = {:e}", c.name, u[tip + 1]);
        assert!(rel(u[tip + 5], c.theta) < 1e-6, "{}: θ = {:e}", c.name, u[tip + 5]);
    }
}

#[test]
fn cantilevers_dynamic_relaxation() {
    for c in &CANTILEVERS {
        let (u, th, steps) = relaxed_tip(c.n, c.lambda, Vec3::new(0.0, c.p, 0.0), Vec3::zeros());
        println!(
            "{}: δ = {:.6e} m ({:+.2e} rel), θ = {:.6e} rad ({:+.2e} rel), {steps} steps",
            c.name,
            u.y,
            u.y / c.delta - 1.0,
            th.z,
            th.z / c.theta - 1.0
        );
        assert!(rel(u.y, c.delta) < 1e-3, "{}: δ = {:e}, expected {:e}", c.name, u.y, c.delta);
        assert!(rel(th.z, c.theta) < 1e-3, "{}: θ = {:e}, expected {:e}", c.name, th.z, c.theta);
        assert!(
            u.z.abs() < 1e-9 * c.delta && th.x.abs() < 1e-9 && th.y.abs() < 1e-9,
            "{}: out-of-plane motion",
            c.name
        );
    }
}

#[test]
fn axial_and_torsion() {
    // (set, n, λ, δ_ax for 1 N, θ_x for 1 mN·m)
    let cases = [
        ("S1", 11, 0.5, 3.637827e-7, 1.746157e-3),
        ("S2", 3, 1.0, 1.818914e-8, 2.182696e-5),
        ("S3", 21, 1.0, 1.818914e-7, 2.182696e-4),
    ];
    for (name, n, lambda, dax, thx) in cases {
        let model = bond(lambda).model();
        let tip = 6 * (n - 1);
        let u = assembled_solve(n, &model, &[0, 1, 2, 3, 4, 5], &[(tip, 1.0), (tip + 3, 1e-3)]);
        assert!(
            rel(u[tip], dax) < 1e-6 && rel(u[tip + 3], thx) < 1e-6,
            "{name} assembled: {:e} {:e}",
            u[tip],
            u[tip + 3]
        );
        let (ua, _, s1) = relaxed_tip(n, lambda, Vec3::new(1.0, 0.0, 0.0), Vec3::zeros());
        let (_, tt, s2) = relaxed_tip(n, lambda, Vec3::zeros(), Vec3::new(1e-3, 0.0, 0.0));
        println!(
            "{name}: δ_ax = {:.6e} m (expected {dax:.6e}, {:+.2e}), θ_x = {:.6e} rad (expected {thx:.6e}, {:+.2e}); {s1}/{s2} steps",
            ua.x,
            ua.x / dax - 1.0,
            tt.x,
            tt.x / thx - 1.0
        );
        assert!(rel(ua.x, dax) < 1e-3, "{name}: δ_ax = {:e}", ua.x);
        assert!(rel(tt.x, thx) < 1e-3, "{name}: θ_x = {:e}", tt.x);
    }
}

/// §4.4: pins at the end particles (0: u_x, u_y, u_z, θ_x; last: u_y, u_z), load at the middle.
#[test]
fn simply_supported_beam() {
    for (n, lambda, expected) in [(21usize, 0.5, 3.885200e-4), (11, 1.0, 3.092153e-6)] {
        let l = 2.0 * R * (n - 1) as f64;
        let mid = (n - 1) / 2;
        let model = bond(lambda).model();
        let last = 6 * (n - 1);
        let u = assembled_solve(n, &model, &[0, 1, 2, 3, last + 1, last + 2], &[(6 * mid + 1, 1.0)]);
        let sec = dem_bond::Section::circle(lambda * R);
        let theta_end = l * l / (16.0 * E * sec.inertia);
        assert!(rel(u[6 * mid + 1], expected) < 1e-6, "assembled δ_mid = {:e}", u[6 * mid + 1]);
        assert!(rel(u[5], theta_end) < 1e-6, "assembled θ_end = {:e}", u[5]);

        let (mut b, hook) = chain_hook(n, &bond(lambda), false, Vec3::x());
        let limit = hook.bonds().time_step_limit(b.particles_mut());
        b.add_hook(hook);
        b.hook(Box::new(PointLoad {
            id: mid as u64,
            force: Vec3::new(0.0, 1.0, 0.0),
            torque: Vec3::zeros(),
        }));
        damping(&mut b);
        b.hook(Box::new(Support {
            fixed: vec![
                (0, [true, true, true, true, false, false]),
                ((n - 1) as u64, [false, true, true, false, false, false]),
            ],
        }));
        b.dt(0.5 * limit);
        let mut sim = b.build().unwrap();
        let x0 = Vec3::new(2.0 * R * mid as f64, 0.0, 0.0);
        let steps = relax(&mut sim, mid as u64, x0, 2000, 2_000_000, 1e-7);
        let (um, _) = displacement(&sim, mid as u64, x0);
        let (_, th0) = displacement(&sim, 0, Vec3::zeros());
        println!(
            "simply supported N = {n}, λ = {lambda}: δ_mid = {:.6e} m (expected {expected:.6e}, {:+.2e}), θ_end = {:.6e} (expected {:.6e}, {:+.2e}); {steps} steps",
            um.y,
            um.y / expected - 1.0,
            th0.z,
            theta_end,
            th0.z / theta_end - 1.0
        );
        assert!(rel(um.y, expected) < 1e-3, "δ_mid = {:e}", um.y);
        assert!(rel(th0.z, theta_end) < 1e-3, "θ_end = {:e}", th0.z);
    }
}

/// Largest displacement from the start after `steps` steps from a small deterministic
/// perturbation, at `factor` × the critical step `dt_crit`; ∞ if the state blew up (the
/// blow-up guard stopped the run).
fn perturbed_run(n: usize, lambda: f64, dt: f64, steps: u64) -> f64 {
    let (mut b, _) = chain(n, &bond(lambda), true);
    let p = b.particles_mut();
    let mut rng = dem_bond::strength::SplitMix64::for_bond(7, 1, 2, 3);
    for k in 1..n {
        p.pos[k] += Vec3::new(rng.uniform() - 0.5, rng.uniform() - 0.5, rng.uniform() - 0.5) * 1e-9;
        p.omega[k] = Vec3::new(rng.uniform() - 0.5, rng.uniform() - 0.5, rng.uniform() - 0.5) * 1e-3;
    }
    b.dt(dt).force_dt(true);
    let mut sim = b.build().unwrap();
    if let Err(e) = sim.run(steps) {
        // the core's blow-up guard stops a diverging run before anything is non-finite
        assert!(e.downcast_ref::<dem_core::BlowUp>().is_some(), "{e:#}");
        return f64::INFINITY;
    }
    let mut worst = 0.0f64;
    for k in 0..n {
        let x0 = Vec3::new(2.0 * R * sim.particles.id[k] as f64, 0.0, 0.0);
        let d = (sim.particles.pos[k] - x0).norm();
        if !d.is_finite() {
            return f64::INFINITY;
        }
        worst = worst.max(d);
    }
    worst
}

/// §4.5: stable at 0.9 and unstable at 1.1 of the exact critical step of the chain; the hook's
/// bound is below the critical step and the builder refuses a step above it.
#[test]
fn critical_time_step() {
    for (name, n, lambda, crit) in [("S1", 11, 0.5, 1.7655e-6), ("S3", 21, 1.0, 0.8754e-6), ("S2", 3, 1.0, 1.0789e-6)] {
        let stable = perturbed_run(n, lambda, 0.9 * crit, 4000);
        let unstable = perturbed_run(n, lambda, 1.1 * crit, 4000);
        let (b, _) = chain(n, &bond(lambda), true);
        let sim = b.build().unwrap();
        let bound = sim.hooks[0].max_time_step(&sim.particles);
        println!(
            "{name}: bound {bound:.4e} s = {:.3} of Δt_crit {crit:.4e}; max |u| at 0.9: {stable:.3e} m, at 1.1: {unstable:.3e} m",
            bound / crit
        );
        assert!(stable < 1e-8, "{name}: unstable at 0.9 Δt_crit (max |u| = {stable:e})");
        assert!(unstable > 1e-3, "{name}: stable at 1.1 Δt_crit (max |u| = {unstable:e})");
        assert!(bound < crit && bound > 0.5 * crit, "{name}: bound {bound:e} vs critical {crit:e}");
        // default dt is 0.2 of the bound; a larger step is refused with a message naming the limit
        assert!((sim.dt / bound - 0.2).abs() < 1e-12);
        let (mut b, _) = chain(n, &bond(lambda), true);
        b.dt(1.01 * bound);
        let err = b.build().err().unwrap().to_string();
        assert!(err.contains("stability limit") && err.contains("timoshenko"), "{err}");
    }
}
