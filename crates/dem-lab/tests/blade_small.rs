//! A blade through a small consolidated EEPA bed (dem_lab::blade, `BladeTest::small`: 500
//! spheres, σc = 5 kPa, blade 3 mm deep at 0.1 m/s).
//!
//! * the blade force equals the integral of the coarse-grained interaction-force density over
//!   the blade: Σ t V_cell of the blade's contacts (t = force per volume the wall exerts on the
//!   material) equals D = −F_blade to 1e-9 relative, in every snapshot;
//! * the servo holds σc within 3 %;
//! * drag and work are finite and positive in the cutting direction (+x), and the work over the
//!   steady window equals mean drag × travel within 2 % (constant speed);
//! * the time-averaged horizontal stress σxx ahead of the blade (0 < ξ < 3 mm, tip < z <
//!   surface) is compressive (positive);
//! * the outputs are written;
//! * a run stopped by the signal flag part-way and called again continues from its checkpoint
//!   to the bits of the uninterrupted run.
#![allow(clippy::unwrap_used)]

use std::path::Path;

#[test]
fn small_blade_cut() {
    dem_contact::link();
    dem_geometry::link();
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let m = dem_lab::EptMaterial::from_file(&root.join("examples/ept/material.toml")).unwrap();
    let t = dem_lab::blade::BladeTest::small(root.join("examples/blade/blade.stl"));
    let out = std::env::temp_dir().join(format!("dem_blade_small_{}", std::process::id()));
    let r = dem_lab::blade::run(&m, &t, Some(&out), false).unwrap();

    let sc_err = (r.sigma_c_reached - t.sigma_c).abs() / t.sigma_c;
    assert!(sc_err < 0.03, "σc reached {} Pa ({:.2} %)", r.sigma_c_reached, 100.0 * sc_err);

    assert!(r.cg_checks.len() >= 4, "{} CG snapshots", r.cg_checks.len());
    for c in &r.cg_checks {
        assert_eq!(c.contacts_outside, 0, "x_front = {}: blade contacts near the grid edge", c.x_front);
        assert!(c.drag[0] > 0.0, "x_front = {}: drag {:?}", c.x_front, c.drag);
        assert!(
            c.rel_error < 1e-9,
            "x_front = {}: Σ t V = {:?} vs D = {:?} (rel. {:.2e})",
            c.x_front,
            c.integrated_t,
            c.drag,
            c.rel_error
        );
    }

    assert!(r.drag_mean.is_finite() && r.drag_mean > 0.0, "mean drag {}", r.drag_mean);
    assert!(r.drag_std.is_finite());
    assert!(r.work_total.is_finite() && r.work_total > 0.0, "work {}", r.work_total);
    assert!(r.work_steady > 0.0 && r.work_steady < r.work_total);
    let travel = t.blade_stop - t.steady_from;
    let ratio = r.work_steady / (r.drag_mean * travel);
    assert!((ratio - 1.0).abs() < 0.02, "W / (D̄ Δx) = {ratio}");

    let f = r.fields.as_ref().unwrap();
    let (mut s, mut n) = (0.0, 0);
    for c in 0..f.len() {
        let x = f.grid.centre(c);
        if x.x > 0.0 && x.x < 3e-3 && x.z > r.blade_tip_z && x.z < r.bed_height {
            s += f.stress(c)[(0, 0)];
            n += 1;
        }
    }
    assert!(n > 10);
    let sxx = s / n as f64;
    assert!(sxx > 0.0, "σxx ahead of the blade {sxx} Pa");

    for name in [
        "force.csv",
        "force.png",
        "blade_fields.vti",
        "blade_fields.csv",
        "stress_map.png",
        "summary.json",
    ] {
        assert!(out.join(name).is_file(), "{name} missing");
    }
    // stopped by a signal part-way (the flag a SIGTERM handler sets) and called again: the run
    // continues from its checkpoint and ends with the bits of the uninterrupted run
    let cut = std::env::temp_dir().join(format!("dem_blade_small_cut_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&cut);
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicUsize::new(0));
    let flag = std::sync::Arc::clone(&stop);
    let killer = std::thread::spawn(move || {
        std::thread::sleep(std::time::Duration::from_secs_f64(0.4 * r.wall_seconds.max(1.0)));
        flag.store(15, std::sync::atomic::Ordering::SeqCst);
    });
    let first = dem_lab::blade::run_until(&m, &t, Some(&cut), false, &stop).unwrap();
    killer.join().unwrap();
    assert!(first.is_none(), "the run finished before the stop flag was set");
    let ck = cut.join(dem_lab::blade::driver::RUN_DIR).join("checkpoint.ckpt");
    assert!(ck.is_file(), "no checkpoint after the stop");
    let resumed = dem_lab::blade::run(&m, &t, Some(&cut), false).unwrap();
    assert_eq!(resumed.state_hash, r.state_hash, "resumed run differs");
    assert_eq!(resumed.drag_mean.to_bits(), r.drag_mean.to_bits());
    assert_eq!(resumed.work_total.to_bits(), r.work_total.to_bits());
    std::fs::remove_dir_all(&cut).ok();
    std::fs::remove_dir_all(&out).ok();
}
