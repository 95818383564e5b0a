//! The blade test as a scenario file (issue 14): `examples/blade/blade.toml` is the stage
//! program of the Rust driver (`dem_lab::blade::run` with `BladeTest::small`), and the scenario
//! runner on that file — what `dem run examples/blade/blade.toml` does — gives the driver's
//! bits: the same state hash and the same drag, work and held stress to the last bit.
//!
//! * the shipped example is the driver's program (scenario and particle file byte-equal to
//!   what `dem_lab::blade::program` writes; regenerate with `cargo run --release -p dem-lab
//!   --example blade -- --small --write-scenario examples/blade`);
//! * every measured stage ended on its condition, not on its time bound;
//! * at constant speed the steady work is the mean drag times the travel (2 %).
#![allow(clippy::unwrap_used)]

use dem::io::run::{Outcome, Progress, Runner};
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicUsize;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn run_scenario(out: &Path) -> serde_json::Value {
    let file = root().join("examples/blade/blade.toml");
    let sc = dem::io::load(&file).unwrap_or_else(|e| panic!("{e}"));
    let mut r = Runner::new(sc, &file, out).unwrap();
    let stop = AtomicUsize::new(0);
    let mut progress = |_: &Progress<'_>| {};
    assert!(matches!(r.run(&stop, &mut progress).unwrap(), Outcome::Finished(_)));
    serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap()
}

#[test]
fn blade_scenario_gives_the_rust_drivers_bits() {
    dem::link();
    let tmp = std::env::temp_dir().join(format!("dem-blade-scenario-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&tmp);
    let m = dem_lab::EptMaterial::from_file(&root().join("examples/ept/material.toml")).unwrap();
    let t = dem_lab::blade::BladeTest::small(root().join("examples/blade/blade.stl"));

    // the example is the driver's program
    let written = tmp.join("written");
    dem_lab::blade::write_program(&m, &t, &written).unwrap();
    for f in ["blade.toml", "blade_particles.csv", "blade.stl"] {
        let a = std::fs::read(written.join(f)).unwrap();
        let b = std::fs::read(root().join("examples/blade").join(f)).unwrap();
        assert!(
            a == b,
            "examples/blade/{f} is not the program of BladeTest::small; regenerate it (see the module docs)"
        );
    }

    // `dem run examples/blade/blade.toml`
    let s = run_scenario(&tmp.join("scenario"));
    let stages = s["stages"].as_array().unwrap();
    let reason = |name: &str| {
        stages.iter().find(|x| x["name"] == name).unwrap()["reason"]
            .as_str()
            .unwrap()
            .to_string()
    };
    assert!(reason("consolidation").contains("stress ≥ 5000 Pa"), "{}", reason("consolidation"));
    assert!(reason("unloading").contains("stress ≤ 0 Pa"), "{}", reason("unloading"));
    assert!(reason("cut_entry").contains("travel"), "{}", reason("cut_entry"));
    assert!(reason("cut_steady").contains("travel"), "{}", reason("cut_steady"));
    let rd = &s["readings"];
    let get = |k: &str| rd[k].as_f64().unwrap_or_else(|| panic!("reading {k} missing"));

    // the Rust driver
    let r = dem_lab::blade::run(&m, &t, Some(&tmp.join("driver")), false).unwrap();
    eprintln!(
        "driver: drag {} ± {} N, work {} J (steady {} J), σc held {} Pa, hash {}",
        r.drag_mean, r.drag_std, r.work_total, r.work_steady, r.sigma_c_reached, r.state_hash
    );
    assert_eq!(s["state_hash"].as_str().unwrap(), r.state_hash, "state hashes differ");
    assert_eq!(s["steps"].as_u64().unwrap(), r.steps);
    assert_eq!((-get("blade_fx_mean")).to_bits(), r.drag_mean.to_bits(), "drag");
    assert_eq!(get("blade_fx_std").to_bits(), r.drag_std.to_bits(), "drag std");
    assert_eq!(get("steady_power_integral").to_bits(), r.work_steady.to_bits(), "steady work");
    let work_total = get("entry_power_integral") + get("steady_power_integral");
    assert_eq!(work_total.to_bits(), r.work_total.to_bits(), "work");
    assert_eq!(get("hold_mean").to_bits(), r.sigma_c_reached.to_bits(), "held stress");

    assert!((r.sigma_c_reached - 5.0e3).abs() < 150.0, "σc held {} Pa", r.sigma_c_reached);
    assert!(r.drag_mean > 0.0 && r.work_total > r.work_steady && r.work_steady > 0.0);
    // constant speed: the steady work is the mean drag times the 4 mm travel
    let ratio = r.work_steady / (r.drag_mean * 0.004);
    assert!((ratio - 1.0).abs() < 0.02, "W / (D̄ Δx) = {ratio}");
    std::fs::remove_dir_all(&tmp).ok();
}
