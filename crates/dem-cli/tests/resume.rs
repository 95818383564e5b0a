//! `dem run` stopped by SIGTERM writes a checkpoint; `dem resume` continues it and ends bit for
//! bit where an uninterrupted run ends (state hash, every particle and history array, the CSV
//! series and every VTU snapshot). Also: incompatible checkpoints are refused, and every plugin
//! crate is linked into the binary.
#![allow(clippy::unwrap_used)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

/// Spheres sliding on a floor with friction, a second layer dropped onto them moving the other
/// way: live tangential history in wall and pair contacts.
const SLIDING: &str = r#"
gravity = [0.0, 0.0, -9.81]
skin = 2e-4
[domain]
lo = [0.0, 0.0, 0.0]
hi = [0.0168, 0.0168, 0.01]
periodic = [true, true, false]
[[material]]
name = "glass"
youngs_modulus = 1e7
poisson_ratio = 0.3
[[material]]
name = "floor"
youngs_modulus = inf
poisson_ratio = 0.3
[[interaction]]
materials = ["glass", "glass"]
law = { type = "hertz_mindlin", restitution = 0.5, friction = 0.4 }
[[interaction]]
materials = ["glass", "floor"]
law = { type = "hertz_mindlin", restitution = 0.5, friction = 0.1 }
[[wall]]
type = "plane"
material = "floor"
point = [0.0, 0.0, 0.0]
normal = [0.0, 0.0, 1.0]
[[particles]]
material = "glass"
lattice = { lo = [0.0, 0.0, 0.0], hi = [0.0168, 0.0168, 0.0021] }
radius = 0.001
velocity = [0.5, 0.0, 0.0]
[[particles]]
material = "glass"
lattice = { lo = [0.00105, 0.00105, 0.0017], hi = [0.0168, 0.0168, 0.0038] }
radius = 0.001
velocity = [-0.5, 0.2, 0.0]
angular_velocity = [0.0, 5.0, 0.0]
[[stage]]
name = "slide"
steps = 40000
[[stage]]
name = "rest"
steps = 40000
kinetic_energy_ratio_below = 1e-9
[output]
csv_every = 500
vtu_every = 10000
checkpoint_every = 25000
"#;

fn dem(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_dem")).args(args).output().unwrap()
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("dem-cli-resume-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn bits<T: serde::Serialize>(x: &T) -> Vec<u8> {
    bincode::serialize(x).unwrap()
}

fn summary(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap()
}

#[test]
fn sigterm_then_resume_equals_an_uninterrupted_run() {
    let dir = tmp("sigterm");
    let scen = dir.join("sliding.toml");
    std::fs::write(&scen, SLIDING).unwrap();
    let s = scen.display().to_string();
    let (reference, cut) = (dir.join("ref"), dir.join("cut"));

    let t0 = Instant::now();
    let r = dem(&["run", &s, "--out", &reference.display().to_string(), "--quiet", "--threads", "1"]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let t_ref = t0.elapsed();

    let child = Command::new(env!("CARGO_BIN_EXE_dem"))
        .args(["run", &s, "--out", &cut.display().to_string(), "--threads", "1"])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // the step-0 CSV row is written after the signal handlers are installed
    let started = Instant::now();
    while !cut.join("series.csv").exists() {
        assert!(started.elapsed() < Duration::from_secs(120), "the run did not start");
        std::thread::sleep(Duration::from_millis(5));
    }
    std::thread::sleep(t_ref.mul_f64(0.4));
    let k = Command::new("kill").args(["-TERM", &child.id().to_string()]).status().unwrap();
    assert!(k.success(), "kill -TERM failed");
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr).to_string();
    assert_ne!(
        out.status.code(),
        Some(0),
        "the run finished before SIGTERM arrived (reference took {t_ref:?}); make it longer"
    );
    assert_eq!(out.status.code(), Some(128 + 15), "exit code after SIGTERM: {stderr}");
    assert!(
        stderr.contains("interrupted by signal 15") && stderr.contains("checkpoint written"),
        "{stderr}"
    );
    assert!(!stderr.contains("panicked"), "{stderr}");
    let ck_path = cut.join("checkpoint.ckpt");
    let ck = dem_io::checkpoint::read(&ck_path).unwrap();
    assert!(ck.step_count > 0 && ck.step_count < 80000, "stopped at step {}", ck.step_count);
    assert_eq!(summary(&cut)["interrupted"], true);
    println!("reference {t_ref:?}; SIGTERM at step {} (stage {})", ck.step_count, ck.run.stage);

    // resume with another thread count: results do not depend on it
    let r = dem(&["resume", &ck_path.display().to_string(), "--quiet", "--threads", "2"]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));

    let (a, b) = (summary(&reference), summary(&cut));
    assert_eq!(a["state_hash"], b["state_hash"], "state hash");
    assert_eq!(a["steps"], b["steps"]);
    assert_eq!(a["stages"], b["stages"], "stage ends");
    assert_eq!(b["interrupted"], false);
    let ca = dem_io::checkpoint::read(&reference.join("checkpoint.ckpt")).unwrap();
    let cb = dem_io::checkpoint::read(&ck_path).unwrap();
    assert_eq!(ca.step_count, cb.step_count);
    assert_eq!(ca.time.to_bits(), cb.time.to_bits());
    assert_eq!(bits(&ca.particles), bits(&cb.particles), "every particle array");
    assert_eq!(
        bits(&ca.neighbours),
        bits(&cb.neighbours),
        "neighbour lists and every history array"
    );
    assert_eq!(bits(&ca.wall_states), bits(&cb.wall_states));
    assert_eq!(bits(&ca.wall_loads), bits(&cb.wall_loads));
    assert_eq!(ca.run, cb.run, "stage and output progress");
    // history is live: sliding contacts carry tangential springs
    let live: usize = ca
        .neighbours
        .laws
        .iter()
        .flat_map(|l| [&l.pairs, &l.walls])
        .map(|st| {
            (0..st.len())
                .filter(|&k| st.hist[k * st.stride..k * st.stride + 3].iter().any(|x| *x != 0.0))
                .count()
        })
        .sum();
    assert!(live > 0);
    // the outputs are the same files
    for f in ["series.csv", "particles.pvd", "walls.pvd"] {
        assert_eq!(
            std::fs::read(reference.join(f)).unwrap(),
            std::fs::read(cut.join(f)).unwrap(),
            "{f}"
        );
    }
    let vtus: Vec<_> = std::fs::read_dir(&reference)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
        .filter(|n| n.ends_with(".vtu"))
        .collect();
    assert!(vtus.len() >= 16, "{vtus:?}");
    for f in &vtus {
        assert_eq!(
            std::fs::read(reference.join(f)).unwrap(),
            std::fs::read(cut.join(f)).unwrap(),
            "{f}"
        );
    }

    // an incompatible checkpoint format version is refused
    let mut bytes = std::fs::read(reference.join("checkpoint.ckpt")).unwrap();
    bytes[8..12].copy_from_slice(&7u32.to_le_bytes());
    let old = dir.join("old.ckpt");
    std::fs::write(&old, &bytes).unwrap();
    let r = dem(&[
        "resume",
        &old.display().to_string(),
        "--out",
        &dir.join("old").display().to_string(),
    ]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(2), "{err}");
    assert!(
        err.contains("checkpoint format version 7") && err.contains("reads version 2"),
        "{err}"
    );
    assert!(!dir.join("old").exists(), "nothing written for a refused checkpoint");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn models_lists_every_plugin_crate() {
    let r = dem(&["models"]);
    let out = String::from_utf8_lossy(&r.stdout);
    assert!(r.status.success());
    for name in ["hertz_mindlin", "linear", "plane", "Contact laws:", "Walls:", "Bond models:"] {
        assert!(
            out.contains(name),
            "`dem models` lacks `{name}`: a plugin crate is not linked into the binary\n{out}"
        );
    }
    assert!(out.contains("restitution") && out.contains("[m]"), "parameters with units\n{out}");
}

#[test]
fn docs_models_md_is_up_to_date() {
    let r = dem(&["models", "--markdown"]);
    assert!(r.status.success());
    let md = String::from_utf8(r.stdout).unwrap();
    assert!(md.contains("### `hertz_mindlin`") && md.contains("| `restitution` |"));
    let committed = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/models.md");
    let doc = std::fs::read_to_string(&committed).unwrap_or_default();
    assert!(
        doc == md,
        "docs/models.md is stale: regenerate it with `cargo run -p dem-cli -- models --markdown > docs/models.md`"
    );
}
