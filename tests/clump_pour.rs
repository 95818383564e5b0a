//! Clumps in scenarios (issue 20, step 3): `examples/clumps/pour.toml`, a pour of paired-sphere
//! clumps (d = 1 mm, AR = 1.5) into a box, reduced to a short window here.
//!
//! Checks:
//! - the scenario reads the clump template (shape, exact mass) and inserts clumps whose members
//!   sit at their bodies' positions, x_k = x + R b_k, with the body orientation;
//! - the inserted clumps' mass and count match the readings, and no member overlaps a wall by
//!   more than a fraction of its radius after the pour;
//! - the snapshot folder has `clumps_SSSSSSSSS.csv` with the clump columns, one row per clump,
//!   and the particle VTU has `clump_id`, `member_index` and `orientation`;
//! - the run is bit-identical on 1 and 2 threads (state hash and clump table).
#![allow(clippy::unwrap_used)]

use dem::io::run::{clumps_csv_name, Outcome, Progress, Runner, CLUMP_HEADER};
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicUsize;

fn example() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/clumps/pour.toml")
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("dem-clump-pour-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The example with a shorter window and stage (the same clumps, fewer of them).
fn reduced(dir: &Path) -> PathBuf {
    let text = std::fs::read_to_string(example()).unwrap();
    let text = text
        .replace("end = 0.06                    # s", "end = 0.02                    # s")
        .replace("time = 0.15                   # s", "time = 0.04                   # s");
    assert!(
        text.contains("end = 0.02") && text.contains("time = 0.04"),
        "example changed: update the test"
    );
    let p = dir.join("pour.toml");
    std::fs::write(&p, text).unwrap();
    p
}

struct Run {
    hash: String,
    table: String,
    out: PathBuf,
}

fn run(threads: usize) -> Run {
    let dir = tmp(&format!("t{threads}"));
    let path = reduced(&dir);
    let out = dir.join("out");
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    pool.install(|| {
        let sc = dem::io::load(&path).unwrap_or_else(|e| panic!("{e}"));
        assert!(sc.has_clumps());
        let plan = &sc.feed.as_ref().unwrap().plan;
        let kind = plan.templates[0].clump.as_ref().expect("a clump template");
        assert_eq!(kind.members, 2);
        // max reach of two spheres d = 1 mm at spacing 0.5 mm: 0.25 + 0.5 mm, over d/2
        assert!((kind.reach - 1.5).abs() < 1e-12, "reach {}", kind.reach);
        let mut r = Runner::new(sc, &path, &out).unwrap();
        let o = r.run(&AtomicUsize::new(0), &mut |_: &Progress<'_>| {}).unwrap();
        assert!(matches!(o, Outcome::Finished(_)));
        let sim = &r.scenario.sim;
        let clumps = sim.clumps();
        let n = clumps.iter().filter(|c| c.is_alive()).count();
        assert!(n >= 30, "{n} clumps inserted");
        assert_eq!(sim.particles.len(), 2 * n, "every particle is a member");
        // members at their bodies' positions, with the body orientation
        let mut mass = 0.0;
        for (c, cl) in clumps.iter().enumerate() {
            let b = cl.body();
            mass += b.mass();
            let members = sim.clump_members(dem::core::ClumpId(c as u32));
            assert_eq!(members.len(), 2);
            for (m, &k) in members.iter().enumerate() {
                let k = k as usize;
                let want = b.x + b.q * cl.offsets()[m];
                let mut got = sim.particles.pos[k];
                let mut w = want;
                sim.domain.wrap(&mut got);
                sim.domain.wrap(&mut w);
                assert!((got - w).norm() < 1e-12, "clump {c} member {m}: {got:?} vs {w:?}");
                assert_eq!(sim.particles.radius[k], 0.5e-3);
                assert_eq!(sim.particles.orientation[k], b.q);
                assert_eq!(sim.clump_of(k), Some(dem::core::ClumpId(c as u32)));
            }
            // no member deep in a wall
            for w in sim.walls.iter() {
                for &k in members {
                    let d = w.query(&sim.particles.pos[k as usize]).distance;
                    assert!(d > 0.25e-3, "clump {c} member inside a wall (distance {d} m)");
                }
            }
        }
        let s: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
        let rd = &s["readings"];
        assert_eq!(rd["feed_inserted_count"].as_f64().unwrap(), n as f64);
        let m_read = rd["feed_inserted_mass"].as_f64().unwrap();
        assert!((m_read / mass - 1.0).abs() < 1e-9, "inserted mass {m_read} kg vs clumps {mass} kg");
        // the exact mass of the union (clumps.md §2.2), not the sum of the two spheres
        let m_sum = 2.0 * 2500.0 * std::f64::consts::PI / 6.0 * 1e-9;
        assert!(clumps[0].body().mass() < 0.9 * m_sum);
        let step = sim.step_count;
        let table = std::fs::read_to_string(out.join(clumps_csv_name(step))).unwrap();
        let mut lines = table.lines();
        assert_eq!(lines.next(), Some(CLUMP_HEADER));
        let cols = CLUMP_HEADER.split(',').count();
        assert_eq!(cols, 30);
        let rows: Vec<&str> = lines.collect();
        assert_eq!(rows.len(), n);
        assert!(rows.iter().all(|r| r.split(',').count() == cols));
        for c in [
            "time_s",
            "clump_id",
            "qw",
            "wx_radps",
            "Lx_kgm2ps",
            "mass_kg",
            "I1_kgm2",
            "E_tr_J",
            "E_rot_J",
            "Fx_N",
            "tx_Nm",
        ] {
            assert!(CLUMP_HEADER.split(',').any(|h| h == c), "column {c}");
        }
        let vtu = std::fs::read(out.join(dem::io::run::particles_vtu_name(step))).unwrap();
        let head = String::from_utf8_lossy(&vtu[..vtu.len().min(4000)]).to_string();
        for a in [
            "Name=\"clump_id\"",
            "Name=\"member_index\"",
            "Name=\"orientation\" NumberOfComponents=\"4\"",
        ] {
            assert!(head.contains(a), "particle VTU lacks {a}");
        }
        println!("{threads} thread(s): {n} clumps, {mass:e} kg, {step} steps");
        Run {
            hash: s["state_hash"].as_str().unwrap_or_default().to_string(),
            table,
            out: out.clone(),
        }
    })
}

#[test]
fn clump_pour_inserts_rigid_pairs_writes_clump_tables_and_is_thread_independent() {
    dem::link();
    let a = run(1);
    let b = run(2);
    assert!(!a.hash.is_empty());
    assert_eq!(a.hash, b.hash, "state_hash differs between 1 and 2 threads");
    assert_eq!(a.table, b.table, "clump table differs between 1 and 2 threads");
    for r in [a, b] {
        let _ = std::fs::remove_dir_all(r.out.parent().unwrap());
    }
}

/// Every shipped clump scenario loads (templates, insertion, the fixed base of the heaps), and
/// the twins of each comparison pour the same mass: the dimers (union mass 9/4 π r³ ρ each)
/// and spheres of the same volume, d_v = 1.190551 mm, at the same `mass_rate` and window.
#[test]
fn shipped_clump_scenarios_load_and_the_twins_pour_the_same_mass() {
    dem::link();
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/clumps");
    let mut rates = std::collections::BTreeMap::new();
    for name in [
        "pour",
        "pack_pairs",
        "pack_spheres",
        "pack_pairs_frictionless",
        "pack_spheres_frictionless",
        "heap_pairs",
        "heap_spheres",
    ] {
        let path = dir.join(format!("{name}.toml"));
        let sc = dem::io::load(&path).unwrap_or_else(|e| panic!("{name}: {e}"));
        let clumps = name.contains("pairs") || name == "pour";
        assert_eq!(sc.has_clumps(), clumps, "{name}");
        let text = std::fs::read_to_string(&path).unwrap();
        let rate = text
            .lines()
            .find_map(|l| l.strip_prefix("mass_rate = "))
            .and_then(|v| v.split_whitespace().next())
            .map(|v| v.parse::<f64>().unwrap());
        rates.insert(name, rate);
        if name.starts_with("heap") {
            // the rough base: fixed spheres inside the plate of radius 22 mm
            let p = &sc.sim.particles;
            assert!(p.len() > 1000, "{name}: {} base spheres", p.len());
            for k in 0..p.len() {
                assert!(
                    p.pos[k].xy().norm() + p.radius[k] <= 0.022 * (1.0 + 1e-12),
                    "{name}: base sphere {k}"
                );
            }
        }
    }
    for (a, b) in [
        ("pack_pairs", "pack_spheres"),
        ("pack_pairs_frictionless", "pack_spheres_frictionless"),
        ("heap_pairs", "heap_spheres"),
    ] {
        assert_eq!(rates[a], rates[b], "{a} and {b} pour at different mass rates");
        assert!(rates[a].is_some(), "{a}: no mass_rate");
    }
    // the volume-equivalent diameter of paired(1 mm, 1.5): π d_v³/6 = 9/4 π r³, d_v = r 13.5^(1/3)
    let d_v = 0.5e-3 * 13.5f64.cbrt();
    assert!((d_v - 1.190551e-3).abs() < 1e-9, "d_v = {d_v:e}");
    for name in ["pack_spheres", "heap_spheres"] {
        let text = std::fs::read_to_string(dir.join(format!("{name}.toml"))).unwrap();
        assert!(
            text.contains("1.190551e-3") || text.contains("0.001190551"),
            "{name}: spheres of d_v"
        );
    }
}

/// `pack_*_frictionless.toml` at a quarter of the floor area (7 × 7 mm, a quarter of the
/// mass): poured, settled and read with `dem_analysis::heap::solid_fraction` in a box a
/// diameter inside the periodic sides, 3 to 12 mm above the floor.
fn frictionless_pack(name: &str) -> (f64, f64) {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("examples/clumps/{name}.toml"));
    let text = std::fs::read_to_string(&src).unwrap();
    let swaps = [
        ("hi = [0.014, 0.014, 0.060]", "hi = [0.007, 0.007, 0.060]"),
        ("hi = [0.0132, 0.0132, 0.059]", "hi = [0.0062, 0.0062, 0.059]"),
        ("mass_rate = 0.0265 ", "mass_rate = 0.006625 "),
        ("vtu_interval = 0.1 ", "vtu_interval = 10.0 "),
    ];
    let mut text = text;
    for (a, b) in swaps {
        assert_eq!(text.matches(a).count(), 1, "{name}: `{a}` (example changed: update the test)");
        text = text.replace(a, b);
    }
    let dir = tmp(name);
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(&path, text).unwrap();
    let out = dir.join("out");
    let sc = dem::io::load(&path).unwrap_or_else(|e| panic!("{e}"));
    let mut r = Runner::new(sc, &path, &out).unwrap();
    let o = r.run(&AtomicUsize::new(0), &mut |_: &Progress<'_>| {}).unwrap();
    assert!(matches!(o, Outcome::Finished(_)));
    let (bed, _, _) = dem::analysis::heap::Bed::read_final(&out).unwrap();
    let region = dem::analysis::Region::Box {
        lo: [0.0015, 0.0015, 0.003],
        hi: [0.0055, 0.0055, 0.012],
    };
    let f = dem::analysis::solid_fraction(&bed, &region, None).unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    (f.lattice, f.centres)
}

/// clumps.md §8(e): frictionless random packings of AR 1.5 dimers are denser than those of
/// spheres (about 0.70 against 0.64, Baule et al. 2013), the one direction of the solid
/// fraction to assert. Measured at full size (`pack_*_frictionless.toml`, 3000 bodies):
/// 0.702 against 0.649; here at a quarter of it.
#[test]
fn frictionless_dimers_pack_denser_than_spheres() {
    dem::link();
    let (pairs, pairs_c) = frictionless_pack("pack_pairs_frictionless");
    let (spheres, spheres_c) = frictionless_pack("pack_spheres_frictionless");
    println!("solid fraction, frictionless: dimers {pairs:.4} (centres {pairs_c:.4}), spheres {spheres:.4} (centres {spheres_c:.4})");
    assert!((0.60..0.68).contains(&spheres), "spheres φ = {spheres}: not a random packing");
    assert!((0.64..0.74).contains(&pairs), "dimers φ = {pairs}");
    assert!(pairs > spheres + 0.02, "dimers φ = {pairs} not above spheres φ = {spheres}");
}
