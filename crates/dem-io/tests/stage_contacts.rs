//! A stage's `contacts_every` and `move_wall` by a reading (the blade program's snapshots and
//! its blade lowered below the measured bed surface):
//!
//! * dumps are written at the stage's start (the step that ended the previous stage) and every
//!   N steps into it, and in no other stage;
//! * `move_wall = { along, by_reading, offset }` moves the wall by along · (reading + offset);
//! * stopped inside the dumping stage and resumed: the same bits, the same dumps, and the
//!   wall where the uninterrupted run put it (the replay reads the checkpointed reading).
#![allow(clippy::unwrap_used)]

use dem_io::run::{Outcome, Progress, Runner};
use std::path::{Path, PathBuf};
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

[[wall]]
name = "lid"
type = "plane"
material = "glass"
point = [0.0, 0.0, 0.011]
normal = [0.0, 0.0, -1.0]

[[particles]]
material = "glass"
random = { lo = [0.0, 0.0, 0.001], hi = [0.01, 0.01, 0.005], count = 40 }
radius = 0.0008

[[stage]]
name = "settle"
steps = 300
on_end = [{ record = { name = "surface", quantity = "bed_height" } }]

[[stage]]
name = "dumping"
steps = 250
contacts_every = 100
on_start = [{ move_wall = { wall = "lid", along = [0.0, 0.0, 2.0], by_reading = "surface", offset = -0.004 } }]

[[stage]]
name = "after"
steps = 120
on_start = [{ record = { name = "lid_z", quantity = "wall_z", wall = "lid" } }]

[output]
csv_every = 50
"#;

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("dem_stage_contacts_{name}_{}", std::process::id()));
    std::fs::remove_dir_all(&d).ok();
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn dump_steps(out: &Path) -> Vec<u64> {
    dem_io::run::cg_dump_steps(out).unwrap()
}

fn summary(out: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap()
}

#[test]
fn stage_contact_dumps_and_move_by_reading_resume_bit_for_bit() {
    dem_contact::link();
    dem_geometry::link();
    let dir = tmp("src");
    let file = dir.join("bed.toml");
    std::fs::write(&file, SCENARIO).unwrap();
    let quiet = &mut |_: &Progress<'_>| {};

    let full = dir.join("full");
    let mut r = Runner::new(dem_io::load(&file).unwrap(), &file, &full).unwrap();
    assert!(matches!(r.run(&AtomicUsize::new(0), quiet).unwrap(), Outcome::Finished(_)));
    assert_eq!(
        dump_steps(&full),
        [300, 400, 500],
        "dumps at the stage start and every 100 steps in it"
    );
    let s = summary(&full);
    let rd = &s["readings"];
    let (surface, lid) = (rd["surface"].as_f64().unwrap(), rd["lid_z"].as_f64().unwrap());
    assert!(surface > 0.001 && surface < 0.005, "bed surface {surface} m");
    let expect = 0.011 + (surface - 0.004);
    assert!((lid - expect).abs() < 1e-15, "lid at {lid} m, expected {expect} m");
    let pvd = std::fs::read_to_string(full.join("contacts.pvd")).unwrap();
    assert_eq!(pvd.matches("<DataSet").count(), 3, "{pvd}");

    // stopped inside the dumping stage, after its second dump, and resumed
    let cut = dir.join("cut");
    let mut r = Runner::new(dem_io::load(&file).unwrap(), &file, &cut).unwrap();
    r.stop_after(450);
    let o = r.run(&AtomicUsize::new(0), quiet).unwrap();
    let Outcome::Interrupted { checkpoint, .. } = o else {
        panic!("not interrupted: {o:?}")
    };
    drop(r);
    let ck = dem_io::checkpoint::read(&checkpoint).unwrap();
    assert_eq!(ck.run.stage, 1);
    let mut r = Runner::resume(ck, &cut).unwrap();
    assert!(matches!(r.run(&AtomicUsize::new(0), quiet).unwrap(), Outcome::Finished(_)));
    let c = summary(&cut);
    assert_eq!(c["state_hash"], s["state_hash"]);
    assert_eq!(c["readings"], s["readings"]);
    assert_eq!(dump_steps(&cut), dump_steps(&full));
    for step in dump_steps(&full) {
        let f = format!("cg_contacts_{step:09}.csv");
        assert_eq!(std::fs::read(cut.join(&f)).unwrap(), std::fs::read(full.join(&f)).unwrap(), "{f}");
    }
    assert_eq!(std::fs::read_to_string(cut.join("contacts.pvd")).unwrap(), pvd);
    std::fs::remove_dir_all(&dir).ok();
}
