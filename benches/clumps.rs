//! The cost of clump members in the pair loop (clumps.md §9): a settled bed of paired spheres
//! (AR 1.5, members of 1 mm) against a settled bed of as many free spheres of the same radius,
//! in the same periodic box, Hertz-Mindlin, one thread. 4 000 members by default;
//! `DEM_CLUMP_BENCH_MEMBERS=200000` runs the size clumps.md §9 names (the box widens with the
//! count, so both beds keep the same depth).
//!
//! Both beds start from a lattice with random jitter and random velocities, so each settles
//! into a random packing: a sphere lattice dropped straight down stacks in columns (two
//! contacts per sphere), a degenerate packing that would flatter the spheres.
//!
//! Printed once per run (stderr, one JSON line): the pair-phase time per member sphere over
//! 1000 steps for each bed and their ratio C = (t_pair,clump / N_members) / (t_pair,sphere /
//! N_spheres) (target ≤ 1.3), the same ratio per contact, the whole-step ratio, and the
//! coordination number of each bed (contacts per particle, 2 N_c / N; a member's contacts are
//! those with members of other clumps). The criterion groups time one whole step of each bed,
//! per member.
#![allow(missing_docs)]

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use dem::core::clump::{ClumpTemplate, MassMode};
use dem::core::{Domain, Material, Particles, Simulation, SimulationBuilder, UnitQuaternion, Vec3};
use dem_core::timers::Phase;
use std::time::Instant;

const D: f64 = 1e-3;
const RHO: f64 = 2500.0;
/// Side of the periodic box for 4 000 members (m); it scales with √(members / 4000).
const SIDE_4000: f64 = 12.8e-3;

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

/// Members in each bed (`DEM_CLUMP_BENCH_MEMBERS`, default 4 000, rounded down to even).
fn members() -> usize {
    let n = std::env::var("DEM_CLUMP_BENCH_MEMBERS")
        .ok()
        .and_then(|v| v.parse::<usize>().ok())
        .unwrap_or(4000);
    (n.max(2) / 2) * 2
}

/// Side of the periodic box (m).
fn side() -> f64 {
    SIDE_4000 * (members() as f64 / 4000.0).sqrt()
}

/// A random velocity with components in ±0.05 m/s.
fn kick(rng: &mut Mix) -> Vec3 {
    Vec3::new(rng.unit() - 0.5, rng.unit() - 0.5, rng.unit() - 0.5) * 0.1
}

fn builder(height: f64) -> SimulationBuilder {
    dem::link();
    let side = side();
    let mut b = SimulationBuilder::new(Domain::new(Vec3::zeros(), Vec3::new(side, side, height), [true, true, false]));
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

/// Lattice sites of spacing `a` filling the box from z = a to `n` sites, each moved by up to
/// ±`jitter` (m) along each axis.
fn sites(a: f64, n: usize, jitter: f64, rng: &mut Mix) -> Vec<Vec3> {
    let per = (side() / a).floor() as usize;
    (0..n)
        .map(|k| {
            let (i, j, l) = (k % per, (k / per) % per, k / (per * per));
            let d = Vec3::new(rng.unit() - 0.5, rng.unit() - 0.5, rng.unit() - 0.5) * (2.0 * jitter);
            Vec3::new((i as f64 + 0.5) * a, (j as f64 + 0.5) * a, (l as f64 + 1.0) * a) + d
        })
        .collect()
}

fn dimer_bed() -> Simulation {
    let t = ClumpTemplate::paired(D, 1.5, RHO, MassMode::Exact).expect("dimer");
    let mut rng = Mix(7);
    let at = sites(1.6e-3, members() / 2, 0.04e-3, &mut rng);
    let mut b = builder(at.last().map_or(0.05, |x| x.z + 2e-3));
    for x in at {
        let axis = Vec3::new(rng.unit() - 0.5, rng.unit() - 0.5, rng.unit() - 0.5);
        let q = UnitQuaternion::from_scaled_axis(axis * 6.0);
        let v = kick(&mut rng);
        b.add_clump(&t, 0, x, q, v, Vec3::zeros());
    }
    b.build().expect("dimer bed")
}

fn sphere_bed() -> Simulation {
    let mut rng = Mix(11);
    let at = sites(1.1e-3, members(), 0.04e-3, &mut rng);
    let mut b = builder(at.last().map_or(0.05, |x| x.z + 2e-3));
    let r = 0.5 * D;
    let m = RHO * 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
    let mut p = Particles::default();
    for (k, x) in at.into_iter().enumerate() {
        p.push(k as u64, x, kick(&mut rng), Vec3::zeros(), r, m, 0.4 * m * r * r, 0);
    }
    b.set_particles(p);
    b.build().expect("sphere bed")
}

/// Settles a bed (until its kinetic energy per particle is below 1e-12 J, at most 40 000
/// steps); returns the steps taken.
fn settle(sim: &mut Simulation) -> u64 {
    for k in 1..=80 {
        sim.run(500).expect("settle");
        if sim.kinetic_energy() / (sim.particles.len() as f64) < 1e-12 {
            return 500 * k;
        }
    }
    40_000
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
    // settled on two threads (the same bits as one), measured on one
    let settle_pool = rayon::ThreadPoolBuilder::new().num_threads(2).build().expect("pool");
    let (mut dimers, mut spheres) = settle_pool.install(|| {
        let (mut a, mut b) = (dimer_bed(), sphere_bed());
        let steps = (settle(&mut a), settle(&mut b));
        eprintln!("settled in {steps:?} steps (dimers, spheres)");
        (a, b)
    });
    let (pd, wd, phd) = pool.install(|| per_particle(&mut dimers, 1000));
    let (ps, ws, phs) = pool.install(|| per_particle(&mut spheres, 1000));
    eprintln!(
        "{}",
        serde_json::json!({
            "members": dimers.particles.len(), "spheres": spheres.particles.len(),
            "pair_ns_per_member": pd * 1e9, "pair_ns_per_sphere": ps * 1e9, "pair_ratio_C": pd / ps,
            "pair_ratio_per_contact": (pd / dimers.coordination()) / (ps / spheres.coordination()),
            "step_ns_per_member": wd * 1e9, "step_ns_per_sphere": ws * 1e9, "step_ratio": wd / ws,
            "coordination_members": dimers.coordination(), "coordination_spheres": spheres.coordination(),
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
