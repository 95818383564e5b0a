//! The settled fill is carried into consolidation whole (issue "The powder tester's readings,
//! made trustworthy", item 2): the powder tester's stage program runs the fill and the
//! consolidation in one simulation (nothing is copied or rebuilt between them), the cohesive
//! fill of examples/ept/small.toml meets a settle criterion, and in the first 1000 steps of
//! consolidation, before the platen touches the bed, the bed's mean displacement is below 1 %
//! of the mean particle radius.
#![allow(clippy::unwrap_used)]

use dem_core::stage::measure::mean_displacement;
use dem_io::run::{Outcome, Runner};
use std::path::Path;
use std::sync::atomic::AtomicUsize;

fn by_id(p: &dem_core::Particles) -> Vec<(u64, dem_core::Vec3)> {
    let mut v: Vec<(u64, dem_core::Vec3)> = (0..p.len()).map(|k| (p.id[k], p.pos[k])).collect();
    v.sort_by_key(|e| e.0);
    v
}

#[test]
fn the_fill_is_continued_not_rebuilt() {
    dem_contact::link();
    dem_geometry::link();
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/ept/small.toml");
    let m = dem_lab::EptMaterial::from_file(&path).unwrap();
    let dir = std::env::temp_dir().join(format!("dem_ept_fill_state_{}", std::process::id()));
    std::fs::remove_dir_all(&dir).ok();
    dem_lab::ept::write_program(&m, 5e3, 1, &dir).unwrap();
    let prog = dir.join(dem_lab::ept::PROGRAM_FILE);
    let sc = dem_io::load(&prog).unwrap();
    let mut runner = Runner::new(sc, &prog, &dir).unwrap();
    let never = AtomicUsize::new(0);
    // the fill is tested for settling every 500 steps: step in blocks of 500 until the
    // consolidation stage has started
    while runner.state.stage == 0 {
        let s = runner.scenario.sim.step_count + 500;
        runner.stop_after(s);
        assert!(matches!(runner.run(&never, &mut |_| {}).unwrap(), Outcome::Interrupted { .. }));
    }
    let (name, end_step, end_time, why) = runner.state.finished[0].clone();
    eprintln!("{name}: ended at step {end_step} (t = {end_time:.4} s): {why}");
    assert!(!why.starts_with("time"), "the cohesive fill must meet a settle criterion: {why}");
    assert_eq!(runner.scenario.sim.step_count, end_step, "stopped at the end of the fill");
    let h0 = runner.state.readings["fill_height"];
    let p = &runner.scenario.sim.particles;
    let v_s: f64 = p.radius.iter().map(|r| 4.0 / 3.0 * std::f64::consts::PI * r * r * r).sum();
    let area = std::f64::consts::PI * 0.25 * m.test.die_diameter * m.test.die_diameter;
    let porosity = 1.0 - v_s / (area * h0);
    assert!(porosity > 0.35 && porosity < 0.8, "fill porosity {porosity}");

    let r_mean = p.radius.iter().sum::<f64>() / p.len() as f64;
    let before = by_id(p);
    let s = runner.scenario.sim.step_count + 1000;
    runner.stop_after(s);
    runner.run(&never, &mut |_| {}).unwrap();
    assert_eq!(runner.state.stage, 1, "still consolidating");
    let sim = &runner.scenario.sim;
    let platen = sim.wall_loads[2].force.norm();
    assert_eq!(platen, 0.0, "the platen has not touched the bed yet");
    let d = mean_displacement(&before, &sim.particles);
    eprintln!(
        "fill porosity {porosity:.4}; mean displacement in 1000 steps: {d:.3e} m = {:.3e} r̄",
        d / r_mean
    );
    assert!(d < 0.01 * r_mean, "mean displacement {d:e} m ≥ 1 % of r̄ = {r_mean:e} m");
    drop(runner);
    std::fs::remove_dir_all(&dir).ok();
}
