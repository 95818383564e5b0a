//! The co-rotational kinematics of `TimoshenkoBond::local_rotations` against a direct
//! transcription of bond-model.md §2.1 (mid frame through log/exp, chord frame through the
//! minimal rotation of the mid frame's axis, end rotations through the SO(3) logarithm), over
//! random states from small to near-π rotations; and a timing of both (ignored by default).
#![allow(clippy::unwrap_used)]

use dem_bond::strength::SplitMix64;
use dem_bond::timoshenko::log_so3;
use dem_bond::TimoshenkoBond;
use dem_core::bond::{BondEnd, BondModel, BondReference, BondState};
use dem_core::Vec3;
use nalgebra::{Quaternion, UnitQuaternion};
use std::hint::black_box;
use std::time::Instant;

/// SO(3) logarithm through atan2 (the textbook form).
fn log_ref(q: &UnitQuaternion<f64>) -> Vec3 {
    let (w, v) = if q.w < 0.0 { (-q.w, -q.imag()) } else { (q.w, q.imag()) };
    let s = v.norm();
    if s < 1e-8 {
        v * (2.0 / w)
    } else {
        v * (2.0 * s.atan2(w) / s)
    }
}

/// §2.1 written out literally: E_m = E_a exp(½ log(E_aᵀ E_b)), E_c = R_min(E_m e1 → n) E_m,
/// θ_a = log(E_cᵀ E_a), θ_b = log(E_cᵀ E_b).
fn reference(s: &BondState, r: &BondReference) -> (Vec3, Vec3, UnitQuaternion<f64>, f64) {
    let l = s.d.norm();
    let n = s.d / l;
    let qa = s.a.orientation * r.frame_a;
    let qb = s.b.orientation * r.frame_b;
    let rel = qa.inverse() * qb;
    let qm = qa * UnitQuaternion::from_scaled_axis(log_ref(&rel) * 0.5);
    let p = qm * Vec3::x();
    let c = p.cross(&n);
    let rmin = UnitQuaternion::new_normalize(Quaternion::new(1.0 + p.dot(&n), c.x, c.y, c.z));
    let qc = rmin * qm;
    let qci = qc.inverse();
    (log_ref(&(qci * qa)), log_ref(&(qci * qb)), qc, l)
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

fn unit(g: &mut SplitMix64) -> Vec3 {
    loop {
        let v = Vec3::new(g.uniform(), g.uniform(), g.uniform()) * 2.0 - Vec3::repeat(1.0);
        let n = v.norm();
        if n > 0.1 && n <= 1.0 {
            return v / n;
        }
    }
}

/// A bond created along a random axis between particles of random orientation, then moved by a
/// random rigid rotation and deformed by end rotations and a chord tilt of size `eps` (rad).
fn random_case(g: &mut SplitMix64, eps: f64) -> (BondState, BondReference) {
    let model = TimoshenkoBond::new(35e9, 0.2, 1.0);
    let l0 = 4e-3;
    let axis = unit(g);
    let qa0 = UnitQuaternion::from_scaled_axis(unit(g) * (3.0 * g.uniform()));
    let qb0 = UnitQuaternion::from_scaled_axis(unit(g) * (3.0 * g.uniform()));
    let r = model.reference(axis * l0, 2e-3, 1.8e-3, &qa0, &qb0);
    let rigid = UnitQuaternion::from_scaled_axis(unit(g) * (3.1 * g.uniform()));
    let da = UnitQuaternion::from_scaled_axis(unit(g) * (eps * g.uniform()));
    let db = UnitQuaternion::from_scaled_axis(unit(g) * (eps * g.uniform()));
    let tilt = UnitQuaternion::from_scaled_axis(unit(g) * (0.5 * eps * g.uniform()));
    let d = rigid * (tilt * axis) * (l0 * (1.0 + 1e-3 * (g.uniform() - 0.5)));
    let s = BondState {
        d,
        a: end(rigid * da * qa0),
        b: end(rigid * db * qb0),
        dt: 1e-7,
    };
    (s, r)
}

/// Largest deviation of `local_rotations` from the reference over random states with
/// rotations of size `eps`: (end rotations, in units of 1e-14 + 1e-12 |θ|; chord frame (rad);
/// length (relative)).
fn deviation(eps: f64, n: usize, seed: u64) -> (f64, f64, f64) {
    let mut g = SplitMix64::for_bond(seed, 1, 2, 0);
    let mut worst = (0.0f64, 0.0f64, 0.0f64);
    for _ in 0..n {
        let (s, r) = random_case(&mut g, eps);
        let (ta, tb, qc, l) = TimoshenkoBond::local_rotations(&s, &r);
        let (ra, rb, qcr, lr) = reference(&s, &r);
        for (t, x) in [(ta, ra), (tb, rb)] {
            worst.0 = worst.0.max((t - x).norm() / (1e-14 + 1e-12 * x.norm()));
        }
        // the chord frames as rotations (sign free)
        worst.1 = worst.1.max(log_so3(&(qcr.inverse() * qc)).norm());
        worst.2 = worst.2.max((l - lr).abs() / lr);
    }
    worst
}

/// Any bond (random axis, particle orientations and rigid rotation): both forms agree to
/// 1e-12 relative, down to an absolute 1e-14 rad for small rotations. That floor is the
/// rounding of the inputs: the end frames are O(1) rotations, so their relative rotation is
/// only known to a few 1e-16 rad, whichever way it is evaluated.
#[test]
fn local_rotations_match_the_literal_kinematics() {
    for (k, eps) in [1e-9, 1e-6, 1e-3, 3e-2, 0.3, 1.5, 3.0].into_iter().enumerate() {
        let (dt, dq, dl) = deviation(eps, 20_000, 17 + k as u64);
        println!("rotations up to {eps:e} rad: |Δθ| ≤ {dt:.2} (1e-14 + 1e-12 |θ|), chord frame ≤ {dq:.2e} rad, length ≤ {dl:.2e}");
        assert!(dt < 1.0, "eps {eps}: end rotations differ by {dt} (1e-14 + 1e-12 |θ|)");
        // (the mid frame, hence the chord frame, is ill conditioned as E_aᵀ E_b nears a half turn)
        assert!(dq < 1e-12, "eps {eps}: chord frames differ by {dq:e} rad");
        assert!(dl < 1e-15, "eps {eps}: lengths differ by {dl:e}");
    }
}

#[test]
fn small_rotations_are_accurate_relative_to_their_size() {
    // a bond along x with identity end frames and near-identity orientations: no rounding from
    // large rotations, so both forms agree relative to the size of the rotations
    let model = TimoshenkoBond::new(35e9, 0.2, 1.0);
    let mut g = SplitMix64::for_bond(5, 1, 2, 0);
    let id = UnitQuaternion::identity();
    let r = BondReference {
        length: 4e-3,
        radius: 2e-3,
        frame_a: id,
        frame_b: id,
    };
    for eps in [1e-9, 1e-7, 1e-5, 1e-3, 1e-2, 5e-2] {
        let mut worst = 0.0f64;
        for _ in 0..5_000 {
            let s = BondState {
                d: UnitQuaternion::from_scaled_axis(unit(&mut g) * (0.5 * eps)) * Vec3::x() * 4e-3,
                a: end(UnitQuaternion::from_scaled_axis(unit(&mut g) * eps)),
                b: end(UnitQuaternion::from_scaled_axis(unit(&mut g) * eps)),
                dt: 1e-7,
            };
            let (ta, tb, _, _) = TimoshenkoBond::local_rotations(&s, &r);
            let (ra, rb, _, _) = reference(&s, &r);
            let scale = ra.norm().max(rb.norm());
            worst = worst.max((ta - ra).norm() / scale).max((tb - rb).norm() / scale);
            let f = model.forces(&s, &r, &mut ());
            assert!(f.force_b.iter().chain(f.torque_b.iter()).all(|x| x.is_finite()));
        }
        println!("unrotated bond, rotations {eps:e} rad: relative deviation ≤ {worst:.2e}");
        assert!(worst < 1e-12, "eps {eps}: relative deviation {worst:e}");
    }
}

/// Mean time per call (ns) of `f` over `cases` (small enough to stay in cache), best of
/// `reps` passes of `inner` sweeps each.
fn time_per_call<T>(cases: &[(BondState, BondReference)], reps: usize, f: impl Fn(&BondState, &BondReference) -> T) -> f64 {
    let inner = 50;
    let mut best = f64::INFINITY;
    for _ in 0..reps {
        let t0 = Instant::now();
        for _ in 0..inner {
            for (s, r) in cases {
                black_box(f(black_box(s), black_box(r)));
            }
        }
        best = best.min(t0.elapsed().as_secs_f64() / (inner * cases.len()) as f64 * 1e9);
    }
    best
}

/// `cargo test -p dem-bond --release --test rotations -- --ignored --nocapture`
#[test]
#[ignore = "timing"]
fn timing_of_the_local_rotations() {
    let mut g = SplitMix64::for_bond(3, 1, 2, 0);
    let model = TimoshenkoBond::new(35e9, 0.2, 1.0);
    for eps in [1e-3, 3e-2, 0.3] {
        let cases: Vec<_> = (0..2_000).map(|_| random_case(&mut g, eps)).collect();
        let t_ref = time_per_call(&cases, 9, reference);
        let t_new = time_per_call(&cases, 9, TimoshenkoBond::local_rotations);
        let t_forces = time_per_call(&cases, 9, |s, r| model.forces(s, r, &mut ()));
        println!(
            "rotations up to {eps} rad: local_rotations {t_new:.1} ns/call, literal §2.1 form {t_ref:.1} ns/call, forces {t_forces:.1} ns/call"
        );
    }
}
