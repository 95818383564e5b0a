//! `dem concrete` from the command line (issue 15, must-show 1, on a tiny specimen): the
//! readings as a JSON line; SIGTERM in the compression test and the same command again (and
//! `dem resume OUT` on a finished folder) give identical readings, loading curves and
//! pictures; bad material keys exit 2 naming the key.
#![allow(clippy::unwrap_used)]

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const MATERIAL: &str = r#"description = "a tiny concrete specimen for the tests"
[specimen]
diameter = 0.025
height = 0.05
disc_diameter = 0.025
disc_thickness = 0.0125
seed = 3
[loading]
speed = 0.1
stop_fraction = 0.7
max_strain = 0.01
sample_every = 50
"#;

fn dem() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_dem"));
    c.env_remove("RUST_LOG").stdin(Stdio::null());
    c
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("dem_concrete_cmd_{name}_{}", std::process::id()));
    std::fs::remove_dir_all(&d).ok();
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn json(p: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))).unwrap()
}

/// The readings without the wall-clock times.
fn readings(s: &serde_json::Value) -> serde_json::Value {
    let mut s = s.clone();
    for t in ["compression", "brazilian"] {
        for part in ["specimen", "readings"] {
            if let Some(o) = s[t][part].as_object_mut() {
                o.retain(|k, _| !k.contains("wall_time"));
            }
        }
    }
    s
}

fn rows(p: &Path) -> usize {
    std::fs::read_to_string(p).map_or(0, |t| t.lines().count())
}

#[test]
fn a_stopped_concrete_test_continues_to_the_same_readings() {
    let base = tmp("stop");
    let material = base.join("tiny.toml");
    std::fs::write(&material, MATERIAL).unwrap();

    // uninterrupted, readings as one JSON line
    let a = base.join("a");
    let t0 = Instant::now();
    let out = dem()
        .arg("concrete")
        .arg(&material)
        .arg("--out")
        .arg(&a)
        .arg("--json")
        .output()
        .unwrap();
    let took = t0.elapsed().as_secs_f64();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(stdout.lines().count(), 1, "one JSON line: {stdout}");
    let line: serde_json::Value = serde_json::from_str(stdout.trim()).unwrap();
    let ucs = line["compression"]["readings"]["ucs_pa"].as_f64().unwrap();
    let sigma_t = line["brazilian"]["readings"]["sigma_t_pa"].as_f64().unwrap();
    assert!(ucs > 1e6 && sigma_t > 1e5 && ucs > sigma_t, "UCS {ucs} Pa, σt {sigma_t} Pa");
    let sa = json(&a.join("summary.json"));
    assert_eq!(sa["compression"]["readings"]["ucs_pa"].as_f64(), Some(ucs));
    let z = sa["compression"]["specimen"]["bonds_per_particle"].as_f64().unwrap();
    assert!((z - 9.58).abs() < 0.3, "Z = {z}");
    for f in ["compression.csv", "brazilian.csv", "stress_strain.png", "concrete.toml"] {
        assert!(a.join(f).is_file(), "{f}");
    }
    // particles and bonds of every snapshot as the two parts of one time series
    let pvd = std::fs::read_to_string(a.join("compression").join("particles_bonds.pvd")).unwrap();
    let sets: Vec<&str> = pvd.lines().filter(|l| l.contains("<DataSet")).collect();
    assert!(sets.len() >= 4 && sets.len().is_multiple_of(2), "{pvd}");
    for pair in sets.chunks(2) {
        assert!(pair[0].contains("part=\"0\"") && pair[0].contains("file=\"particles_"), "{pvd}");
        assert!(pair[1].contains("part=\"1\"") && pair[1].contains("file=\"bonds_"), "{pvd}");
        let time = |l: &str| l.split("timestep=\"").nth(1).and_then(|r| r.split('"').next()).map(String::from);
        assert_eq!(time(pair[0]), time(pair[1]));
    }
    for f in [
        "particles_initial",
        "particles_final",
        "bonds_initial",
        "bonds_final",
        "crack",
        "crack_post_peak",
    ] {
        assert!(a.join("pictures").join(format!("compression_{f}.png")).is_file(), "{f}");
    }

    // SIGTERM once a third of the compression rows are written, then the same command
    let total = rows(&a.join("compression").join("series.csv"));
    let b = base.join("b");
    let mut child = dem()
        .arg("concrete")
        .arg(&material)
        .arg("--out")
        .arg(&b)
        .arg("--quiet")
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    while rows(&b.join("compression").join("series.csv")) < total / 3 {
        assert!(
            t0.elapsed() < Duration::from_secs(300),
            "the compression never reached a third of its rows"
        );
        assert!(child.try_wait().unwrap().is_none(), "the run ended before it could be stopped");
        std::thread::sleep(Duration::from_millis(2));
    }
    assert!(Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap()
        .success());
    let res = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&res.stderr).to_string();
    assert_eq!(res.status.code(), Some(143), "{stderr}");
    assert!(stderr.contains("continue with: dem concrete"), "{stderr}");
    assert!(!b.join("summary.json").exists(), "no readings from a stopped test");
    let stopped = json(&b.join("compression").join("summary.json"));
    assert_eq!(stopped["interrupted"], true);
    let out = dem()
        .arg("concrete")
        .arg(&material)
        .arg("--out")
        .arg(&b)
        .arg("--quiet")
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let sb = json(&b.join("summary.json"));
    assert_eq!(readings(&sa), readings(&sb));
    for f in [
        "compression.csv",
        "brazilian.csv",
        "stress_strain.png",
        "pictures/compression_crack.png",
        "compression/series.csv",
        "compression/events.csv",
    ] {
        assert_eq!(std::fs::read(a.join(f)).unwrap(), std::fs::read(b.join(f)).unwrap(), "{f}");
    }
    assert_eq!(
        json(&a.join("compression").join("summary.json"))["state_hash"],
        json(&b.join("compression").join("summary.json"))["state_hash"]
    );

    // `dem resume` on the finished folder reads it back
    let out = dem().arg("resume").arg(&b).arg("--quiet").output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(readings(&json(&b.join("summary.json"))), readings(&sa));
    eprintln!(
        "tiny specimen: UCS {:.3} MPa, σt {:.3} MPa, Z {z:.2}; stopped at step {} and continued: same readings; {took:.1} s uninterrupted",
        ucs / 1e6,
        sigma_t / 1e6,
        stopped["steps"]
    );
    std::fs::remove_dir_all(&base).ok();
}

#[test]
fn bad_material_keys_exit_2_naming_the_key() {
    let base = tmp("bad");
    for (text, key) in [
        ("[loading]\nspeed = -1.0\n", "loading.speed"),
        ("[bonds]\nstrength_law = \"normal\"\n", "strength_cov"),
        ("[specimen]\ntests = [\"shear_box\"]\n", "tests"),
    ] {
        let m = base.join("m.toml");
        std::fs::write(&m, text).unwrap();
        let out = dem().arg("concrete").arg(&m).arg("--out").arg(base.join("o")).output().unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{text}: {stderr}");
        assert!(stderr.contains(key) && stderr.contains("m.toml:"), "{text}: {stderr}");
        assert!(!base.join("o").exists(), "nothing written for bad input");
    }
    std::fs::remove_dir_all(&base).ok();
}
