//! "Consolidate, then pull apart" through the public API (contact-models.md §8.5): two spheres
//! (and a sphere on a plane wall) with the EEPA law; the pull-off grows as √δp in the Δγ form and
//! linearly with δmax for a constant k_adh.
//!
//! The spheres are fixed in translation (`inv_mass = 0`) and moved by prescribing their velocity
//! every step, so the overlap path is exactly the imposed one (quasi-static, no damping).
#![allow(clippy::unwrap_used)]

use dem::contact::eepa::{ContactRadius, EepaConfig, TangentialModel};
use dem::core::{ContactLawConfig, Domain, Material, SimulationBuilder, Vec3};
use dem::geometry::PlaneWall;
use std::f64::consts::PI;

const R: f64 = 1e-3;
const DT: f64 = 1e-7;
/// Overlap increment per step (m).
const STEP: f64 = 5e-10;

/// Drives the pair (or the sphere on the wall) to the overlap `dmax` and back to separation;
/// returns the most tensile normal force (N, negative) seen while pulling apart.
fn consolidate_and_pull(law: EepaConfig, dmax: f64, wall: bool) -> f64 {
    dem::link();
    let mut b = SimulationBuilder::new(Domain::new(Vec3::new(-0.01, -0.01, -0.01), Vec3::new(0.01, 0.01, 0.01), [false; 3]));
    let m = b.material(Material::new("powder", 2500.0, 5e7, 0.25));
    let cfg: Box<dyn ContactLawConfig> = Box::new(law);
    if wall {
        let w = b.material(Material::new("steel", 7800.0, f64::INFINITY, 0.3));
        b.interaction("powder", "steel", cfg);
        b.wall(Box::new(
            PlaneWall::new(Vec3::zeros(), Vec3::new(1.0, 0.0, 0.0), Vec3::zeros(), w).unwrap(),
        ));
        b.particles_mut().push_sphere(2, Vec3::new(R, 0.0, 0.0), R, 2500.0, m);
    } else {
        b.interaction("powder", "powder", cfg);
        b.particles_mut().push_sphere(1, Vec3::zeros(), R, 2500.0, m);
        b.particles_mut().push_sphere(2, Vec3::new(2.0 * R, 0.0, 0.0), R, 2500.0, m);
    }
    for im in b.particles_mut().inv_mass.iter_mut() {
        *im = 0.0;
    }
    b.dt(DT).sort_particles(false);
    let mut sim = b.build().unwrap();
    let mover = sim.particles.find(2).unwrap();
    let u = STEP / DT;
    // the normal force on the moving sphere: +x is repulsive for both set-ups
    let overlap = |sim: &dem::core::Simulation| {
        if wall {
            R - sim.particles.pos[mover].x
        } else {
            2.0 * R - sim.particles.pos[mover].x
        }
    };
    let n_load = (dmax / STEP).round() as usize;
    for _ in 0..n_load {
        sim.particles.vel[mover] = Vec3::new(-u, 0.0, 0.0);
        sim.step().unwrap();
    }
    assert!((overlap(&sim) - dmax).abs() < 1e-3 * dmax, "reached δmax = {}", overlap(&sim));
    let mut f_min = f64::INFINITY;
    let mut steps = 0;
    while overlap(&sim) > -10.0 * STEP {
        sim.particles.vel[mover] = Vec3::new(u, 0.0, 0.0);
        sim.step().unwrap();
        f_min = f_min.min(sim.particles.force[mover].x);
        steps += 1;
        assert!(steps < 10 * n_load, "separation reached");
    }
    assert_eq!(sim.particles.force[mover].x, 0.0, "no force after separation");
    f_min
}

fn delta_gamma_law(radius: ContactRadius) -> EepaConfig {
    EepaConfig {
        plasticity_ratio: Some(0.5),
        n: 1.5,
        x: 1.5,
        surface_energy: Some(5.0),
        contact_radius: radius,
        pull_off_force: 1e-4,
        restitution: 1.0,
        friction: 0.3,
        ..Default::default()
    }
}

#[test]
fn pull_off_grows_as_sqrt_of_plastic_overlap_delta_gamma() {
    let f0 = -1e-4;
    let rstar = 0.5 * R;
    for radius in [ContactRadius::Hertzian, ContactRadius::Geometric] {
        let p1 = f0 - consolidate_and_pull(delta_gamma_law(radius), 10e-6, false);
        let p4 = f0 - consolidate_and_pull(delta_gamma_law(radius), 40e-6, false);
        let ratio = p4 / p1;
        eprintln!("Δγ {radius:?}: Δf_adh(δmax = 10 µm) = {p1:.6e} N, Δf_adh(40 µm) = {p4:.6e} N, ratio {ratio:.5} (√4 = 2)");
        // δp = λp^(1/n) δmax: a_p ∝ √δp, so 4 × δmax gives 2 × the adhesive pull-off
        let tol = if radius == ContactRadius::Hertzian { 5e-3 } else { 2e-2 };
        assert!((ratio - 2.0).abs() < tol, "{radius:?}: pull-off ratio {ratio}");
        if radius == ContactRadius::Hertzian {
            let dp = 0.5f64.powf(1.0 / 1.5) * 10e-6;
            let expected = 1.5 * PI * 5.0 * (rstar * dp).sqrt();
            assert!((p1 - expected).abs() / expected < 5e-3, "Δf_adh = {p1}, expected {expected}");
        }
    }
}

#[test]
fn pull_off_grows_linearly_with_pre_load_constant_k_adh() {
    let law = EepaConfig {
        k1: Some(1000.0),
        plasticity_ratio: Some(0.5),
        n: 1.0,
        x: 1.0,
        k_adh: Some(500.0),
        pull_off_force: 1e-3,
        restitution: 1.0,
        friction: 0.3,
        tangential: TangentialModel::Linear,
        ..Default::default()
    };
    let f0 = -1e-3;
    let p1 = f0 - consolidate_and_pull(law.clone(), 10e-6, false);
    let p4 = f0 - consolidate_and_pull(law, 40e-6, false);
    let ratio = p4 / p1;
    eprintln!("constant k_adh: Δf_adh(10 µm) = {p1:.6e} N, Δf_adh(40 µm) = {p4:.6e} N, ratio {ratio:.5} (4)");
    // f_min − f0 = −k_adh k2 δp/(k2 + k_adh), δp = λp δmax: 2e-3 N at δmax = 10 µm
    assert!((p1 - 2e-3).abs() / 2e-3 < 5e-3, "Δf_adh = {p1}");
    assert!((ratio - 4.0).abs() < 2e-2, "pull-off ratio {ratio}");
}

#[test]
fn sphere_on_wall_gets_delta_gamma_adhesion() {
    // the wall is a half-space for the geometric contact radius: a_p = √(2Rδp − δp²)
    let f0 = -1e-4;
    let p1 = f0 - consolidate_and_pull(delta_gamma_law(ContactRadius::Geometric), 10e-6, true);
    let p4 = f0 - consolidate_and_pull(delta_gamma_law(ContactRadius::Geometric), 40e-6, true);
    let dp = 0.5f64.powf(1.0 / 1.5) * 10e-6;
    let expected = 1.5 * PI * 5.0 * (dp * (2.0 * R - dp)).sqrt();
    eprintln!("wall: Δf_adh(10 µm) = {p1:.6e} N (expected {expected:.6e}), ratio {:.5}", p4 / p1);
    assert!((p1 - expected).abs() / expected < 5e-3, "wall Δf_adh = {p1}, expected {expected}");
    assert!((p4 / p1 - 2.0).abs() < 2e-2, "wall ratio {}", p4 / p1);
}

#[test]
fn cohesive_laws_are_registered_and_deserialise_by_type() {
    dem::link();
    let names: Vec<&str> = dem::core::law::registered().iter().map(|d| d.name).collect();
    for law in ["eepa", "luding", "jkr", "dmt"] {
        assert!(names.contains(&law), "`{law}` registered: {names:?}");
    }
    let cfg: Box<dyn ContactLawConfig> = serde_json::from_str(
        r#"{"type": "eepa", "plasticity_ratio": 0.5, "surface_energy": 5.0, "contact_radius": "hertzian",
            "pull_off_force": 1e-4, "restitution": 0.5, "tangential": "linear"}"#,
    )
    .unwrap();
    cfg.validate().unwrap();
    let m = Material::new("powder", 2500.0, 5e7, 0.25);
    let model = cfg.build(&m, &m).unwrap();
    assert_eq!(model.name(), "eepa");
    assert_eq!(model.history_len(), 10);
    for (json, key) in [
        (
            r#"{"type": "luding", "k1": 1e3, "k2_max": 5e2, "phi_f": 0.05, "restitution": 0.5}"#,
            "`k2_max`",
        ),
        (r#"{"type": "eepa", "k1": 1e3, "k2": 5e2, "restitution": 0.5}"#, "`k2`"),
        (
            r#"{"type": "jkr", "work_of_adhesion": -0.1, "restitution": 0.5}"#,
            "`work_of_adhesion`",
        ),
        (r#"{"type": "dmt", "work_of_adhesion": 0.1, "restitution": 2.0}"#, "`restitution`"),
    ] {
        let cfg: Box<dyn ContactLawConfig> = serde_json::from_str(json).unwrap();
        let e = cfg.validate().unwrap_err().to_string();
        assert!(e.contains(key) && e.contains("allowed"), "{json}: {e}");
    }
    let e = serde_json::from_str::<Box<dyn ContactLawConfig>>(r#"{"type": "eepa", "restitution": 0.5, "surface_energy_j": 1.0}"#)
        .unwrap_err()
        .to_string();
    assert!(e.contains("surface_energy_j"), "unknown keys are rejected: {e}");
    // JKR needs a range beyond contact: |δc| for R* = range_radius (default 1 m)
    let jkr: Box<dyn ContactLawConfig> = serde_json::from_str(r#"{"type": "jkr", "work_of_adhesion": 0.05, "restitution": 0.5}"#).unwrap();
    let model = jkr.build(&m, &m).unwrap();
    let estar = 5e7 / (2.0 * (1.0 - 0.25 * 0.25));
    let dc = 0.75 * (PI * PI * 0.05 * 0.05 * 1.0 / (estar * estar)).cbrt();
    assert!((model.range() - dc).abs() / dc < 1e-12, "range {} vs {dc}", model.range());
}
