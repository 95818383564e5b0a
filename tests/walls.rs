//! Walls and loading for virtual testers: triangle meshes against the analytic plane, servo
//! platens holding a target stress on a settled bed, and die compaction through the builder.
#![allow(clippy::unwrap_used)]

use dem::contact::HertzMindlinConfig;
use dem::core::wall::WallConfig;
use dem::core::{Domain, Material, Simulation, SimulationBuilder, Vec3, Wall};
use dem::geometry::insertion::{push_spheres, InsertionConfig, PourConfig, Pourer, Region, SizeDistribution};
use dem::geometry::mesh::{write_stl, MeshConfig};
use dem::geometry::{CylinderSide, CylinderWall, Motion, PlaneWall, PlatenWall, ServoConfig, WallSeries};

/// Hertz-Mindlin with the total tangential history: the servo-hold figures below were set with
/// it (with the rescaled default the periodic-bed hold fluctuates by 9.6 % instead of 0.9 %; see
/// `dem_contact::tangential`).
fn hertz(friction: f64) -> Box<HertzMindlinConfig> {
    Box::new(HertzMindlinConfig {
        restitution: 0.3,
        friction,
        rolling: Default::default(),
        tangential_history: dem::contact::TangentialHistory::Total,
    })
}

/// A square [-a, a]² at z = 0 made of `n × n` cells, each split into two triangles along
/// alternating diagonals (so vertices are shared by 4 or 8 triangles).
fn square_mesh(a: f64, n: usize) -> Vec<[Vec3; 3]> {
    let h = 2.0 * a / n as f64;
    let p = |i: usize, j: usize| Vec3::new(-a + i as f64 * h, -a + j as f64 * h, 0.0);
    let mut t = Vec::new();
    for i in 0..n {
        for j in 0..n {
            let (p00, p10, p01, p11) = (p(i, j), p(i + 1, j), p(i, j + 1), p(i + 1, j + 1));
            if (i + j) % 2 == 0 {
                t.push([p00, p10, p11]);
                t.push([p00, p11, p01]);
            } else {
                t.push([p00, p10, p01]);
                t.push([p10, p11, p01]);
            }
        }
    }
    t
}

/// One sphere and one wall, no gravity; returns the simulation.
fn one_sphere(wall: Box<dyn Wall>, r: f64) -> Simulation {
    let mut b = SimulationBuilder::new(Domain::new(Vec3::new(-0.05, -0.05, -0.01), Vec3::new(0.05, 0.05, 0.02), [false; 3]));
    let g = b.material(Material::new("grain", 2500.0, 1e8, 0.3));
    b.material(Material::new("steel", 7800.0, 2e11, 0.3));
    b.interaction("grain", "steel", hertz(0.0));
    b.interaction("grain", "grain", hertz(0.0));
    b.particles_mut().push_sphere(1, Vec3::new(0.0, 0.0, r), r, 2500.0, g);
    b.wall(wall).skin(1e-3);
    b.build().unwrap()
}

/// Normal force on the sphere centred at `x` (N).
fn force_at(sim: &mut Simulation, x: Vec3) -> f64 {
    sim.particles.pos[0] = x;
    sim.particles.vel[0] = Vec3::zeros();
    sim.particles.omega[0] = Vec3::zeros();
    sim.rebuild().unwrap();
    sim.compute_forces().unwrap();
    sim.particles.force[0].z
}

#[test]
fn sphere_on_triangulated_plane_matches_analytic_plane() {
    dem::link();
    let dir = std::env::temp_dir().join(format!("dem_walls_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let stl = dir.join("square.stl");
    write_stl(stl.to_str().unwrap(), &square_mesh(0.04, 8)).unwrap();
    // through the scenario config (typetag) as the loader would
    let cfg: Box<dyn WallConfig> = serde_json::from_str(&format!(
        r#"{{"type": "mesh", "material": "steel", "file": {:?}}}"#,
        stl.to_str().unwrap()
    ))
    .unwrap();
    let mesh = cfg.build(1).unwrap();
    let r = 1e-3;
    let mut sm = one_sphere(mesh, r);
    let mut sp = one_sphere(Box::new(PlaneWall::new(Vec3::zeros(), Vec3::z(), Vec3::zeros(), 1).unwrap()), r);
    let z = r - 1e-5; // overlap 10 µm
                      // path 1 along x at fixed y (crosses cell edges and diagonals); path 2 along the diagonal
                      // x = y through shared vertices (8 triangles meet at every other vertex)
    let mut paths: Vec<Vec<Vec3>> = Vec::new();
    paths.push((0..=600).map(|k| Vec3::new(-0.03 + 1e-4 * k as f64, 0.00137, z)).collect());
    paths.push(
        (0..=600)
            .map(|k| {
                let s = -0.03 + 1e-4 * k as f64;
                Vec3::new(s, s, z)
            })
            .collect(),
    );
    // a few points within 1e-9 m of a vertex and of an edge
    let v = 0.01f32 as f64;
    paths.push(vec![
        Vec3::new(v - 1e-9, v - 1e-9, z),
        Vec3::new(v, v, z),
        Vec3::new(v + 1e-9, v + 1e-9, z),
        Vec3::new(v + 1e-9, 0.003, z),
        Vec3::new(v - 1e-9, 0.003, z),
    ]);
    let f0 = force_at(&mut sp, Vec3::new(0.0, 0.0, z));
    let expect = 4.0 / 3.0 * (1e8 / (1.0 - 0.09)) * r.sqrt() * 1e-5f64.powf(1.5) / (1.0 + 1e8 * (1.0 - 0.09) / (2e11 * (1.0 - 0.09)));
    assert!((f0 - expect).abs() / expect < 1e-9, "plane force {f0} vs Hertz {expect}");
    let mut worst: f64 = 0.0;
    let mut jump: f64 = 0.0;
    for path in &paths {
        let mut prev: Option<f64> = None;
        for x in path {
            let fm = force_at(&mut sm, *x);
            let fp = force_at(&mut sp, *x);
            worst = worst.max((fm - fp).abs() / fp);
            if let Some(q) = prev {
                jump = jump.max((fm - q).abs() / fp);
            }
            prev = Some(fm);
        }
    }
    println!("mesh vs plane: max relative difference {worst:.2e}, max relative jump along the paths {jump:.2e}");
    assert!(worst < 1e-9, "mesh force differs from the plane force by {worst:e} (relative)");
    assert!(
        jump < 1e-9,
        "normal force jumps by {jump:e} (relative) along a path over edges and vertices"
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn ascii_stl_and_convex_ridge_are_continuous() {
    dem::link();
    // a roof: two faces meeting at the ridge x = 0, z = 0.01, slopes ±0.5, as ASCII STL
    let dir = std::env::temp_dir().join(format!("dem_walls_ascii_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("roof.stl");
    let v = |x: f64, y: f64| format!("vertex {x} {y} {}", 0.01 - 0.5 * x.abs());
    let tri = |a: String, b: String, c: String| format!("facet normal 0 0 0\nouter loop\n{a}\n{b}\n{c}\nendloop\nendfacet\n");
    let mut s = String::from("solid roof\n");
    s += &tri(v(-0.02, -0.02), v(0.0, -0.02), v(0.0, 0.02));
    s += &tri(v(-0.02, -0.02), v(0.0, 0.02), v(-0.02, 0.02));
    s += &tri(v(0.0, -0.02), v(0.02, -0.02), v(0.02, 0.02));
    s += &tri(v(0.0, -0.02), v(0.02, 0.02), v(0.0, 0.02));
    s += "endsolid roof\n";
    std::fs::write(&path, s).unwrap();
    let cfg = MeshConfig {
        material: "steel".into(),
        name: None,
        file: path.to_str().unwrap().into(),
        scale: 1.0,
        translate: [0.0; 3],
        motion: Motion::Fixed,
        remove_at: None,
    };
    let w = cfg.build(1).unwrap();
    // distance over the ridge: face distance on either side, edge distance in the wedge between
    let q = w.query(&Vec3::new(0.0, 0.0, 0.011));
    assert!((q.distance - 0.001).abs() < 1e-9 && (q.normal - Vec3::z()).norm() < 1e-6, "{q:?}");
    let n_face = Vec3::new(-0.5, 0.0, 1.0).normalize();
    let x = Vec3::new(-0.005, 0.003, 0.01 - 0.0025) + n_face * 0.001;
    let q = w.query(&x);
    assert!((q.distance - 0.001).abs() < 1e-8 && (q.normal - n_face).norm() < 1e-6, "{q:?}");
    let r = 1e-3;
    let mut sim = one_sphere(w, r);
    // roll over the ridge at constant height: the distance is 1-Lipschitz, so the force may
    // change by at most 1.5 F/δ per unit of path; a double-counted or missed contact would
    // jump by the order of F
    let h = 0.01 + r - 2e-5;
    let f_top = force_at(&mut sim, Vec3::new(0.0, 0.0, h));
    // the STL stores f32: the ridge lies at 0.01f32, not 0.01
    let delta = r - (h - 0.01f32 as f64);
    let hertz = 4.0 / 3.0 * (1.0 / (0.91 / 1e8 + 0.91 / 2e11)) * r.sqrt() * delta.powf(1.5);
    assert!((f_top - hertz).abs() / hertz < 1e-9, "edge contact {f_top} vs Hertz {hertz}");
    let (fl, fr) = (
        force_at(&mut sim, Vec3::new(-1e-10, 0.0, h)),
        force_at(&mut sim, Vec3::new(1e-10, 0.0, h)),
    );
    let mut prev = force_at(&mut sim, Vec3::new(-1e-4, 0.0, h));
    let mut max_step: f64 = 0.0;
    for k in 1..=400 {
        let f = force_at(&mut sim, Vec3::new(-1e-4 + 5e-7 * k as f64, 0.0, h));
        max_step = max_step.max((f - prev).abs());
        prev = f;
    }
    let bound = 1.5 * f_top / 2e-5 * 5e-7;
    println!("ridge: F = {f_top:.5e} N (Hertz {hertz:.5e}), left/right limits differ by {:.2e} (relative), largest change per 0.5 µm {max_step:.3e} N (Lipschitz bound {bound:.3e})", (fl - fr).abs() / f_top);
    assert!((fl - fr).abs() / f_top < 1e-4, "force jumps at the ridge: {fl} vs {fr}");
    assert!(max_step <= bound, "force changes by {max_step} N per 0.5 µm, more than {bound}");
    std::fs::remove_dir_all(&dir).ok();
}

/// Materials and laws shared by the bed tests: grain (E = 100 MPa) and rigid steel walls.
fn bed_builder(domain: Domain) -> (SimulationBuilder, u16, u16) {
    let mut b = SimulationBuilder::new(domain);
    let g = b.material(Material::new("grain", 2500.0, 1e8, 0.3));
    let s = b.material(Material::new("steel", 7800.0, f64::INFINITY, 0.3));
    b.interaction("grain", "grain", hertz(0.3));
    b.interaction("grain", "steel", hertz(0.3));
    b.gravity(Vec3::new(0.0, 0.0, -9.81));
    (b, g, s)
}

/// Servo settings for a bed of area `area` (m²): time constant about 5 ms for K/A ≈ 2e8 Pa/m.
fn servo(target: f64, area: f64) -> Motion {
    Motion::Servo(ServoConfig {
        direction: [0.0, 0.0, -1.0],
        target_force: None,
        target_stress: Some(target),
        area: Some(area),
        gain: 1e-6,
        integral_time: Some(0.02),
        max_velocity: Some(0.05),
        skin_fraction: 0.1,
        start: 0.0,
    })
}

/// Runs the simulation for `t_run` (s), recording wall `wall`'s stress every 10 steps; returns
/// (mean, max |deviation|) over the last third of the run.
fn hold(sim: &mut Simulation, wall: usize, area: f64, target: f64, t_run: f64) -> (f64, f64, WallSeries) {
    let mut ser = WallSeries::new(wall, -Vec3::z(), area).unwrap();
    let t0 = sim.time;
    let n = (t_run / sim.dt).ceil() as u64;
    for k in 0..n {
        sim.step().unwrap();
        if k % 10 == 0 {
            ser.record(sim).unwrap();
        }
    }
    let (mean, dev) = ser.stress_stats(t0 + t_run * 2.0 / 3.0, target).unwrap();
    (mean, dev, ser)
}

/// Replaces wall `k` by a servo platen just above the bed.
fn top_platen(sim: &mut Simulation, k: usize, make: impl Fn(f64) -> Box<dyn Wall>) {
    let p = &sim.particles;
    let top = (0..p.len()).map(|i| p.pos[i].z + p.radius[i]).fold(f64::NEG_INFINITY, f64::max);
    let mut w = make(top + 5e-5);
    w.prepare(sim.skin, sim.dt);
    sim.walls[k] = w;
    sim.force_rebuild = true;
}

#[test]
fn servo_platen_holds_target_stress_on_periodic_bed() {
    dem::link();
    let l = 0.01;
    let domain = Domain::new(Vec3::new(0.0, 0.0, -0.002), Vec3::new(l, l, 0.05), [true, true, false]);
    let (mut b, g, s) = bed_builder(domain);
    let ins = InsertionConfig {
        region: Region::Box {
            lo: [0.0, 0.0, 0.0],
            hi: [l, l, 0.045],
        },
        distribution: SizeDistribution::Uniform { min: 0.9e-3, max: 1.1e-3 },
        count: Some(300),
        mass: None,
        density: 2500.0,
        seed: 3,
        max_attempts: 10_000,
    };
    let spheres = ins.insert(&[]).unwrap();
    push_spheres(b.particles_mut(), &spheres, 0, 2500.0, g, Vec3::zeros());
    b.wall(Box::new(PlaneWall::new(Vec3::zeros(), Vec3::z(), Vec3::zeros(), s).unwrap()));
    // the platen rests far above during settling
    b.wall(Box::new(
        PlaneWall::new(Vec3::new(0.0, 0.0, 0.049), -Vec3::z(), Vec3::zeros(), s).unwrap(),
    ));
    let mut sim = b.build().unwrap();
    sim.run((0.15 / sim.dt) as u64).unwrap();
    let area = l * l;
    let target = 5e3;
    top_platen(&mut sim, 1, |z| {
        Box::new(
            PlaneWall::new(Vec3::new(0.0, 0.0, z), -Vec3::z(), Vec3::zeros(), s)
                .unwrap()
                .with_motion(servo(target, area), None)
                .unwrap(),
        )
    });
    let (mean, dev, ser) = hold(&mut sim, 1, area, target, 0.3);
    let floor = dem::geometry::normal_stress(&sim.wall_loads[0], &Vec3::z(), area);
    println!(
        "periodic bed: target {target} Pa, mean {mean:.2} Pa ({:+.3} %), max deviation {:.2} % over the last third; floor {floor:.1} Pa; samples {}",
        100.0 * (mean - target) / target,
        100.0 * dev / target,
        ser.time.len()
    );
    assert!((mean - target).abs() / target < 0.01, "mean stress {mean} vs target {target}");
    assert!(
        dev / target < 0.05,
        "stress deviates by {:.2} % while holding",
        100.0 * dev / target
    );
    // the floor carries the platen stress plus the bed weight
    let weight: f64 = sim.particles.mass.iter().sum::<f64>() * 9.81 / area;
    assert!(
        (floor - target - weight).abs() / (target + weight) < 0.05,
        "floor {floor} vs {}",
        target + weight
    );
}

#[test]
fn die_compaction_reaches_target_stress() {
    dem::link();
    let (rd, h) = (6e-3, 0.04);
    let domain = Domain::new(Vec3::new(-0.008, -0.008, -0.002), Vec3::new(0.008, 0.008, 0.045), [false; 3]);
    let (mut b, g, s) = bed_builder(domain);
    b.wall(Box::new(
        CylinderWall::new(Vec3::zeros(), Vec3::z(), rd, h, CylinderSide::Inside, s).unwrap(),
    ));
    b.wall(Box::new(PlaneWall::new(Vec3::zeros(), Vec3::z(), Vec3::zeros(), s).unwrap()));
    b.wall(Box::new(
        PlatenWall::disc(Vec3::new(0.0, 0.0, 0.044), -Vec3::z(), rd - 1e-5, s).unwrap(),
    ));
    b.skin(2e-4).dt(4e-6);
    let mut sim = b.build().unwrap();
    // pour 250 particles into the die from a zone near its top at 5000 per second
    let mut pourer = Pourer::new(PourConfig {
        region: Region::Cylinder {
            centre: [0.0, 0.0, 0.02],
            axis: [0.0, 0.0, 1.0],
            radius: rd,
            height: 0.018,
        },
        distribution: SizeDistribution::Uniform { min: 0.8e-3, max: 1.0e-3 },
        rate: 5000.0,
        count: 250,
        start: 0.0,
        density: 2500.0,
        velocity: [0.0, 0.0, -0.2],
        seed: 11,
        max_attempts: 200,
    })
    .unwrap();
    while !pourer.finished() {
        pourer.pour(&mut sim, g).unwrap();
        sim.run(250).unwrap();
        assert!(sim.time < 0.3, "pouring did not finish: {} placed", pourer.placed());
    }
    sim.run((0.12 / sim.dt) as u64).unwrap();
    assert_eq!(sim.particles.len(), 250);
    assert!(
        sim.particles.pos.iter().all(|x| x.z > 0.0 && x.x.hypot(x.y) < rd),
        "a particle left the die"
    );
    let area = std::f64::consts::PI * rd * rd;
    let target = 1e4;
    top_platen(&mut sim, 2, |z| {
        Box::new(
            PlatenWall::disc(Vec3::new(0.0, 0.0, z), -Vec3::z(), rd - 1e-5, s)
                .unwrap()
                .with_motion(servo(target, area), None)
                .unwrap(),
        )
    });
    let (mean, dev, _) = hold(&mut sim, 2, area, target, 0.3);
    let side = sim.wall_loads[0].force;
    println!(
        "die: target {target} Pa, mean {mean:.2} Pa ({:+.3} %), max deviation {:.2} %; die axial friction force {:.4} N",
        100.0 * (mean - target) / target,
        100.0 * dev / target,
        side.z
    );
    assert!((mean - target).abs() / target < 0.01, "mean stress {mean} vs target {target}");
    assert!(dev / target < 0.05, "stress deviates by {:.2} %", 100.0 * dev / target);
}
