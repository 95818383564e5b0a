//! Torque-free tops and rigid-body kinematics of the clump integrator (clumps.md §3, §4.1 and
//! §8(c)): kick–rotate–kick with the split free rotor.
#![allow(clippy::unwrap_used)]

use std::f64::consts::PI;

use dem_core::clump::rotor::{free_rotor, RigidBody};
use dem_core::{UnitQuaternion, Vec3};
use proptest::prelude::*;

/// A body of unit mass at the origin, at rest translationally, with body-frame angular velocity
/// `omega_b` and orientation `q`.
fn top(inertia: [f64; 3], omega_b: Vec3, q: UnitQuaternion<f64>) -> RigidBody {
    let l = Vec3::new(inertia[0] * omega_b.x, inertia[1] * omega_b.y, inertia[2] * omega_b.z);
    RigidBody::from_body_momentum(1.0, inertia, Vec3::zeros(), Vec3::zeros(), q, l)
}

/// One full velocity-Verlet step with constant world force and torque (about the COM).
fn step(b: &mut RigidBody, f: Vec3, tau: Vec3, dt: f64) {
    b.half_kick(f, tau, 0.5 * dt);
    b.drift(dt);
    b.half_kick(f, tau, 0.5 * dt);
}

/// Least-squares slope of `y` against `t`.
fn slope(t: &[f64], y: &[f64]) -> f64 {
    let n = t.len() as f64;
    let tm = t.iter().sum::<f64>() / n;
    let ym = y.iter().sum::<f64>() / n;
    let (mut sty, mut stt) = (0.0, 0.0);
    for (ti, yi) in t.iter().zip(y) {
        sty += (ti - tm) * (yi - ym);
        stt += (ti - tm) * (ti - tm);
    }
    sty / stt
}

/// Appends `phi` to an unwrapped phase series (no jump larger than π between samples).
fn push_unwrapped(series: &mut Vec<f64>, phi: f64) {
    match series.last() {
        None => series.push(phi),
        Some(&prev) => {
            let d = (phi - prev).rem_euclid(2.0 * PI);
            let d = if d > PI { d - 2.0 * PI } else { d };
            series.push(prev + d);
        }
    }
}

fn rel(a: f64, b: f64) -> f64 {
    ((a - b) / b).abs()
}

// ---------------------------------------------------------------------------------------------
// 1. Asymmetric top
// ---------------------------------------------------------------------------------------------

/// Runs the asymmetric top of §8(c)1; returns |ΔE|/E at every step and max |ΔL_w|/|L_w|.
fn asymmetric_run(dt: f64, steps: usize) -> (Vec<f64>, f64) {
    let mut b = top([1.0, 2.0, 3.0], Vec3::new(1.0, 0.5, 0.3), UnitQuaternion::identity());
    let e0 = b.rotational_energy();
    let l0 = b.l_world();
    let mut de = Vec::with_capacity(steps);
    let mut dl: f64 = 0.0;
    for _ in 0..steps {
        step(&mut b, Vec3::zeros(), Vec3::zeros(), dt);
        de.push(((b.rotational_energy() - e0) / e0).abs());
        dl = dl.max((b.l_world() - l0).norm() / l0.norm());
    }
    (de, dl)
}

fn max_of(s: &[f64]) -> f64 {
    s.iter().copied().fold(0.0, f64::max)
}

#[test]
fn asymmetric_top_energy_bounded_momentum_exact() {
    let (de, dl) = asymmetric_run(0.01, 100_000);
    let de_max = max_of(&de);
    let first = max_of(&de[..10_000]);
    let last = max_of(&de[de.len() - 10_000..]);
    println!("asymmetric top dt=0.01: max|dE|/E = {de_max:.3e}, max|dL|/|L| = {dl:.3e}, first/last 1e4 max = {first:.3e}/{last:.3e}");
    assert!(de_max <= 2e-5, "max|dE|/E = {de_max:e}");
    assert!(dl <= 1e-11, "max|dL_w|/|L_w| = {dl:e}");
    assert!(last <= 2.0 * first, "energy drift: last {last:e} > 2 x first {first:e}");

    // Halving dt (same total time) divides the energy error by 4.
    let (de2, dl2) = asymmetric_run(0.005, 200_000);
    let ratio = de_max / max_of(&de2);
    println!(
        "asymmetric top dt=0.005: max|dE|/E = {:.3e}, max|dL|/|L| = {dl2:.3e}, ratio = {ratio:.4}",
        max_of(&de2)
    );
    assert!((ratio - 4.0).abs() <= 0.3, "energy error ratio on halving dt = {ratio}");
    assert!(dl2 <= 1e-11);
}

// ---------------------------------------------------------------------------------------------
// 2. Dzhanibekov flips
// ---------------------------------------------------------------------------------------------

/// Carlson's symmetric elliptic integral of the first kind R_F(x, y, z) (duplication theorem).
fn carlson_rf(mut x: f64, mut y: f64, mut z: f64) -> f64 {
    loop {
        let a = (x + y + z) / 3.0;
        let (dx, dy, dz) = ((a - x) / a, (a - y) / a, (a - z) / a);
        if dx.abs().max(dy.abs()).max(dz.abs()) < 1e-4 {
            let e2 = dx * dy - dz * dz;
            let e3 = dx * dy * dz;
            return (1.0 + (e2 / 24.0 - 0.1 - 3.0 / 44.0 * e3) * e2 + e3 / 14.0) / a.sqrt();
        }
        let (sx, sy, sz) = (x.sqrt(), y.sqrt(), z.sqrt());
        let lam = sx * sy + sy * sz + sz * sx;
        x = 0.25 * (x + lam);
        y = 0.25 * (y + lam);
        z = 0.25 * (z + lam);
    }
}

/// Incomplete elliptic integral of the first kind F(φ | m) (parameter m = k²).
fn ellip_f(phi: f64, m: f64) -> f64 {
    let (s, c) = phi.sin_cos();
    s * carlson_rf(c * c, 1.0 - m * s * s, 1.0)
}

/// Complete elliptic integral K(m) by the arithmetic-geometric mean.
fn ellip_k_agm(m: f64) -> f64 {
    let (mut a, mut g) = (1.0_f64, (1.0 - m).sqrt());
    while (a - g).abs() > 1e-16 * a {
        (a, g) = (0.5 * (a + g), (a * g).sqrt());
    }
    PI / (2.0 * a)
}

#[test]
fn dzhanibekov_flips_match_jacobi_solution() {
    let inertia = [1.0, 2.0, 3.0];
    let (i1, i2, i3) = (inertia[0], inertia[1], inertia[2]);
    let w0 = Vec3::new(0.01, 1.0, 0.01);
    let two_e = i1 * w0.x * w0.x + i2 * w0.y * w0.y + i3 * w0.z * w0.z;
    let l2 = (i1 * w0.x).powi(2) + (i2 * w0.y).powi(2) + (i3 * w0.z).powi(2);
    assert!((two_e - 2.0004).abs() < 1e-12 && (l2 - 4.0010).abs() < 1e-12 && l2 > two_e * i2);

    // Jacobi solution (Landau & Lifshitz §37), L² > 2E I_2.
    let lambda = ((i3 - i2) * (l2 - two_e * i1) / (i1 * i2 * i3)).sqrt();
    let m = (i2 - i1) * (two_e * i3 - l2) / ((i3 - i2) * (l2 - two_e * i1));
    let k = carlson_rf(0.0, 1.0 - m, 1.0);
    assert!(rel(k, ellip_k_agm(m)) < 1e-14, "K: Carlson {k} vs AGM {}", ellip_k_agm(m));
    let a1 = ((two_e * i3 - l2) / (i1 * (i3 - i1))).sqrt();
    let a2 = ((two_e * i3 - l2) / (i2 * (i3 - i2))).sqrt();
    // ω_1 = A_1 cn(u), ω_2 = A_2 sn(u), u = λ t + τ0 with 0 < τ0 < K (ω_1, ω_2 > 0, ω_2 rising).
    let tau0 = ellip_f((w0.y / a2).atan2(w0.x / a1), m);
    let t1_theory = (2.0 * k - tau0) / lambda;
    let period_theory = 2.0 * k / lambda;
    println!("lambda = {lambda:.7}, m = {m:.7}, K = {k:.7}, t1 = {t1_theory:.6}, 2K/lambda = {period_theory:.6}");
    // The quoted numbers of §8(c)2, to their printed digits.
    assert!((lambda - 0.577437).abs() < 1e-6);
    assert!((m - 0.999800).abs() < 1e-6);
    assert!((k - 5.64527).abs() < 1e-5);
    assert!((t1_theory - 10.9169).abs() < 1e-4);
    assert!((period_theory - 19.5529).abs() < 1e-4);

    // Integrate and find the sign reversals of ω_2 (linear interpolation of the crossing).
    let dt = 0.005;
    let mut b = top(inertia, w0, UnitQuaternion::identity());
    let l0 = b.l_world();
    let mut dl: f64 = 0.0;
    let mut crossings = Vec::new();
    let mut prev = b.omega_body().y;
    let steps = (232.0 / dt) as usize;
    for n in 0..steps {
        step(&mut b, Vec3::zeros(), Vec3::zeros(), dt);
        dl = dl.max((b.l_world() - l0).norm() / l0.norm());
        let w2 = b.omega_body().y;
        if (prev > 0.0) != (w2 > 0.0) {
            crossings.push(n as f64 * dt + dt * prev / (prev - w2));
        }
        prev = w2;
    }
    assert!(crossings.len() >= 11, "only {} flips", crossings.len());
    let t1 = crossings[0];
    let mean = (crossings[crossings.len() - 1] - t1) / (crossings.len() - 1) as f64;
    println!(
        "{} flips: t1 = {t1:.6} s, mean interval = {mean:.6} s, max|dL|/|L| = {dl:.3e}",
        crossings.len()
    );
    assert!(rel(t1, t1_theory) <= 1e-4, "t1 = {t1}, theory {t1_theory}");
    assert!(rel(t1, 10.9169) <= 1e-4);
    assert!(rel(mean, period_theory) <= 1e-4, "mean interval {mean}, theory {period_theory}");
    assert!(rel(mean, 19.5529) <= 1e-4);
    assert!(dl <= 1e-11, "L_w changed by {dl:e} through the flips");
}

// ---------------------------------------------------------------------------------------------
// 3. Symmetric top: the AR 1.5 dimer
// ---------------------------------------------------------------------------------------------

#[test]
fn symmetric_dimer_precession_rates() {
    let (i_perp, i_par) = (1.629088e-12, 9.387962e-13);
    let (w_perp, w_par) = (10.0, 100.0);
    let inertia = [i_par, i_perp, i_perp];
    let mut b = top(
        inertia,
        Vec3::new(w_par, w_perp, 0.0),
        UnitQuaternion::from_euler_angles(0.4, -0.3, 1.2),
    );
    let l_w = b.l_world();
    let l_hat = l_w.normalize();

    let omega_b_theory = (i_par - i_perp) / i_perp * w_par;
    let omega_s_theory = l_w.norm() / i_perp;
    let cone_theory = (i_perp * w_perp / (i_par * w_par)).atan().to_degrees();
    assert!((omega_b_theory + 42.373).abs() < 5e-4 && (omega_b_theory + 25.0 / 59.0 * w_par).abs() < 2e-3);
    assert!((omega_s_theory - 58.488).abs() < 5e-4);
    assert!((cone_theory - 9.844).abs() < 5e-4);

    // Basis of the plane normal to L for the world precession angle of the axis a = R e_1.
    let a0 = b.q * Vec3::x();
    let u = (a0 - l_hat * a0.dot(&l_hat)).normalize();
    let w = l_hat.cross(&u);

    let dt = 1e-4;
    let steps = 100_000;
    let (mut t, mut ph_b, mut ph_s) = (Vec::with_capacity(steps), Vec::with_capacity(steps), Vec::with_capacity(steps));
    let (mut dw_par, mut dcone): (f64, f64) = (0.0, 0.0);
    for n in 1..=steps {
        step(&mut b, Vec3::zeros(), Vec3::zeros(), dt);
        let wb = b.omega_body();
        let a = b.q * Vec3::x();
        t.push(n as f64 * dt);
        push_unwrapped(&mut ph_b, wb.z.atan2(wb.y));
        push_unwrapped(&mut ph_s, a.dot(&w).atan2(a.dot(&u)));
        dw_par = dw_par.max(rel(wb.x, w_par));
        dcone = dcone.max(rel(a.dot(&l_hat).clamp(-1.0, 1.0).acos().to_degrees(), cone_theory));
    }
    let omega_b = slope(&t, &ph_b);
    let omega_s = slope(&t, &ph_s);
    println!(
        "dimer: Omega_b = {omega_b:.6} (theory {omega_b_theory:.6}, rel {:.2e}), Omega_s = {omega_s:.6} (theory {omega_s_theory:.6}, rel {:.2e}), \
         max rel d(omega_par) = {dw_par:.2e}, max rel d(cone) = {dcone:.2e}",
        rel(omega_b, omega_b_theory),
        rel(omega_s, omega_s_theory)
    );
    assert!(omega_b < 0.0, "the prolate dimer's body-frame precession is retrograde");
    assert!(rel(omega_b, omega_b_theory) <= 1e-4);
    assert!(rel(omega_s, omega_s_theory) <= 1e-4);
    assert!(dw_par <= 1e-5, "omega_par changed by {dw_par:e}");
    assert!(dcone <= 1e-4, "cone half-angle changed by {dcone:e}");
}

// ---------------------------------------------------------------------------------------------
// 4. Properties: momentum conservation, reversibility, exact kicks
// ---------------------------------------------------------------------------------------------

fn arb_vec(r: f64) -> impl Strategy<Value = Vec3> {
    (-r..r, -r..r, -r..r).prop_map(|(a, b, c)| Vec3::new(a, b, c))
}

/// Moments of any scale (1e-13 to 1e2 kg m²) with ratios up to 25.
fn arb_inertia() -> impl Strategy<Value = [f64; 3]> {
    (-13.0..2.0_f64, 0.2..5.0_f64, 0.2..5.0_f64, 0.2..5.0_f64).prop_map(|(e, a, b, c)| {
        let s = 10f64.powf(e);
        [s * a, s * b, s * c]
    })
}

fn arb_q() -> impl Strategy<Value = UnitQuaternion<f64>> {
    (-PI..PI, -1.5..1.5_f64, -PI..PI).prop_map(|(r, p, y)| UnitQuaternion::from_euler_angles(r, p, y))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(128))]

    #[test]
    fn zero_torque_conserves_world_momentum(inertia in arb_inertia(), w in arb_vec(10.0), q in arb_q(), dt in 1e-4..0.02_f64) {
        let mut b = RigidBody::new(2.0, inertia, Vec3::zeros(), Vec3::zeros(), q, w);
        let l0 = b.l_world();
        prop_assume!(l0.norm() > 0.0);
        for _ in 0..1000 {
            step(&mut b, Vec3::zeros(), Vec3::zeros(), dt);
        }
        let d = (b.l_world() - l0).norm() / l0.norm();
        prop_assert!(d <= 1e-12, "|dL_w|/|L_w| = {:e}", d);
    }

    #[test]
    fn drift_is_time_reversible(inertia in arb_inertia(), w in arb_vec(10.0), q in arb_q(), dt in 1e-4..0.05_f64, n in 1usize..50) {
        let b0 = RigidBody::new(1.0, inertia, Vec3::zeros(), Vec3::new(1.0, -2.0, 0.5), q, w);
        let lnorm = b0.l_body.norm();
        prop_assume!(lnorm > 0.0);
        // One step forward and back.
        let mut b = b0.clone();
        b.drift(dt);
        b.drift(-dt);
        prop_assert!((b.q.coords - b0.q.coords).norm() <= 1e-12);
        prop_assert!((b.l_body - b0.l_body).norm() <= 1e-12 * lnorm);
        prop_assert!((b.x - b0.x).norm() <= 1e-12 * (1.0 + dt));
        // n steps forward and back, through the standalone flow, at a step that turns each body
        // axis by at most 0.05 rad (the accuracy bound of clumps.md §6): at large |ω| dt the
        // split map is no longer close to the integrable top and round-off grows exponentially
        let w_max = (0..3).map(|i| (b0.l_body[i] / inertia[i]).abs()).fold(0.0, f64::max);
        let h = dt / w_max.max(1e-12);
        let (mut qq, mut l) = (b0.q, b0.l_body);
        for _ in 0..n { (qq, l) = free_rotor(qq, l, inertia, h); }
        for _ in 0..n { (qq, l) = free_rotor(qq, l, inertia, -h); }
        // round-off grows with the steps; a scheme that is not reversible would be off by
        // O((|ω| h)²) ≈ 1e-3 here
        let tol = 1e-12 * n as f64;
        prop_assert!((qq.coords - b0.q.coords).norm() <= tol, "q off by {:e}, tolerance {tol:e}", (qq.coords - b0.q.coords).norm());
        prop_assert!((l - b0.l_body).norm() <= tol * lnorm, "L off by {:e}", (l - b0.l_body).norm() / lnorm);
    }

    #[test]
    fn constant_torque_changes_momentum_by_impulse(
        inertia in arb_inertia(), w in arb_vec(5.0), q in arb_q(), tau_unit in arb_vec(1.0), f in arb_vec(1.0), dt in 1e-4..0.01_f64,
    ) {
        let scale = inertia[0] + inertia[1] + inertia[2];
        let tau = tau_unit * scale; // N m, comparable to L_w / T
        let mass = 3.0;
        let mut b = RigidBody::new(mass, inertia, Vec3::zeros(), Vec3::zeros(), q, w);
        let l0 = b.l_world();
        let steps = 1000;
        for _ in 0..steps {
            step(&mut b, f, tau, dt);
        }
        let t_total = steps as f64 * dt;
        let expect = l0 + tau * t_total;
        let size = l0.norm() + tau.norm() * t_total;
        let d = (b.l_world() - expect).norm() / size;
        prop_assert!(d <= 1e-12, "|L_w - (L0 + tau T)| / size = {:e}", d);
        let dv = (b.v - f * (t_total / mass)).norm() / (f.norm() * t_total / mass + 1e-300);
        prop_assert!(dv <= 1e-12, "|v - F T/M| rel = {:e}", dv);
    }
}

// ---------------------------------------------------------------------------------------------
// 5. Member kinematics and constructors
// ---------------------------------------------------------------------------------------------

#[test]
fn member_velocity_is_derivative_of_member_position() {
    let offset = Vec3::new(0.3e-3, -0.1e-3, 0.2e-3);
    let b0 = RigidBody::new(
        8.836e-6,
        [9.387962e-13, 1.629088e-12, 1.9e-12],
        Vec3::new(1e-3, 2e-3, -1e-3),
        Vec3::new(0.3, 0.2, -1.0),
        UnitQuaternion::from_euler_angles(0.2, 0.7, -0.4),
        Vec3::new(300.0, -150.0, 500.0),
    );
    assert!((b0.member_position(offset) - (b0.x + b0.rotation_matrix() * offset)).norm() < 1e-18);
    let v_k = b0.member_velocity(offset);
    let central = |h: f64| {
        let (mut p, mut m) = (b0.clone(), b0.clone());
        p.drift(h);
        m.drift(-h);
        (p.member_position(offset) - m.member_position(offset)) / (2.0 * h)
    };
    let forward = |h: f64| {
        let mut p = b0.clone();
        p.drift(h);
        (p.member_position(offset) - b0.member_position(offset)) / h
    };
    // |ω| ≈ 600 rad/s: h|ω| from 6e-3 down; round-off stays far below the truncation error.
    let (h1, h2) = (1e-5, 5e-6);
    let (ec1, ec2) = ((central(h1) - v_k).norm(), (central(h2) - v_k).norm());
    let (ef1, ef2) = ((forward(h1) - v_k).norm(), (forward(h2) - v_k).norm());
    println!(
        "member FD errors: central {ec1:.3e} -> {ec2:.3e} (x{:.3}), forward {ef1:.3e} -> {ef2:.3e} (x{:.3})",
        ec1 / ec2,
        ef1 / ef2
    );
    assert!(ec1 / v_k.norm() < 1e-4 && ef1 / v_k.norm() < 1e-2);
    assert!((ec1 / ec2 - 4.0).abs() < 0.2, "central difference is second order");
    assert!((ef1 / ef2 - 2.0).abs() < 0.1, "forward difference is first order");
    // The angular part alone: v_k - v = ω × (x_k - x).
    let r = b0.member_position(offset) - b0.x;
    assert!((v_k - b0.v - b0.omega_world().cross(&r)).norm() < 1e-15);
}

#[test]
fn constructors_and_derived_quantities() {
    let inertia = [1.0, 2.0, 3.0];
    let q = UnitQuaternion::from_euler_angles(0.5, -0.25, 2.0);
    let w = Vec3::new(0.3, -1.0, 2.0);
    let b = RigidBody::new(2.5, inertia, Vec3::new(1.0, 2.0, 3.0), Vec3::new(0.0, 1.0, -2.0), q, w);
    // L_b = diag(I) Rᵀ ω0, and the round trip back to ω.
    let wb = q.inverse_transform_vector(&w);
    assert!((b.l_body - Vec3::new(wb.x, 2.0 * wb.y, 3.0 * wb.z)).norm() < 1e-14);
    assert!((b.omega_world() - w).norm() < 1e-14);
    assert!((b.omega_body() - wb).norm() < 1e-14);
    // L_w = R diag(I) Rᵀ ω.
    let r = b.rotation_matrix();
    let j_world = r * nalgebra::Matrix3::from_diagonal(&Vec3::new(1.0, 2.0, 3.0)) * r.transpose();
    assert!((b.l_world() - j_world * w).norm() < 1e-13);
    assert!((b.rotational_energy() - 0.5 * w.dot(&(j_world * w))).abs() < 1e-13);
    assert!((b.translational_energy() - 0.5 * 2.5 * 5.0).abs() < 1e-15);
    assert_eq!(b.mass(), 2.5);
    assert_eq!(b.inertia(), inertia);
    let mut c = b.clone();
    c.set_l_world(b.l_world());
    assert!((c.l_body - b.l_body).norm() < 1e-14);
    let rest = RigidBody::at_rest(1.0, inertia, Vec3::zeros(), q);
    assert_eq!(rest.kinetic_energy(), 0.0);
}

#[test]
#[should_panic(expected = "principal moment")]
fn rejects_nonpositive_moment() {
    let _ = RigidBody::at_rest(1.0, [1.0, 0.0, 1.0], Vec3::zeros(), UnitQuaternion::identity());
}
