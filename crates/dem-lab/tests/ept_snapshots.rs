//! The snapshot folders of `dem ept` (issue 21): each run's folder is named like its CSV, by σc
//! in Pa (`run_sc5000_seed1/` beside `run_sc5000_seed1.csv`), and holds `particles.pvd` and
//! `walls.pvd` listing its stage snapshots, in stage order, each an existing file at the
//! increasing simulated time stored in it (the runner's snapshots at the start and at every
//! stage end of the run's program), so ParaView opens the run as a time series (read back with
//! the real VTK reader where Python's `vtk` is installed). Snapshots change no
//! result (`flow_function.csv` is byte-identical without them); a continued sweep keeps the
//! folders of its stored runs, removes its own stale temporaries there and leaves a user's
//! files alone; a recomputed run's folder shows only that run. Two stresses that round to the
//! same run name are refused.
#![allow(clippy::unwrap_used)]

use dem_lab::ept::{run_sweep, SweepState};
use std::path::{Path, PathBuf};
use std::process::Command;

const MATERIAL: &str = r#"[particles]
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

# a frictionless, non-adhesive die (as the shipped materials): an adhesive die dragging the
# outer particles down as it slides off would crush this 40-sphere sample
[die_law]
type = "hertz_mindlin"
restitution = 0.5
friction = 0.0

[test]
die_diameter = 0.005
consolidation_stresses = [5.0e3, 20.0e3]
seeds = [1]
fill_solid_fraction = 0.2
consolidation_strain_rate = 20.0
unconfined_strain_rate = 20.0
die_speed = 0.8
hold_time = 0.001
relax_time = 0.0005
dt = 5e-6
max_settle_time = 0.02
snapshots = true
"#;

/// The stages of the powder tester's program (fill, consolidation, hold, hold_end, unloading,
/// die_removal, relax, unconfined).
const STAGES: usize = 8;

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("dem_ept_snapshots_{name}_{}", std::process::id()));
    std::fs::remove_dir_all(&d).ok();
    d
}

fn material(text: &str) -> dem_lab::EptMaterial {
    dem_contact::link();
    dem_geometry::link();
    dem_lab::EptMaterial::from_str_named(text, "m.toml").unwrap()
}

/// `(timestep, file)` of every `DataSet` of a PVD written by dem-io, in file order.
fn pvd(path: &Path) -> Vec<(f64, String)> {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert!(text.trim_end().ends_with("</VTKFile>"), "{}", path.display());
    let attr = |l: &str, k: &str| l.split(&format!("{k}=\"")).nth(1).unwrap().split('"').next().unwrap().to_string();
    text.lines()
        .filter(|l| l.contains("<DataSet "))
        .map(|l| (attr(l, "timestep").parse().unwrap(), attr(l, "file")))
        .collect()
}

/// Checks both PVDs of the run folder `dir`: every stage, in order, existing, at the time in
/// the file, increasing. Returns the particle PVD's entries.
fn check_run_folder(dir: &Path) -> Vec<(f64, String)> {
    let mut first = Vec::new();
    for kind in ["particles", "walls"] {
        let entries = pvd(&dir.join(format!("{kind}.pvd")));
        let names: Vec<String> = entries.iter().map(|e| e.1.clone()).collect();
        // the runner's snapshots: the start and the end of each of the program's stages
        assert_eq!(names.len(), 1 + STAGES, "{}: {kind}.pvd: {names:?}", dir.display());
        assert!(
            names.iter().all(|n| n.starts_with(&format!("{kind}_")) && n.ends_with(".vtu")),
            "{names:?}"
        );
        for (t, f) in &entries {
            let p = dir.join(f);
            assert!(p.is_file(), "{} is listed but missing", p.display());
            let stored = dem_io::vtu::read_vtu_time(&p).unwrap();
            assert_eq!(
                t.to_bits(),
                stored.to_bits(),
                "{}: PVD time {t:e} s, file time {stored:e} s",
                p.display()
            );
        }
        for w in entries.windows(2) {
            assert!(w[1].0 > w[0].0, "{}: times {} then {} s", dir.display(), w[0].0, w[1].0);
        }
        assert!(entries[0].0 == 0.0 && entries[1].0 > 0.0, "the start, then the end of the fill");
        if kind == "particles" {
            first = entries;
        } else {
            let tp: Vec<u64> = first.iter().map(|e| e.0.to_bits()).collect();
            let tw: Vec<u64> = entries.iter().map(|e| e.0.to_bits()).collect();
            assert_eq!(tp, tw, "particles and walls of a stage share its time");
        }
    }
    first
}

/// The run folders and run CSVs of a sweep folder, by name.
fn run_entries(out: &Path) -> (Vec<String>, Vec<String>) {
    let (mut dirs, mut csvs) = (Vec::new(), Vec::new());
    for e in std::fs::read_dir(out).unwrap().flatten() {
        let n = e.file_name().to_string_lossy().to_string();
        if e.path().is_dir() && n.starts_with("run_") {
            dirs.push(n);
        } else if let Some(stem) = n.strip_prefix("run_").and_then(|r| r.strip_suffix(".csv")) {
            csvs.push(format!("run_{stem}"));
        }
    }
    dirs.sort();
    csvs.sort();
    (dirs, csvs)
}

/// VTK reads the run folder's PVDs: the same datasets at the same times (skipped, with a
/// message, where Python's `vtk` is not installed).
fn vtk_reads(dir: &Path, entries: &[(f64, String)]) {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../dem-io/tests/read_vtk.py");
    let res = match Command::new("python3").arg(&script).arg(dir).output() {
        Ok(r) => r,
        Err(e) => return eprintln!("skipping the VTK read-back: cannot start python3: {e}"),
    };
    let stdout = String::from_utf8_lossy(&res.stdout).to_string();
    if stdout.starts_with("MISSING-VTK") {
        return eprintln!("skipping the VTK read-back: the Python `vtk` package is not installed");
    }
    assert!(res.status.success(), "VTK: {stdout}\n{}", String::from_utf8_lossy(&res.stderr));
    let mut lines = stdout.lines();
    assert_eq!(lines.next().unwrap(), format!("PVD particles {}", entries.len()));
    let files: Vec<(String, f64, usize)> = stdout
        .lines()
        .filter(|l| l.starts_with("FILE "))
        .map(|l| {
            let w: Vec<&str> = l.split_whitespace().collect();
            (w[1].to_string(), w[2].parse().unwrap(), w[3].parse().unwrap())
        })
        .collect();
    assert_eq!(files.len(), entries.len());
    for ((f, t, n), (te, fe)) in files.iter().zip(entries) {
        assert_eq!((f, t.to_bits()), (fe, te.to_bits()));
        assert_eq!(*n, 40, "{f}: every particle");
    }
    let walls = stdout.lines().filter(|l| l.starts_with("WALLS ")).count();
    assert_eq!(walls, entries.len(), "walls.pvd read too");
}

#[test]
fn run_folders_are_named_by_stress_and_open_as_time_series() {
    let m = material(MATERIAL);
    let out = tmp("out");
    let full = run_sweep(&m, Some(&out), None).unwrap();
    assert_eq!(full.state, SweepState::Complete);
    let (dirs, csvs) = run_entries(&out);
    assert_eq!(dirs, ["run_sc20000_seed1", "run_sc5000_seed1"], "folders named by σc in Pa");
    assert_eq!(dirs, csvs, "each run's folder and CSV share its name");
    let mut listed = Vec::new();
    for d in &dirs {
        listed.push(check_run_folder(&out.join(d)));
    }
    vtk_reads(&out.join("run_sc5000_seed1"), &listed[1]);

    // snapshots change no result
    let plain = tmp("plain");
    run_sweep(
        &material(&MATERIAL.replace("snapshots = true", "snapshots = false")),
        Some(&plain),
        None,
    )
    .unwrap();
    let want = std::fs::read(plain.join("flow_function.csv")).unwrap();
    assert_eq!(std::fs::read(out.join("flow_function.csv")).unwrap(), want);
    for d in run_entries(&plain).0 {
        let n = pvd(&plain.join(&d).join("particles.pvd")).len();
        assert_eq!(n, 2, "{d}: with snapshots = false only the first and the last snapshot");
    }

    // a continued sweep: the stored runs' folders are kept, stale temporaries of ours removed,
    // a user's file left alone
    let run = out.join("run_sc5000_seed1");
    std::fs::write(run.join("particles_000000100.vtu.tmp"), "half a fi").unwrap();
    std::fs::write(run.join("particles.pvd.tmp"), "<?xml").unwrap();
    std::fs::write(run.join("notes.txt"), "mine").unwrap();
    let pvd_before = std::fs::read(run.join("particles.pvd")).unwrap();
    let s = run_sweep(&m, Some(&out), None).unwrap();
    assert_eq!(s.reused, 2);
    assert!(!run.join("particles_000000100.vtu.tmp").exists() && !run.join("particles.pvd.tmp").exists());
    assert!(run.join("notes.txt").exists(), "a user's file is left alone");
    assert_eq!(std::fs::read(run.join("particles.pvd")).unwrap(), pvd_before);
    assert_eq!(std::fs::read(out.join("flow_function.csv")).unwrap(), want);

    // a run whose stored result was removed: read back from its finished folder
    std::fs::remove_file(out.join("runs/sc0_seed1.json")).unwrap();
    let s = run_sweep(&m, Some(&out), None).unwrap();
    assert_eq!(s.reused, 1);
    assert!(run.join("notes.txt").exists());
    assert_eq!(check_run_folder(&run), listed[1], "the recomputed run has the same snapshot times");
    assert_eq!(std::fs::read(out.join("flow_function.csv")).unwrap(), want);
    for d in [out, plain] {
        std::fs::remove_dir_all(d).ok();
    }
}

#[test]
fn stresses_with_the_same_run_name_are_refused() {
    // 1001.5 Pa and 1002.5 Pa (1 Pa apart) both round to 1002 Pa
    assert_eq!(dem_lab::ept::output::run_name(1001.5, 1), dem_lab::ept::output::run_name(1002.5, 1));
    let m = material(&MATERIAL.replace("[5.0e3, 20.0e3]", "[1001.5, 1002.5]"));
    let out = tmp("clash");
    let e = format!("{:#}", run_sweep(&m, Some(&out), None).unwrap_err());
    assert!(
        e.contains("consolidation_stresses[1]") && e.contains("run_sc1002_seed1.csv") && e.contains("whole pascals"),
        "{e}"
    );
    assert!(
        !out.exists() || std::fs::read_dir(&out).unwrap().next().is_none(),
        "nothing written"
    );
}
