//! Fast smoke test of the public API: a head-on elastic Hertz impact (Chung & Ooi Test 1, glass).
#![allow(clippy::unwrap_used)]

use dem::contact::HertzMindlinConfig;
use dem::core::{Domain, Material, SimulationBuilder, Vec3};

#[test]
fn head_on_hertz_peak_force() {
    dem::link();
    let r = 0.01;
    let mut b = SimulationBuilder::new(Domain::new(Vec3::new(-0.1, -0.1, -0.1), Vec3::new(0.1, 0.1, 0.1), [false; 3]));
    let glass = b.material(Material::new("glass", 2800.0, 4.8e10, 0.2));
    b.interaction(
        "glass",
        "glass",
        Box::new(HertzMindlinConfig {
            restitution: 1.0,
            friction: 0.0,
            rolling: Default::default(),
            tangential_history: Default::default(),
        }),
    );
    let m = 2800.0 * 4.0 / 3.0 * std::f64::consts::PI * r * r * r;
    let p = b.particles_mut();
    p.push(
        1,
        Vec3::new(-r - 1e-5, 0.0, 0.0),
        Vec3::new(10.0, 0.0, 0.0),
        Vec3::zeros(),
        r,
        m,
        0.4 * m * r * r,
        glass,
    );
    p.push(
        2,
        Vec3::new(r + 1e-5, 0.0, 0.0),
        Vec3::new(-10.0, 0.0, 0.0),
        Vec3::zeros(),
        r,
        m,
        0.4 * m * r * r,
        glass,
    );
    b.dt(40.34e-6 / 200.0).skin(1e-3);
    let mut sim = b.build().unwrap();
    let mut fmax: f64 = 0.0;
    for _ in 0..1000 {
        sim.step().unwrap();
        fmax = fmax.max(sim.particles.force[0].norm());
    }
    assert!((fmax - 10697.0).abs() / 10697.0 < 0.01, "F_max = {fmax}");
    let k = sim.particles.find(1).unwrap();
    assert!((sim.particles.vel[k].x + 10.0).abs() < 0.01, "rebound {}", sim.particles.vel[k].x);
}
