//! A scenario-like construction with the example law: the configuration is deserialised from
//! TOML into `Box<dyn ContactLawConfig>` by its `type` tag, then used by a SimulationBuilder.
#![allow(clippy::unwrap_used)]

use dem_core::{ContactLawConfig, Domain, Material, SimulationBuilder, Vec3};

const LAW: &str = r#"
type = "custom_hysteretic_linear"
k_load = 1000.0
k_unload = 4000.0
"#;

#[test]
fn registered_when_linked() {
    dem_custom_law::link();
    let names: Vec<&str> = dem_core::law::registered().iter().map(|d| d.name).collect();
    assert!(names.contains(&"custom_hysteretic_linear"), "registered: {names:?}");
    let d = dem_core::law::registered()
        .into_iter()
        .find(|d| d.name == "custom_hysteretic_linear")
        .unwrap();
    assert_eq!(d.kind, "contact law");
    assert_eq!(d.params.len(), 2);
}

#[test]
fn toml_config_drives_a_two_sphere_load_unload_cycle() {
    dem_custom_law::link();
    let cfg: Box<dyn ContactLawConfig> = toml::from_str(LAW).unwrap();
    cfg.validate().unwrap();
    let mut b = SimulationBuilder::new(Domain::new(Vec3::new(-0.01, -0.01, -0.01), Vec3::new(0.01, 0.01, 0.01), [false; 3]));
    let m = b.material(Material::new("grain", 2500.0, 1e8, 0.3));
    b.interaction("grain", "grain", cfg);
    let r = 1e-3;
    b.particles_mut().push_sphere(1, Vec3::zeros(), r, 2500.0, m);
    b.particles_mut().push_sphere(2, Vec3::new(2.0 * r, 0.0, 0.0), r, 2500.0, m);
    for im in b.particles_mut().inv_mass.iter_mut() {
        *im = 0.0; // both spheres are moved kinematically
    }
    let dt = 1e-7;
    b.dt(dt).sort_particles(false);
    let mut sim = b.build().unwrap();
    assert_eq!(sim.laws[0].model.name(), "custom_hysteretic_linear");
    assert_eq!(sim.laws[0].model.history_len(), 1);
    let k = sim.particles.find(2).unwrap();
    // the stability limit comes from the law: 0.2 π √(m/2 / k_unload)
    let mass = 2500.0 * 4.0 / 3.0 * std::f64::consts::PI * r * r * r;
    let (limit, by) = sim.stability_limit();
    assert!(
        (limit - 0.2 * std::f64::consts::PI * (0.5 * mass / 4000.0).sqrt()).abs() / limit < 1e-12,
        "{limit} by {by}"
    );
    // load to δ = 10 µm at 1 nm per step: F = k_load δ = 0.01 N
    let u = 1e-9 / dt;
    let run = |sim: &mut dem_core::Simulation, v: f64, n: usize| {
        for _ in 0..n {
            sim.particles.vel[k] = Vec3::new(v, 0.0, 0.0);
            sim.step().unwrap();
        }
    };
    run(&mut sim, -u, 10_000);
    let delta = 2.0 * r - sim.particles.pos[k].x;
    assert!((delta - 10e-6).abs() < 1e-12, "δ = {delta}");
    let f = sim.particles.force[k].x;
    assert!((f - 1000.0 * delta).abs() < 1e-9, "loading force {f} N, expected 0.01 N");
    assert!(
        (sim.laws[0].pairs.hist[0] - delta).abs() < 1e-15,
        "history δmax = {}",
        sim.laws[0].pairs.hist[0]
    );
    // unload to 8 µm: δ0 = 0.75 δmax = 7.5 µm, F = 4000 (8 − 7.5) µm = 2 mN
    run(&mut sim, u, 2_000);
    let f = sim.particles.force[k].x;
    assert!((f - 2e-3).abs() < 1e-9, "unloading force {f} N, expected 2e-3 N");
    // reload to 9 µm stays on the k_unload line: 6 mN
    run(&mut sim, -u, 1_000);
    let f = sim.particles.force[k].x;
    assert!((f - 6e-3).abs() < 1e-9, "reloading force {f} N, expected 6e-3 N");
    // below δ0 the force is zero, and the history survives until separation
    run(&mut sim, u, 2_000);
    assert_eq!(sim.particles.force[k].x, 0.0);
    assert!((sim.laws[0].pairs.hist[0] - 10e-6).abs() < 1e-12);
}

#[test]
fn bad_parameters_name_the_key() {
    let cfg: Box<dyn ContactLawConfig> = toml::from_str("type = \"custom_hysteretic_linear\"\nk_load = 1000.0\nk_unload = 10.0\n").unwrap();
    let e = cfg.validate().unwrap_err().to_string();
    assert!(e.contains("`k_unload`") && e.contains("allowed"), "{e}");
    let e = toml::from_str::<Box<dyn ContactLawConfig>>("type = \"custom_hysteretic_linear\"\nk_load = 1.0\nk_unload = 2.0\nkn = 3.0\n")
        .unwrap_err()
        .to_string();
    assert!(e.contains("kn"), "unknown key is rejected: {e}");
}
