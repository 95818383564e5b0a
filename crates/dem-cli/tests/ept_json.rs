//! `dem ept --json --rate-check --compare-elastic` on a tiny material (40 spheres, two σc, one
//! seed; a few seconds): stdout is exactly one JSON line holding the flow function, every run,
//! the rate check and the elastic reference, whose values are those of the files written
//! (`flow_function.csv`, `rate_check.csv`); the comparison pictures exist.
#![allow(clippy::unwrap_used)]

use std::process::{Command, Stdio};

#[path = "support/tiny_ept.rs"]
mod tiny_ept;

#[test]
fn json_line_holds_the_readings_of_the_files() {
    let dir = std::env::temp_dir().join(format!("dem_ept_json_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let material = dir.join("material.toml");
    std::fs::write(&material, tiny_ept::MATERIAL.replace("snapshots = true", "snapshots = false")).unwrap();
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
    // one seed: no standard error of the change (null in JSON, an empty CSV field)
    assert!(rc["points"][0]["change_se"].is_null(), "{rc}");
    let rcsv = std::fs::read_to_string(out.join("rate_check.csv")).unwrap();
    assert_eq!(rcsv.lines().count(), 3);
    assert!(
        rcsv.starts_with("sigma_c_pa,sigma_u_pa,sigma_u_half_pa,change,change_se,"),
        "{rcsv}"
    );
    assert_eq!(rcsv.lines().nth(1).unwrap().split(',').nth(4), Some(""), "{rcsv}");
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
