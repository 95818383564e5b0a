//! Timoshenko-beam bonds through the umbrella crate (bond-model.md §4.3, §4.8, and a bonded
//! lattice between plane walls): S1's first bending frequency from a dynamic run, the α = 2
//! elastica, and the elastic modulus of a bonded cubic lattice compressed by two platens.
#![allow(clippy::unwrap_used)]

#[path = "../crates/dem-bond/tests/common/mod.rs"]
mod common;
use common::*;
use dem::core::{Domain, Material, SimulationBuilder, Vec3};

/// §4.3: step tip load P = 0.1 N on S1, no damping, Δt = 0.4 µs, 42 000 steps; the period from
/// up-crossings of y − δ_static gives f1 = 363.102 Hz; the peak is ≈ 2 δ_static.
#[test]
fn s1_first_bending_frequency() {
    dem::bond::link();
    let (n, p) = (11usize, 0.1);
    let (mut b, _) = chain(n, &bond(0.5), true);
    let tip = (n - 1) as u64;
    b.hook(Box::new(PointLoad {
        id: tip,
        force: Vec3::new(0.0, p, 0.0),
        torque: Vec3::zeros(),
    }));
    b.dt(0.4e-6);
    let mut sim = b.build().unwrap();
    let delta = 7.770399e-5;
    let x0 = Vec3::new(2.0 * R * (n - 1) as f64, 0.0, 0.0);
    let mut prev = (0.0, -delta);
    let mut crossings = Vec::new();
    let mut peak = 0.0f64;
    for _ in 0..42_000 {
        sim.step().unwrap();
        let y = displacement(&sim, tip, x0).0.y;
        peak = peak.max(y);
        let s = y - delta;
        if prev.1 < 0.0 && s >= 0.0 {
            crossings.push(prev.0 + (sim.time - prev.0) * (-prev.1) / (s - prev.1));
        }
        prev = (sim.time, s);
    }
    let periods = (crossings.len() - 1) as f64;
    let f = periods / (crossings[crossings.len() - 1] - crossings[0]);
    println!(
        "S1: f1 = {f:.3} Hz from {periods} periods (expected 363.102 Hz, {:+.2e}); peak {peak:.6e} m vs 2δ = {:.6e} m",
        f / 363.102 - 1.0,
        2.0 * delta
    );
    assert!(periods >= 5.0);
    assert!((f / 363.102 - 1.0).abs() < 2e-3, "f1 = {f} Hz");
    assert!((peak / (2.0 * delta) - 1.0).abs() < 1e-2, "peak {peak:e}");
}

/// §4.8: cantilever elastica under a dead tip load with α = P L²/(E I) = 2 on the S1 chain.
#[test]
fn elastica_alpha_2() {
    let n = 11usize;
    let l = 2.0 * R * (n - 1) as f64;
    let ei = E * dem::bond::Section::circle(0.5 * R).inertia;
    let p = 2.0 * ei / (l * l);
    let (mut b, hook) = chain_hook(n, &bond(0.5), true, Vec3::x());
    let limit = hook.bonds().time_step_limit(b.particles_mut());
    b.add_hook(hook);
    let tip = (n - 1) as u64;
    b.hook(Box::new(PointLoad {
        id: tip,
        force: Vec3::new(0.0, p, 0.0),
        torque: Vec3::zeros(),
    }));
    damping(&mut b);
    b.dt(0.5 * limit);
    let mut sim = b.build().unwrap();
    let x0 = Vec3::new(l, 0.0, 0.0);
    let steps = relax(&mut sim, tip, x0, 2000, 1_000_000, 1e-8);
    let (u, th) = displacement(&sim, tip, x0);
    let (v, s, t) = (u.y / l, -u.x / l, th.z);
    println!("elastica α = 2 (P = {p:.4} N): v/L = {v:.5} (0.493457), u/L = {s:.5} (0.160642), θ = {t:.5} (0.781750); {steps} steps");
    assert!((p - 34.3612).abs() < 1e-3);
    assert!((v - 0.493457).abs() < 0.005, "v/L = {v}");
    assert!((s - 0.160642).abs() < 0.005, "u/L = {s}");
    assert!((t - 0.781750).abs() < 0.005, "θ = {t}");
}

/// A simple-cubic lattice of bonded spheres (spacing 2r) compressed along x between two
/// frictionless plane walls: stress / interior strain = E_b π λ²/4 (bonds in series, one per
/// 4r² of section) and no lateral coupling (ν = 0), in the elastic range.
#[test]
fn cubic_lattice_between_platens() {
    dem::link();
    let (nx, ny, lambda) = (8usize, 5usize, 0.6);
    let s = 2.0 * R;
    let mut b = SimulationBuilder::new(Domain::new(Vec3::repeat(-0.01), Vec3::repeat(0.03), [false; 3]));
    let c = b.material(Material::new("concrete", RHO, 40e9, 0.25));
    let steel = b.material(Material::new("steel", 7800.0, 200e9, 0.3));
    let mut id = 0;
    for i in 0..nx {
        for j in 0..ny {
            for k in 0..ny {
                b.particles_mut()
                    .push_sphere(id, Vec3::new(i as f64, j as f64, k as f64) * s, R, RHO, c);
                id += 1;
            }
        }
    }
    let hm = || {
        Box::new(dem::contact::HertzMindlinConfig {
            restitution: 0.5,
            friction: 0.0,
            rolling: Default::default(),
            tangential_history: Default::default(),
        })
    };
    b.interaction("concrete", "concrete", hm());
    b.interaction("concrete", "steel", hm());
    let v = 0.02;
    let lx = s * (nx - 1) as f64;
    let low = b.add_wall(dem::geometry::PlaneWall::new(Vec3::new(-R, 0.0, 0.0), Vec3::x(), Vec3::new(v / 2.0, 0.0, 0.0), steel).unwrap());
    let high =
        b.add_wall(dem::geometry::PlaneWall::new(Vec3::new(lx + R, 0.0, 0.0), -Vec3::x(), Vec3::new(-v / 2.0, 0.0, 0.0), steel).unwrap());
    let mut cfg = bond(lambda);
    cfg.gap = Some(1e-9);
    cfg.materials = vec!["concrete".into()];
    cfg.damping = 0.1;
    let hook = cfg.hook(&mut b).unwrap();
    let limit = hook.bonds().time_step_limit(b.particles_mut());
    let bonds = b.add_hook(hook);
    b.hook(Box::new(dem::bond::LocalDamping::new(0.1).unwrap()));
    b.dt(0.4 * limit);
    let mut sim = b.build().unwrap();
    assert_eq!(
        bond_set(&sim, bonds).len(),
        3 * nx * ny * ny - nx * ny * 2 - ny * ny,
        "lattice bonds"
    );
    let layer_mean = |sim: &dem::core::Simulation, pick: &dyn Fn(u64) -> bool, axis: usize| {
        let p = &sim.particles;
        let v: Vec<f64> = (0..p.len()).filter(|&k| pick(p.id[k])).map(|k| p.pos[k][axis]).collect();
        v.iter().sum::<f64>() / v.len() as f64
    };
    let per_layer = (ny * ny) as u64;
    let (l1, l2) = (1u64, (nx - 2) as u64);
    let gauge0 = s * (l2 - l1) as f64;
    let w0 = s * (ny - 1) as f64;
    let mut samples = Vec::new();
    let total = (2e-4 * lx / v / sim.dt) as u64; // to 0.02 % platen strain
    for step in 1..=total {
        sim.step().unwrap();
        if step % (total / 20) == 0 {
            let x1 = layer_mean(&sim, &|id| id / per_layer == l1, 0);
            let x2 = layer_mean(&sim, &|id| id / per_layer == l2, 0);
            let eps = 1.0 - (x2 - x1) / gauge0;
            let ylo = layer_mean(&sim, &|id| (id % per_layer) / ny as u64 == 0, 1);
            let yhi = layer_mean(&sim, &|id| (id % per_layer) / ny as u64 == (ny - 1) as u64, 1);
            let eps_lat = (yhi - ylo) / w0 - 1.0;
            let area = (ny as f64 * s).powi(2);
            let f = 0.5 * (sim.wall_load(low).force.x.abs() + sim.wall_load(high).force.x.abs());
            samples.push((eps, eps_lat, f / area));
        }
    }
    // chord between the 10th and the last sample (quasi-static)
    let (a, z) = (samples[9], samples[samples.len() - 1]);
    let e_meas = (z.2 - a.2) / (z.0 - a.0);
    let nu = -(z.1 - a.1) / (z.0 - a.0);
    let expected = E * std::f64::consts::PI * lambda * lambda / 4.0;
    println!(
        "cubic lattice: E = {:.4} GPa (expected {:.4} GPa, {:+.2e}), ν = {nu:.2e}; ε = {:.3e}",
        e_meas / 1e9,
        expected / 1e9,
        e_meas / expected - 1.0,
        z.0
    );
    assert!((e_meas / expected - 1.0).abs() < 0.02, "E = {e_meas:e}");
    assert!(nu.abs() < 0.01, "ν = {nu}");
    assert_eq!(bond_set(&sim, bonds).n_broken(), 0);
}
