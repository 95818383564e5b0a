//! The cost of the Timoshenko-beam bond kernel (bond-model.md): a simple-cubic lattice of
//! 20 × 20 × 20 touching spheres (r = 2 mm, concrete-like E_b = 35 GPa, ν_b = 0.2, λ = 1,
//! unbreakable) bonded to its 6 neighbours (22 800 bonds), shaken by a small random initial
//! velocity field so that every bond is stretched, bent and twisted; no gravity, no contact
//! law between bonded spheres (Hertz-Mindlin between the rest, which never touch). One thread.
//!
//! Printed once per run (stderr, one JSON line): the bond phase (`Phase::Bond`: the force of
//! every bond from the two particles' positions and orientations, scattered onto both) in ns
//! per bond and step over 1000 steps, and every phase per particle. The criterion group times
//! one whole step.
#![allow(missing_docs)]

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use dem::core::{Domain, Material, Simulation, SimulationBuilder, Vec3};
use dem_bond::{TimoshenkoBondConfig, TimoshenkoBonds};
use dem_core::timers::Phase;

const R: f64 = 2e-3;
const N: usize = 20;

/// A deterministic generator for the initial velocities (splitmix64), in [−1, 1).
struct Mix(u64);
impl Mix {
    fn signed(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        2.0 * (((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64) - 1.0
    }
}

fn lattice() -> (Simulation, TimoshenkoBonds) {
    dem::link();
    let side = 2.0 * R * N as f64;
    let mut b = SimulationBuilder::new(Domain::new(
        Vec3::new(-side, -side, -side),
        Vec3::new(2.0 * side, 2.0 * side, 2.0 * side),
        [false; 3],
    ));
    let m = b.material(Material::new("concrete", 2500.0, 35e9, 0.2));
    let law: Box<dyn dem::core::ContactLawConfig> =
        toml::from_str("type = \"hertz_mindlin\"\nrestitution = 0.5\nfriction = 0.5\n").expect("law");
    b.interaction("concrete", "concrete", law);
    let mut rng = Mix(11);
    let mut k = 0u64;
    for i in 0..N {
        for j in 0..N {
            for l in 0..N {
                let x = Vec3::new(i as f64, j as f64, l as f64) * (2.0 * R);
                b.particles_mut().push_sphere(k, x, R, 2500.0, m);
                k += 1;
            }
        }
    }
    {
        let p = b.particles_mut();
        for (v, w) in p.vel.iter_mut().zip(p.omega.iter_mut()) {
            *v = Vec3::new(rng.signed(), rng.signed(), rng.signed()) * 1e-3;
            *w = Vec3::new(rng.signed(), rng.signed(), rng.signed()) * 0.5;
        }
    }
    b.skin(0.2 * R).dt(5e-8);
    let mut cfg = TimoshenkoBondConfig::new(35e9, 0.2, 1.0);
    cfg.gap = Some(1e-9);
    let bonds = cfg.attach_to(&mut b).expect("bonds");
    (b.build().expect("lattice"), bonds)
}

fn bonds(c: &mut Criterion) {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().expect("pool");
    let (mut sim, id) = pool.install(lattice);
    let n_bonds = sim.hook(id).expect("hook").bonds().n_intact();
    let steps = 1000u64;
    pool.install(|| sim.run(10)).expect("warm-up");
    sim.timers = Default::default();
    pool.install(|| sim.run(steps)).expect("run");
    let per_particle = (sim.particles.len() as u64 * steps) as f64;
    let phases: serde_json::Map<String, serde_json::Value> = dem_core::timers::PHASES
        .iter()
        .map(|p| (p.name().to_string(), serde_json::json!(sim.timers.get(*p) / per_particle * 1e9)))
        .collect();
    let broken = n_bonds - sim.hook(id).expect("hook").bonds().n_intact();
    eprintln!(
        "{}",
        serde_json::json!({
            "particles": sim.particles.len(), "bonds": n_bonds, "broken": broken, "steps": steps,
            "bond_ns_per_bond": sim.timers.get(Phase::Bond) / (n_bonds as f64 * steps as f64) * 1e9,
            "phases_ns_per_particle": phases,
        })
    );
    let mut g = c.benchmark_group("bond_lattice");
    g.sample_size(20);
    g.throughput(Throughput::Elements(n_bonds as u64));
    g.bench_function("timoshenko_step_1t", |b| b.iter(|| pool.install(|| sim.step()).expect("step")));
    g.finish();
}

criterion_group!(benches, bonds);
criterion_main!(benches);
