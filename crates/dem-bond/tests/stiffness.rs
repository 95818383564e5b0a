//! The 12×12 local stiffness of bond-model.md §1.3 and the consistency of the co-rotational
//! model with it.
#![allow(clippy::unwrap_used)]

use dem_bond::timoshenko::{initial_frame, log_so3};
use dem_bond::{stiffness_matrix, Coefficients, Section, TimoshenkoBond};
use dem_core::bond::{BondEnd, BondModel, BondState};
use dem_core::Vec3;
use nalgebra::{SVector, UnitQuaternion};

const E: f64 = 35e9;
const NU: f64 = 0.2;
const L: f64 = 4e-3;

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

fn coeffs(lambda: f64) -> Coefficients {
    Coefficients::new(E, NU, 0.9, &Section::circle(lambda * 2e-3), L)
}

#[test]
fn section_constants_match_the_tables() {
    // §4.1 section data
    let s = Section::circle(1e-3);
    assert!(rel(s.area, 3.141593e-6) < 1e-6 && rel(s.inertia, 7.853982e-13) < 1e-6 && rel(s.polar, 1.570796e-12) < 1e-6);
    let s = Section::circle(2e-3);
    assert!(rel(s.area, 1.256637e-5) < 1e-6 && rel(s.inertia, 1.256637e-11) < 1e-6 && rel(s.polar, 2.513274e-11) < 1e-6);
    assert!(rel(coeffs(0.5).phi, 0.5) < 1e-12, "Φ(λ=0.5) = {}", coeffs(0.5).phi);
    assert!(rel(coeffs(1.0).phi, 2.0) < 1e-12, "Φ(λ=1) = {}", coeffs(1.0).phi);
    // kB2 vanishes exactly at Φ = 2
    let c = coeffs(1.0);
    assert!(c.kb2.abs() < 1e-12 * c.kb1, "kB2 = {}", c.kb2);
}

#[test]
fn symmetric_and_balanced() {
    for lambda in [0.3, 0.5, 1.0] {
        let c = coeffs(lambda);
        let k = stiffness_matrix(&c);
        let scale = k.abs().max();
        assert!((k - k.transpose()).abs().max() < 1e-15 * scale, "K not symmetric (λ = {lambda})");
        // force balance: rows F_b = −rows F_a
        for r in 0..3 {
            for col in 0..12 {
                assert!((k[(r, col)] + k[(r + 6, col)]).abs() <= 1e-15 * scale);
            }
        }
        // coefficient identities of moment balance
        assert!(rel(c.kb1 + c.kb2, c.kc * L) < 1e-14 && rel(c.ks * L, 2.0 * c.kc) < 1e-14);
        // row-wise moment balance about a: M_a + M_b + L e1 × F_b = 0 for every column
        for col in 0..12 {
            let fb = Vec3::new(k[(6, col)], k[(7, col)], k[(8, col)]);
            let ma = Vec3::new(k[(3, col)], k[(4, col)], k[(5, col)]);
            let mb = Vec3::new(k[(9, col)], k[(10, col)], k[(11, col)]);
            let res = ma + mb + (Vec3::x() * L).cross(&fb);
            assert!(res.norm() < 1e-14 * scale * L, "moment balance, column {col}: {res:?}");
        }
    }
}

#[test]
fn rigid_body_modes_are_in_the_null_space() {
    let c = coeffs(0.5);
    let k = stiffness_matrix(&c);
    let th = 1e-3;
    let mut modes: Vec<SVector<f64, 12>> = Vec::new();
    for a in 0..3 {
        let mut d = SVector::<f64, 12>::zeros();
        d[a] = 1e-6;
        d[a + 6] = 1e-6;
        modes.push(d);
    }
    // rotation about e1
    let mut d = SVector::<f64, 12>::zeros();
    d[3] = th;
    d[9] = th;
    modes.push(d);
    // rotation about e2: w_b − w_a = −θ L
    let mut d = SVector::<f64, 12>::zeros();
    d[4] = th;
    d[10] = th;
    d[8] = -th * L;
    modes.push(d);
    // rotation about e3: v_b − v_a = θ L
    let mut d = SVector::<f64, 12>::zeros();
    d[5] = th;
    d[11] = th;
    d[7] = th * L;
    modes.push(d);
    let scale = k.abs().max() * 1e-6;
    for (m, d) in modes.iter().enumerate() {
        let f = k * d;
        assert!(f.abs().max() < 1e-12 * scale, "rigid mode {m} gives force {:e}", f.abs().max());
    }
    // and K has rank 6
    let sv = k.singular_values();
    let nonzero = sv.iter().filter(|s| **s > 1e-9 * sv.max()).count();
    assert_eq!(nonzero, 6, "rank of K: {nonzero}");
}

#[test]
fn euler_bernoulli_limit() {
    let s = Section::circle(1e-3);
    let ei = E * s.inertia;
    let c = Coefficients::with_phi(E * s.area, 1.0, ei, 0.0, L);
    assert!(rel(c.ks, 12.0 * ei / L.powi(3)) < 1e-14);
    assert!(rel(c.kc, 6.0 * ei / (L * L)) < 1e-14);
    assert!(rel(c.kb1, 4.0 * ei / L) < 1e-14);
    assert!(rel(c.kb2, 2.0 * ei / L) < 1e-14);
}

fn end(q: UnitQuaternion<f64>) -> BondEnd {
    BondEnd {
        vel: Vec3::zeros(),
        omega: Vec3::zeros(),
        orientation: q,
        radius: 2e-3,
        inv_mass: 1.0,
        inv_inertia: 1.0,
    }
}

/// Small local displacements applied through positions and orientations give −E·K·d on the
/// particles to first order (checks every sign convention of the co-rotational model).
#[test]
fn model_linearises_to_the_stiffness_matrix() {
    let model = TimoshenkoBond::new(E, NU, 0.5);
    let axis = Vec3::new(0.3, -0.5, 0.8).normalize();
    let qa0 = UnitQuaternion::from_scaled_axis(Vec3::new(0.2, 0.1, -0.4));
    let qb0 = UnitQuaternion::from_scaled_axis(Vec3::new(-0.3, 0.5, 0.1));
    let r = model.reference(axis * L, 2e-3, 2e-3, &qa0, &qb0);
    let e0 = initial_frame(&axis);
    let k = stiffness_matrix(&model.coefficients(&r));
    let eps = 1e-7;
    let d = SVector::<f64, 12>::from_column_slice(&[0.3, -0.7, 0.4, 1.1, -0.6, 0.9, -0.2, 0.5, -0.8, -0.4, 0.7, 0.3]) * eps;
    let to_g = |v: Vec3| e0 * v;
    let ua = to_g(Vec3::new(d[0], d[1], d[2])) * L;
    let ub = to_g(Vec3::new(d[6], d[7], d[8])) * L;
    let qa = UnitQuaternion::from_scaled_axis(to_g(Vec3::new(d[3], d[4], d[5]))) * qa0;
    let qb = UnitQuaternion::from_scaled_axis(to_g(Vec3::new(d[9], d[10], d[11]))) * qb0;
    let s = BondState {
        d: axis * L + ub - ua,
        a: end(qa),
        b: end(qb),
        dt: 1e-6,
    };
    let f = model.forces(&s, &r, &mut ());
    let mut dl = d;
    for i in [0, 1, 2, 6, 7, 8] {
        dl[i] *= L;
    }
    let fl = k * dl;
    let expect = [
        -to_g(Vec3::new(fl[0], fl[1], fl[2])),
        -to_g(Vec3::new(fl[3], fl[4], fl[5])),
        -to_g(Vec3::new(fl[6], fl[7], fl[8])),
        -to_g(Vec3::new(fl[9], fl[10], fl[11])),
    ];
    let got = [f.force_a, f.torque_a, f.force_b, f.torque_b];
    let fscale = expect[0].norm().max(expect[2].norm());
    let mscale = expect[1].norm().max(expect[3].norm());
    for (i, (g, x)) in got.iter().zip(&expect).enumerate() {
        let sc = if i % 2 == 0 { fscale } else { mscale };
        let err = (g - x).norm() / sc;
        assert!(err < 1e-5, "component {i}: model {g:?} vs K d {x:?} (rel {err:e})");
    }
    // axial force sign: tension positive
    assert!(rel(f.axial, model.coefficients(&r).ka * (s.d.norm() - L)) < 1e-12);
}

#[test]
fn angular_momentum_is_balanced_for_large_states() {
    let mut model = TimoshenkoBond::new(E, NU, 1.0);
    model.damping = 0.1;
    let axis = Vec3::new(-0.2, 0.9, 0.4).normalize();
    let r = model.reference(axis * L, 2e-3, 1.5e-3, &UnitQuaternion::identity(), &UnitQuaternion::identity());
    let mut s = BondState {
        d: (axis + Vec3::new(0.05, -0.03, 0.08)) * L * 1.01,
        a: end(UnitQuaternion::from_scaled_axis(Vec3::new(0.2, -0.1, 0.3))),
        b: end(UnitQuaternion::from_scaled_axis(Vec3::new(-0.25, 0.15, 0.05))),
        dt: 1e-7,
    };
    s.a.vel = Vec3::new(0.1, -0.2, 0.05);
    s.b.vel = Vec3::new(-0.3, 0.1, 0.2);
    s.a.omega = Vec3::new(5.0, -3.0, 2.0);
    s.b.omega = Vec3::new(-1.0, 4.0, 6.0);
    let f = model.forces(&s, &r, &mut ());
    let fs = f.force_b.norm();
    assert!((f.force_a + f.force_b).norm() < 1e-14 * fs);
    let res = f.torque_a + f.torque_b + s.d.cross(&f.force_b);
    assert!(res.norm() < 1e-13 * fs * L, "angular momentum residual {:e} N·m", res.norm());
    // local rotations are those of the orientation quaternions relative to the chord
    let (ta, tb, _, _) = TimoshenkoBond::local_rotations(&s, &r);
    assert!(ta.norm() < 0.6 && tb.norm() < 0.6 && log_so3(&UnitQuaternion::identity()).norm() == 0.0);
}

#[test]
fn damping_is_objective_and_dissipative() {
    let mut model = TimoshenkoBond::new(E, NU, 0.5);
    model.damping = 0.2;
    let axis = Vec3::x();
    let r = model.reference(axis * L, 2e-3, 2e-3, &UnitQuaternion::identity(), &UnitQuaternion::identity());
    // rigid motion: translation + rotation about the centre of a
    let w = Vec3::new(3.0, -7.0, 11.0);
    let mut s = BondState {
        d: axis * L,
        a: end(UnitQuaternion::identity()),
        b: end(UnitQuaternion::identity()),
        dt: 1e-7,
    };
    s.a.vel = Vec3::new(0.4, 0.2, -0.1);
    s.b.vel = s.a.vel + w.cross(&s.d);
    s.a.omega = w;
    s.b.omega = w;
    let f = model.forces(&s, &r, &mut ());
    assert!(
        f.force_b.norm() < 1e-12 && f.torque_a.norm() < 1e-15 && f.torque_b.norm() < 1e-15,
        "rigid motion is damped: {f:?}"
    );
    // a deforming motion: the damping power is negative
    s.b.vel = s.a.vel + Vec3::new(0.01, 0.02, -0.03);
    s.b.omega = Vec3::new(-2.0, 5.0, 1.0);
    let f = model.forces(&s, &r, &mut ());
    let power = f.force_a.dot(&s.a.vel) + f.force_b.dot(&s.b.vel) + f.torque_a.dot(&s.a.omega) + f.torque_b.dot(&s.b.omega);
    assert!(power < 0.0, "damping power {power} W");
}
