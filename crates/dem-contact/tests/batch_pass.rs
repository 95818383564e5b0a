//! The batched pair pass (`PairLaw::BATCHED`, four contacts per `interact4`, compiled for
//! AVX2 where the CPU has it) against the scalar pass (`interact` pair by pair) on the
//! benchmark bed (/work/shared/bench/bed10k.csv: 10,000 settled spheres, d = 1 mm, periodic
//! in x and y; here without the floor), for the batched laws: Hertz-Mindlin without rolling
//! (rescaled and total tangential history), with EPSD rolling, and EEPA. Expected: identical
//! bits of every position, velocity, angular velocity, contact history and recorded pair
//! output after 40 steps, on 1 and on 2 threads. A law of its own (`Cheap`, written on lanes
//! as a downstream crate would) goes through the same check.
//!
//! Timing A/B of the two passes: `DEM_PAIR_KERNEL=scalar dem bench` against `dem bench`.
#![allow(clippy::unwrap_used)]

use dem_contact::eepa::EepaConfig;
use dem_contact::hertz_mindlin::{HertzMindlinConfig, HertzMindlinSliding};
use dem_contact::rolling::RollingConfig;
use dem_contact::TangentialHistory;
use dem_core::law::batch::{add4, scale4, select4, v4_from, v4_to};
use dem_core::law::{Contact4, ContactForce4, ContactModel, LawAdapter, PairLaw, F4};
use dem_core::{Contact, ContactForce, ContactLawConfig, Domain, Material, Particles, Simulation, SimulationBuilder, Vec3};

/// A law that keeps `BATCHED = false`: the scalar reference pass over the same `interact`.
struct ScalarOnly<L>(L);

impl<L: PairLaw> PairLaw for ScalarOnly<L> {
    type History = L::History;
    fn name(&self) -> &str {
        self.0.name()
    }
    #[inline(always)]
    fn interact(&self, c: &Contact, h: &mut L::History) -> ContactForce {
        self.0.interact(c, h)
    }
    fn range(&self) -> f64 {
        self.0.range()
    }
    fn max_time_step(&self, r_min: f64, m_min: f64) -> f64 {
        self.0.max_time_step(r_min, m_min)
    }
}

/// A law of its own with almost no arithmetic and the Hertz-Mindlin history layout (3 words),
/// batched as a downstream crate would write it: F_n = k δ, ξ ← ξ + v_t Δt.
struct Cheap;

impl PairLaw for Cheap {
    type History = dem_contact::hertz_mindlin::HertzMindlinSlidingHistory;
    const BATCHED: bool = true;
    fn name(&self) -> &str {
        "cheap"
    }
    #[inline(always)]
    fn interact(&self, c: &Contact, h: &mut Self::History) -> ContactForce {
        if c.delta <= 0.0 {
            *h = Default::default();
            return ContactForce::default();
        }
        let x = Vec3::from(h.xi) + c.vt * c.dt;
        h.xi = x.into();
        ContactForce {
            normal: 1e3 * c.delta,
            tangential: x * -1e3,
            torque: Vec3::zeros(),
        }
    }
    #[inline(always)]
    fn interact4(&self, c: &Contact4, h: &mut [Self::History; 4]) -> ContactForce4 {
        let lanes = c.lanes();
        let touch = !c.delta.cmp_le(lanes.zero());
        let xi = v4_from(lanes, [&h[0].xi, &h[1].xi, &h[2].xi, &h[3].xi]);
        let x = add4(&xi, &scale4(&c.vt, c.dt));
        let zero = lanes.zero3();
        for (hl, x) in h.iter_mut().zip(v4_to(&select4(touch, &x, &zero))) {
            hl.xi = x;
        }
        ContactForce4 {
            normal: F4::select(touch, 1e3 * c.delta, lanes.zero()),
            tangential: select4(touch, &scale4(&x, lanes.splat(-1e3)), &zero),
            torque: zero,
        }
    }
    fn max_time_step(&self, _r_min: f64, _m_min: f64) -> f64 {
        1.0
    }
}

const CELL: f64 = 0.025;
const RADIUS: f64 = 0.0005;
const DENSITY: f64 = 2500.0;

fn read_bed() -> Vec<(u64, Vec3)> {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/bench/bed10k.csv");
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("reading {path}: {e}"));
    text.lines()
        .skip(2)
        .filter(|l| !l.trim().is_empty())
        .map(|line| {
            let f: Vec<f64> = line.split(',').map(|s| s.trim().parse().unwrap()).collect();
            (f[0] as u64, Vec3::new(f[1], f[2], f[3]))
        })
        .collect()
}

/// Which law the bed runs.
#[derive(Clone, Copy, Debug)]
enum Law {
    Sliding(TangentialHistory),
    Rolling,
    Eepa,
    Cheap,
}

const ROLLING: RollingConfig = RollingConfig::Epsd { mu_r: 0.1, eta_r: 0.3 };

fn material() -> Material {
    Material::new("bed", DENSITY, 1e7, 0.3)
}

fn hm(rolling: RollingConfig, th: TangentialHistory) -> HertzMindlinConfig {
    HertzMindlinConfig {
        restitution: 0.5,
        friction: 0.5,
        rolling,
        tangential_history: th,
    }
}

fn eepa() -> EepaConfig {
    EepaConfig {
        plasticity_ratio: Some(0.5),
        surface_energy: Some(0.0),
        restitution: 0.5,
        friction: 0.5,
        ..Default::default()
    }
}

/// The batched model of `law`, or its scalar reference.
fn model(law: Law, scalar: bool) -> Box<dyn ContactModel> {
    let m = material();
    fn wrap<L: PairLaw>(l: L, scalar: bool) -> Box<dyn ContactModel> {
        if scalar {
            Box::new(LawAdapter(ScalarOnly(l)))
        } else {
            Box::new(LawAdapter(l))
        }
    }
    match law {
        Law::Sliding(th) => wrap(HertzMindlinSliding(hm(RollingConfig::None, th).law(&m, &m).unwrap()), scalar),
        Law::Rolling => wrap(hm(ROLLING, TangentialHistory::Rescaled).law(&m, &m).unwrap(), scalar),
        Law::Eepa => wrap(eepa().law(&m, &m).unwrap(), scalar),
        Law::Cheap => wrap(Cheap, scalar),
    }
}

/// The bed tiled `nx` times in x, with `law` (batched or scalar), its bottom layer frozen (in
/// place of the floor). `stir`: random velocities and spins, so that the tangential springs
/// load, unload and slide and contacts open and close.
fn bed(nx: usize, law: Law, scalar: bool, stir: bool) -> Simulation {
    let bed = read_bed();
    let n0 = bed.len() as u64;
    let mut p = Particles::default();
    let m = DENSITY * 4.0 / 3.0 * std::f64::consts::PI * RADIUS.powi(3);
    for tx in 0..nx {
        for (k, (id, x)) in bed.iter().enumerate() {
            let pos = x + Vec3::new(tx as f64 * CELL, 0.0, 0.0);
            let s = (k % 17) as f64 / 17.0 - 0.5;
            let (v, w) = if stir {
                (
                    Vec3::new(0.02 * s, -0.015 * s, 0.01 * (k % 5) as f64 - 0.02),
                    Vec3::new(30.0 * s, 10.0, -20.0 * s),
                )
            } else {
                (Vec3::zeros(), Vec3::zeros())
            };
            p.push(tx as u64 * n0 + id, pos, v, w, RADIUS, m, 0.4 * m * RADIUS * RADIUS, 0);
            if pos.z < 1.5 * RADIUS {
                let k = p.len() - 1;
                p.inv_mass[k] = 0.0;
                p.inv_inertia[k] = 0.0;
            }
        }
    }
    let domain = Domain::new(
        Vec3::new(0.0, 0.0, -0.01),
        Vec3::new(CELL * nx as f64, CELL, 0.04),
        [true, true, false],
    );
    let mut b = SimulationBuilder::new(domain);
    b.material(material());
    // the configuration of the same law (it sets the history layout), then its model replaced
    let cfg: Box<dyn ContactLawConfig> = match law {
        Law::Sliding(th) => Box::new(hm(RollingConfig::None, th)),
        Law::Cheap => Box::new(hm(RollingConfig::None, TangentialHistory::Rescaled)),
        Law::Rolling => Box::new(hm(ROLLING, TangentialHistory::Rescaled)),
        Law::Eepa => Box::new(eepa()),
    };
    b.interaction("bed", "bed", cfg);
    b.set_particles(p).gravity(Vec3::new(0.0, 0.0, -9.81)).dt(8.65e-6).skin(1e-4);
    b.track_orientation(false);
    let mut sim = b.build().unwrap();
    sim.laws[0].model = model(law, scalar);
    sim
}

/// Everything the run produced, as bits.
fn state(sim: &Simulation) -> (Vec<u64>, Vec<u64>, Vec<u64>) {
    let p = &sim.particles;
    let mut kin = Vec::new();
    for k in 0..p.len() {
        for v in [p.pos[k], p.vel[k], p.omega[k], p.force[k], p.torque[k]] {
            kin.extend(v.iter().map(|x| x.to_bits()));
        }
    }
    let hist = sim.laws[0].pairs.hist.iter().map(|x| x.to_bits()).collect();
    let rec = match sim.pair_list() {
        Some((_, outs)) => outs
            .iter()
            .flat_map(|o| [o.f, o.ti, o.tj])
            .flat_map(|v| [v.x, v.y, v.z])
            .map(f64::to_bits)
            .collect(),
        None => Vec::new(),
    };
    (kin, hist, rec)
}

fn run(law: Law, scalar: bool, threads: usize, record: bool) -> (Vec<u64>, Vec<u64>, Vec<u64>) {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    pool.install(|| {
        let mut sim = bed(1, law, scalar, true);
        sim.record_pair_forces = record;
        sim.run(40).unwrap();
        assert!(sim.n_contacts() > 15_000, "{law:?}: {} contacts", sim.n_contacts());
        state(&sim)
    })
}

fn check(law: Law) {
    for record in [false, true] {
        let want = run(law, true, 1, record);
        for threads in [1, 2] {
            let got = run(law, false, threads, record);
            assert!(
                got.0 == want.0,
                "{law:?}, record {record}, {threads} threads: particle state differs"
            );
            assert!(got.1 == want.1, "{law:?}, record {record}, {threads} threads: history differs");
            assert!(
                got.2 == want.2,
                "{law:?}, record {record}, {threads} threads: recorded pairs differ"
            );
        }
    }
}

#[test]
fn batched_pass_is_bit_identical_hertz_mindlin_rescaled() {
    check(Law::Sliding(TangentialHistory::Rescaled));
}

#[test]
fn batched_pass_is_bit_identical_hertz_mindlin_total() {
    check(Law::Sliding(TangentialHistory::Total));
}

#[test]
fn batched_pass_is_bit_identical_hertz_mindlin_rolling() {
    check(Law::Rolling);
}

#[test]
fn batched_pass_is_bit_identical_eepa() {
    check(Law::Eepa);
}

#[test]
fn batched_pass_is_bit_identical_custom_batched_law() {
    check(Law::Cheap);
}
