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
