//! Kill tests of `dem ept` (issue 13, must-show 4): SIGTERM and SIGKILL at 10 reproducible
//! random points each of a sweep on a tiny material (40 spheres, two σc, one seed, short
//! stages; under a second). After every kill:
//!
//! - no file in the output folder is broken or half-written (temporaries aside): CSVs have
//!   whole rows, JSON parses, PNGs end with their IEND chunk, VTUs with `</VTKFile>`;
//! - after SIGTERM the exit code is 143 with "continue with:" and `summary.json` says
//!   `"interrupted"`, and every flow-function point written is one of the uninterrupted
//!   sweep's (or the sweep had finished: exit 0);
//! - running the same command again finishes (exit 0), leaves no temporary, and its
//!   `flow_function.csv` is byte-identical to an uninterrupted sweep's.
#![allow(clippy::unwrap_used)]

use std::os::unix::process::ExitStatusExt;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

#[path = "support/tiny_ept.rs"]
mod tiny_ept;
use tiny_ept::MATERIAL;

const KILLS: usize = 10;

fn dem() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_dem"));
    c.env_remove("RUST_LOG").stdin(Stdio::null());
    c
}

fn ept(material: &Path, out: &Path, threads: usize) -> Command {
    let mut c = dem();
    c.arg("ept")
        .arg(material)
        .arg("--out")
        .arg(out)
        .args(["--threads", &threads.to_string(), "--quiet"]);
    c
}

/// xorshift64*: reproducible kill points.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
    }
}

fn files(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let Ok(rd) = std::fs::read_dir(dir) else {
        return out;
    };
    for e in rd.flatten() {
        let p = e.path();
        if p.is_dir() {
            out.extend(files(&p));
        } else {
            out.push(p);
        }
    }
    out.sort();
    out
}

fn is_tmp(p: &Path) -> bool {
    let n = p.file_name().unwrap().to_string_lossy();
    n.ends_with(".tmp") || n.ends_with(".tmp.png")
}

/// Every file of `dir` that is not a temporary is complete.
fn check_whole(dir: &Path, what: &str, material: &str) {
    for p in files(dir).iter().filter(|p| !is_tmp(p)) {
        let bytes = std::fs::read(p).unwrap();
        let name = p.file_name().unwrap().to_string_lossy().to_string();
        let ctx = format!("{what}: {}", p.display());
        if name.ends_with(".csv") {
            let text = String::from_utf8(bytes).expect(&ctx);
            assert!(text.ends_with('\n'), "{ctx}: no final newline");
            // the `dem cg` dumps start with `# time`, `# domain` comment lines
            let mut lines = text.lines().skip_while(|l| l.starts_with('#'));
            let cols = lines.next().expect(&ctx).split(',').count();
            for l in lines {
                assert_eq!(l.split(',').count(), cols, "{ctx}: row `{l}`");
            }
        } else if name.ends_with(".json") {
            let v: serde_json::Value = serde_json::from_slice(&bytes).expect(&ctx);
            assert!(v.is_object(), "{ctx}");
        } else if name.ends_with(".png") {
            assert!(bytes.starts_with(b"\x89PNG"), "{ctx}: not a PNG");
            assert!(
                bytes.len() > 12 && &bytes[bytes.len() - 8..bytes.len() - 4] == b"IEND",
                "{ctx}: truncated PNG"
            );
        } else if name.ends_with(".vtu") {
            let text = String::from_utf8_lossy(&bytes);
            assert!(text.trim_end().ends_with("</VTKFile>"), "{ctx}: truncated VTU");
        } else if name.ends_with(".pvd") {
            let text = String::from_utf8(bytes).expect(&ctx);
            assert!(text.trim_end().ends_with("</VTKFile>"), "{ctx}: truncated PVD");
            for f in text.split("file=\"").skip(1).filter_map(|r| r.split('"').next()) {
                assert!(p.with_file_name(f).is_file(), "{ctx}: lists the missing {f}");
            }
        } else if name == "material.toml" {
            assert_eq!(String::from_utf8(bytes).unwrap(), material, "{ctx}");
        } else if name.ends_with(".toml") {
            // a run's program and the runner's copy of it
            let text = String::from_utf8(bytes).expect(&ctx);
            assert!(text.contains("[[stage]]"), "{ctx}: not a stage program");
        } else if name == "checkpoint.ckpt" {
            dem_io::checkpoint::read(p).unwrap_or_else(|e| panic!("{ctx}: {e:#}"));
        } else if name == "dem.lock" {
            // the lock of a killed runner (its pid); the next run takes it over
        } else {
            panic!("{ctx}: unexpected file");
        }
    }
}

fn run_killed(material: &Path, out: &Path, delay: Duration, term: bool) -> (std::process::ExitStatus, String) {
    let mut child = ept(material, out, 1).stderr(Stdio::piped()).stdout(Stdio::null()).spawn().unwrap();
    std::thread::sleep(delay);
    if term {
        let ok = Command::new("kill").args(["-TERM", &child.id().to_string()]).status().unwrap();
        assert!(ok.success());
    } else {
        child.kill().unwrap();
    }
    let o = child.wait_with_output().unwrap();
    (o.status, String::from_utf8_lossy(&o.stderr).to_string())
}

#[test]
fn sigterm_and_sigkill_never_break_a_file_and_continuing_gives_the_same_flow_function() {
    let root = std::env::temp_dir().join(format!("dem_ept_kill_{}", std::process::id()));
    std::fs::remove_dir_all(&root).ok();
    std::fs::create_dir_all(&root).unwrap();
    let material = root.join("tiny.toml");
    std::fs::write(&material, MATERIAL).unwrap();

    // the uninterrupted sweep (two threads: the results do not depend on them)
    let t0 = Instant::now();
    let reference = root.join("reference");
    let o = ept(&material, &reference, 2).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let span = t0.elapsed().as_secs_f64();
    let want = std::fs::read(reference.join("flow_function.csv")).unwrap();
    assert_eq!(String::from_utf8_lossy(&want).lines().count(), 3);
    check_whole(&reference, "reference", MATERIAL);

    let mut rng = Rng(0x5eed_2026);
    let mut interrupted = 0;
    for (k, term) in (0..2 * KILLS).map(|k| (k, k < KILLS)) {
        // kill points spread over the first 80 % of the sweep's duration, so that start-up
        // jitter cannot push most of them past its end
        let delay = Duration::from_secs_f64(0.8 * span * rng.next());
        let out = root.join(format!("kill{k}"));
        let what = format!("{} #{k} at {:.3} s", if term { "SIGTERM" } else { "SIGKILL" }, delay.as_secs_f64());
        let (status, stderr) = run_killed(&material, &out, delay, term);
        if term {
            match status.code() {
                Some(143) => {
                    interrupted += 1;
                    assert!(stderr.contains("continue with: dem ept"), "{what}: {stderr}");
                    let s: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
                    assert_eq!(s["state"], "interrupted", "{what}");
                    let got = std::fs::read_to_string(out.join("flow_function.csv")).unwrap();
                    let full = String::from_utf8_lossy(&want).to_string();
                    for l in got.lines() {
                        assert!(full.lines().any(|w| w == l), "{what}: point `{l}` is not the uninterrupted one");
                    }
                }
                Some(0) => {}
                // before the handler was installed (the first milliseconds)
                None => assert_eq!(status.signal(), Some(15), "{what}: {stderr}"),
                Some(c) => panic!("{what}: exit code {c}: {stderr}"),
            }
        } else {
            assert!(status.code().is_none() || status.success(), "{what}: {status:?}: {stderr}");
        }
        check_whole(&out, &what, MATERIAL);
        // continue
        let o = ept(&material, &out, 1).output().unwrap();
        assert!(
            o.status.success(),
            "{what}: continuation failed: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        check_whole(&out, &format!("{what}, continued"), MATERIAL);
        let left: Vec<_> = files(&out).into_iter().filter(|p| is_tmp(p)).collect();
        assert!(left.is_empty(), "{what}: temporaries left after the continuation: {left:?}");
        assert_eq!(
            std::fs::read(out.join("flow_function.csv")).unwrap(),
            want,
            "{what}: the continued flow function differs from the uninterrupted one"
        );
        std::fs::remove_dir_all(&out).ok();
    }
    assert!(
        interrupted >= KILLS / 2,
        "only {interrupted} of {KILLS} SIGTERMs interrupted the sweep"
    );
    std::fs::remove_dir_all(&root).ok();
}

/// SIGTERM inside a long stage (a fill that never meets its criterion, `settle_ke = 0`, with
/// 4e6 steps allowed) is honoured within a second or two, not at the stage's end.
#[test]
fn sigterm_inside_a_long_fill_is_honoured_promptly() {
    let root = std::env::temp_dir().join(format!("dem_ept_kill_long_{}", std::process::id()));
    std::fs::remove_dir_all(&root).ok();
    std::fs::create_dir_all(&root).unwrap();
    let material = root.join("long.toml");
    let text = MATERIAL
        .replace("max_settle_time = 0.02", "max_settle_time = 20.0\nsettle_ke = 0.0")
        .replace("snapshots = true", "snapshots = false");
    std::fs::write(&material, &text).unwrap();
    let out = root.join("out");
    let mut child = ept(&material, &out, 1)
        .stderr(Stdio::piped())
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(1500));
    let sent = Instant::now();
    assert!(Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap()
        .success());
    let mut waited = 0;
    while child.try_wait().unwrap().is_none() {
        waited += 1;
        assert!(waited < 200, "no exit 20 s after SIGTERM");
        std::thread::sleep(Duration::from_millis(100));
    }
    let took = sent.elapsed().as_secs_f64();
    let o = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(143), "{stderr}");
    assert!(took < 5.0, "{took:.2} s from SIGTERM to exit");
    assert!(
        stderr.contains("0 of 2 runs finished") && stderr.contains("continue with: dem ept"),
        "{stderr}"
    );
    assert_eq!(std::fs::read_to_string(out.join("flow_function.csv")).unwrap().lines().count(), 1);
    let s: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["state"], "interrupted");
    assert_eq!(s["signal"], 15);
    check_whole(&out, "long fill", &text);
    std::fs::remove_dir_all(&root).ok();
}
