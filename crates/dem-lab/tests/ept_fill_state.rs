//! The settled fill is carried into consolidation whole (issue "The powder tester's readings,
//! made trustworthy", item 2): the tester of a run is an exact copy of the fill's simulation
//! (same state hash: particles, velocities, contact history, walls), the cohesive fill of
//! examples/ept/small.toml meets a settle criterion, and in the first 1000 steps of
//! consolidation, before the platen touches the bed, the bed's mean displacement is below 1 %
//! of the mean particle radius (a rebuilt simulation re-settled by ~3 µm, 0.6 % of r̄, and its
//! fill porosity was measured before that).
#![allow(clippy::unwrap_used)]

use dem_lab::ept::fill::{mean_displacement, positions_by_id};
use dem_lab::ept::Stop;
use std::path::Path;

#[test]
fn the_fill_is_continued_not_rebuilt() {
    dem_contact::link();
    dem_geometry::link();
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/ept/small.toml");
    let m = dem_lab::EptMaterial::from_file(&path).unwrap();
    let f = dem_lab::ept::fill(&m, 1, &Stop::never()).unwrap();
    eprintln!(
        "fill: settled {} after {:.4} s ({} steps), E_kin ratio {:.2e}, displacement {:.2e} r̄ per check, porosity {:.4}",
        f.settled, f.time, f.steps, f.ke_ratio, f.displacement_ratio, f.porosity
    );
    assert!(f.settled, "the cohesive fill must meet a settle criterion");
    assert!(f.porosity > 0.35 && f.porosity < 0.8, "fill porosity {}", f.porosity);

    let copy = f.simulation(&m).unwrap();
    assert_eq!(copy.state_hash(), f.state_hash(), "the copy is the fill's state");
    assert_eq!(copy.step_count, f.steps);

    let mut sim = f.tester(&m).unwrap();
    let r_mean = sim.particles.radius.iter().sum::<f64>() / sim.particles.len() as f64;
    // the platen descends as in consolidation (strain rate × h₀); 1000 steps leave it short of
    // the bed (it starts 0.05 d̄ above the highest particle)
    let v_c = m.test.consolidation_strain_rate * f.height;
    {
        // wall 2 is the platen; a new motion law moves nothing, so no neighbour rebuild
        let mut w = sim.wall_dyn_mut(2).unwrap().keep_neighbours();
        let k = dem_geometry::control::kinematics_mut(&mut *w).unwrap();
        dem_geometry::control::set_motion(
            k,
            dem_geometry::Motion::Velocity {
                velocity: [0.0, 0.0, -v_c],
            },
        )
        .unwrap();
    }
    let before = positions_by_id(&sim.particles);
    sim.run(1000).unwrap();
    let platen = sim.wall_loads[2].force.norm();
    assert_eq!(platen, 0.0, "the platen has not touched the bed yet");
    let d = mean_displacement(&before, &sim.particles);
    eprintln!("mean displacement in 1000 steps: {d:.3e} m = {:.3e} r̄", d / r_mean);
    assert!(d < 0.01 * r_mean, "mean displacement {d:e} m ≥ 1 % of r̄ = {r_mean:e} m");
}
