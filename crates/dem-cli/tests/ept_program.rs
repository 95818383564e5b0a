//! The powder tester as a stage program run by the one runner (issue 14, must-show 2):
//!
//! - `dem ept M --out A`, stopped by SIGTERM in the unconfined stage of its third run and
//!   continued with `dem resume A`, writes a `flow_function.csv` byte-identical to an
//!   uninterrupted sweep's, and the stopped run itself ends in the same state (state hash,
//!   `series.csv`);
//! - `dem ept M --write-scenario W` writes each run's program as a scenario file, and
//!   `dem run` on the third one gives the bits of the sweep's run (state hash, `series.csv`).
#![allow(clippy::unwrap_used)]

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const MATERIAL: &str = r#"# A tiny powder-tester material: 40 spheres, three stresses, short stages.
[particles]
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
consolidation_stresses = [5.0e3, 10.0e3, 20.0e3]
seeds = [1]
fill_solid_fraction = 0.2
consolidation_strain_rate = 20.0
unconfined_strain_rate = 1.0
die_speed = 0.8
hold_time = 0.001
relax_time = 0.0005
dt = 5e-6
max_settle_time = 0.02
snapshots = true
"#;

fn dem() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_dem"));
    c.env_remove("RUST_LOG").stdin(Stdio::null());
    c
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("dem_ept_program_{name}_{}", std::process::id()));
    std::fs::remove_dir_all(&d).ok();
    d
}

fn json(p: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))).unwrap()
}

/// The particle snapshots a run folder holds (the start, then one per finished stage).
fn snapshots(dir: &Path) -> usize {
    std::fs::read_dir(dir).map_or(0, |d| {
        d.flatten()
            .filter(|e| {
                let n = e.file_name().to_string_lossy().to_string();
                n.starts_with("particles_") && n.ends_with(".vtu")
            })
            .count()
    })
}

#[test]
fn a_stopped_sweep_resumes_to_the_same_bits_and_its_programs_run_alone() {
    let base = tmp("base");
    std::fs::create_dir_all(&base).unwrap();
    let material = base.join("material.toml");
    std::fs::write(&material, MATERIAL).unwrap();
    let third = "run_sc20000_seed1";

    // the uninterrupted sweep, one run at a time (in the order of the stresses)
    let reference = base.join("reference");
    let st = dem()
        .args(["ept"])
        .arg(&material)
        .arg("--out")
        .arg(&reference)
        .args(["--threads", "1", "--quiet"])
        .status()
        .unwrap();
    assert!(st.success());
    let want = std::fs::read(reference.join("flow_function.csv")).unwrap();
    assert_eq!(String::from_utf8_lossy(&want).lines().count(), 4, "three flow-function points");

    // the same sweep, SIGTERM once the third run is in its unconfined stage (its folder holds
    // the start snapshot and those of the seven stages before)
    let out = base.join("stopped");
    let mut child = dem()
        .args(["ept"])
        .arg(&material)
        .arg("--out")
        .arg(&out)
        .args(["--threads", "1", "--quiet"])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    while snapshots(&out.join(third)) < 8 {
        assert!(
            t0.elapsed() < Duration::from_secs(300),
            "the third run never reached its unconfined stage"
        );
        assert!(child.try_wait().unwrap().is_none(), "the sweep ended before it could be stopped");
        std::thread::sleep(Duration::from_millis(2));
    }
    let pid = child.id().to_string();
    assert!(Command::new("kill").args(["-TERM", &pid]).status().unwrap().success());
    let res = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&res.stderr).to_string();
    assert_eq!(res.status.code(), Some(143), "{stderr}");
    assert!(stderr.contains("dem resume"), "{stderr}");
    let s = json(&out.join(third).join("summary.json"));
    assert_eq!(s["interrupted"], true, "the third run was stopped");
    let done: Vec<&str> = s["stages"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x["name"].as_str().unwrap())
        .collect();
    assert_eq!(done.last(), Some(&"relax"), "stopped in the unconfined stage: {done:?}");
    assert_eq!(json(&out.join("summary.json"))["state"], "interrupted");

    let st = dem().arg("resume").arg(&out).arg("--quiet").status().unwrap();
    assert!(st.success());
    assert_eq!(
        std::fs::read(out.join("flow_function.csv")).unwrap(),
        want,
        "the flow function of the uninterrupted sweep"
    );
    let a = json(&out.join(third).join("summary.json"));
    let b = json(&reference.join(third).join("summary.json"));
    assert_eq!(a["state_hash"], b["state_hash"]);
    assert_eq!(a["readings"], b["readings"]);
    for f in ["series.csv", "scenario.toml"] {
        assert_eq!(
            std::fs::read(out.join(third).join(f)).unwrap(),
            std::fs::read(reference.join(third).join(f)).unwrap(),
            "{f}"
        );
    }

    // the written-out programs: `dem run` on the third gives the sweep's bits
    let w = base.join("programs");
    let res = dem().arg("ept").arg(&material).arg("--write-scenario").arg(&w).output().unwrap();
    assert!(res.status.success(), "{}", String::from_utf8_lossy(&res.stderr));
    let listed = String::from_utf8_lossy(&res.stdout).to_string();
    assert_eq!(listed.lines().count(), 3, "{listed}");
    let run_out = base.join("alone");
    let st = dem()
        .arg("run")
        .arg(w.join(format!("{third}.toml")))
        .arg("--out")
        .arg(&run_out)
        .arg("--quiet")
        .status()
        .unwrap();
    assert!(st.success());
    let c = json(&run_out.join("summary.json"));
    assert_eq!(
        c["state_hash"], b["state_hash"],
        "dem run on the written program: the sweep's state"
    );
    assert_eq!(c["readings"], b["readings"]);
    assert_eq!(
        std::fs::read(run_out.join("series.csv")).unwrap(),
        std::fs::read(reference.join(third).join("series.csv")).unwrap()
    );
    eprintln!(
        "third run: state hash {}, {} steps; stopped after stage `relax` and resumed",
        b["state_hash"], b["steps"]
    );
    std::fs::remove_dir_all(&base).ok();
}
