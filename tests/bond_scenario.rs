//! Bonds in scenarios (issue 14): `examples/cantilever/cantilever.toml` runs the S1 chain of
//! tests/bonds.rs through the scenario runner (`[[bond]]`, a clamped source, a tip load,
//! local damping, a `record` of the tip) and relaxes to the static tip deflection; with a
//! finite tensile strength the bonds near the clamp break and every break is a row of
//! `events.csv`, also after a resume.
#![allow(clippy::unwrap_used)]

use dem::io::run::{Outcome, Progress, Runner};
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicUsize;

fn example() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/cantilever/cantilever.toml")
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("dem-bond-scenario-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn run_text(text: &str, out: &Path, stop_at_step: Option<u64>) -> Outcome {
    let path = example();
    let base = path.parent().unwrap();
    let sc = dem::io::scenario::from_text("cantilever.toml", text, base, None).unwrap_or_else(|e| panic!("{e}"));
    let mut r = Runner::new(sc, &path, out).unwrap();
    if let Some(s) = stop_at_step {
        r.stop_after(s);
    }
    r.run(&AtomicUsize::new(0), &mut |_: &Progress<'_>| {}).unwrap()
}

fn summary(out: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap()
}

/// §4.3's static tip deflection of S1 under P = 0.1 N (the δ_static of tests/bonds.rs).
const DELTA_STATIC: f64 = 7.770399e-5;

#[test]
fn bonded_cantilever_scenario_relaxes_to_the_static_tip_deflection() {
    dem::link();
    let text = std::fs::read_to_string(example()).unwrap();
    let out = tmp("elastic");
    assert!(matches!(run_text(&text, &out, None), Outcome::Finished(_)));
    let s = summary(&out);
    let tip_y = s["readings"]["tip_y"].as_f64().unwrap();
    let rel = (tip_y - DELTA_STATIC).abs() / DELTA_STATIC;
    println!("tip deflection {tip_y:e} m, library value {DELTA_STATIC:e} m, relative difference {rel:.2e}");
    assert!(rel < 1e-4, "tip deflection {tip_y} m vs {DELTA_STATIC} m ({rel:e})");
    assert!(
        s["stages"][0]["reason"].as_str().unwrap().starts_with("kinetic energy"),
        "{}",
        s["stages"][0]["reason"]
    );
    // unbreakable bonds: the events file exists and holds its header only
    let ev = std::fs::read_to_string(out.join("events.csv")).unwrap();
    assert_eq!(ev, format!("{}\n", dem::io::run::EVENTS_HEADER));
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn bond_breaks_are_written_to_events_csv_and_survive_a_resume() {
    dem::link();
    // the root bond's extreme-fibre stress under M = P L = 4e-3 N m is about 5 MPa
    let text = std::fs::read_to_string(example())
        .unwrap()
        .replace(
            "damping = 0.1 ",
            "tensile_strength = { law = \"constant\", value = 3e6 }\ndamping = 0.1 ",
        )
        .replace("kinetic_energy_below = 1e-22", "kinetic_energy_below = 0.0")
        .replace("time = 0.2 ", "time = 0.01 ");
    assert!(text.contains("tensile_strength"));
    let full = tmp("break");
    assert!(matches!(run_text(&text, &full, None), Outcome::Finished(_)));
    let ev = std::fs::read_to_string(full.join("events.csv")).unwrap();
    let rows: Vec<Vec<&str>> = ev.lines().skip(1).map(|l| l.split(',').collect()).collect();
    assert!(!rows.is_empty(), "no break event:\n{ev}");
    for r in &rows {
        assert_eq!(r.len(), 10, "{r:?}");
        assert!(["tensile", "compressive", "shear"].contains(&r[3]), "{r:?}");
        let (a, b): (u64, u64) = (r[4].parse().unwrap(), r[5].parse().unwrap());
        assert_eq!(b, a + 1, "a bond of the chain joins neighbours: {r:?}");
        assert!(
            r[9].parse::<f64>().unwrap() >= 3e6 * (1.0 - 1e-12),
            "the stress reached the strength: {r:?}"
        );
    }
    // the first bond to go is the most loaded one, at the clamp
    assert_eq!((rows[0][4], rows[0][5]), ("0", "1"), "{:?}", rows[0]);
    // each bond breaks once
    let mut pairs: Vec<(&str, &str)> = rows.iter().map(|r| (r[4], r[5])).collect();
    pairs.sort_unstable();
    pairs.dedup();
    assert_eq!(pairs.len(), rows.len());

    // stopped part way and resumed: the same events, the same bits
    let cut = tmp("break-cut");
    let o = run_text(&text, &cut, Some(2000));
    let Outcome::Interrupted { checkpoint, .. } = o else {
        panic!("not interrupted: {o:?}")
    };
    let ck = dem::io::checkpoint::read(&checkpoint).unwrap();
    let mut r = Runner::resume(ck, &cut).unwrap();
    assert!(matches!(
        r.run(&AtomicUsize::new(0), &mut |_: &Progress<'_>| {}).unwrap(),
        Outcome::Finished(_)
    ));
    assert_eq!(std::fs::read_to_string(cut.join("events.csv")).unwrap(), ev);
    assert_eq!(summary(&cut)["state_hash"], summary(&full)["state_hash"]);
    let _ = std::fs::remove_dir_all(&full);
    let _ = std::fs::remove_dir_all(&cut);
}
