//! `dem` on several MPI processes (the `mpi` feature; `cargo test -p dem-cli --features mpi
//! --test mpi`, run by `.ci/run`): `mpirun -np N dem ept` spreads the tester's runs over the
//! ranks and gives the same flow function and the same stored runs, bit for bit, as one
//! process; a command that does not run distributed is refused on every rank, with exit code
//! 2 and no hang. Needs `mpirun` (Open MPI) on the path: without it these tests fail, they are
//! not skipped.
#![cfg(feature = "mpi")]
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

fn dem() -> &'static str {
    env!("CARGO_BIN_EXE_dem")
}

fn small() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/ept/small.toml")
}

/// `mpirun -np n` of `dem args…` (run as root and oversubscribed where the machine needs it;
/// one rayon thread per rank), killed after `limit`; returns (exit code, stderr).
fn mpirun(n: usize, args: &[&str], limit: Duration) -> (i32, String) {
    let mut c = Command::new("mpirun");
    c.args(["--oversubscribe", "--mca", "btl_vader_single_copy_mechanism", "none", "-np"])
        .arg(n.to_string())
        .arg(dem())
        .args(args)
        .env("OMPI_ALLOW_RUN_AS_ROOT", "1")
        .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
        .env("RAYON_NUM_THREADS", "1");
    let mut child = c
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("mpirun (Open MPI) must be installed for the MPI tests: apt-get install openmpi-bin");
    let t0 = Instant::now();
    loop {
        if let Some(_status) = child.try_wait().unwrap() {
            break;
        }
        if t0.elapsed() > limit {
            let _ = child.kill();
            panic!("mpirun -np {n} dem {args:?} did not finish within {limit:?} (a hang)");
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    let out = child.wait_with_output().unwrap();
    (out.status.code().unwrap_or(-1), String::from_utf8_lossy(&out.stderr).into_owned())
}

/// Every stored run of a sweep folder with its wall-clock time removed (the one value that
/// differs between two runs of the same job).
fn stored_runs(dir: &Path) -> Vec<(String, serde_json::Value)> {
    let mut v: Vec<(String, serde_json::Value)> = std::fs::read_dir(dir.join("runs"))
        .unwrap()
        .flatten()
        .map(|e| {
            let mut j: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(e.path()).unwrap()).unwrap();
            j["values"].as_object_mut().unwrap().remove("wall_seconds");
            (e.file_name().to_string_lossy().into_owned(), j)
        })
        .collect();
    v.sort_by(|a, b| a.0.cmp(&b.0));
    v
}

#[test]
fn ept_on_one_two_and_three_ranks_gives_the_same_bits() {
    let base = std::env::temp_dir().join(format!("dem_mpi_ept_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&base);
    let mut folders = Vec::new();
    for n in [1usize, 2, 3] {
        let out = base.join(format!("np{n}"));
        let (code, err) = mpirun(
            n,
            &["ept", small().to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"],
            Duration::from_secs(600),
        );
        assert_eq!(code, 0, "np {n}: {err}");
        folders.push(out);
    }
    let reference = std::fs::read_to_string(folders[0].join("flow_function.csv")).unwrap();
    let runs = stored_runs(&folders[0]);
    assert_eq!(runs.len(), 2, "two (σc, seed) runs");
    for (n, f) in [2, 3].iter().zip(&folders[1..]) {
        assert_eq!(
            std::fs::read_to_string(f.join("flow_function.csv")).unwrap(),
            reference,
            "flow function on {n} ranks"
        );
        assert_eq!(stored_runs(f), runs, "every stored run on {n} ranks, bit for bit");
        for p in ["flow_function.png", "summary.json", "material.toml"] {
            assert!(f.join(p).is_file(), "{n} ranks: rank 0 wrote {p}");
        }
    }
    // the same folder again on two ranks: every run is read back, nothing recomputed
    let (code, err) = mpirun(
        2,
        &["ept", small().to_str().unwrap(), "--out", folders[0].to_str().unwrap(), "--json"],
        Duration::from_secs(120),
    );
    assert_eq!(code, 0, "{err}");
    assert_eq!(std::fs::read_to_string(folders[0].join("flow_function.csv")).unwrap(), reference);
    let _ = std::fs::remove_dir_all(&base);
}

#[test]
fn a_command_that_is_not_distributed_is_refused_on_every_rank() {
    let scenario = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/pour.toml");
    let out = std::env::temp_dir().join(format!("dem_mpi_refused_{}", std::process::id()));
    let (code, err) = mpirun(
        2,
        &["run", scenario.to_str().unwrap(), "--out", out.to_str().unwrap()],
        Duration::from_secs(60),
    );
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("`dem run` runs on one process") && err.contains("2 ranks"), "{err}");
    assert!(!out.exists(), "nothing was written");
}
