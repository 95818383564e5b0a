//! Stage programs run by the scenario runner (issue 14): `examples/die_program.toml` settles a
//! bed, servo-consolidates it, holds, unloads, removes the die and crushes the sample, every
//! step written as `on_start`/`until`/`on_end` entries. Checks that each stage ends for the
//! reason its program gives, with the numbers the conditions promise; that the readings are
//! recorded; and that a run stopped after a stage change (in the middle of the program, with
//! a servo and a removed wall in force) and resumed ends with the same bits as one that ran
//! through.
#![allow(clippy::unwrap_used)]

use dem::io::run::{Outcome, Progress, Runner};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

fn example() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/die_program.toml")
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("dem-stage-program-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// Runs the example into `out`; with `stop_in = Some(stage)` the run is stopped (as by a
/// signal) at the first progress report inside that stage.
fn run(out: &Path, stop_in: Option<&str>) -> Outcome {
    let sc = dem::io::load(&example()).unwrap_or_else(|e| panic!("{e}"));
    let mut r = Runner::new(sc, &example(), out).unwrap();
    let stop = AtomicUsize::new(0);
    let mut progress = |p: &Progress<'_>| {
        if Some(p.stage) == stop_in {
            stop.store(15, Ordering::SeqCst);
        }
    };
    r.run(&stop, &mut progress).unwrap()
}

fn summary(out: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap()
}

#[test]
fn die_program_runs_its_stages_and_resumes_to_the_same_bits() {
    dem::link();
    let full = tmp("full");
    assert!(matches!(run(&full, None), Outcome::Finished(_)));
    let s = summary(&full);
    let stages = s["stages"].as_array().unwrap();
    let names: Vec<&str> = stages.iter().map(|x| x["name"].as_str().unwrap()).collect();
    assert_eq!(names, ["settle", "consolidate", "hold", "unload", "unconfined"]);
    let reason = |k: usize| stages[k]["reason"].as_str().unwrap().to_string();
    assert!(reason(0).starts_with("time = 0.06 s"), "{}", reason(0));
    // the servo reached its target before the stage's time bound
    assert!(reason(1).contains("stress ≥ 2000 Pa"), "{}", reason(1));
    assert!(reason(3).contains("stress ≤ 50 Pa"), "{}", reason(3));
    assert!(reason(4).contains("below 0.8 × its peak"), "{}", reason(4));
    // the readings: the servo held 2 kPa within 10 % at the end of the hold stage
    let rd = &s["readings"];
    let sigma = rd["consolidation_stress"].as_f64().unwrap();
    assert!((sigma - 2.0e3).abs() < 200.0, "consolidation stress {sigma} Pa");
    let top = rd["bed_top"].as_f64().unwrap();
    assert!(top > 0.001 && top < 0.012, "bed top {top} m");
    assert!(rd["end_stress"].as_f64().unwrap().is_finite());
    // the monitors: the servo held 2 kPa on average over the hold stage, and the platen did
    // positive work on the sample while crushing it
    let mean = rd["hold_stress_mean"].as_f64().unwrap();
    let (lo, hi) = (rd["hold_stress_min"].as_f64().unwrap(), rd["hold_stress_max"].as_f64().unwrap());
    // (the PI servo overshoots to about 3 kPa when the platen meets the bed, then settles:
    // the mean is about 2.4 kPa at this gain)
    assert!((mean - 2.0e3).abs() < 600.0, "mean stress in the hold {mean} Pa");
    assert!(lo <= mean && mean <= hi && rd["hold_stress_std"].as_f64().unwrap() < 0.5 * mean);
    let hold_time = stages[2]["end_time"].as_f64().unwrap() - stages[1]["end_time"].as_f64().unwrap();
    let integral = rd["hold_stress_integral"].as_f64().unwrap();
    assert!(
        (integral / hold_time / mean - 1.0).abs() < 1e-3,
        "∫σ dt / T = {} vs mean {mean}",
        integral / hold_time
    );
    let work = rd["crush_power_integral"].as_f64().unwrap();
    println!("hold: σ̄ = {mean:.1} Pa ({lo:.1} to {hi:.1}); crush work {work:e} J");
    assert!(work > 0.0, "work done by the platen {work} J");
    // the die was removed: no force on it after the unconfined stage began
    let series = std::fs::read_to_string(full.join("series.csv")).unwrap();
    let t_unconf = stages[3]["end_time"].as_f64().unwrap();
    let after: Vec<f64> = series
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|x| x.parse::<f64>().unwrap()).collect::<Vec<_>>())
        .filter(|r| r[1] > t_unconf + 1e-9)
        .map(|r| r[5].abs() + r[6].abs() + r[7].abs())
        .collect();
    assert!(after.iter().all(|f| *f == 0.0), "force on the removed die: {after:?}");
    // the platen's servo target (N) is in series.csv while the servo is in force: 2 kPa over
    // the platen's area, and 0 before the consolidation and after the hold
    let header: Vec<&str> = series.lines().next().unwrap().split(',').collect();
    let platen = 2; // die, base, platen
    let col = header.iter().position(|h| *h == format!("wall{platen}_target")).unwrap();
    let rows: Vec<Vec<f64>> = series
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|x| x.parse::<f64>().unwrap()).collect())
        .collect();
    let area = std::f64::consts::PI * 0.00399f64.powi(2);
    let (t0, t_hold_end) = (stages[0]["end_time"].as_f64().unwrap(), stages[2]["end_time"].as_f64().unwrap());
    for r in &rows {
        let (t, target) = (r[1], r[col]);
        if t > t0 + 1e-9 && t < t_hold_end - 1e-9 {
            assert!((target - 2.0e3 * area).abs() < 1e-9 * area * 2e3, "t = {t}: target {target} N");
        } else if t < t0 - 1e-9 {
            assert_eq!(target, 0.0, "t = {t}: no servo yet");
        }
    }
    assert!(rows.iter().any(|r| r[col] > 0.0) && rows.iter().any(|r| r[col] == 0.0));

    // stopped in the hold stage (servo in force), resumed: the same bits
    let cut = tmp("cut");
    let o = run(&cut, Some("hold"));
    let Outcome::Interrupted { checkpoint, .. } = o else {
        panic!("the run was not interrupted: {o:?}")
    };
    let ck = dem::io::checkpoint::read(&checkpoint).unwrap();
    assert_eq!(ck.run.stage, 2, "stopped in the hold stage");
    let mut r = Runner::resume(ck, &cut).unwrap();
    let o = r.run(&AtomicUsize::new(0), &mut |_: &Progress<'_>| {}).unwrap();
    assert!(matches!(o, Outcome::Finished(_)));
    let c = summary(&cut);
    assert_eq!(c["state_hash"], s["state_hash"]);
    assert_eq!(c["stages"], s["stages"]);
    assert_eq!(c["readings"], s["readings"]);
    assert_eq!(std::fs::read(cut.join("series.csv")).unwrap(), series.as_bytes());
    let _ = std::fs::remove_dir_all(&full);
    let _ = std::fs::remove_dir_all(&cut);
}
