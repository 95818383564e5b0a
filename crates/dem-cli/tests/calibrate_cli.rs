//! `dem calibrate` on a tiny powder tester (40 spheres, two σc, one seed per evaluation):
//! `--check` runs nothing; SIGTERM at three points, each followed by `--resume DIR`, ends in the
//! `result.json` and `evaluations.csv` of an uninterrupted study; `--json` prints the result;
//! `dem resume DIR` on a study folder continues the study.
#![allow(clippy::unwrap_used)]

use std::os::unix::process::ExitStatusExt;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Duration;

#[path = "support/tiny_ept.rs"]
mod tiny_ept;

const STUDY: &str = r#"description = "tiny study for the command-line tests"
test = "ept"
material = "material.toml"
seeds = [1]
confirm_seeds = [9]
seed = 3

[[parameter]]
key = "law.pull_off_force"
lower = 2.0e-5
upper = 2.0e-3
scale = "log"

[[parameter]]
key = "law.friction"
lower = 0.2
upper = 0.8

[[measurement]]
reading = "sigma_u"
sigma_c = 5.0e3
value = 900.0
std = 20.0

[[measurement]]
reading = "sigma_u"
sigma_c = 20.0e3
value = 3000.0
std = 60.0
fit = false

[[measurement]]
reading = "fill_bulk_density"
value = 760.0
std = 2.0

[budget]
evaluations = 8
initial = 4
batch = 2
stop_within_noise = false
"#;

fn dem() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_dem"));
    c.env_remove("RUST_LOG").stdin(Stdio::null());
    c
}

fn setup(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("dem_calibrate_cli_{name}_{}", std::process::id()));
    std::fs::remove_dir_all(&d).ok();
    std::fs::create_dir_all(&d).unwrap();
    // the tiny material without its contact dumps
    std::fs::write(
        d.join("material.toml"),
        tiny_ept::MATERIAL.replace("snapshots = true", "snapshots = false"),
    )
    .unwrap();
    std::fs::write(d.join("study.toml"), STUDY).unwrap();
    d
}

fn run(study: &Path, out: &Path) -> std::process::Output {
    dem()
        .arg("calibrate")
        .arg(study)
        .arg("--out")
        .arg(out)
        .args(["--json", "-q"])
        .output()
        .unwrap()
}

#[test]
fn check_runs_nothing_and_a_killed_study_resumes_to_the_same_result() {
    let d = setup("kill");
    let o = dem().arg("calibrate").arg(d.join("study.toml")).arg("--check").output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).contains("the study is valid"));
    assert!(!d.join("study_calibration").exists(), "--check wrote a folder");

    let full = d.join("full");
    let o = run(&d.join("study.toml"), &full);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let line = String::from_utf8(o.stdout).unwrap();
    let v: serde_json::Value = serde_json::from_str(line.trim()).unwrap();
    assert_eq!(v["evaluations"], 8);
    assert_eq!(v["stop"], "budget");
    let want = std::fs::read(full.join("result.json")).unwrap();
    let from_file: serde_json::Value = serde_json::from_slice(&want).unwrap();
    assert_eq!(v, from_file, "--json prints result.json");

    // SIGTERM three times at growing delays, each time continued with --resume
    let out = d.join("killed");
    let mut first = true;
    let mut stopped = 0;
    for delay_ms in [300u64, 1200, 2500] {
        let mut c = dem();
        c.arg("calibrate").arg("-q");
        if first {
            c.arg(d.join("study.toml")).arg("--out").arg(&out);
        } else {
            c.arg("--resume").arg(&out);
        }
        first = false;
        let child = c.stdout(Stdio::null()).stderr(Stdio::piped()).spawn().unwrap();
        std::thread::sleep(Duration::from_millis(delay_ms));
        sigterm(child.id());
        let o = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        match o.status.code() {
            Some(143) => {
                stopped += 1;
                assert!(err.contains("continue with: dem calibrate --resume"), "{err}");
            }
            Some(0) => {}
            c => panic!("exit {c:?} (signal {:?}): {err}", o.status.signal()),
        }
        assert!(!err.contains("panicked"), "{err}");
    }
    assert!(stopped >= 1, "no kill landed while the study ran");
    let o = dem().arg("calibrate").arg("--resume").arg(&out).arg("-q").output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(
        String::from_utf8(std::fs::read(out.join("result.json")).unwrap()).unwrap(),
        String::from_utf8(want).unwrap(),
        "the killed and resumed study's result.json differs from the uninterrupted one"
    );
    assert_eq!(
        std::fs::read(out.join("evaluations.csv")).unwrap(),
        std::fs::read(full.join("evaluations.csv")).unwrap()
    );
    // `dem resume` on a study folder continues the study (a finished one: re-read, unchanged),
    // not a powder-tester sweep of its material.toml
    let o = dem().arg("resume").arg(&out).arg("-q").output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(
        std::fs::read(out.join("result.json")).unwrap(),
        std::fs::read(full.join("result.json")).unwrap()
    );
    assert!(
        !out.join("flow_function.csv").exists(),
        "dem resume ran a sweep in the study folder"
    );
    std::fs::remove_dir_all(&d).ok();
}

/// SIGTERM to `pid` through the `kill` command.
fn sigterm(pid: u32) {
    let s = Command::new("kill").args(["-TERM", &pid.to_string()]).status().unwrap();
    assert!(s.success() || s.code() == Some(1), "kill failed");
}
