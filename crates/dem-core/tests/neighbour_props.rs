//! Properties of the cell-list neighbour search (`dem_core::neighbour::CellGrid`).
//!
//! 1. `pairs` equals an O(n²) brute force (same distance formula, same orientation rule) for
//!    random boxes (periodic and non-periodic axes, few and many cells), particles inside, in the
//!    edge cells, outside the box and at equal positions, random radii and `extra`, ids in random
//!    order, particles in input order and in cell order: 512 cases. Expected: the same set.
//! 2. The list is a function of the input only: 1 and 3 threads give the same list; for
//!    particles in cell order it is ordered by first particle, then second (the former order).
//! 3. A 1 m³ box with 200 spheres of radius 1 mm: pairs in well under a second, at most 200
//!    cells and a few kB stored (a dense grid would have had 10⁸ cells).
//! 4. NaN and infinite coordinates: no panic, no pairs for those particles, sorted last, and
//!    200,000 of them cost no search time. Particles far outside a non-periodic face keep cells
//!    of their own (no pile-up in the edge layer).
#![allow(clippy::unwrap_used)]

use dem_core::neighbour::CellGrid;
use dem_core::{Domain, Vec3};
use proptest::prelude::*;
use std::time::Instant;

/// Every pair within `rᵢ + rⱼ + extra` (minimum image), oriented by id as the grid does, sorted.
fn brute_force(domain: &Domain, pos: &[Vec3], radius: &[f64], id: &[u64], extra: f64) -> Vec<[u32; 2]> {
    let len = domain.lengths();
    let inv_len = Vec3::new(1.0 / len.x, 1.0 / len.y, 1.0 / len.z);
    let mut out = Vec::new();
    for i in 0..pos.len() {
        for j in i + 1..pos.len() {
            let d = domain.min_image(pos[i] - pos[j], &len, &inv_len);
            let cut = radius[i] + radius[j] + extra;
            if d.norm_squared() < cut * cut {
                out.push(if id[i] < id[j] {
                    [i as u32, j as u32]
                } else {
                    [j as u32, i as u32]
                });
            }
        }
    }
    out.sort_unstable();
    out
}

fn sorted(mut v: Vec<[u32; 2]>) -> Vec<[u32; 2]> {
    v.sort_unstable();
    v
}

/// Pseudo-random numbers in [0, 1) from a seed (splitmix64), for the large cases.
fn uniform(seed: &mut u64) -> f64 {
    *seed = seed.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *seed;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
}

/// A random case: domain, `min_cell`, positions, radii, ids, `extra`.
#[derive(Debug, Clone)]
struct Case {
    domain: Domain,
    min_cell: f64,
    pos: Vec<Vec3>,
    radius: Vec<f64>,
    id: Vec<u64>,
    extra: f64,
}

fn case() -> impl Strategy<Value = Case> {
    let axis = (any::<bool>(), 0.2f64..12.0, -5.0f64..5.0);
    let setup = (
        [axis.clone(), axis.clone(), axis],
        0.0f64..1.0,                         // largest radius, as a fraction of half the cell
        0.0f64..1.0,                         // extra, as a fraction of what is left of the cell
        prop_oneof![Just(1.0), 1.0f64..1.5], // min_cell over the largest cut-off
        1usize..160,
        any::<u64>(),
    );
    setup
        .prop_flat_map(|(axes, rf, ef, slack, np, seed)| {
            // cells of 1 m: the box is 0.2 to 12 cells per axis; a periodic axis at least 3
            let periodic = [axes[0].0, axes[1].0, axes[2].0];
            let lo = Vec3::new(axes[0].2, axes[1].2, axes[2].2);
            let len = Vec3::from_fn(|a, _| if periodic[a] { axes[a].1.max(3.0 * slack) } else { axes[a].1 });
            let r_max = 0.5 * rf;
            let extra = (1.0 - 2.0 * r_max) * ef;
            let cutoff = 2.0 * r_max + extra;
            let min_cell = cutoff * slack;
            let domain = Domain::new(lo, lo + len, periodic);
            // positions: clusters (so that pairs exist even in many cells), inside and outside
            let point = (0usize..8, -1.0f64..1.0, -1.0f64..1.0, -1.0f64..1.0, 0.0f64..1.0);
            (
                Just((domain, min_cell, r_max, extra, seed)),
                proptest::collection::vec(point, np),
                proptest::collection::vec(0.0f64..1.0, np),
            )
        })
        .prop_map(|((domain, min_cell, r_max, extra, mut seed), pts, rs)| {
            let len = domain.lengths();
            let centres: Vec<Vec3> = (0..8)
                .map(|k| {
                    Vec3::from_fn(|a, _| {
                        let u = uniform(&mut seed);
                        match k {
                            0 => domain.lo[a],                          // a corner
                            1 => domain.hi[a],                          // the opposite corner
                            2 => domain.lo[a] - 1.5 * len[a] * u - 0.5, // outside, below
                            3 => domain.hi[a] + 1.5 * len[a] * u + 0.5, // outside, above
                            _ => domain.lo[a] + len[a] * u,             // inside
                        }
                    })
                })
                .collect();
            let pos: Vec<Vec3> = pts
                .iter()
                .map(|&(c, dx, dy, dz, spread)| {
                    // spread 0 .. 2 cells, and some exactly at the centre (coincident particles)
                    let s = if spread < 0.1 { 0.0 } else { 2.0 * spread };
                    centres[c] + Vec3::new(dx, dy, dz) * s
                })
                .collect();
            let radius: Vec<f64> = rs.iter().map(|&u| r_max * u).collect();
            // ids: a random permutation of spread-out values
            let mut id: Vec<u64> = (0..pos.len() as u64).map(|k| k * 7 + 3).collect();
            for k in (1..id.len()).rev() {
                let j = (uniform(&mut seed) * (k + 1) as f64) as usize;
                id.swap(k, j.min(k));
            }
            Case {
                domain,
                min_cell,
                pos,
                radius,
                id,
                extra,
            }
        })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    /// The grid's pairs are the brute force's, for particles in input order and in cell order.
    #[test]
    fn pairs_match_brute_force(c in case()) {
        let grid = CellGrid::new(&c.domain, c.min_cell).unwrap();
        let expect = brute_force(&c.domain, &c.pos, &c.radius, &c.id, c.extra);
        let got = grid.pairs(&c.domain, &c.pos, &c.radius, &c.id, c.extra);
        prop_assert_eq!(got.len(), expect.len(), "listed twice or missed");
        prop_assert_eq!(sorted(got), expect.clone());

        // in cell order: the same pairs, in the order (first particle, second particle)
        let perm = grid.sort_permutation(&c.pos);
        let mut seen = vec![false; c.pos.len()];
        for &k in &perm {
            prop_assert!(!seen[k as usize], "not a permutation");
            seen[k as usize] = true;
        }
        let pos: Vec<Vec3> = perm.iter().map(|&k| c.pos[k as usize]).collect();
        let radius: Vec<f64> = perm.iter().map(|&k| c.radius[k as usize]).collect();
        let id: Vec<u64> = perm.iter().map(|&k| c.id[k as usize]).collect();
        let keys: Vec<u64> = pos.iter().map(|x| grid.key(x)).collect();
        prop_assert!(keys.windows(2).all(|w| w[0] <= w[1]), "sort_permutation does not sort by cell");
        let got = grid.pairs(&c.domain, &pos, &radius, &id, c.extra);
        let by_index: Vec<[u32; 2]> = got.iter().map(|p| [p[0].min(p[1]), p[0].max(p[1])]).collect();
        prop_assert!(by_index.windows(2).all(|w| w[0] < w[1]), "cell-ordered list not by (first, second)");
        prop_assert_eq!(sorted(got), brute_force(&c.domain, &pos, &radius, &id, c.extra));
    }
}

/// Random particles in a box: `n` spheres of radius `r` uniform in the domain.
fn scatter(domain: &Domain, n: usize, r: f64, seed: u64) -> (Vec<Vec3>, Vec<f64>, Vec<u64>) {
    let mut s = seed;
    let len = domain.lengths();
    let pos = (0..n).map(|_| domain.lo + Vec3::from_fn(|a, _| len[a] * uniform(&mut s))).collect();
    (pos, vec![r; n], (0..n as u64).rev().collect())
}

/// The list is the same on 1 and 3 threads (several parallel chunks), and `try_pairs` agrees.
#[test]
fn pair_list_does_not_depend_on_threads() {
    let domain = Domain::new(Vec3::zeros(), Vec3::new(0.05, 0.03, 0.02), [true, false, true]);
    let (pos, radius, id) = scatter(&domain, 30_000, 4e-4, 7);
    let grid = CellGrid::new(&domain, 1e-3).unwrap();
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| (grid.sort_permutation(&pos), grid.pairs(&domain, &pos, &radius, &id, 1e-4)))
    };
    let (p1, l1) = run(1);
    let (p3, l3) = run(3);
    assert!(l1.len() > 10_000, "{} pairs: too few to test", l1.len());
    assert_eq!(p1, p3, "sort permutation depends on the thread count");
    assert_eq!(l1, l3, "pair list depends on the thread count");
    assert_eq!(grid.try_pairs(&domain, &pos, &radius, &id, 1e-4).unwrap(), l1);
}

/// The case: a 1 m³ box with 200 spheres of radius 1 mm. The former dense grid had
/// 2³⁰ cells here (over 6 GB); now at most one cell per particle is stored.
#[test]
fn sparse_box_is_fast_and_small() {
    for periodic in [[false; 3], [true; 3]] {
        let domain = Domain::new(Vec3::zeros(), Vec3::new(1.0, 1.0, 1.0), periodic);
        let (mut pos, radius, id) = scatter(&domain, 200, 1e-3, 11);
        // a few touching pairs
        for k in 0..20 {
            pos[k + 100] = pos[k] + Vec3::new(1.5e-3, 0.0, 0.0);
        }
        let t0 = Instant::now();
        let grid = CellGrid::new(&domain, 2e-3 + 1e-4).unwrap();
        let bins = grid.bin(&pos);
        let pairs = grid.pairs(&domain, &pos, &radius, &id, 1e-4);
        let perm = grid.sort_permutation(&pos);
        let dt = t0.elapsed().as_secs_f64();
        assert!(dt < 0.1, "{dt} s");
        assert_eq!(perm.len(), 200);
        assert!(pairs.len() >= 20, "{} pairs", pairs.len());
        assert_eq!(sorted(pairs), brute_force(&domain, &pos, &radius, &id, 1e-4));
        assert!(
            grid.len() > 1 << 26,
            "a grid of {} cells only: the test no longer tests",
            grid.len()
        );
        assert!(bins.occupied() <= 200, "{} cells stored", bins.occupied());
        assert!(bins.heap_bytes() <= 64 * 200 + 4096, "{} bytes", bins.heap_bytes());
    }
}

/// NaN and infinite coordinates: no panic, no pairs, sorted last; 200,000 of them (which would
/// all share one cell if they were binned) are skipped, not searched pairwise.
#[test]
fn non_finite_positions_are_harmless() {
    let domain = Domain::new(Vec3::zeros(), Vec3::new(0.01, 0.01, 0.01), [true, false, true]);
    let (mut pos, radius, id) = scatter(&domain, 1000, 2e-4, 3);
    let bad = [f64::NAN, f64::INFINITY, f64::NEG_INFINITY];
    for k in (0..1000).step_by(7) {
        pos[k][k % 3] = bad[(k / 3) % 3];
    }
    let grid = CellGrid::new(&domain, 5e-4).unwrap();
    assert!(grid.pairs(&domain, &[], &[], &[], 1e-4).is_empty() && grid.sort_permutation(&[]).is_empty());
    assert_eq!(
        sorted(grid.pairs(&domain, &pos, &radius, &id, 1e-4)),
        brute_force(&domain, &pos, &radius, &id, 1e-4)
    );
    let perm = grid.sort_permutation(&pos);
    let nbad = (0..1000).step_by(7).count();
    assert!(perm[1000 - nbad..].iter().all(|&k| k % 7 == 0), "non-finite particles not last");
    assert!(perm[..1000 - nbad].iter().all(|&k| k % 7 != 0));
    assert_eq!(grid.bin(&pos).unbinned(), nbad);

    let n = 200_000;
    let pos = vec![Vec3::new(f64::NAN, 0.0, f64::INFINITY); n];
    let t0 = Instant::now();
    assert!(grid
        .pairs(&domain, &pos, &vec![1e-4; n], &(0..n as u64).collect::<Vec<_>>(), 1e-4)
        .is_empty());
    assert_eq!(grid.sort_permutation(&pos), (0..n as u32).collect::<Vec<_>>());
    assert!(t0.elapsed().as_secs_f64() < 2.0, "{:?}", t0.elapsed());
    // a NaN or infinite cell size is refused with the quantity named
    for bad in [f64::NAN, f64::INFINITY, -1.0] {
        let e = CellGrid::new(&domain, bad).unwrap_err().to_string();
        assert!(e.contains("interaction distance") && e.contains("skin"), "{e}");
    }
}

/// Particles that fell far out of a non-periodic box keep cells of their own: they do not pile
/// up in the edge layer (which would make the search quadratic), and their pairs are exact.
#[test]
fn particles_far_outside_keep_their_own_cells() {
    let domain = Domain::new(Vec3::zeros(), Vec3::new(0.01, 0.01, 0.01), [true, true, false]);
    let (mut pos, radius, id) = scatter(&domain, 20_000, 2e-4, 5);
    for (k, x) in pos.iter_mut().enumerate() {
        x.z = -100.0 * (k as f64 / 20_000.0); // a column falling 100 m below the floor
    }
    let grid = CellGrid::new(&domain, 5e-4).unwrap();
    let bins = grid.bin(&pos);
    assert!(bins.occupied() > 15_000, "{} cells for 20,000 particles", bins.occupied());
    let pairs = grid.pairs(&domain, &pos, &radius, &id, 1e-4);
    assert_eq!(sorted(pairs), brute_force(&domain, &pos, &radius, &id, 1e-4));
}

/// A list larger than the memory limit is refused with a `MemoryLimit` naming the pair count.
#[test]
fn try_pairs_refuses_a_list_over_the_memory_limit() {
    // 3000 coincident particles: 4.5 million pairs, 450 MB at BYTES_PER_PAIR each
    let domain = Domain::new(Vec3::zeros(), Vec3::new(0.01, 0.01, 0.01), [false; 3]);
    let n = 3000;
    let pos = vec![Vec3::new(0.005, 0.005, 0.005); n];
    let grid = CellGrid::new(&domain, 1e-3).unwrap();
    let id: Vec<u64> = (0..n as u64).collect();
    assert_eq!(grid.pairs(&domain, &pos, &vec![1e-4; n], &id, 0.0).len(), n * (n - 1) / 2);
    // 100 MB: no other test of this file comes near it
    std::env::set_var(dem_core::guard::MEMORY_LIMIT_ENV, "1e8");
    let e = grid.try_pairs(&domain, &pos, &vec![1e-4; n], &id, 0.0).unwrap_err();
    std::env::remove_var(dem_core::guard::MEMORY_LIMIT_ENV);
    assert!(e.downcast_ref::<dem_core::MemoryLimit>().is_some(), "{e}");
    let msg = e.to_string();
    assert!(
        msg.contains("neighbour list of more than 1000000 pairs for 3000 particles"),
        "{msg}"
    );
    assert!(msg.contains(dem_core::guard::MEMORY_LIMIT_ENV), "{msg}");
}
