//! The downstream binary `dem-custom` (the `dem` command line plus this crate's law) runs a
//! scenario that uses the law, and `dem models` lists it.
#![allow(clippy::unwrap_used)]

use std::process::Command;

#[test]
fn downstream_dem_binary_runs_a_scenario_with_the_custom_law() {
    let exe = env!("CARGO_BIN_EXE_dem-custom");
    let models = Command::new(exe).arg("models").output().unwrap();
    assert!(models.status.success());
    assert!(String::from_utf8_lossy(&models.stdout).contains("custom_hysteretic_linear"));
    let scenario = concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/drop.toml");
    let out = std::env::temp_dir().join(format!("dem_custom_law_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let r = Command::new(exe)
        .args(["run", scenario, "--quiet", "--threads", "1", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(r.status.success(), "dem-custom run failed: {err}");
    let summary: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert!(summary["steps"].as_u64().unwrap() > 100);
    // the spheres came down onto the floor through the custom law: the floor carries load
    let series = std::fs::read_to_string(out.join("series.csv")).unwrap();
    let last = series.lines().last().unwrap();
    let fz: f64 = last.split(',').nth(7).unwrap().parse().unwrap();
    assert!(fz < 0.0, "the floor carries no load at the end: {last}");
    let _ = std::fs::remove_dir_all(&out);
}
