//! `[output] contacts_history = true` (issue 21): the contact network carries each law's
//! history fields as cell arrays `history_<field>`, taken from the law's own store for the same
//! contact; Hertz–Mindlin's tangential spring lies in the contact's tangent plane (a bed thrown sideways onto a floor); the key
//! without contact output is refused.
#![allow(clippy::unwrap_used)]

use dem_analysis::Snapshot;
use dem_io::run::{history_arrays, Outcome, Progress, Runner};
use std::sync::atomic::AtomicUsize;

const SCENARIO: &str = r#"gravity = [0.0, 0.0, -9.81]
skin = 1e-4
seed = 1

[domain]
lo = [0.0, 0.0, 0.0]
hi = [0.01, 0.01, 0.012]
periodic = [true, true, false]

[[material]]
name = "glass"
density = 2500.0
youngs_modulus = 5e8
poisson_ratio = 0.3

[[interaction]]
materials = ["glass", "glass"]
law = { type = "hertz_mindlin", restitution = 0.5, friction = 0.5 }

[[wall]]
name = "floor"
type = "plane"
material = "glass"
point = [0.0, 0.0, 0.0]
normal = [0.0, 0.0, 1.0]

[[particles]]
material = "glass"
random = { lo = [0.0, 0.0, 0.001], hi = [0.01, 0.01, 0.006], count = 50 }
radius = 0.0008
velocity = [0.05, 0.02, 0.0]   # m/s: the bed slides, springs stretch

[[stage]]
time = 0.08

[output]
csv_every = 100
contacts_at_end = true
"#;

fn tmp(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("dem_contacts_history_{name}_{}", std::process::id()));
    std::fs::remove_dir_all(&d).ok();
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn the_contact_network_carries_the_law_history() {
    dem_contact::link();
    dem_geometry::link();
    let dir = tmp("ok");
    let file = dir.join("bed.toml");
    std::fs::write(
        &file,
        SCENARIO.replace("contacts_at_end = true", "contacts_at_end = true\ncontacts_history = true"),
    )
    .unwrap();
    let sc = dem_io::load(&file).unwrap_or_else(|e| panic!("{e}"));
    let out = dir.join("out");
    let mut r = Runner::new(sc, &file, &out).unwrap();
    let mut progress = |_: &Progress<'_>| {};
    assert!(matches!(r.run(&AtomicUsize::new(0), &mut progress).unwrap(), Outcome::Finished(_)));
    let sim = &r.scenario.sim;
    let snap = Snapshot::from_simulation(sim).unwrap();
    let h = history_arrays(sim, &snap);
    let names: Vec<&str> = h.iter().map(|x| x.0.as_str()).collect();
    assert_eq!(names, ["history_xi_x", "history_xi_y", "history_xi_z"]);
    assert!(snap.pairs.len() > 20, "{} pair contacts", snap.pairs.len());
    // each value is the law store's own for that contact
    let store = &sim.laws[0].pairs;
    let (mut sliding, mut worst) = (0, 0.0f64);
    for (c, p) in snap.pairs.iter().enumerate() {
        let want = store.get((p.i.min(p.j), p.i.max(p.j))).unwrap();
        let xi = dem_core::Vec3::new(h[0].1[c], h[1].1[c], h[2].1[c]);
        assert_eq!([xi.x, xi.y, xi.z], [want[0], want[1], want[2]]);
        // the spring lies in the tangent plane
        let n = snap.branch(p).normalize(); // minimum image: the box is periodic
        if xi.norm() > 0.0 {
            sliding += 1;
            worst = worst.max(xi.dot(&n).abs() / xi.norm());
        }
    }
    assert!(sliding > 0, "no tangential spring in a sliding bed");
    assert!(worst < 1e-6, "spring out of the tangent plane: |ξ·n|/|ξ| = {worst}");
    // wall contacts follow the pairs, with their own springs
    let walls: Vec<f64> = (snap.pairs.len()..snap.pairs.len() + snap.walls.len())
        .map(|c| h[0].1[c].abs() + h[1].1[c].abs())
        .collect();
    assert!(!walls.is_empty() && walls.iter().any(|v| *v > 0.0), "wall springs {walls:?}");
    // and the VTU names them
    let vtu = std::fs::read_dir(&out)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .find(|p| p.file_name().unwrap().to_string_lossy().starts_with("contacts_0"))
        .unwrap();
    let text = String::from_utf8_lossy(&std::fs::read(&vtu).unwrap()).to_string();
    for n in names {
        assert!(text.contains(&format!("Name=\"{n}\"")), "{n} missing in {}", vtu.display());
    }
    println!(
        "{} pair and {} wall contacts, {sliding} pair springs, |ξ·n|/|ξ| ≤ {worst:e}",
        snap.pairs.len(),
        snap.walls.len()
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn contacts_history_needs_contact_output() {
    dem_contact::link();
    dem_geometry::link();
    let dir = tmp("bad");
    let file = dir.join("bed.toml");
    std::fs::write(&file, SCENARIO.replace("contacts_at_end = true", "contacts_history = true")).unwrap();
    let e = dem_io::load(&file).err().map(|e| e.to_string()).unwrap_or_default();
    assert!(e.contains("contacts_history") && e.contains("contacts_every"), "{e}");
    std::fs::remove_dir_all(&dir).ok();
}
