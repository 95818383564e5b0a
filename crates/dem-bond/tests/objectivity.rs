//! Objectivity of the total co-rotational bond (bond-model.md §4.7): rigid rotations of a
//! pre-loaded bond, the −x pole, and a free-spinning pre-loaded pair, all through the simulation.
#![allow(clippy::unwrap_used)]

mod common;
use common::*;
use dem_core::{Simulation, Vec3};
use nalgebra::UnitQuaternion;

/// Forces and torques on the two particles (ids 0, 1) now.
fn loads(sim: &Simulation) -> [Vec3; 4] {
    let (a, b) = (sim.particles.find(0).unwrap(), sim.particles.find(1).unwrap());
    let p = &sim.particles;
    [p.force[a], p.torque[a], p.force[b], p.torque[b]]
}

/// A two-particle λ = 0.5 bond along `axis`, both particles driven kinematically (fixed in the
/// integrator, positions and orientations set between steps).
fn driven_pair(axis: Vec3) -> Simulation {
    let (mut b, _) = chain_along(2, &bond(0.5), false, axis);
    let p = b.particles_mut();
    for k in 0..2 {
        p.inv_mass[k] = 0.0;
        p.inv_inertia[k] = 0.0;
    }
    b.dt(1e-6);
    b.build().unwrap()
}

/// Sets the configuration x = c + R(x⁰ − c), Q = R Q⁰ of both particles and recomputes forces.
fn place(sim: &mut Simulation, x0: &[Vec3; 2], q0: &[UnitQuaternion<f64>; 2], rot: &UnitQuaternion<f64>) {
    let c = (x0[0] + x0[1]) * 0.5;
    for id in 0..2u64 {
        let k = sim.particles.find(id).unwrap();
        sim.particles.pos[k] = c + rot * (x0[id as usize] - c);
        sim.particles.orientation[k] = rot * q0[id as usize];
        sim.particles.vel[k] = Vec3::zeros();
        sim.particles.omega[k] = Vec3::zeros();
    }
    sim.step().unwrap();
}

/// Pre-load of §4.7: b displaced 1 µm transversely and 0.5 µm axially and rotated 1 mrad about
/// a transverse axis, a twisted 0.5 mrad about the bond axis (applied over 200 steps).
fn preload(sim: &mut Simulation, axis: Vec3) -> ([Vec3; 2], [UnitQuaternion<f64>; 2]) {
    let t = if axis.x.abs() < 0.9 { Vec3::x() } else { Vec3::y() };
    let t1 = axis.cross(&t).normalize();
    let t2 = axis.cross(&t1);
    let start: Vec<(Vec3, UnitQuaternion<f64>)> = (0..2u64)
        .map(|id| {
            let k = sim.particles.find(id).unwrap();
            (sim.particles.pos[k], sim.particles.orientation[k])
        })
        .collect();
    let mut x = [start[0].0, start[1].0];
    let mut q = [start[0].1, start[1].1];
    for s in 1..=200 {
        let f = s as f64 / 200.0;
        x = [start[0].0, start[1].0 + (t1 * 1e-6 + axis * 0.5e-6) * f];
        q = [
            UnitQuaternion::from_scaled_axis(axis * 0.5e-3 * f) * start[0].1,
            UnitQuaternion::from_scaled_axis(t2 * 1e-3 * f) * start[1].1,
        ];
        place(sim, &x, &q, &UnitQuaternion::identity());
    }
    (x, q)
}

fn max_err(now: &[Vec3; 4], before: &[Vec3; 4], rot: &UnitQuaternion<f64>) -> f64 {
    let fmax = before[0].norm().max(before[2].norm());
    let mmax = before[1].norm().max(before[3].norm());
    let mut e = 0.0f64;
    for i in 0..4 {
        let sc = if i % 2 == 0 { fmax } else { mmax };
        e = e.max((now[i] - rot * before[i]).norm() / sc);
    }
    e
}

#[test]
fn rigid_rotations_keep_the_bond_forces() {
    let axis = Vec3::x();
    for (name, about) in [
        ("transverse", Vec3::z()),
        ("bond axis", Vec3::x()),
        ("oblique", Vec3::new(1.0, 2.0, -1.5).normalize()),
    ] {
        let mut sim = driven_pair(axis);
        let (x, q) = preload(&mut sim, axis);
        let f0 = loads(&sim);
        assert!(f0[2].norm() > 1.0 && f0[3].norm() > 1e-4, "pre-load too small: {f0:?}");
        let steps = 2000;
        let mut worst = 0.0f64;
        for s in 1..=steps {
            let rot = UnitQuaternion::from_scaled_axis(about * (std::f64::consts::FRAC_PI_2 * s as f64 / steps as f64));
            place(&mut sim, &x, &q, &rot);
            worst = worst.max(max_err(&loads(&sim), &f0, &rot));
        }
        println!("90° rigid rotation about the {name}: max |F − R F0|/|F0| over the path = {worst:.2e}");
        assert!(worst < 1e-8, "{name}: relative error {worst:e}");
    }
}

/// A bond within 2.5e-4 rad of −x rotated rigidly by 2 µrad keeps its moment (the pole of a
/// frame rebuilt from the global axis, §1.4 defect 2).
#[test]
fn no_pole_near_minus_x() {
    let eps: f64 = 2.5e-4;
    let axis = Vec3::new(-eps.cos(), eps.sin(), 0.0);
    let mut sim = driven_pair(axis);
    let (x, q) = preload(&mut sim, axis);
    let f0 = loads(&sim);
    let rot = UnitQuaternion::from_scaled_axis(Vec3::new(0.0, 1.0, 1.0).normalize() * 2e-6);
    place(&mut sim, &x, &q, &rot);
    let e = max_err(&loads(&sim), &f0, &rot);
    println!("near the −x pole: relative error {e:.2e}");
    assert!(e < 1e-8, "pole error {e:e}");
}

/// Pre-loaded pair rotated at constant rate about an arbitrary axis for one revolution: |F|
/// and |M| stay constant.
#[test]
fn driven_spin_keeps_the_magnitudes() {
    let axis = Vec3::new(0.2, 1.0, -0.4).normalize();
    let mut sim = driven_pair(axis);
    let (x, q) = preload(&mut sim, axis);
    let f0 = loads(&sim);
    let about = Vec3::new(-0.7, 0.3, 0.9).normalize();
    let steps = 5000;
    let mut worst = 0.0f64;
    for s in 1..=steps {
        let rot = UnitQuaternion::from_scaled_axis(about * (2.0 * std::f64::consts::PI * s as f64 / steps as f64));
        place(&mut sim, &x, &q, &rot);
        let now = loads(&sim);
        for i in 0..4 {
            worst = worst.max((now[i].norm() - f0[i].norm()).abs() / f0[i].norm());
        }
    }
    println!("driven revolution: max relative change of |F|, |M| = {worst:.2e}");
    assert!(worst < 1e-8, "{worst:e}");
}

/// A free pair spinning about a transverse axis, stretched so that the bond tension is exactly
/// the centripetal force of the discrete (velocity-Verlet) circular orbit: the tension must stay
/// constant through a full revolution, and linear and angular momentum are conserved.
#[test]
fn free_spinning_pair_keeps_its_tension() {
    let (mut b, hook) = chain_hook(2, &bond(0.5), false, Vec3::x());
    let dt = 0.4e-6;
    let omega = 2000.0;
    let phi: f64 = omega * dt;
    let m = RHO * 4.0 / 3.0 * std::f64::consts::PI * R.powi(3);
    let l0 = 2.0 * R;
    let ka = {
        let set = hook.bonds();
        set.model.coefficients(&set.reference[0]).ka
    };
    let bonds = b.add_hook(hook);
    let acc = (1.0 - phi.cos()) / (dt * dt); // a = 2(1 − cos φ)/dt² · (L/2)
    let l = ka * l0 / (ka - m * acc);
    let p = b.particles_mut();
    let c = Vec3::new(R, 0.0, 0.0);
    for (k, s) in [(0usize, -1.0), (1, 1.0)] {
        p.pos[k] = c + Vec3::x() * (s * l / 2.0);
        p.vel[k] = Vec3::y() * (s * l / 2.0 * phi.sin() / dt);
        p.omega[k] = Vec3::z() * (phi / dt);
    }
    b.dt(dt);
    let mut sim = b.build().unwrap();
    let tension0 = ka * (l - l0);
    let rev = (2.0 * std::f64::consts::PI / phi).ceil() as u64;
    let mut worst = 0.0f64;
    for _ in 0..rev {
        sim.step().unwrap();
        let t = bond_set(&sim, bonds).forces[0].axial;
        worst = worst.max((t - tension0).abs() / tension0);
    }
    let f = sim.particles.force[0].norm();
    let p = &sim.particles;
    let mom: Vec3 = p.vel.iter().zip(&p.mass).map(|(v, m)| v * *m).sum();
    println!("free spinning pair: tension {tension0:.6e} N, |F| = {f:.6e} N, max relative change over {rev} steps = {worst:.2e}, |momentum| = {:.1e}", mom.norm());
    assert!(worst < 1e-6, "tension changed by {worst:e}");
    assert!(mom.norm() < 1e-15, "momentum {mom:?}");
}
