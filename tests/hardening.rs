//! The core's guards: blow-ups stop the step with the particle named, lost particles follow
//! the policy, radii grown between steps are seen by the next rebuild, and the set-up force
//! pass leaves contact history alone.
#![allow(clippy::unwrap_used)]

use dem::contact::HertzMindlinConfig;
use dem::core::{BlowUp, BlowUpKind, Domain, LostParticles, LostPolicy, Material, Simulation, SimulationBuilder, Vec3};

fn hertz() -> Box<HertzMindlinConfig> {
    Box::new(HertzMindlinConfig {
        restitution: 0.5,
        friction: 0.5,
        rolling: Default::default(),
        tangential_history: Default::default(),
    })
}

/// A 4 × 4 × 2 lattice of spheres of radius 1 mm just touching, in a 1 cm box.
fn builder(periodic: [bool; 3]) -> SimulationBuilder {
    let mut b = SimulationBuilder::new(Domain::new(Vec3::zeros(), Vec3::new(0.01, 0.01, 0.01), periodic));
    let g = b.material(Material::new("glass", 2500.0, 1e7, 0.3));
    b.interaction("glass", "glass", hertz());
    let mut id = 1;
    for i in 0..4 {
        for j in 0..4 {
            for k in 0..2 {
                let x = Vec3::new(1.5e-3 + 2e-3 * i as f64, 1.5e-3 + 2e-3 * j as f64, 1.5e-3 + 2e-3 * k as f64);
                b.particles_mut().push_sphere(id, x, 1e-3, 2500.0, g);
                id += 1;
            }
        }
    }
    b.skin(1e-4);
    b
}

fn blow_up(sim: &mut Simulation, steps: u64) -> BlowUp {
    let e = sim.run(steps).unwrap_err();
    e.downcast_ref::<BlowUp>()
        .cloned()
        .unwrap_or_else(|| panic!("not a blow-up: {e:#}"))
}

#[test]
fn a_runaway_particle_stops_the_step_with_its_id() {
    dem::link();
    let mut sim = builder([false; 3]).build().unwrap();
    let k = sim.particles.find(7).unwrap();
    sim.particles.vel[k] = Vec3::new(1e4, 0.0, 0.0);
    let b = blow_up(&mut sim, 10);
    assert_eq!(b.id, 7);
    assert_eq!(b.kind, BlowUpKind::Displacement);
    assert_eq!(b.step, 1);
    let msg = b.to_string();
    assert!(msg.contains("particle id 7") && msg.contains("initial velocities"), "{msg}");
    // nothing non-finite was produced
    assert!(sim.particles.pos.iter().all(|x| x.iter().all(|c| c.is_finite())));
}

#[test]
fn a_forced_time_step_far_above_the_limit_is_caught_and_explained() {
    dem::link();
    let mut b = builder([false; 3]);
    b.gravity(Vec3::new(0.0, 0.0, -9.81));
    let probe = builder([false; 3]).build().unwrap();
    let (limit, _) = probe.stability_limit();
    b.dt(20.0 * limit).force_dt(true);
    let mut sim = b.build().unwrap();
    // squeeze the lattice so contacts are loaded
    for k in 0..sim.particles.len() {
        let up = sim.particles.pos[k].z < 2e-3;
        sim.particles.vel[k] = Vec3::new(0.0, 0.0, if up { 0.01 } else { -0.01 });
    }
    let e = sim.run(200_000).unwrap_err();
    let b = e.downcast_ref::<BlowUp>().unwrap_or_else(|| panic!("{e:#}"));
    let msg = b.to_string();
    assert!(msg.contains("stability limit") && msg.contains("× the stability limit"), "{msg}");
    assert!(sim.step_count < 200_000);
}

#[test]
fn absurd_gravity_is_caught_at_the_first_step() {
    dem::link();
    let mut b = builder([false; 3]);
    b.gravity(Vec3::new(0.0, 0.0, -1e308));
    let mut sim = b.build().unwrap();
    let b = blow_up(&mut sim, 3);
    assert_eq!(b.step, 1);
    assert_eq!(b.count, 32, "every particle fails");
    assert_eq!(b.id, 1, "the first id is named");
    assert!(b.to_string().contains("gravity"), "{b}");
}

#[test]
fn a_huge_coordinate_in_a_periodic_box_does_not_hang() {
    dem::link();
    let mut sim = builder([true, true, false]).build().unwrap();
    sim.particles.vel[0] = Vec3::new(1e300, 0.0, 0.0);
    let t = std::time::Instant::now();
    let b = blow_up(&mut sim, 2);
    assert!(t.elapsed().as_secs_f64() < 5.0);
    assert_eq!(b.kind, BlowUpKind::Displacement);
}

#[test]
fn lost_particles_follow_the_policy() {
    dem::link();
    for policy in [LostPolicy::Warn, LostPolicy::Remove, LostPolicy::Stop] {
        let mut sim = builder([false; 3]).build().unwrap();
        sim.set_lost_policy(policy);
        for id in [3u64, 9] {
            let k = sim.particles.find(id).unwrap();
            sim.particles.pos[k].z = 0.02; // above the box
        }
        let r = sim.rebuild();
        match policy {
            LostPolicy::Warn => {
                r.unwrap();
                assert_eq!(sim.particles.len(), 32);
                assert_eq!(sim.particles_outside().len(), 2);
            }
            LostPolicy::Remove => {
                r.unwrap();
                assert_eq!(sim.particles.len(), 30);
                assert!(sim.particles.find(3).is_none() && sim.particles.find(9).is_none());
                sim.run(20).unwrap();
            }
            LostPolicy::Stop => {
                let e = r.unwrap_err();
                let l = e.downcast_ref::<LostParticles>().unwrap();
                assert_eq!((l.count, l.ids.clone()), (2, vec![3, 9]));
            }
        }
    }
}

#[test]
fn grown_radii_are_seen_at_the_next_rebuild() {
    dem::link();
    // two spheres 3 mm apart with radius 1 mm: no pair within the skin
    let mut b = SimulationBuilder::new(Domain::new(Vec3::zeros(), Vec3::new(0.02, 0.02, 0.02), [false; 3]));
    let g = b.material(Material::new("glass", 2500.0, 1e7, 0.3));
    b.interaction("glass", "glass", hertz());
    b.particles_mut().push_sphere(1, Vec3::new(0.005, 0.01, 0.01), 1e-3, 2500.0, g);
    b.particles_mut().push_sphere(2, Vec3::new(0.009, 0.01, 0.01), 1e-3, 2500.0, g);
    b.skin(1e-5);
    let mut sim = b.build().unwrap();
    assert_eq!(sim.n_pairs(), 0);
    for r in sim.particles.radius.iter_mut() {
        *r = 2.1e-3; // now overlapping by 0.2 mm
    }
    sim.rebuild().unwrap();
    sim.compute_forces().unwrap();
    assert_eq!(sim.n_pairs(), 1);
    assert!(sim.particles.force[0].x < 0.0, "sphere 1 pushed away from sphere 2");
}

#[test]
fn the_set_up_force_pass_leaves_history_alone() {
    dem::link();
    let mut b = builder([false; 3]);
    // an overlapping, sliding pair at the start: its tangential spring must not be advanced
    // by the build, only by steps
    let mut sim = {
        b.particles_mut().vel[0] = Vec3::new(0.0, 0.3, 0.0);
        b.particles_mut().pos[1].z -= 1e-5;
        b.build().unwrap()
    };
    let hist0: Vec<f64> = sim.laws[0].pairs.hist.clone();
    assert!(hist0.iter().all(|&h| h == 0.0), "build advanced the history: {hist0:?}");
    sim.refresh_forces().unwrap();
    assert_eq!(sim.laws[0].pairs.hist, hist0);
    sim.step().unwrap();
    assert!(sim.laws[0].pairs.hist.iter().any(|&h| h != 0.0), "a step advances it");
}

#[test]
fn typed_wall_handles_give_guarded_access() {
    use dem::core::Wall;
    use dem::geometry::PlaneWall;
    dem::link();
    let mut b = builder([false; 3]);
    let floor = b.add_wall(PlaneWall::new(Vec3::zeros(), Vec3::z(), Vec3::zeros(), 0).unwrap());
    let mut sim = b.build().unwrap();
    sim.run(2).unwrap();
    assert!(!sim.force_rebuild);
    assert_eq!(sim.wall(floor).unwrap().type_name(), "plane");
    {
        // teleport the floor up by 0.7 mm (the bottom layer sits 0.5 mm above it): the guard schedules a rebuild when dropped
        let mut w = sim.wall_mut(floor).unwrap();
        w.kin.offset.z += 7e-4;
    }
    assert!(sim.force_rebuild);
    sim.step().unwrap();
    assert!(
        sim.wall_load(floor).force.z < 0.0,
        "the bottom layer now presses on the raised floor"
    );
    // a handle of another type is refused with the wall's type named
    let wrong: dem::core::WallId<dem::geometry::CylinderWall> = other_type(floor);
    let e = sim.wall_mut(wrong).err().unwrap().to_string();
    assert!(e.contains("is a `plane`"), "{e}");
    assert!(sim.set_dt(1.0, false).is_err());
    let dt = sim.dt;
    sim.set_dt(0.5 * dt, false).unwrap();
}

/// A handle of another type with the same index (what a caller mixing up simulations gets).
fn other_type<A, B>(id: dem::core::WallId<A>) -> dem::core::WallId<B> {
    dem::core::handle::wall_id_at(id.index())
}
