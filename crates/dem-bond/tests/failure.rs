//! Bond creation, strengths, failure (bond-model.md §1.8-§1.11), determinism and configuration.
#![allow(clippy::unwrap_used)]

mod common;
use common::*;
use dem_bond::runtime::intact_keys;
use dem_bond::strength::SplitMix64;
use dem_bond::{FailureMode, Section, Strength, TimoshenkoBondConfig, TimoshenkoBonds};
use dem_core::bond::BondConfig;
use dem_core::hook::{ForceHook, HookEvent};
use dem_core::{Domain, Material, SimulationBuilder, Vec3};

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

/// A bonded pair (λ = 0.5, L0 = 4 mm) whose particle 1 is driven at `vel` with particle 0 fixed,
/// and a linear contact law (k_n = 1e6 N/m, e = 1) for the pair after failure.
fn driven(cfg: TimoshenkoBondConfig, vel: Vec3, dt: f64) -> (dem_core::Simulation, TimoshenkoBonds) {
    let (mut b, bonds) = chain(2, &cfg, false);
    b.interaction(
        "steel",
        "steel",
        Box::new(dem_contact::LinearConfig {
            kn: 1e6,
            kt_ratio: 2.0 / 7.0,
            restitution: 1.0,
            friction: 0.0,
            rolling: Default::default(),
        }),
    );
    let p = b.particles_mut();
    for k in 0..2 {
        p.inv_mass[k] = 0.0;
        p.inv_inertia[k] = 0.0;
    }
    p.vel[1] = vel;
    b.dt(dt).force_dt(true);
    (b.build().unwrap(), bonds)
}

/// Steps until the bond breaks; returns the simulated time of the break.
fn run_to_break(sim: &mut dem_core::Simulation, bonds: TimoshenkoBonds, max: u64) -> f64 {
    for _ in 0..max {
        sim.step().unwrap();
        if bond_set(sim, bonds).n_broken() > 0 {
            return sim.time;
        }
    }
    panic!("bond did not break in {max} steps");
}

#[test]
fn tensile_failure_at_the_strength() {
    let mut cfg = bond(0.5);
    cfg.tensile_strength = Strength::Constant { value: 10e6 };
    let (v, dt) = (0.1, 1e-9);
    let (mut sim, bonds) = driven(cfg, Vec3::new(v, 0.0, 0.0), dt);
    assert!(sim.excluded.contains(&(0, 1)));
    let t = run_to_break(&mut sim, bonds, 100_000);
    let expected = 10e6 * 4e-3 / E / v; // N/A = E ΔL/L0 = σ_t
    println!("tensile break at t = {t:.6e} s (expected {expected:.6e} s + ≤ 1 step)");
    assert!(t >= expected && t <= expected + dt * 1.0001, "t = {t:e}");
    let set = bond_set(&sim, bonds);
    let e = set.events[0];
    assert_eq!((e.mode, e.ids), (FailureMode::Tensile, (0, 1)));
    assert!(
        e.stress >= 10e6 && e.stress < 10e6 * (1.0 + 1e-3),
        "stress at failure {:e} Pa",
        e.stress
    );
    assert!((e.position - Vec3::new(R + 0.5 * v * t, 0.0, 0.0)).norm() < 1e-12 && (e.axis - Vec3::x()).norm() < 1e-12);
    assert_eq!(set.broken_by_mode(), [1, 0, 0]);
    assert!(
        !sim.excluded.contains(&(0, 1)) && sim.force_rebuild,
        "the pair must go back to the contact law"
    );
    sim.step().unwrap();
    assert_eq!(
        sim.particles.force[0].norm(),
        0.0,
        "a broken bond carries no force (gap: no contact)"
    );
    assert_eq!(bond_set(&sim, bonds).n_broken(), 1);
}

#[test]
fn compressive_failure_then_contact() {
    let mut cfg = bond(0.5);
    cfg.compressive_strength = Strength::Constant { value: 20e6 };
    let (v, dt) = (0.1, 1e-9);
    let (mut sim, bonds) = driven(cfg, Vec3::new(-v, 0.0, 0.0), dt);
    let t = run_to_break(&mut sim, bonds, 100_000);
    let expected = 20e6 * 4e-3 / E / v;
    println!("compressive break at t = {t:.6e} s (expected {expected:.6e} s)");
    assert!(t >= expected && t <= expected + dt * 1.0001, "t = {t:e}");
    assert_eq!(bond_set(&sim, bonds).events[0].mode, FailureMode::Compressive);
    // next step: the overlapping pair is now a linear contact, F = k_n δ on particle 1 along +x
    sim.step().unwrap();
    let k1 = sim.particles.find(1).unwrap();
    let k0 = sim.particles.find(0).unwrap();
    let delta = 2.0 * R - (sim.particles.pos[k1] - sim.particles.pos[k0]).norm();
    let f = sim.particles.force[k1].x;
    println!("contact after failure: F = {f:.6e} N, k_n δ = {:.6e} N", 1e6 * delta);
    assert!(rel(f, 1e6 * delta) < 1e-6, "F = {f:e}");
}

#[test]
fn shear_and_bending_failure() {
    // b moves transversely with both rotations fixed: V = k_S δ, M_end = k_S L δ/2
    let dt = 1e-9;
    let v = 0.1;
    let model = bond(0.5).model();
    let r = dem_core::bond::BondReference {
        length: 4e-3,
        radius: 1e-3,
        frame_a: Default::default(),
        frame_b: Default::default(),
    };
    let k = model.coefficients(&r);
    let s = Section::circle(1e-3);
    // shear only
    let mut cfg = bond(0.5);
    cfg.shear_strength = Strength::Constant { value: 5e6 };
    let (mut sim, bonds) = driven(cfg, Vec3::new(0.0, v, 0.0), dt);
    let t = run_to_break(&mut sim, bonds, 100_000);
    let expected = 5e6 * s.area / (4.0 / 3.0 * k.ks) / v;
    println!("shear break at t = {t:.6e} s (expected {expected:.6e} s)");
    assert!(rel(t, expected) < 2e-3, "t = {t:e}");
    assert_eq!(bond_set(&sim, bonds).events[0].mode, FailureMode::Shear);
    // tensile from bending at the extreme fibre
    let mut cfg = bond(0.5);
    cfg.tensile_strength = Strength::Constant { value: 5e6 };
    let (mut sim, bonds) = driven(cfg, Vec3::new(0.0, v, 0.0), dt);
    let t = run_to_break(&mut sim, bonds, 100_000);
    let expected = 5e6 * s.inertia / s.radius / (k.ks * 4e-3 / 2.0) / v;
    println!("bending (tensile) break at t = {t:.6e} s (expected {expected:.6e} s)");
    assert!(rel(t, expected) < 2e-3, "t = {t:e}");
    assert_eq!(bond_set(&sim, bonds).events[0].mode, FailureMode::Tensile);
}

fn stats(x: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    let m = x.iter().sum::<f64>() / n;
    let v = x.iter().map(|s| (s - m).powi(2)).sum::<f64>() / (n - 1.0);
    (m, v.sqrt() / m)
}

#[test]
fn strength_distributions() {
    let draw = |s: Strength, ch: u64| -> Vec<f64> {
        (0..40_000u64)
            .map(|k| s.sample(&mut SplitMix64::for_bond(11, k, k + 7, ch)))
            .collect()
    };
    // the generator depends on the pair, not its order
    let a = Strength::Normal { mean: 1.0, cov: 0.3 }.sample(&mut SplitMix64::for_bond(3, 5, 9, 0));
    let b = Strength::Normal { mean: 1.0, cov: 0.3 }.sample(&mut SplitMix64::for_bond(3, 9, 5, 0));
    assert_eq!(a, b);
    let (m, cv) = stats(&draw(Strength::Normal { mean: 50e6, cov: 0.3 }, 0));
    println!("normal(50 MPa, 0.3): mean {m:.4e}, CoV {cv:.4}");
    assert!(rel(m, 50e6) < 0.01 && rel(cv, 0.3) < 0.03);
    let x = draw(Strength::Normal { mean: 50e6, cov: 0.9 }, 1);
    assert!(x.iter().all(|s| *s > 0.0), "truncated normal gave a non-positive strength");
    // `mean` and `cov` are the drawn strengths' moments, even where the truncation matters
    let (m, cv) = stats(&x);
    println!("normal(50 MPa, 0.9): drawn mean {m:.4e}, CoV {cv:.4}");
    assert!(rel(m, 50e6) < 0.01, "drawn mean {m:e} vs configured 50 MPa");
    assert!(rel(cv, 0.9) < 0.03, "drawn CoV {cv}");
    for cov in [0.05, 0.5, 0.95] {
        let (m, cv) = stats(&draw(Strength::Normal { mean: 2e6, cov }, 3));
        assert!(rel(m, 2e6) < 0.01 && rel(cv, cov) < 0.03, "cov {cov}: mean {m:e}, CoV {cv}");
    }
    assert_eq!(Strength::Normal { mean: 50e6, cov: 0.9 }.moments(), (50e6, 0.9));
    let (wm, wc) = Strength::Weibull { scale: 10e6, modulus: 2.0 }.moments();
    assert!(rel(wm, 10e6 * 0.886227) < 1e-6 && rel(wc, 0.522723) < 1e-5, "{wm} {wc}");
    // Weibull: mean σ0 Γ(1 + 1/m), CoV from §1.9
    let (m, cv) = stats(&draw(Strength::Weibull { scale: 10e6, modulus: 2.0 }, 2));
    println!(
        "Weibull(σ0 = 10 MPa, m = 2): mean {m:.4e} (expected {:.4e}), CoV {cv:.4} (expected 0.523)",
        10e6 * 0.886227
    );
    assert!(rel(m, 10e6 * 0.886227) < 0.01 && rel(cv, 0.523) < 0.03);
    let (_, cv) = stats(&draw(Strength::Weibull { scale: 10e6, modulus: 5.0 }, 2));
    assert!(rel(cv, 0.229) < 0.03, "CoV(m = 5) = {cv}");
}

/// A cubic lattice of 6×6×6 bonded spheres (ids 7k + 3) with Weibull tensile and shear
/// strengths, pulled apart by its two end layers (kinematic, ±0.5 m/s along x).
fn pulled_lattice() -> (dem_core::Simulation, TimoshenkoBonds) {
    let mut b = SimulationBuilder::new(Domain::new(Vec3::repeat(-0.01), Vec3::repeat(0.04), [false; 3]));
    let m = b.material(Material::new("c", RHO, 40e9, 0.25));
    let n = 6;
    let mut id = 0u64;
    for i in 0..n {
        for j in 0..n {
            for k in 0..n {
                b.particles_mut()
                    .push_sphere(id * 7 + 3, Vec3::new(i as f64, j as f64, k as f64) * (2.0 * R), R, RHO, m);
                id += 1;
            }
        }
    }
    let p = b.particles_mut();
    for k in 0..p.len() {
        let x = p.pos[k].x;
        if x < R || x > 2.0 * R * (n - 1) as f64 - R {
            p.inv_mass[k] = 0.0;
            p.inv_inertia[k] = 0.0;
            p.vel[k] = Vec3::new(if x < R { -0.5 } else { 0.5 }, 0.0, 0.0);
        }
    }
    b.interaction(
        "c",
        "c",
        Box::new(dem_contact::HertzMindlinConfig {
            restitution: 0.5,
            friction: 0.5,
            rolling: Default::default(),
            tangential_history: Default::default(),
        }),
    );
    let mut cfg = bond(0.8);
    cfg.gap = Some(1e-6);
    cfg.tensile_strength = Strength::Weibull { scale: 20e6, modulus: 3.0 };
    cfg.shear_strength = Strength::Weibull { scale: 40e6, modulus: 3.0 };
    cfg.seed = 42;
    let bonds = cfg.attach_to(&mut b).unwrap();
    (b.build().unwrap(), bonds)
}

/// The pulled lattice: the same bonds break, in the same order, at the same times, with 1 and
/// 2 threads.
#[test]
fn breakage_is_independent_of_thread_count() {
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap().install(|| {
            let (mut sim, bonds) = pulled_lattice();
            sim.run(3000).unwrap();
            let set = bond_set(&sim, bonds);
            (sim.state_hash(), set.events.clone(), set.len(), intact_keys(set) == sim.excluded)
        })
    };
    let (h1, e1, n1, ok1) = run(1);
    let (h2, e2, _, ok2) = run(2);
    println!("lattice: {n1} bonds, {} broken, hashes {h1:x} / {h2:x}", e1.len());
    assert_eq!(n1, 3 * 6 * 6 * 5, "bonds of a 6×6×6 cubic lattice");
    assert!(e1.len() > 10 && e1.len() < n1, "{} bonds broke", e1.len());
    assert_eq!(h1, h2, "state differs between 1 and 2 threads");
    assert_eq!(e1, e2, "break events differ between 1 and 2 threads");
    assert!(ok1 && ok2, "excluded pairs must be exactly the intact bonds");
}

/// Every break of the pulled lattice is reported once by `drain_events`, at the end of the
/// step in which it happened, in bond order, with its mode, ids, mid-point and stress; a second
/// drain returns nothing.
#[test]
fn break_events_are_drained_once() {
    let (mut sim, bonds) = pulled_lattice();
    let mut drained: Vec<HookEvent> = Vec::new();
    for _ in 0..3000 {
        sim.step().unwrap();
        let mut out = Vec::new();
        sim.hook_mut(bonds).unwrap().drain_events(&mut out);
        for e in &out {
            assert_eq!(e.time, sim.time, "event time = end of the step");
        }
        for w in out.windows(2) {
            assert!(
                w[0].ids < w[1].ids,
                "events of one step in bond order: {:?} then {:?}",
                w[0].ids,
                w[1].ids
            );
        }
        drained.extend(out);
    }
    let mut again = Vec::new();
    sim.hook_mut(bonds).unwrap().drain_events(&mut again);
    assert!(again.is_empty(), "a second drain returned {} events", again.len());
    let set = bond_set(&sim, bonds);
    let broken: Vec<(u64, u64)> = (0..set.len())
        .filter(|&k| set.broken[k])
        .map(|k| (set.id_a[k], set.id_b[k]))
        .collect();
    let mut ids: Vec<(u64, u64)> = drained.iter().map(|e| (e.ids[0], e.ids[1])).collect();
    println!(
        "drained {} break events ({} broken bonds, by mode {:?})",
        drained.len(),
        broken.len(),
        set.broken_by_mode()
    );
    assert!(drained.len() > 10, "{} bonds broke", drained.len());
    assert_eq!(drained.len(), set.events.len());
    let modes: Vec<&str> = drained.iter().map(|e| e.kind.as_str()).collect();
    let expected: Vec<&str> = set.events.iter().map(|e| e.mode.name()).collect();
    assert_eq!(modes, expected, "modes");
    assert!(modes.contains(&"tensile") && modes.contains(&"shear"), "{modes:?}");
    for (e, b) in drained.iter().zip(&set.events) {
        assert_eq!(e.hook, "timoshenko bonds");
        assert!(e.ids[0] < e.ids[1], "smaller id first");
        assert_eq!((e.ids[0], e.ids[1]), b.ids);
        assert_eq!((e.time, e.position, e.value), (b.time, <[f64; 3]>::from(b.position), b.stress));
        // the stress reached the bond's strength in that mode
        let k = set.find(b.ids.0, b.ids.1).unwrap();
        assert!(e.value >= set.strength[k][b.mode as usize], "{e:?}");
    }
    ids.sort_unstable();
    ids.dedup();
    assert_eq!(ids, broken, "one event per broken bond");
}

#[test]
fn creation_later_by_material_and_periodic() {
    // ids 0, 1 of material A, id 2 of material B; bonds among A only, created at t = 5 ns
    let mut b = SimulationBuilder::new(Domain::new(Vec3::repeat(-0.02), Vec3::repeat(0.02), [false; 3]));
    let a = b.material(Material::new("A", RHO, 40e9, 0.25));
    let bm = b.material(Material::new("B", RHO, 40e9, 0.25));
    for (id, m) in [(0u64, a), (1, a), (2, bm)] {
        b.particles_mut()
            .push_sphere(id, Vec3::new(2.0 * R * id as f64, 0.0, 0.0), R, RHO, m);
    }
    let mut cfg = bond(1.0);
    cfg.time = 5e-9;
    cfg.materials = vec!["A".into()];
    cfg.contact_radius_multiplier = Some(1.01);
    let bonds = cfg.attach_to(&mut b).unwrap();
    b.dt(1e-9);
    let mut sim = b.build().unwrap();
    sim.run(3).unwrap();
    assert!(
        bond_set(&sim, bonds).is_empty() && sim.excluded.is_empty(),
        "bonds before their time"
    );
    sim.run(3).unwrap();
    let set = bond_set(&sim, bonds);
    assert_eq!((set.len(), set.id_a[0], set.id_b[0]), (1, 0, 1));
    assert!(sim.excluded.contains(&(0, 1)) && sim.excluded.len() == 1);
    // unknown material
    let mut b2 = SimulationBuilder::new(Domain::new(Vec3::repeat(-0.02), Vec3::repeat(0.02), [false; 3]));
    b2.material(Material::new("A", RHO, 40e9, 0.25));
    let mut cfg = bond(1.0);
    cfg.materials = vec!["X".into()];
    let err = cfg.attach_to(&mut b2).err().unwrap().to_string();
    assert!(err.contains("materials") && err.contains("`X`"), "{err}");

    // a pair across the periodic x boundary is bonded with its minimum image, stress-free
    let mut b = SimulationBuilder::new(Domain::new(Vec3::zeros(), Vec3::new(0.1, 0.02, 0.02), [true, false, false]));
    let m = b.material(Material::new("A", RHO, 40e9, 0.25));
    b.particles_mut().push_sphere(0, Vec3::new(0.001, 0.01, 0.01), 1e-3, RHO, m);
    b.particles_mut().push_sphere(1, Vec3::new(0.099, 0.01, 0.01), 1e-3, RHO, m);
    let mut cfg = bond(1.0);
    cfg.gap = Some(1e-9);
    let bonds = cfg.attach_to(&mut b).unwrap();
    b.dt(1e-8);
    let mut sim = b.build().unwrap();
    sim.step().unwrap();
    let set = bond_set(&sim, bonds);
    assert_eq!(set.len(), 1, "periodic pair not bonded");
    assert!(rel(set.reference[0].length, 2e-3) < 1e-9);
    assert!(set.forces[0].force_a.norm() < 1e-9 && sim.excluded.contains(&(0, 1)));
}

#[test]
fn configuration_and_registration() {
    dem_bond::link();
    let d = dem_core::law::registered()
        .into_iter()
        .find(|d| d.kind == "bond model" && d.name == "timoshenko");
    assert!(d.is_some_and(|d| d.params.len() == 15), "descriptor missing");
    let json = r#"{"type": "timoshenko", "youngs_modulus": 35e9, "poisson_ratio": 0.2, "radius_multiplier": 0.5,
                   "gap": 1e-6, "tensile_strength": {"law": "normal", "mean": 50e6, "cov": 0.3}, "seed": 3}"#;
    let cfg: Box<dyn BondConfig> = serde_json::from_str(json).unwrap();
    cfg.validate().unwrap();
    let c: TimoshenkoBondConfig = serde_json::from_str(json.replace("\"type\": \"timoshenko\",", "").as_str()).unwrap();
    assert_eq!((c.shear_coefficient, c.radius_multiplier, c.seed), (0.9, 0.5, 3));
    let err = serde_json::from_str::<TimoshenkoBondConfig>(r#"{"youngs_modulus": 1e9, "poisson_ratio": 0.2, "lamda": 1}"#)
        .err()
        .unwrap();
    assert!(err.to_string().contains("unknown field `lamda`"), "{err}");
    let bad = |f: &dyn Fn(&mut TimoshenkoBondConfig), key: &str| {
        let mut c = bond(1.0);
        f(&mut c);
        let e = c.check().err().unwrap().to_string();
        assert!(e.contains(key) && e.contains("allowed"), "{key}: {e}");
    };
    bad(&|c| c.radius_multiplier = 3.0, "radius_multiplier");
    bad(&|c| c.shear_coefficient = 0.0, "shear_coefficient");
    bad(&|c| c.youngs_modulus = -1.0, "youngs_modulus");
    bad(&|c| c.poisson_ratio = 0.5, "poisson_ratio");
    bad(&|c| c.damping = 1.5, "damping");
    bad(&|c| c.contact_radius_multiplier = Some(0.9), "contact_radius_multiplier");
    bad(&|c| c.gap = Some(-1.0), "gap");
    bad(
        &|c| c.tensile_strength = Strength::Normal { mean: 1e6, cov: 0.97 },
        "tensile_strength.cov",
    );
    bad(
        &|c| c.shear_strength = Strength::Weibull { scale: 1e6, modulus: 0.1 },
        "shear_strength.modulus",
    );
    let mut c = bond(1.0);
    c.gap = Some(0.0);
    c.contact_radius_multiplier = Some(1.1);
    assert!(c.check().err().unwrap().to_string().contains("not both"));
}

#[test]
fn checkpoint_state_round_trip() {
    let mut cfg = bond(0.5);
    cfg.tensile_strength = Strength::Weibull { scale: 1e7, modulus: 2.0 };
    let (b, bonds) = chain(5, &cfg, true);
    let sim = b.build().unwrap();
    let s = sim.hooks[bonds.index()].state();
    let (_, mut other) = chain_hook(1, &bond(0.5), true, Vec3::x());
    other.set_state(&s).unwrap();
    let (o, set) = (other.bonds(), bond_set(&sim, bonds));
    assert_eq!(
        (&o.id_a, &o.id_b, &o.strength, &o.broken, &o.history),
        (&set.id_a, &set.id_b, &set.strength, &set.broken, &set.history)
    );
    assert_eq!(o.reference, set.reference);
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<u64>>();
    assert_eq!(bits(&other.state()), bits(&s), "state → set_state → state is exact");
    assert_eq!(s[..4], [2.0, 1.0, 4.0, 0.0], "layout version 2, created, 4 bonds, no history words");
    let err = other.set_state(&s[..s.len() - 1]).err().unwrap().to_string();
    assert!(err.contains("bond checkpoint") && err.contains("layout"), "{err}");
    let mut bad = s.clone();
    bad[0] = 7.0;
    let err = other.set_state(&bad).err().unwrap().to_string();
    assert!(err.contains("layout version 7"), "{err}");
    // a version 1 state of an earlier build (no version word, no history) is still read
    let mut v1 = vec![s[1], s[2]];
    v1.extend_from_slice(&s[4..]);
    let (_, mut old) = chain_hook(1, &bond(0.5), true, Vec3::x());
    old.set_state(&v1).unwrap();
    assert_eq!(bits(&old.state()), bits(&s));
}
