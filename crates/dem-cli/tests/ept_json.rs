//! `dem ept --json --rate-check --compare-elastic` on a tiny material (40 spheres, two σc, one
//! seed; a few seconds): stdout is exactly one JSON line holding the flow function, every run,
//! the rate check and the elastic reference, whose values are those of the files written
//! (`flow_function.csv`, `rate_check.csv`); the comparison pictures exist.
#![allow(clippy::unwrap_used)]

use std::process::{Command, Stdio};

const MATERIAL: &str = r#"[particles]
distribution = { kind = "uniform", min = 0.45e-3, max = 0.55e-3 }
count = 40
density = 2500.0
youngs_modulus = 1.0e7
poisson_ratio = 0.25

[law]
type = "eepa"
plasticity_ratio = 0.5
n = 1.5
x = 1.5
k_adh = 4.0e5
pull_off_force = 2.0e-4
restitution = 0.5
friction = 0.5

[platen_law]
type = "hertz_mindlin"
restitution = 0.5
friction = 0.1

[die_law]
type = "hertz_mindlin"
restitution = 0.5
friction = 0.0

[test]
die_diameter = 0.005
consolidation_stresses = [5.0e3, 20.0e3]
seeds = [1]
fill_solid_fraction = 0.2
consolidation_strain_rate = 20.0
unconfined_strain_rate = 20.0
die_speed = 0.8
hold_time = 0.001
relax_time = 0.0005
dt = 5e-6
max_settle_time = 0.02
snapshots = false
"#;

#[test]
fn json_line_holds_the_readings_of_the_files() {
    let dir = std::env::temp_dir().join(format!("dem_ept_json_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let material = dir.join("material.toml");
    std::fs::write(&material, MATERIAL).unwrap();
    let out = dir.join("out");
    let r = Command::new(env!("CARGO_BIN_EXE_dem"))
        .env_remove("RUST_LOG")
        .stdin(Stdio::null())
        .arg("ept")
        .arg(&material)
        .arg("--out")
        .arg(&out)
        .args(["--json", "--rate-check", "--compare-elastic"])
        .output()
        .unwrap();
    let stdout = String::from_utf8(r.stdout).unwrap();
    assert!(r.status.success(), "{stdout}\n{}", String::from_utf8_lossy(&r.stderr));
    let lines: Vec<&str> = stdout.lines().collect();
    assert_eq!(lines.len(), 1, "stdout: {stdout}");
    let v: serde_json::Value = serde_json::from_str(lines[0]).unwrap();
    let ff = v["flow_function"].as_array().unwrap();
    assert_eq!(ff.len(), 2);
    assert_eq!(v["runs"].as_array().unwrap().len(), 2);
    // the values are those of flow_function.csv (written with 7 significant digits)
    let csv = std::fs::read_to_string(out.join("flow_function.csv")).unwrap();
    for (row, f) in csv.lines().skip(1).zip(ff) {
        let c: Vec<f64> = row.split(',').map(|x| x.parse().unwrap()).collect();
        let (sc, su) = (f["sigma_c"].as_f64().unwrap(), f["sigma_u"].as_f64().unwrap());
        assert!(
            (c[0] - sc).abs() <= 1e-6 * sc && (c[1] - su).abs() <= 1e-6 * su.abs(),
            "{row} vs {f}"
        );
    }
    let rc = &v["rate_check"];
    assert_eq!(rc["points"].as_array().unwrap().len(), 2);
    assert!(rc["rate_independent"].is_boolean() && rc["quasi_static"].is_boolean());
    let rcsv = std::fs::read_to_string(out.join("rate_check.csv")).unwrap();
    assert_eq!(rcsv.lines().count(), 3);
    assert_eq!(v["elastic_flow_function"].as_array().unwrap().len(), 2);
    for f in [
        "rate_check.png",
        "plastic_vs_elastic.png",
        "compressibility.png",
        "half_speed/flow_function.csv",
        "elastic/flow_function.csv",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    std::fs::remove_dir_all(&dir).ok();
}
