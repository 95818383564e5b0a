//! The small blade test as a scenario file (issue 14): `examples/blade/blade.toml`, run by the
//! scenario runner, gives the drag and work of the Rust driver (`dem_lab::blade::run` with
//! `BladeTest::small`) within the seed-to-seed spread of that driver.
//!
//! The two fills differ (the driver's insertion and the scenario's random sources draw
//! different beds), so "the same" means within the spread over fills: the figures of both over
//! several seeds and the tolerance are with [`DRAG_RANGE`] (the driver's figures for seeds 1 to
//! 3 come from `dem_lab::blade::run` with `BladeTest::small` and `seed` set).
#![allow(clippy::unwrap_used)]

use dem::io::run::{Outcome, Progress, Runner};
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicUsize;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn run_scenario(out: &Path) -> serde_json::Value {
    let file = root().join("examples/blade/blade.toml");
    let sc = dem::io::load(&file).unwrap_or_else(|e| panic!("{e}"));
    let mut r = Runner::new(sc, &file, out).unwrap();
    let stop = AtomicUsize::new(0);
    let mut progress = |_: &Progress<'_>| {};
    assert!(matches!(r.run(&stop, &mut progress).unwrap(), Outcome::Finished(_)));
    serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap()
}

#[test]
fn blade_scenario_matches_the_rust_driver() {
    dem::link();
    let out = std::env::temp_dir().join(format!("dem-blade-scenario-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let s = run_scenario(&out);
    let stages = s["stages"].as_array().unwrap();
    let reason = |name: &str| {
        stages.iter().find(|x| x["name"] == name).unwrap()["reason"]
            .as_str()
            .unwrap()
            .to_string()
    };
    // every measured stage ended on its condition, not on its time bound
    assert!(reason("consolidate").contains("stress ≥ 5000 Pa"), "{}", reason("consolidate"));
    assert!(reason("unload").contains("stress ≤ 0 Pa"), "{}", reason("unload"));
    assert!(reason("cut_entry").contains("travel"), "{}", reason("cut_entry"));
    assert!(reason("cut_steady").contains("travel"), "{}", reason("cut_steady"));

    let rd = &s["readings"];
    let get = |k: &str| rd[k].as_f64().unwrap_or_else(|| panic!("reading {k} missing"));
    let sigma = get("hold_stress_mean");
    assert!((sigma - 5.0e3).abs() < 150.0, "σc held {sigma} Pa");

    let drag = -get("blade_fx_mean");
    let drag_std = get("blade_fx_std");
    let work_steady = get("steady_power_integral");
    let work_total = get("entry_power_integral") + work_steady;
    eprintln!("scenario: drag {drag} ± {drag_std} N, work steady {work_steady} J, total {work_total} J, σc {sigma} Pa");
    // constant speed: the steady work is the mean drag times the 4 mm travel
    let ratio = work_steady / (drag * 0.004);
    assert!((ratio - 1.0).abs() < 0.02, "W / (D̄ Δx) = {ratio}");
    // within the scatter over fills of the Rust driver (see DRAG_RANGE)
    let within = |x: f64, lo: f64, hi: f64, what: &str| {
        assert!(x >= lo && x <= hi, "{what} = {x}, allowed [{lo}, {hi}]");
    };
    within(drag, DRAG_RANGE.0, DRAG_RANGE.1, "mean drag (N)");
    within(work_total, WORK_RANGE.0, WORK_RANGE.1, "work of the whole cut (J)");
    std::fs::remove_dir_all(&out).ok();
}

// The tolerance. Over fills the figures scatter (steady window x_front in [3, 7] mm):
//
// | run                 | drag mean (N) | drag std (N) | work total (J) | work steady (J) |
// |---------------------|---------------|--------------|----------------|-----------------|
// | Rust seed 1         | 0.02044       | 0.00561      | 1.437e-4       | 8.18e-5         |
// | Rust seed 2         | 0.02152       | 0.00493      | 1.595e-4       | 8.60e-5         |
// | Rust seed 3         | 0.01739       | 0.00565      | 1.388e-4       | 6.96e-5         |
// | scenario seed 1     | 0.02380       | 0.00949      | 1.562e-4       | 9.52e-5         |
// | scenario seed 2     | 0.02312       | 0.00589      | 1.604e-4       | 9.25e-5         |
// | scenario seed 3     | 0.02073       | 0.00660      | 1.522e-4       | 8.29e-5         |
// | scenario seed 4     | 0.01749       | 0.00485      | 1.292e-4       | 7.00e-5         |
// | scenario seed 5     | 0.01879       | 0.00522      | 1.368e-4       | 7.52e-5         |
//
// Rust mean 0.01978 N (sd 0.00214), scenario 0.02079 N (sd 0.00271): the means differ by 5 %,
// a Welch t of 0.6; the work of the whole cut 1.474e-4 J (sd 1.08e-5) against 1.470e-4 J
// (sd 1.33e-5). One fill is one draw from that scatter, so the scenario's run must lie within
// the Rust mean ± 3 pooled standard deviations of a single run (pooled over the 8 runs: drag
// 0.00254 N, work 1.26e-5 J); a change of the protocol that shifts drag or work by more than
// that fails.

/// Allowed mean drag (N): 0.01978 ± 3 × 0.00254.
const DRAG_RANGE: (f64, f64) = (0.0122, 0.0274);
/// Allowed work of the whole cut (J): 1.474e-4 ± 3 × 1.26e-5.
const WORK_RANGE: (f64, f64) = (1.10e-4, 1.85e-4);
