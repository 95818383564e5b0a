//! A stopped sweep writes its finished runs and a later sweep into the same folder continues
//! it: stored runs are read back (not recomputed) and the flow function is byte-identical to
//! an uninterrupted sweep's; a complete folder is re-read with nothing recomputed; stored runs
//! of another material are not used.
#![allow(clippy::unwrap_used)]

use dem_lab::ept::{run_sweep, run_sweep_until, SweepState};
use std::path::PathBuf;
use std::sync::atomic::AtomicUsize;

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
snapshots = false
"#;

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("dem_ept_continue_{name}_{}", std::process::id()));
    std::fs::remove_dir_all(&d).ok();
    d
}

#[test]
fn stopped_sweeps_continue_to_the_uninterrupted_bits() {
    dem_contact::link();
    dem_geometry::link();
    let m = dem_lab::EptMaterial::from_str_named(MATERIAL, "m.toml").unwrap();

    let reference = tmp("reference");
    let full = run_sweep(&m, Some(&reference), None).unwrap();
    assert_eq!(full.state, SweepState::Complete);
    assert_eq!((full.runs.len(), full.reused), (2, 0));
    let want = std::fs::read(reference.join("flow_function.csv")).unwrap();

    // a signal before the start: nothing is computed, an empty flow function is written
    let out = tmp("stopped");
    let sig = AtomicUsize::new(15);
    let s = run_sweep_until(&m, Some(&out), None, Some(&sig)).unwrap();
    match &s.state {
        SweepState::Interrupted { signal, missing } => {
            assert_eq!(*signal, 15);
            assert_eq!(missing, &vec![(5e3, 1), (20e3, 1)]);
        }
        st => panic!("{st:?}"),
    }
    assert!(s.runs.is_empty());
    let csv = std::fs::read_to_string(out.join("flow_function.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1, "{csv}");
    let summary: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["state"], "interrupted");
    assert_eq!(summary["missing_runs"].as_array().unwrap().len(), 2);

    // one run finished earlier (copied from the reference): only the other is computed
    std::fs::create_dir_all(out.join("runs")).unwrap();
    std::fs::copy(reference.join("runs/sc1_seed1.json"), out.join("runs/sc1_seed1.json")).unwrap();
    std::fs::write(out.join("flow_function.csv.tmp"), "half a fi").unwrap();
    std::fs::write(out.join("notes.tmp"), "mine").unwrap();
    let s = run_sweep(&m, Some(&out), None).unwrap();
    assert_eq!((s.state.clone(), s.runs.len(), s.reused), (SweepState::Complete, 2, 1));
    assert_eq!(std::fs::read(out.join("flow_function.csv")).unwrap(), want);
    assert!(!out.join("flow_function.csv.tmp").exists(), "a stale temporary of ours is removed");
    assert!(out.join("notes.tmp").exists(), "a user's file is left alone");
    for (a, b) in s.runs.iter().zip(&full.runs) {
        assert_eq!(a.sigma_u.to_bits(), b.sigma_u.to_bits());
        assert_eq!(a.rows.len(), b.rows.len());
        for (x, y) in a.rows.iter().zip(&b.rows) {
            assert_eq!(
                (x.stage, x.time.to_bits(), x.sigma_v.to_bits()),
                (y.stage, y.time.to_bits(), y.sigma_v.to_bits())
            );
        }
    }
    assert_eq!(
        std::fs::read(out.join("run_sc20000_seed1.csv")).unwrap(),
        std::fs::read(reference.join("run_sc20000_seed1.csv")).unwrap()
    );

    // a complete folder: nothing recomputed, the same bytes
    let s = run_sweep(&m, Some(&out), None).unwrap();
    assert_eq!(s.reused, 2);
    assert_eq!(std::fs::read(out.join("flow_function.csv")).unwrap(), want);

    // another material (a different hold): the stored runs are not used
    let other = dem_lab::EptMaterial::from_str_named(&MATERIAL.replace("hold_time = 0.001", "hold_time = 0.0012"), "m2.toml").unwrap();
    let s = run_sweep(&other, Some(&out), None).unwrap();
    assert_eq!(s.reused, 0);
    // and a material differing only in the sweep lists shares them
    let more = dem_lab::EptMaterial::from_str_named(&MATERIAL.replace("[5.0e3, 20.0e3]", "[5.0e3, 20.0e3, 1.0e4]"), "m3.toml").unwrap();
    let s = run_sweep(&more, Some(&reference), None).unwrap();
    assert_eq!((s.runs.len(), s.reused), (3, 2));
    for d in [reference, out] {
        std::fs::remove_dir_all(d).ok();
    }
}
