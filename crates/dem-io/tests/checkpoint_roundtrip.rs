//! 2N steps in one go equal N steps, checkpoint (through the file format's bytes), restore into
//! a freshly built simulation, N steps: bit for bit, with live tangential history.
#![allow(clippy::unwrap_used)]

use dem_core::Simulation;
use dem_io::checkpoint::{self, Checkpoint, RunState};
use dem_io::scenario;
use std::path::Path;

/// A layer of spheres sliding on a floor with friction (+x), and a second layer dropped onto it
/// moving the other way, so wall and pair contacts carry tangential springs. Periodic in x, y.
pub const SLIDING: &str = r#"
gravity = [0.0, 0.0, -9.81]
skin = 2e-4
[domain]
lo = [0.0, 0.0, 0.0]
hi = [0.0168, 0.0168, 0.01]
periodic = [true, true, false]
[[material]]
name = "glass"
youngs_modulus = 1e7
poisson_ratio = 0.3
[[material]]
name = "floor"
youngs_modulus = inf
poisson_ratio = 0.3
[[interaction]]
materials = ["glass", "glass"]
law = { type = "hertz_mindlin", restitution = 0.5, friction = 0.4 }
[[interaction]]
materials = ["glass", "floor"]
law = { type = "hertz_mindlin", restitution = 0.5, friction = 0.3 }
[[wall]]
type = "plane"
material = "floor"
point = [0.0, 0.0, 0.0]
normal = [0.0, 0.0, 1.0]
[[particles]]
material = "glass"
lattice = { lo = [0.0, 0.0, 0.0], hi = [0.0168, 0.0168, 0.0021] }
radius = 0.001
velocity = [0.2, 0.0, 0.0]
[[particles]]
material = "glass"
lattice = { lo = [0.00105, 0.00105, 0.0017], hi = [0.0168, 0.0168, 0.0038] }
radius = 0.001
velocity = [-0.2, 0.1, 0.0]
angular_velocity = [0.0, 5.0, 0.0]
[[stage]]
steps = 3000
"#;

fn build(particles: Option<dem_core::Particles>) -> Simulation {
    dem_contact::link();
    dem_geometry::link();
    scenario::from_text("sliding.toml", SLIDING, Path::new("."), particles)
        .unwrap_or_else(|e| panic!("{e}"))
        .sim
}

fn bits<T: serde::Serialize>(x: &T) -> Vec<u8> {
    bincode::serialize(x).unwrap()
}

fn live_history(sim: &Simulation) -> (usize, usize) {
    let mut pairs = 0;
    let mut walls = 0;
    for slot in &sim.laws {
        let s = slot.pairs.stride;
        pairs += (0..slot.pairs.len())
            .filter(|&k| slot.pairs.hist[k * s..k * s + 3].iter().any(|x| *x != 0.0))
            .count();
        walls += (0..slot.walls.len())
            .filter(|&k| slot.walls.hist[k * s..k * s + 3].iter().any(|x| *x != 0.0))
            .count();
    }
    (pairs, walls)
}

#[test]
fn two_n_steps_equal_n_checkpoint_resume_n() {
    let n = 1500;
    let mut a = build(None);
    assert_eq!(a.particles.len(), 64 + 49);
    a.run(2 * n).unwrap();

    let mut b = build(None);
    b.run(n).unwrap();
    let (lp, lw) = live_history(&b);
    assert!(lw > 20, "sliding on the floor: {lw} wall contacts with a tangential spring");
    assert!(
        lp > 10,
        "the upper layer slides over the lower: {lp} pair contacts with a tangential spring"
    );
    let ck = Checkpoint::capture(&b, "sliding.toml", ".", SLIDING, &RunState::default(), 0, 0.0);
    let bytes = checkpoint::to_bytes(&ck).unwrap();
    drop(b);
    let ck = checkpoint::from_bytes("mem", &bytes).unwrap();
    let mut c = build(Some(ck.particles.clone()));
    ck.restore(&mut c).unwrap();
    c.run(n).unwrap();

    assert_eq!(a.step_count, c.step_count);
    assert_eq!(a.time.to_bits(), c.time.to_bits());
    assert_eq!(a.state_hash(), c.state_hash(), "state hash");
    assert_eq!(bits(&a.particles), bits(&c.particles), "every particle array, bit for bit");
    assert_eq!(
        bits(&a.neighbour_snapshot()),
        bits(&c.neighbour_snapshot()),
        "neighbour lists and every history array"
    );
    for (x, y) in a.walls.iter().zip(&c.walls) {
        assert_eq!(bits(&x.state()), bits(&y.state()));
    }
    for (x, y) in a.wall_loads.iter().zip(&c.wall_loads) {
        assert_eq!(bits(&[x.force, x.torque]), bits(&[y.force, y.torque]));
    }
    let (lp, lw) = live_history(&a);
    assert!(lp > 0 && lw > 0);
}

#[test]
fn checkpoint_files_are_versioned_and_checked() {
    let mut b = build(None);
    b.run(10).unwrap();
    let ck = Checkpoint::capture(&b, "sliding.toml", ".", SLIDING, &RunState::default(), 0, 0.0);
    let mut bytes = checkpoint::to_bytes(&ck).unwrap();
    let dir = std::env::temp_dir().join(format!("dem-io-ckpt-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("c.ckpt");
    checkpoint::write(&p, &ck).unwrap();
    assert!(!dir.join("c.ckpt.tmp").exists(), "temporary file renamed");
    assert_eq!(std::fs::read(&p).unwrap(), bytes);
    let back = checkpoint::read(&p).unwrap();
    assert_eq!(back.state_hash, b.state_hash());
    // a corrupt payload
    let last = bytes.len() - 20;
    bytes[last] ^= 1;
    let e = checkpoint::from_bytes("x.ckpt", &bytes).unwrap_err().to_string();
    assert!(e.contains("checksum"), "{e}");
    // another version
    bytes[8] = 99;
    let e = checkpoint::from_bytes("x.ckpt", &bytes).unwrap_err().to_string();
    assert!(e.contains("format version 99") && e.contains("reads version 2"), "{e}");
    let e = checkpoint::from_bytes("x.ckpt", b"not a checkpoint at all....")
        .unwrap_err()
        .to_string();
    assert!(e.contains("not a dem checkpoint"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}
