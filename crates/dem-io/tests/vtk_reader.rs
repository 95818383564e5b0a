//! The VTU and PVD files are read back with the real VTK reader (Python `vtk`), and what VTK
//! sees is compared, bit for bit, with the simulation.
#![allow(clippy::unwrap_used, clippy::type_complexity)]

use dem_io::run::{Outcome, Runner};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::atomic::AtomicUsize;

const SCENARIO: &str = r#"
gravity = [0.0, 0.0, -9.81]
seed = 7
[domain]
lo = [0.0, 0.0, 0.0]
hi = [0.01, 0.01, 0.02]
[[material]]
name = "glass"
youngs_modulus = 1e7
poisson_ratio = 0.3
[[material]]
name = "steel"
youngs_modulus = inf
poisson_ratio = 0.3
[[interaction]]
materials = ["glass", "glass"]
law = { type = "hertz_mindlin", restitution = 0.5, friction = 0.5 }
[[interaction]]
materials = ["glass", "steel"]
law = { type = "hertz_mindlin", restitution = 0.5, friction = 0.5 }
[[wall]]
type = "plane"
material = "steel"
point = [0.0, 0.0, 0.0]
normal = [0.0, 0.0, 1.0]
[[wall]]
type = "plane"
material = "steel"
point = [0.0, 0.0, 0.0]
normal = [1.0, 0.0, 0.0]
[[particles]]
material = "glass"
random = { lo = [0.0, 0.0, 0.0], hi = [0.01, 0.01, 0.02], count = 150 }
radius_range = [0.0006, 0.0009]
velocity = [0.05, -0.02, 0.0]
angular_velocity = [0.0, 0.0, 3.0]
[[stage]]
steps = 600
[output]
vtu_every = 200
"#;

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("dem-io-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn python_vtk(out: &Path) -> String {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/read_vtk.py");
    let res = Command::new("python3").arg(&script).arg(out).output();
    let res = match res {
        Ok(r) => r,
        Err(e) => panic!("this test needs python3 with the `vtk` package (pip install vtk); cannot start python3: {e}"),
    };
    let stdout = String::from_utf8_lossy(&res.stdout).to_string();
    let stderr = String::from_utf8_lossy(&res.stderr).to_string();
    assert!(
        !stdout.starts_with("MISSING-VTK"),
        "this test needs the Python `vtk` package (pip install vtk): {stdout}"
    );
    assert!(res.status.success(), "VTK failed to read the output:\n{stdout}\n{stderr}");
    stdout
}

#[test]
fn vtu_and_pvd_read_by_vtk_match_the_simulation() {
    dem_contact::link();
    dem_geometry::link();
    let dir = tmp("vtk");
    let path = dir.join("s.toml");
    std::fs::write(&path, SCENARIO).unwrap();
    let sc = dem_io::load(&path).unwrap_or_else(|e| panic!("{e}"));
    let out = dir.join("out");
    let mut r = Runner::new(sc, &path, &out).unwrap();
    let outcome = r.run(&AtomicUsize::new(0), &mut |_| {}).unwrap();
    assert!(matches!(outcome, Outcome::Finished(_)));
    let sim = &r.scenario.sim;

    let text = python_vtk(&out);
    let mut lines = text.lines();
    let first = lines.next().unwrap();
    assert_eq!(first, "PVD particles 4", "snapshots at steps 0, 200, 400, 600");
    // parse the datasets
    let mut files: Vec<(String, f64, usize, usize, Vec<Vec<String>>)> = Vec::new();
    let mut walls = Vec::new();
    for l in lines {
        let w: Vec<&str> = l.split_whitespace().collect();
        match w[0] {
            "FILE" => files.push((
                w[1].into(),
                w[2].parse().unwrap(),
                w[3].parse().unwrap(),
                w[4].parse().unwrap(),
                Vec::new(),
            )),
            "ROW" => files.last_mut().unwrap().4.push(w[1..].iter().map(|s| s.to_string()).collect()),
            "WALLS" => walls.push((
                w[2].parse::<usize>().unwrap(),
                w[3].parse::<usize>().unwrap(),
                w[4].parse::<i64>().unwrap(),
            )),
            _ => panic!("unexpected line {l}"),
        }
    }
    assert_eq!(files.len(), 4);
    for (k, f) in files.iter().enumerate() {
        assert_eq!(f.0, format!("particles_{:09}.vtu", 200 * k), "snapshots named by step");
        assert_eq!(f.2, 150, "points in {}", f.0);
        assert_eq!(f.3, 150, "vertex cells in {}", f.0);
        assert_eq!(f.4.len(), 150);
    }
    assert!(
        (files[3].1 - sim.time).abs() <= 1e-12 * sim.time,
        "PVD timestep {} vs t = {}",
        files[3].1,
        sim.time
    );
    // the last snapshot is the final state: compare every value exactly, in id order
    let p = &sim.particles;
    let order = p.index_by_id();
    for (row, (id, k)) in files[3].4.iter().zip(order) {
        let k = k as usize;
        let f = |i: usize| row[i].parse::<f64>().unwrap();
        assert_eq!(row[0].parse::<u64>().unwrap(), id);
        assert_eq!(f(1).to_bits(), p.radius[k].to_bits(), "radius of id {id}");
        for a in 0..3 {
            assert_eq!(f(2 + a).to_bits(), p.vel[k][a].to_bits(), "velocity of id {id}");
            assert_eq!(f(5 + a).to_bits(), p.omega[k][a].to_bits(), "angular velocity of id {id}");
            assert_eq!(f(8 + a).to_bits(), p.force[k][a].to_bits(), "force of id {id}");
        }
        assert_eq!(row[11].parse::<u16>().unwrap(), p.material[k]);
        assert_eq!(row[12].parse::<u32>().unwrap(), p.coordination[k]);
    }
    // the first snapshot is the initial state: the generated velocities
    for row in &files[0].4 {
        assert_eq!(row[2].parse::<f64>().unwrap(), 0.05);
        assert_eq!(row[3].parse::<f64>().unwrap(), -0.02);
        assert_eq!(row[7].parse::<f64>().unwrap(), 3.0);
    }
    let moving = files[3].4.iter().filter(|r| r[4].parse::<f64>().unwrap() != 0.0).count();
    assert!(moving > 100, "particles fall under gravity");
    // walls: two planes, 2 triangles and 4 points each
    assert_eq!(walls.len(), 4);
    for w in &walls {
        assert_eq!(*w, (8, 4, 5), "points, triangles, VTK_TRIANGLE");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
