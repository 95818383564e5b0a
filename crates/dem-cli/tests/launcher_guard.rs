//! A `dem` built without the `mpi` feature but started as one of several processes (an MPI
//! launcher's environment) refuses to run, with the reason and exit code 2, instead of running
//! the whole job once per process into the same files.
#![cfg(not(feature = "mpi"))]
#![allow(clippy::unwrap_used)]

use std::process::Command;

#[test]
fn several_launched_copies_without_mpi_are_refused() {
    for var in ["OMPI_COMM_WORLD_SIZE", "PMI_SIZE"] {
        let out = Command::new(env!("CARGO_BIN_EXE_dem"))
            .args(["models"])
            .env(var, "2")
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{var}: {err}");
        assert!(err.contains("built without MPI") && err.contains("--features mpi"), "{var}: {err}");
        assert!(out.stdout.is_empty(), "{var}: nothing run");
    }
    // one launched process is an ordinary run
    let out = Command::new(env!("CARGO_BIN_EXE_dem"))
        .args(["models"])
        .env("OMPI_COMM_WORLD_SIZE", "1")
        .output()
        .unwrap();
    assert!(out.status.success());
}
