//! The bonded concrete test as a stage program run by the one runner (issue 14, must-show 2,
//! the concrete part): the compression program that `dem_lab::concrete` writes for a small
//! packed cylinder is run by `dem run`; a second `dem run` of it, stopped by SIGTERM
//! mid-loading and continued with `dem resume`, ends with the same bits (state hash,
//! `series.csv`, `events.csv`) and the same readings (UCS, moduli, broken bonds); and the lab's
//! own run of the program (`run_compression`) gives those bits too.
#![allow(clippy::unwrap_used)]

use dem_lab::concrete::{self, Params, Test, TestOutcome};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::atomic::AtomicUsize;
use std::time::{Duration, Instant};

fn dem() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_dem"));
    c.env_remove("RUST_LOG").stdin(Stdio::null());
    c
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("dem_concrete_program_{name}_{}", std::process::id()));
    std::fs::remove_dir_all(&d).ok();
    d
}

fn json(p: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))).unwrap()
}

fn rows(dir: &Path) -> usize {
    std::fs::read_to_string(dir.join("series.csv")).map_or(0, |t| t.lines().count())
}

#[test]
fn a_stopped_compression_resumes_to_the_same_bits() {
    let base = tmp("base");
    let params = Params {
        speed: 0.1,
        stop_fraction: 0.7,
        max_strain: 0.01,
        sample_every: 50,
        ..Params::default()
    };
    let (p, _) = concrete::pack_cylinder(0.012, 0.04, &params, 3).unwrap();
    let (mu, _) = concrete::choose_multiplier(&p, &params, concrete::TARGET_Z).unwrap();
    let programs = base.join("program");
    let prog = concrete::write_program(&p, &params, mu, Test::Compression, &programs).unwrap();
    let scenario = programs.join("program.toml");

    // uninterrupted
    let a = base.join("a");
    let st = dem()
        .arg("run")
        .arg(&scenario)
        .arg("--out")
        .arg(&a)
        .arg("--quiet")
        .status()
        .unwrap();
    assert!(st.success());
    let ca = concrete::reading::read_compression(&prog, mu, &a).unwrap();
    let total = rows(&a);
    assert!(
        ca.ucs > 1e6 && ca.i_peak + 1 < ca.samples.len(),
        "UCS {} Pa, peak sample {}",
        ca.ucs,
        ca.i_peak
    );

    // SIGTERM once a third of the rows are written, then `dem resume`
    let b = base.join("b");
    let mut child = dem()
        .arg("run")
        .arg(&scenario)
        .arg("--out")
        .arg(&b)
        .arg("--quiet")
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    while rows(&b) < total / 3 {
        assert!(t0.elapsed() < Duration::from_secs(300), "the run never reached a third of its rows");
        assert!(child.try_wait().unwrap().is_none(), "the run ended before it could be stopped");
        std::thread::sleep(Duration::from_millis(2));
    }
    let pid = child.id().to_string();
    assert!(Command::new("kill").args(["-TERM", &pid]).status().unwrap().success());
    let res = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&res.stderr).to_string();
    assert_eq!(res.status.code(), Some(143), "{stderr}");
    let sb = json(&b.join("summary.json"));
    assert_eq!(sb["interrupted"], true);
    let stopped_at = sb["steps"].as_u64().unwrap();
    let out = dem().arg("resume").arg(&b).arg("--quiet").output().unwrap();
    assert!(out.status.success(), "dem resume: {}", String::from_utf8_lossy(&out.stderr));
    let cb = concrete::reading::read_compression(&prog, mu, &b).unwrap();
    let (ja, jb) = (json(&a.join("summary.json")), json(&b.join("summary.json")));
    assert_eq!(ja["state_hash"], jb["state_hash"]);
    for f in ["series.csv", "events.csv"] {
        assert_eq!(std::fs::read(a.join(f)).unwrap(), std::fs::read(b.join(f)).unwrap(), "{f}");
    }
    assert_eq!(ca.ucs.to_bits(), cb.ucs.to_bits());
    assert_eq!(ca.e_gauge.to_bits(), cb.e_gauge.to_bits());
    assert_eq!(ca.samples, cb.samples);
    assert_eq!(ca.broken_end, cb.broken_end);

    // the lab's own run of the program: the same bits as `dem run`
    let c = base.join("lab");
    let cc = match concrete::run_compression(&p, &params, mu, &c, &AtomicUsize::new(0), &mut |_| {}).unwrap() {
        TestOutcome::Done(c) => c,
        TestOutcome::Stopped { .. } => panic!("not stopped"),
    };
    assert_eq!(json(&c.join("summary.json"))["state_hash"], ja["state_hash"]);
    assert_eq!(cc.samples, ca.samples);
    eprintln!(
        "{} spheres, {} bonds: UCS {:.4} MPa, E_gauge {:.2} GPa, broken {:?}; stopped at step {stopped_at} of {}, resumed: same bits ({})",
        prog.n,
        prog.n_bonds,
        ca.ucs / 1e6,
        ca.e_gauge / 1e9,
        ca.broken_end,
        ja["steps"],
        ja["state_hash"]
    );
    std::fs::remove_dir_all(&base).ok();
}
