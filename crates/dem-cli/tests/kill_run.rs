//! Kill tests of `dem run`: SIGTERM and SIGKILL at 10 random (seeded) points each never leave a
//! broken or half-written file (every VTU complete, the PVDs list only existing files once,
//! every CSV row complete, the checkpoint readable, every file in the manifest), `dem run` then
//! refuses the unfinished folder naming `dem resume`, and `dem resume` (or, when no checkpoint
//! was written yet, a new `dem run`) ends with the uninterrupted run's bits: `state_hash`,
//! `series.csv`, the PVDs and every VTU. Also: the output-folder lock, and `--force` never
//! deleting user files.
#![allow(clippy::unwrap_used)]

use std::collections::BTreeSet;
use std::os::unix::process::ExitStatusExt;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

/// Spheres sliding on a floor with friction, a second layer dropped onto them: live contact
/// history; checkpoints every 150 steps so a SIGKILL loses little.
const SCENARIO: &str = r#"
gravity = [0.0, 0.0, -9.81]
skin = 2e-4
[domain]
lo = [0.0, 0.0, 0.0]
hi = [0.008, 0.008, 0.01]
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
law = { type = "hertz_mindlin", restitution = 0.5, friction = 0.3 }
[[wall]]
type = "plane"
material = "floor"
point = [0.0, 0.0, 0.0]
normal = [0.0, 0.0, 1.0]
[[particles]]
material = "glass"
lattice = { lo = [0.0, 0.0, 0.0], hi = [0.008, 0.008, 0.0021] }
radius = 0.001
velocity = [0.3, 0.0, 0.0]
[[particles]]
material = "glass"
lattice = { lo = [0.00105, 0.00105, 0.0017], hi = [0.008, 0.008, 0.0038] }
radius = 0.001
velocity = [-0.3, 0.2, 0.0]
angular_velocity = [0.0, 5.0, 0.0]
[[stage]]
name = "slide"
steps = 3000
[[stage]]
name = "rest"
steps = 3000
[output]
csv_every = 25
vtu_every = 250
checkpoint_every = 150
"#;

fn dem(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_dem")).args(args).output().unwrap()
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("dem-cli-kill-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn summary(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap()
}

/// A seeded generator (xorshift64*), so the kill points are reproducible.
struct Rng(u64);
impl Rng {
    fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64
    }
}

fn names(dir: &Path) -> BTreeSet<String> {
    std::fs::read_dir(dir)
        .map(|d| d.map(|e| e.unwrap().file_name().to_string_lossy().to_string()).collect())
        .unwrap_or_default()
}

/// A VTU written by dem is complete: its XML header, every appended block its header says,
/// and the closing tags, nothing more.
fn check_vtu(path: &Path) {
    let b = std::fs::read(path).unwrap();
    let what = path.display();
    assert!(b.starts_with(b"<?xml version=\"1.0\"?>\n<VTKFile"), "{what}: no XML header");
    let marker = b"<AppendedData encoding=\"raw\">\n   _";
    let start = b
        .windows(marker.len())
        .position(|w| w == marker)
        .unwrap_or_else(|| panic!("{what}: no appended data"))
        + marker.len();
    let xml = String::from_utf8_lossy(&b[..start]);
    let blocks = xml.matches("format=\"appended\"").count();
    assert!(blocks >= 4, "{what}: {blocks} arrays");
    let mut at = start;
    for _ in 0..blocks {
        assert!(at + 8 <= b.len(), "{what}: truncated");
        let n = u64::from_le_bytes(b[at..at + 8].try_into().unwrap()) as usize;
        at += 8 + n;
    }
    assert_eq!(
        &b[at.min(b.len())..],
        b"\n  </AppendedData>\n</VTKFile>\n",
        "{what}: truncated or padded"
    );
}

/// The files a PVD lists (checked to exist, each once).
fn check_pvd(dir: &Path, pvd: &str) -> Vec<String> {
    let text = std::fs::read_to_string(dir.join(pvd)).unwrap();
    assert!(text.ends_with("</VTKFile>\n"), "{pvd} incomplete");
    let files: Vec<String> = text
        .split("file=\"")
        .skip(1)
        .map(|s| s.split('"').next().unwrap().to_string())
        .collect();
    let unique: BTreeSet<_> = files.iter().collect();
    assert_eq!(unique.len(), files.len(), "{pvd} lists a file twice: {files:?}");
    for f in &files {
        assert!(dir.join(f).is_file(), "{pvd} lists the missing {f}");
    }
    files
}

/// Every file in `dir` is whole; `.tmp` files (of listed names) only when `killed` hard.
fn check_folder(dir: &Path, hard_kill: bool) {
    let all = names(dir);
    if all.is_empty() {
        return;
    }
    let manifest: BTreeSet<String> = match std::fs::read_to_string(dir.join("manifest.json")) {
        Ok(t) => {
            let v: serde_json::Value = serde_json::from_str(&t).unwrap();
            v["files"]
                .as_array()
                .unwrap()
                .iter()
                .map(|n| n.as_str().unwrap().to_string())
                .collect()
        }
        Err(_) => BTreeSet::new(),
    };
    for n in &all {
        let p = dir.join(n);
        if let Some(base) = n.strip_suffix(".tmp") {
            assert!(hard_kill, "{n} left behind");
            assert!(manifest.contains(base) || base == "manifest.json", "{n}: not of a listed file");
            continue;
        }
        if n == "manifest.json" || n == "dem.lock" {
            assert!(n != "dem.lock" || hard_kill, "the lock is left behind");
            continue;
        }
        assert!(manifest.contains(n), "{n} is not in the manifest {manifest:?}");
        if n.ends_with(".vtu") {
            check_vtu(&p);
        }
    }
    if all.contains("particles.pvd") {
        check_pvd(dir, "particles.pvd");
    }
    if all.contains("walls.pvd") {
        check_pvd(dir, "walls.pvd");
    }
    if all.contains("series.csv") {
        let text = std::fs::read_to_string(dir.join("series.csv")).unwrap();
        assert!(text.ends_with('\n'), "series.csv ends in a partial row");
        let mut lines = text.lines();
        let fields = lines.next().unwrap().split(',').count();
        for l in lines {
            let f: Vec<&str> = l.split(',').collect();
            assert_eq!(f.len(), fields, "incomplete row `{l}`");
            assert!(f.iter().all(|x| x.parse::<f64>().is_ok_and(f64::is_finite)), "row `{l}`");
        }
    }
    if all.contains("checkpoint.ckpt") {
        dem_io::checkpoint::read(&dir.join("checkpoint.ckpt")).unwrap();
    }
    if all.contains("summary.json") {
        summary(dir);
    }
}

/// The finished folder equals the reference: state hash, series, PVDs, every VTU.
fn same_as_reference(reference: &Path, dir: &Path, what: &str) {
    let (a, b) = (summary(reference), summary(dir));
    assert_eq!(a["state_hash"], b["state_hash"], "{what}: state hash");
    assert_eq!(a["steps"], b["steps"], "{what}");
    assert_eq!(b["interrupted"], false, "{what}");
    let listed = check_pvd(dir, "particles.pvd");
    assert_eq!(listed, check_pvd(reference, "particles.pvd"), "{what}: snapshots");
    for f in ["series.csv", "particles.pvd", "walls.pvd"]
        .iter()
        .map(|s| s.to_string())
        .chain(listed)
    {
        assert!(
            std::fs::read(reference.join(&f)).unwrap() == std::fs::read(dir.join(&f)).unwrap(),
            "{what}: {f} differs"
        );
    }
    for f in check_pvd(dir, "walls.pvd") {
        assert!(
            std::fs::read(reference.join(&f)).unwrap() == std::fs::read(dir.join(&f)).unwrap(),
            "{what}: {f} differs"
        );
    }
}

#[test]
fn sigterm_and_sigkill_at_random_points_lose_nothing_and_resume_exactly() {
    let dir = tmp("random");
    let scen = dir.join("slide.toml");
    // four times the stages of the other tests: the run lasts long enough (~0.6 s) that process
    // start-up jitter cannot make a run finish before a signal drawn inside its first 60 %
    std::fs::write(&scen, SCENARIO.replace("steps = 3000", "steps = 12000")).unwrap();
    let s = scen.display().to_string();
    let reference = dir.join("ref");
    let t0 = Instant::now();
    let r = dem(&["run", &s, "--out", &reference.display().to_string(), "--quiet", "--threads", "1"]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let t_ref = t0.elapsed();
    check_folder(&reference, false);
    println!("reference run: {t_ref:?}");

    let mut rng = Rng(0x005e_ed13);
    let mut resumed = [0usize; 2];
    for (si, (sig, name)) in [("-TERM", "term"), ("-KILL", "kill")].into_iter().enumerate() {
        for i in 0..10 {
            let out = dir.join(format!("{name}{i}"));
            let o = out.display().to_string();
            let delay = t_ref.mul_f64(0.05 + 0.55 * rng.uniform());
            let child = Command::new(env!("CARGO_BIN_EXE_dem"))
                .args(["run", &s, "--out", &o, "--quiet", "--threads", "1"])
                .stdout(Stdio::null())
                .stderr(Stdio::piped())
                .spawn()
                .unwrap();
            std::thread::sleep(delay);
            let _ = Command::new("kill").args([sig, &child.id().to_string()]).status().unwrap();
            let res = child.wait_with_output().unwrap();
            let stderr = String::from_utf8_lossy(&res.stderr).to_string();
            assert!(!stderr.contains("panicked"), "{stderr}");
            let what = format!("{name} #{i} after {delay:?}");
            let finished = res.status.success();
            let by_signal = res.status.signal().is_some();
            assert!(
                finished || by_signal || res.status.code() == Some(143),
                "{what}: {:?} {stderr}",
                res.status
            );
            check_folder(&out, by_signal);
            let ck = out.join("checkpoint.ckpt");
            if finished {
                println!("{what}: finished before the signal");
            } else if ck.is_file() {
                let before = std::fs::read(&ck).unwrap();
                let step = dem_io::checkpoint::read(&ck).unwrap().step_count;
                // `dem run` into the unfinished folder refuses and names the resume command
                let again = dem(&["run", &s, "--out", &o, "--quiet"]);
                let err = String::from_utf8_lossy(&again.stderr);
                assert_eq!(again.status.code(), Some(2), "{what}: {err}");
                assert!(
                    err.contains(&format!("dem resume {}", ck.display())) && err.contains("--force"),
                    "{what}: {err}"
                );
                assert_eq!(
                    std::fs::read(&ck).unwrap(),
                    before,
                    "{what}: the refused run changed the checkpoint"
                );
                let r = dem(&["resume", &ck.display().to_string(), "--threads", "1"]);
                let err = String::from_utf8_lossy(&r.stderr);
                assert!(r.status.success(), "{what}: resume failed: {err}");
                if by_signal && out.join("dem.lock").exists() {
                    panic!("{what}: lock left by the resume");
                }
                println!("{what}: resumed from step {step}");
                resumed[si] += 1;
            } else {
                // killed before the first checkpoint: a new run (taking over a stale lock) starts over
                let r = dem(&["run", &s, "--out", &o, "--quiet", "--threads", "1"]);
                assert!(r.status.success(), "{what}: rerun failed: {}", String::from_utf8_lossy(&r.stderr));
                println!("{what}: no checkpoint yet, rerun");
            }
            check_folder(&out, false);
            same_as_reference(&reference, &out, &what);
            let _ = std::fs::remove_dir_all(&out);
        }
    }
    println!("resumed after SIGTERM {}, after SIGKILL {} (of 10 each)", resumed[0], resumed[1]);
    assert!(
        resumed[0] >= 5 && resumed[1] >= 5,
        "too few kills landed mid-run ({resumed:?} of 10); the reference took {t_ref:?}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_second_run_on_a_folder_is_refused_and_a_stale_lock_taken_over() {
    let dir = tmp("lock");
    let scen = dir.join("slide.toml");
    std::fs::write(&scen, SCENARIO).unwrap();
    let s = scen.display().to_string();
    let out = dir.join("out");
    let o = out.display().to_string();
    let mut child = Command::new(env!("CARGO_BIN_EXE_dem"))
        .args(["run", &s, "--out", &o, "--quiet", "--threads", "1"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let started = Instant::now();
    while !out.join("series.csv").exists() {
        assert!(started.elapsed() < Duration::from_secs(60), "the run did not start");
        std::thread::sleep(Duration::from_millis(2));
    }
    for args in [
        vec!["run", &s, "--out", &o, "--quiet"],
        vec!["run", &s, "--out", &o, "--quiet", "--force"],
    ] {
        let r = dem(&args);
        let err = String::from_utf8_lossy(&r.stderr);
        assert_eq!(r.status.code(), Some(2), "{err}");
        assert!(err.contains(&o) && err.contains(&format!("process {}", child.id())), "{err}");
    }
    let _ = Command::new("kill").args(["-KILL", &child.id().to_string()]).status();
    let _ = child.wait();
    assert!(out.join("dem.lock").exists());
    // the killed run's lock is stale: `dem run --force` takes it over with a warning
    let r = dem(&["run", &s, "--out", &o, "--force", "--threads", "1"]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(r.status.success(), "{err}");
    assert!(err.contains("stale lock") && err.contains("dem.lock"), "{err}");
    assert!(!out.join("dem.lock").exists(), "the lock is removed at the end");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn force_and_reruns_delete_only_the_files_dem_wrote() {
    let dir = tmp("force");
    let scen = dir.join("slide.toml");
    std::fs::write(&scen, SCENARIO.replace("steps = 3000", "steps = 300")).unwrap();
    let s = scen.display().to_string();
    let out = dir.join("out");
    let o = out.display().to_string();
    std::fs::create_dir_all(&out).unwrap();
    let user = ["notes.tmp", "particles_1.vtu", "walls_x.vtu", "particles_old.vtu", "series.csv.bak"];
    for u in user {
        std::fs::write(out.join(u), u).unwrap();
    }
    let r = dem(&["run", &s, "--out", &o, "--quiet"]);
    assert_eq!(r.status.code(), Some(2), "a folder of user files needs --force");
    for k in 0..2 {
        let r = dem(&["run", &s, "--out", &o, "--quiet", "--force"]);
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
        for u in user {
            assert_eq!(
                std::fs::read_to_string(out.join(u)).unwrap(),
                u,
                "run {k} touched the user file {u}"
            );
        }
        assert!(out.join("particles_000000300.vtu").is_file());
    }
    // a user file with the name of a file dem would write is never replaced
    let user_csv = dir.join("out3");
    std::fs::create_dir_all(&user_csv).unwrap();
    std::fs::write(user_csv.join("series.csv"), "my data\n").unwrap();
    let r = dem(&["run", &s, "--out", &user_csv.display().to_string(), "--quiet", "--force"]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(2), "{err}");
    assert!(err.contains("series.csv") && err.contains("not written by dem"), "{err}");
    assert_eq!(std::fs::read_to_string(user_csv.join("series.csv")).unwrap(), "my data\n");
    // a finished run's folder is run again from the start (it holds nothing to resume)
    let r = dem(&["run", &s, "--out", &o, "--quiet"]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn resume_after_a_snapshot_was_deleted_overwrites_nothing() {
    let dir = tmp("deleted");
    let scen = dir.join("slide.toml");
    std::fs::write(&scen, SCENARIO).unwrap();
    let s = scen.display().to_string();
    let (reference, out) = (dir.join("ref"), dir.join("out"));
    let t0 = Instant::now();
    assert!(
        dem(&["run", &s, "--out", &reference.display().to_string(), "--quiet", "--threads", "1"])
            .status
            .success()
    );
    let t_ref = t0.elapsed();
    // stop a run past its third snapshot (retrying later if the signal came too early)
    let mut frac = 0.6;
    let step = loop {
        let _ = std::fs::remove_dir_all(&out);
        let child = Command::new(env!("CARGO_BIN_EXE_dem"))
            .args(["run", &s, "--out", &out.display().to_string(), "--quiet", "--threads", "1"])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        std::thread::sleep(t_ref.mul_f64(frac));
        let _ = Command::new("kill").args(["-TERM", &child.id().to_string()]).status();
        let st = child.wait_with_output().unwrap().status;
        assert!(!st.success(), "the run finished before SIGTERM (reference {t_ref:?})");
        let step = dem_io::checkpoint::peek(&out.join("checkpoint.ckpt")).map(|p| p.0).unwrap_or(0);
        if step > 750 || frac > 0.9 {
            break step;
        }
        frac += 0.1;
    };
    assert!(step > 750, "stopped at step {step}");
    std::fs::remove_file(out.join("particles_000000250.vtu")).unwrap();
    let r = dem(&[
        "resume",
        &out.join("checkpoint.ckpt").display().to_string(),
        "--quiet",
        "--threads",
        "1",
    ]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let files = check_pvd(&out, "particles.pvd");
    let mut expected = check_pvd(&reference, "particles.pvd");
    expected.retain(|f| f != "particles_000000250.vtu");
    assert_eq!(files, expected, "the PVD lists every other snapshot once");
    for f in &files {
        assert!(
            std::fs::read(reference.join(f)).unwrap() == std::fs::read(out.join(f)).unwrap(),
            "{f} differs"
        );
    }
    assert_eq!(summary(&reference)["state_hash"], summary(&out)["state_hash"]);
    let _ = std::fs::remove_dir_all(&dir);
}
