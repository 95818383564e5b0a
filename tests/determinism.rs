//! Determinism and history carry-over.
//!
//! 1. The benchmark bed (/work/shared/bench/bed10k.csv, set-up of /work/shared/bench/README.md:
//!    10,000 spheres d = 1 mm, ρ = 2500 kg/m³, periodic 0.025 m × 0.025 m in x and y, plane floor
//!    at z = 0, Hertz-Mindlin E = 1e7 Pa, ν = 0.3, e = 0.5, μ = 0.5, dt = 8.65e-6 s, skin 1e-4 m,
//!    gravity 9.81 m/s² along −z) run for 1000 steps on 1 and on 2 threads gives bit-identical
//!    positions, velocities, angular velocities and contact history (compared by id and key),
//!    and the same `state_hash`. Expected: exact equality (dem-core promises results independent
//!    of the thread count).
//! 2. Contact history survives neighbour rebuilds: a sheared bed rebuilt at every step matches,
//!    to 1e-12 relative, the same bed run with a skin so large that it never rebuilds
//!    (positions, velocities, angular velocities, tangential spring history of particle and
//!    wall contacts). The two runs sum contact forces in different orders (different pair
//!    lists), so agreement is to rounding, not bitwise.
#![allow(clippy::unwrap_used)]

use dem::contact::{HertzMindlinConfig, RollingConfig};
use dem::core::{Domain, Material, Simulation, SimulationBuilder, Vec3};
use dem::geometry::PlaneWall;
use std::collections::BTreeMap;

/// (id, position) of the benchmark bed.
fn read_bed() -> Vec<(u64, Vec3)> {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/bench/bed10k.csv");
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("reading {path}: {e}"));
    let mut out = Vec::new();
    for (k, line) in text.lines().enumerate().skip(2) {
        if line.trim().is_empty() {
            continue;
        }
        let f: Vec<&str> = line.split(',').collect();
        assert_eq!(f.len(), 4, "line {}: expected id,x,y,z", k + 1);
        let id: u64 = f[0].trim().parse().unwrap();
        let x: Vec<f64> = f[1..].iter().map(|s| s.trim().parse().unwrap()).collect();
        out.push((id, Vec3::new(x[0], x[1], x[2])));
    }
    out
}

fn law() -> HertzMindlinConfig {
    HertzMindlinConfig {
        restitution: 0.5,
        friction: 0.5,
        rolling: RollingConfig::None,
        tangential_history: Default::default(),
    }
}

/// Builds a bed from (id, position, velocity, frozen) with the benchmark material and floor. A
/// frozen particle (1/m = 1/I = 0) keeps its initial velocity whatever the forces.
fn build(parts: &[(u64, Vec3, Vec3, bool)], domain: Domain, skin: f64, sort: bool) -> Simulation {
    dem::link();
    let (r, rho) = (0.5e-3, 2500.0);
    let mut b = SimulationBuilder::new(domain);
    let m = b.material(Material::new("grain", rho, 1e7, 0.3));
    let floor = b.material(Material::new("floor", rho, 1e7, 0.3));
    b.interaction("grain", "grain", Box::new(law()));
    b.interaction("grain", "floor", Box::new(law()));
    b.wall(Box::new(PlaneWall::new(Vec3::zeros(), Vec3::z(), Vec3::zeros(), floor).unwrap()));
    for &(id, x, v, frozen) in parts {
        let p = b.particles_mut();
        p.push_sphere(id, x, r, rho, m);
        let k = p.len() - 1;
        p.vel[k] = v;
        if frozen {
            p.inv_mass[k] = 0.0;
            p.inv_inertia[k] = 0.0;
        }
    }
    b.gravity(Vec3::new(0.0, 0.0, -9.81)).dt(8.65e-6).skin(skin).sort_particles(sort);
    b.build().unwrap()
}

/// Particle state by id: (position, velocity, angular velocity).
fn by_id(sim: &Simulation) -> BTreeMap<u64, [Vec3; 3]> {
    let p = &sim.particles;
    (0..p.len()).map(|k| (p.id[k], [p.pos[k], p.vel[k], p.omega[k]])).collect()
}

/// Contact history by (law, pair or wall store, key), dropping all-zero entries (candidates that
/// never touched).
fn history(sim: &Simulation) -> BTreeMap<(usize, usize, (u64, u64)), Vec<f64>> {
    let mut out = BTreeMap::new();
    for (l, slot) in sim.laws.iter().enumerate() {
        for (s, st) in [&slot.pairs, &slot.walls].into_iter().enumerate() {
            for (k, key) in st.keys.iter().enumerate() {
                let h = &st.hist[k * st.stride..(k + 1) * st.stride];
                if h.iter().any(|x| *x != 0.0) {
                    out.insert((l, s, *key), h.to_vec());
                }
            }
        }
    }
    out
}

fn bits(v: &Vec3) -> [u64; 3] {
    [v.x.to_bits(), v.y.to_bits(), v.z.to_bits()]
}

#[test]
fn bed10k_is_bit_identical_on_1_and_2_threads() {
    let bed: Vec<(u64, Vec3, Vec3, bool)> = read_bed().into_iter().map(|(id, x)| (id, x, Vec3::zeros(), false)).collect();
    assert_eq!(bed.len(), 10_000);
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            let t0 = std::time::Instant::now();
            let domain = Domain::new(Vec3::new(0.0, 0.0, 0.0), Vec3::new(0.025, 0.025, 0.02), [true, true, false]);
            let mut sim = build(&bed, domain, 1e-4, true);
            sim.run(1000).unwrap();
            eprintln!(
                "bed10k, {threads} thread(s): 1000 steps in {:.2} s, {} rebuilds, {} contacts",
                t0.elapsed().as_secs_f64(),
                sim.timers.rebuilds,
                sim.n_contacts()
            );
            (sim.state_hash(), by_id(&sim), history(&sim), sim.n_contacts())
        })
    };
    let (h1, s1, c1, n1) = run(1);
    let (h2, s2, c2, n2) = run(2);
    assert_eq!(s1.len(), 10_000);
    assert!(n1 > 10_000, "the bed must be in contact ({n1} contacts)");
    // the history is live: many contacts carry a tangential spring
    let live = c1.values().filter(|h| h[..3].iter().any(|x| *x != 0.0)).count();
    assert!(live > 10_000, "only {live} contacts carry tangential history");
    assert_eq!(n1, n2);
    let ids1: Vec<u64> = s1.keys().copied().collect();
    let ids2: Vec<u64> = s2.keys().copied().collect();
    assert_eq!(ids1, ids2);
    for (id, a) in &s1 {
        let b = &s2[id];
        for (q, name) in ["position", "velocity", "angular velocity"].iter().enumerate() {
            assert_eq!(bits(&a[q]), bits(&b[q]), "particle {id}: {name} differs: {:?} vs {:?}", a[q], b[q]);
        }
    }
    assert_eq!(c1.len(), c2.len(), "number of contacts with history");
    for (key, a) in &c1 {
        let b = c2.get(key).unwrap_or_else(|| panic!("contact {key:?} missing on 2 threads"));
        let ab: Vec<u64> = a.iter().map(|x| x.to_bits()).collect();
        let bb: Vec<u64> = b.iter().map(|x| x.to_bits()).collect();
        assert_eq!(ab, bb, "contact {key:?}: history differs");
    }
    assert_eq!(h1, h2, "state_hash differs between 1 and 2 threads");
}

/// max |a − b| / max |a| over a set of vectors.
fn rel_diff<'a>(pairs: impl Iterator<Item = (&'a [f64], &'a [f64])>) -> (f64, f64) {
    let (mut d, mut s) = (0.0f64, 0.0f64);
    for (a, b) in pairs {
        for (x, y) in a.iter().zip(b) {
            d = d.max((x - y).abs());
            s = s.max(x.abs());
        }
    }
    (d / s, s)
}

#[test]
fn contact_history_survives_rebuilds() {
    // A 6 mm × 6 mm block of the settled bed (~560 spheres) in a non-periodic box (so that
    // neither run wraps coordinates), sheared: the spheres within 1 mm of the block's sides are
    // frozen in place (they hold the block together), those within 1 mm of the top are frozen
    // and driven at v_x = 0.02 m/s, the rest are free. The top drags the free spheres over the
    // floor and the frozen sides, so tangential springs load, slide and carry history.
    let mut parts: Vec<(u64, Vec3, Vec3, bool)> = Vec::new();
    let bed = read_bed();
    let side = 6e-3;
    let top = bed
        .iter()
        .filter(|(_, x)| x.x < side && x.y < side)
        .map(|(_, x)| x.z)
        .fold(0.0, f64::max);
    for (id, x) in bed {
        if x.x < side && x.y < side {
            let frame = x.x < 1e-3 || x.x > side - 1e-3 || x.y < 1e-3 || x.y > side - 1e-3;
            if x.z > top - 1e-3 {
                parts.push((id, x, Vec3::new(0.02, 0.0, 0.0), true));
            } else {
                parts.push((id, x, Vec3::zeros(), frame));
            }
        }
    }
    let n = parts.len();
    assert!(n > 300, "{n} particles");
    let domain = Domain::new(Vec3::new(-0.004, -0.004, 0.0), Vec3::new(0.010, 0.010, 0.02), [false; 3]);
    // 100 steps = 100 history carry-overs in the rebuilt run. Longer runs drift apart by
    // amplified rounding (different summation orders): velocities differ by 2.2e-13 after
    // 100 steps, 2.4e-12 after 300 and 3.2e-11 after 1000 (relative to max |v|).
    let steps: u64 = 100;
    // reference: a skin (1.5 mm) that the largest displacement (0.02 m/s × 2.6 ms = 52 µm)
    // never uses up, so the list is never rebuilt
    let mut never = build(&parts, domain.clone(), 1.5e-3, false);
    let r0 = never.timers.rebuilds;
    never.run(steps).unwrap();
    assert_eq!(never.timers.rebuilds, r0, "the large-skin run must not rebuild");
    // rebuilt at every step, ordinary skin
    let mut every = build(&parts, domain, 1e-4, false);
    every.rebuild_every_step = true;
    let r1 = every.timers.rebuilds;
    every.run(steps).unwrap();
    assert_eq!(every.timers.rebuilds - r1, steps, "the other run must rebuild every step");

    let (sa, sb) = (by_id(&never), by_id(&every));
    assert_eq!(sa.len(), n);
    for (q, name) in ["position", "velocity", "angular velocity"].iter().enumerate() {
        let (e, scale) = rel_diff(sa.iter().map(|(id, a)| (a[q].as_slice(), sb[id][q].as_slice())));
        eprintln!("rebuild every step vs never: {name} max rel. difference {e:.3e} (scale {scale:.3e})");
        assert!(e <= 1e-12, "{name}: relative difference {e:e}");
    }
    let (ha, hb) = (history(&never), history(&every));
    let live = ha.values().filter(|h| h[..3].iter().any(|x| *x != 0.0)).count();
    eprintln!(
        "contacts with history: {} / {}, with a live tangential spring: {live}",
        ha.len(),
        hb.len()
    );
    assert!(live > n, "tangential history must be live ({live} springs)");
    assert_eq!(
        ha.keys().collect::<Vec<_>>(),
        hb.keys().collect::<Vec<_>>(),
        "the same contacts must carry history"
    );
    let (e, scale) = rel_diff(ha.iter().map(|(k, a)| (a.as_slice(), hb[k].as_slice())));
    eprintln!("rebuild every step vs never: tangential history max rel. difference {e:.3e} (scale {scale:.3e} m)");
    assert!(e <= 1e-12, "history: relative difference {e:e}");
    // control: the comparison detects lost history (springs wiped at every step)
    let mut wiped = build(
        &parts,
        Domain::new(Vec3::new(-0.004, -0.004, 0.0), Vec3::new(0.010, 0.010, 0.02), [false; 3]),
        1e-4,
        false,
    );
    for _ in 0..steps {
        wiped.step().unwrap();
        for slot in wiped.laws.iter_mut() {
            slot.pairs.hist.iter_mut().for_each(|x| *x = 0.0);
            slot.walls.hist.iter_mut().for_each(|x| *x = 0.0);
        }
    }
    let sw = by_id(&wiped);
    let (e, _) = rel_diff(sa.iter().map(|(id, a)| (a[1].as_slice(), sw[id][1].as_slice())));
    eprintln!("control, history wiped every step: velocity max rel. difference {e:.3e}");
    assert!(e > 1e-3, "wiping the history must change the motion (rel. difference {e:e})");
    // and the motion is real: the driven top moved by 0.02 m/s × t
    let moved = sa
        .iter()
        .map(|(id, a)| (a[0] - parts.iter().find(|p| p.0 == *id).unwrap().1).norm())
        .fold(0.0, f64::max);
    assert!(
        (moved - 0.02 * steps as f64 * 8.65e-6).abs() < 1e-9,
        "largest displacement {moved:e} m"
    );
}

/// Recording the per-pair forces (for analysis) changes no bit of the run, and the recorded
/// forces add up to each particle's force: gravity + Σ pair forces (force on the pair's first
/// particle, its negative on the second) + wall forces, to 1e-12 of the largest force. On 2
/// threads, so that the scatter's deferred contributions are exercised.
#[test]
fn recorded_pair_forces_change_nothing_and_balance() {
    let bed: Vec<(u64, Vec3, Vec3, bool)> = read_bed().into_iter().map(|(id, x)| (id, x, Vec3::zeros(), false)).collect();
    let pool = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
    pool.install(|| {
        let domain = Domain::new(Vec3::new(0.0, 0.0, 0.0), Vec3::new(0.025, 0.025, 0.02), [true, true, false]);
        let mut plain = build(&bed, domain.clone(), 1e-4, true);
        let mut rec = build(&bed, domain, 1e-4, true);
        rec.record_pair_forces = true;
        assert!(plain.pair_list().is_none(), "nothing recorded before a force pass");
        plain.run(200).unwrap();
        rec.run(200).unwrap();
        assert!(plain.pair_list().is_none(), "recording is off by default");
        assert_eq!(plain.state_hash(), rec.state_hash(), "recording changed the run");
        let p = &rec.particles;
        let mut sum: Vec<Vec3> = (0..p.len()).map(|k| rec.gravity * p.mass[k]).collect();
        let (pairs, outs) = rec.pair_list().unwrap();
        assert_eq!(pairs.len(), outs.len());
        let mut active = 0;
        for (pr, o) in pairs.iter().zip(outs) {
            sum[pr[0] as usize] += o.f;
            sum[pr[1] as usize] -= o.f;
            active += o.active() as usize;
        }
        assert_eq!(active, rec.n_contacts());
        for (_, k, f, _) in rec.wall_contact_forces() {
            sum[k as usize] += f;
        }
        let fmax = p.force.iter().map(|f| f.norm()).fold(0.0, f64::max);
        let worst = (0..p.len()).map(|k| (sum[k] - p.force[k]).norm()).fold(0.0, f64::max);
        assert!(
            worst <= 1e-12 * fmax,
            "recorded forces miss the particle forces by {worst:e} N (max force {fmax:e} N)"
        );
    });
}
