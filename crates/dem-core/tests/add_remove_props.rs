//! Property test of adding and removing particles in a running simulation: contact history
//! belongs to stable ids, not to array positions.
//!
//! A random bed (periodic or not in x and y, a floor wall at z = 0, ids in random order) goes
//! through random rounds of `Simulation::add_particles` (fresh ids) and removals (particles
//! moved below the box and deleted by the rebuild under `LostPolicy::Remove`), with particle
//! re-sorting on or off. Before each round every pair and wall contact gets a history value
//! that encodes its key and the round. After the round's rebuild:
//!
//! * the particles are exactly the expected ids, each with its own position and radius;
//! * the pair keys are exactly the id pairs within rᵢ + rⱼ + skin (brute force, minimum image),
//!   each `(id_i, id_j)` with `id_i < id_j`, and the pair list is oriented the same way
//!   (`id[i] < id[j]`, as `Contact` documents); the wall keys are `(wall, id)` for the
//!   particles within r + skin of the floor;
//! * a contact listed before and after carries the history it was given; a new contact starts
//!   from zero; no key names a removed particle.
#![allow(clippy::unwrap_used)]

use dem_core::law::{ContactModel, LawAdapter, PairLaw};
use dem_core::store::Key;
use dem_core::wall::{Wall, WallPoint};
use dem_core::{Contact, ContactForce, Domain, LostPolicy, Material, Particles, Simulation, SimulationBuilder, Vec3};
use proptest::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, BTreeSet};

/// History of the test law: two words set by the test, never changed by the law.
#[derive(Clone, Copy, Debug, Default, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
struct Tag {
    /// Encodes the key (-).
    key: f64,
    /// The round that wrote it (-).
    round: f64,
}

/// A law without force that leaves its history alone.
struct TagLaw;

impl PairLaw for TagLaw {
    type History = Tag;
    fn name(&self) -> &str {
        TAG_LAW.name
    }
    fn interact(&self, _c: &Contact, _h: &mut Tag) -> ContactForce {
        ContactForce::default()
    }
    fn max_time_step(&self, _r_min: f64, _m_min: f64) -> f64 {
        1.0
    }
}

/// Scenario side of [`TagLaw`].
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct TagLawConfig {}

dem_core::plugin! {
    /// Descriptor of the test law.
    const TAG_LAW = "test_tag_history";
    summary = "test law: no force, history written by the test";
    params = &[];
    impl ContactLawConfig for TagLawConfig {
        fn build(&self, _a: &Material, _b: &Material) -> anyhow::Result<Box<dyn ContactModel>> {
            Ok(Box::new(LawAdapter(TagLaw)))
        }
    }
}

/// The floor z = 0, particles above.
struct Floor;

impl Wall for Floor {
    fn type_name(&self) -> &str {
        "test_floor"
    }
    fn material(&self) -> u16 {
        0
    }
    fn query(&self, x: &Vec3) -> WallPoint {
        WallPoint {
            distance: x.z,
            normal: Vec3::z(),
            velocity: Vec3::zeros(),
        }
    }
    fn reference_point(&self) -> Vec3 {
        Vec3::zeros()
    }
    fn mesh(&self, _lo: &Vec3, _hi: &Vec3) -> (Vec<Vec3>, Vec<[u32; 3]>) {
        (Vec::new(), Vec::new())
    }
}

const L: f64 = 4.0;

/// A particle of the test: id, position (inside the box), radius.
type P = (u64, Vec3, f64);

fn particle() -> impl Strategy<Value = (Vec3, f64)> {
    // z from 0.2 (touching the floor) up; a few exactly on the box faces of x and y
    let coord = prop_oneof![4 => 0.0f64..L, 1 => Just(0.0)];
    ((coord.clone(), coord, 0.2f64..L), 0.2f64..0.6).prop_map(|((x, y, z), r)| (Vec3::new(x, y, z), r))
}

/// One round: particles to add, or the removal of particles chosen by a mask (of the current
/// particles, in id order).
#[derive(Clone, Debug)]
enum Round {
    Add(Vec<(Vec3, f64)>),
    Remove(Vec<bool>),
}

fn round() -> impl Strategy<Value = Round> {
    prop_oneof![
        proptest::collection::vec(particle(), 0..25).prop_map(Round::Add),
        proptest::collection::vec(any::<bool>(), 80).prop_map(Round::Remove),
    ]
}

fn mix(key: Key, round: usize) -> Tag {
    Tag {
        key: (key.0 * 1000 + key.1) as f64,
        round: round as f64 + 1.0,
    }
}

/// Every expected pair key: ids within rᵢ + rⱼ + skin (minimum image), smaller id first.
fn brute_pairs(domain: &Domain, ps: &[P], skin: f64) -> BTreeSet<Key> {
    let len = domain.lengths();
    let mut out = BTreeSet::new();
    for (a, (ia, xa, ra)) in ps.iter().enumerate() {
        for (ib, xb, rb) in &ps[a + 1..] {
            let mut d = xa - xb;
            for k in 0..3 {
                if domain.periodic[k] {
                    d[k] -= len[k] * (d[k] / len[k]).round();
                }
            }
            let cut = ra + rb + skin;
            if d.norm_squared() < cut * cut {
                out.insert((*ia.min(ib), *ia.max(ib)));
            }
        }
    }
    out
}

fn histories(keys: &[Key], hist: &[f64]) -> BTreeMap<Key, Tag> {
    let hs: &[Tag] = bytemuck::cast_slice(hist);
    keys.iter().copied().zip(hs.iter().copied()).collect()
}

/// Checks the lists against `expect` and the carried histories against `before`.
fn check(sim: &Simulation, expect: &BTreeMap<u64, (Vec3, f64)>, before: &BTreeMap<Key, Tag>) -> Result<(), TestCaseError> {
    let p = &sim.particles;
    let ids: BTreeSet<u64> = p.id.iter().copied().collect();
    prop_assert_eq!(p.len(), ids.len(), "an id appears twice");
    prop_assert_eq!(&ids, &expect.keys().copied().collect::<BTreeSet<_>>());
    for (id, (x, r)) in expect {
        let k = p.find(*id).unwrap();
        prop_assert_eq!((p.pos[k], p.radius[k]), (*x, *r), "particle {} moved or changed", id);
    }
    let ps: Vec<P> = expect.iter().map(|(id, (x, r))| (*id, *x, *r)).collect();
    let slot = &sim.laws[0];
    let keys: BTreeSet<Key> = slot.pairs.keys.iter().copied().collect();
    prop_assert_eq!(keys.len(), slot.pairs.keys.len(), "a pair key is listed twice");
    prop_assert_eq!(&keys, &brute_pairs(&sim.domain, &ps, sim.skin));
    for (k, pr) in sim.pairs().iter().enumerate() {
        let (a, b) = (p.id[pr[0] as usize], p.id[pr[1] as usize]);
        prop_assert!(a < b, "pair {} not oriented by id: ({}, {})", k, a, b);
        prop_assert_eq!(slot.pairs.keys[k], (a, b));
    }
    let floor: BTreeSet<Key> = ps
        .iter()
        .filter(|(_, x, r)| x.z < r + sim.skin)
        .map(|(id, _, _)| (0, *id))
        .collect();
    prop_assert_eq!(&slot.walls.keys.iter().copied().collect::<BTreeSet<_>>(), &floor);
    for (key, h) in histories(&slot.pairs.keys, &slot.pairs.hist)
        .into_iter()
        .chain(histories(&slot.walls.keys, &slot.walls.hist))
    {
        prop_assert_eq!(h, before.get(&key).copied().unwrap_or_default(), "history of {:?}", key);
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn history_follows_stable_ids_through_adds_and_removals(
        start in proptest::collection::vec(particle(), 1..50),
        rounds in proptest::collection::vec(round(), 1..6),
        periodic in (any::<bool>(), any::<bool>()),
        sort in any::<bool>(),
        id_seed in any::<u64>(),
    ) {
        // ids in an order unrelated to the array order: a multiplicative scramble
        let mut next = 0u64;
        let mut fresh = || {
            next += 1;
            (next.wrapping_mul(0x9E37_79B9) ^ id_seed) % 1_000_003 + (next << 20)
        };
        let domain = Domain::new(Vec3::zeros(), Vec3::new(L, L, L), [periodic.0, periodic.1, false]);
        let mut b = SimulationBuilder::new(domain);
        let m = b.material(Material::new("grain", 1000.0, 1e7, 0.3));
        b.interaction("grain", "grain", Box::new(TagLawConfig {}));
        b.wall(Box::new(Floor));
        let mut expect = BTreeMap::new();
        for (x, r) in &start {
            let id = fresh();
            b.particles_mut().push_sphere(id, *x, *r, 1000.0, m);
            expect.insert(id, (*x, *r));
        }
        b.dt(1e-4).skin(0.1).sort_particles(sort);
        let mut sim = b.build().unwrap();
        sim.set_lost_policy(LostPolicy::Remove);
        check(&sim, &expect, &BTreeMap::new())?;
        for (n, r) in rounds.iter().enumerate() {
            // tag every contact with its key and the round
            for slot in sim.laws.iter_mut() {
                for store in [&mut slot.pairs, &mut slot.walls] {
                    let tags: Vec<Tag> = store.keys.iter().map(|&k| mix(k, n)).collect();
                    store.hist = bytemuck::cast_slice(&tags).to_vec();
                }
            }
            let slot = &sim.laws[0];
            let before: BTreeMap<Key, Tag> =
                histories(&slot.pairs.keys, &slot.pairs.hist).into_iter().chain(histories(&slot.walls.keys, &slot.walls.hist)).collect();
            match r {
                Round::Add(new) => {
                    let mut q = Particles::default();
                    for (x, r) in new {
                        let id = fresh();
                        q.push_sphere(id, *x, *r, 1000.0, m);
                        expect.insert(id, (*x, *r));
                    }
                    sim.add_particles(q).unwrap();
                }
                Round::Remove(mask) => {
                    let gone: Vec<u64> = expect.keys().zip(mask.iter().cycle()).filter(|(_, &g)| g).map(|(id, _)| *id).collect();
                    for id in &gone {
                        let k = sim.particles.find(*id).unwrap();
                        sim.particles.pos[k].z = -2.0 * L; // below the floor and the box
                        expect.remove(id);
                    }
                    sim.rebuild().unwrap();
                    let named_gone = |k: &Key| gone.contains(&k.0) || gone.contains(&k.1);
                    prop_assert!(!sim.laws[0].pairs.keys.iter().any(named_gone), "a pair of a removed particle is listed");
                    prop_assert!(!sim.laws[0].walls.keys.iter().any(|k| gone.contains(&k.1)), "a wall contact of a removed particle is listed");
                }
            }
            check(&sim, &expect, &before)?;
        }
    }
}
