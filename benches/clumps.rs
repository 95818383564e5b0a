//! The cost of clump members in the pair loop (clumps.md §9): a settled bed of 2 000 paired
//! spheres (AR 1.5, members of 1 mm) against a settled bed of 4 000 free spheres of the same
//! radius, in the same periodic box, Hertz-Mindlin, one thread.
//!
//! Printed once per run (stderr, one JSON line): the pair-phase time per member sphere over
//! 1000 steps for each bed and their ratio C = (t_pair,clump / N_members) / (t_pair,sphere /
//! N_spheres) (target ≤ 1.3), the whole-step ratio, and the contacts per particle of each bed
//! (the dimer bed is denser in contacts, which the ratio includes). The criterion groups time one
//! whole step of each bed, per member.
#![allow(missing_docs)]

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use dem::core::clump::{ClumpTemplate, MassMode};
use dem::core::{Domain, Material, Particles, Simulation, SimulationBuilder, UnitQuaternion, Vec3};
use dem_core::timers::Phase;
use std::time::Instant;

const D: f64 = 1e-3;
const RHO: f64 = 2500.0;
const SIDE: f64 = 12.8e-3;

/// A deterministic generator for the orientations (splitmix64).
struct Mix(u64);
impl Mix {
    fn unit(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
}

fn builder(height: f64) -> SimulationBuilder {
    dem::link();
    let mut b = SimulationBuilder::new(Domain::new(Vec3::zeros(), Vec3::new(SIDE, SIDE, height), [true, true, false]));
    b.material(Material::new("bed", RHO, 1e7, 0.3));
    let law: Box<dyn dem::core::ContactLawConfig> =
        toml::from_str("type = \"hertz_mindlin\"\nrestitution = 0.3\nfriction = 0.5\n").expect("law");
    b.interaction("bed", "bed", law);
    b.wall(Box::new(
        dem_geometry::PlaneWall::new(Vec3::zeros(), Vec3::z(), Vec3::zeros(), 0).expect("floor"),
    ));
    b.gravity(Vec3::new(0.0, 0.0, -9.81)).dt(8.0e-6).skin(1e-4);
    b
}

/// Lattice sites of spacing `a` filling the box from z = a to `n` sites.
fn sites(a: f64, n: usize) -> Vec<Vec3> {
    let per = (SIDE / a).floor() as usize;
    (0..n)
        .map(|k| {
            let (i, j, l) = (k % per, (k / per) % per, k / (per * per));
            Vec3::new((i as f64 + 0.5) * a, (j as f64 + 0.5) * a, (l as f64 + 1.0) * a)
        })
        .collect()
}

fn dimer_bed() -> Simulation {
    let t = ClumpTemplate::paired(D, 1.5, RHO, MassMode::Exact).expect("dimer");
    let at = sites(1.6e-3, 2000);
    let mut b = builder(at.last().map_or(0.05, |x| x.z + 2e-3));
    let mut rng = Mix(7);
    for x in at {
        let axis = Vec3::new(rng.unit() - 0.5, rng.unit() - 0.5, rng.unit() - 0.5);
        let q = UnitQuaternion::from_scaled_axis(axis * 6.0);
        b.add_clump(&t, 0, x, q, Vec3::zeros(), Vec3::zeros());
    }
    b.build().expect("dimer bed")
}

fn sphere_bed() -> Simulation {
    let at = sites(1.1e-3, 4000);
    let mut b = builder(at.last().map_or(0.05, |x| x.z + 2e-3));
    let r = 0.5 * D;
    let m = RHO * 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
    let mut p = Particles::default();
    for (k, x) in at.into_iter().enumerate() {
        p.push(k as u64, x, Vec3::zeros(), Vec3::zeros(), r, m, 0.4 * m * r * r, 0);
    }
    b.set_particles(p);
    b.build().expect("sphere bed")
}

/// Settles a bed (until its kinetic energy per particle is small, at most 40 000 steps).
fn settle(sim: &mut Simulation) {
    for _ in 0..80 {
        sim.run(500).expect("settle");
        if sim.kinetic_energy() / (sim.particles.len() as f64) < 1e-12 {
            break;
        }
    }
}

/// (pair-phase seconds, whole seconds) per particle and step over `steps` steps, and every
/// phase's nanoseconds per particle and step with the number of rebuilds.
fn per_particle(sim: &mut Simulation, steps: u64) -> (f64, f64, serde_json::Value) {
    sim.timers = Default::default();
    let t0 = Instant::now();
    sim.run(steps).expect("run");
    let n = (sim.particles.len() as u64 * steps) as f64;
    let mut phases: serde_json::Map<String, serde_json::Value> = dem_core::timers::PHASES
        .iter()
        .map(|p| (p.name().to_string(), serde_json::json!(sim.timers.get(*p) / n * 1e9)))
        .collect();
    phases.insert("rebuilds".into(), serde_json::json!(sim.timers.rebuilds));
    (
        sim.timers.get(Phase::Pair) / n,
        t0.elapsed().as_secs_f64() / n,
        serde_json::Value::Object(phases),
    )
}

fn beds(c: &mut Criterion) {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().expect("pool");
    let (mut dimers, mut spheres) = pool.install(|| {
        let (mut a, mut b) = (dimer_bed(), sphere_bed());
        settle(&mut a);
        settle(&mut b);
        (a, b)
    });
    let (pd, wd, phd) = pool.install(|| per_particle(&mut dimers, 1000));
    let (ps, ws, phs) = pool.install(|| per_particle(&mut spheres, 1000));
    eprintln!(
        "{}",
        serde_json::json!({
            "members": dimers.particles.len(), "spheres": spheres.particles.len(),
            "pair_ns_per_member": pd * 1e9, "pair_ns_per_sphere": ps * 1e9, "pair_ratio_C": pd / ps,
            "step_ns_per_member": wd * 1e9, "step_ns_per_sphere": ws * 1e9, "step_ratio": wd / ws,
            "contacts_per_member": dimers.coordination(), "contacts_per_sphere": spheres.coordination(),
            "phases_ns_per_member": phd, "phases_ns_per_sphere": phs,
            "kinetic_energy_per_member_j": dimers.kinetic_energy() / dimers.particles.len() as f64,
            "kinetic_energy_per_sphere_j": spheres.kinetic_energy() / spheres.particles.len() as f64,
        })
    );
    let mut g = c.benchmark_group("clump_bed");
    g.sample_size(20);
    g.throughput(Throughput::Elements(dimers.particles.len() as u64));
    g.bench_function("dimer_members_step_1t", |b| {
        b.iter(|| pool.install(|| dimers.step()).expect("step"))
    });
    g.throughput(Throughput::Elements(spheres.particles.len() as u64));
    g.bench_function("spheres_step_1t", |b| b.iter(|| pool.install(|| spheres.step()).expect("step")));
    g.finish();
}

criterion_group!(benches, beds);
criterion_main!(benches);
