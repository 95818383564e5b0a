//! Templates, insertion sources and deletion regions in scenarios: one template reused by two
//! sources (by mass and by number), deletion windows, the time step and skin of a scenario
//! that starts empty, a full region, and the checkpointed state.
#![allow(clippy::unwrap_used)]

use super::super::{from_text, Scenario};
use dem_core::hook::ForceHook;
use dem_core::stage::Readings;
use std::path::Path;

const BASE: &str = r#"
gravity = [0.0, 0.0, -9.81]
[domain]
lo = [0.0, 0.0, 0.0]
hi = [0.02, 0.02, 0.04]
periodic = [true, true, false]

[[material]]
name = "glass"
density = 2500.0
youngs_modulus = 1e7
poisson_ratio = 0.3

[[material]]
name = "steel"
density = 7800.0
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

[[template]]
name = "beads"
material = "glass"
psd = { basis = "mass", passing = [[1.0e-3, 0.0], [1.5e-3, 0.5], [2.0e-3, 1.0]] }

[[insertion]]
name = "left"
template = "beads"
region = { shape = "box", lo = [0.0, 0.0, 0.02], hi = [0.01, 0.02, 0.035] }
mass_rate = 0.02
end = 0.01
velocity = [0.0, 0.0, -1.0]
every = 20

[[insertion]]
name = "right"
template = "beads"
region = { shape = "cylinder", centre = [0.015, 0.01, 0.02], axis = [0.0, 0.0, 1.0], radius = 0.0045, height = 0.015 }
number_rate = 10000.0
start = 0.002
end = 0.012
velocity = [0.0, 0.0, -2.0]
every = 20

[[deletion]]
name = "window"
region = { shape = "box", lo = [0.0, 0.0, 0.0], hi = [0.02, 0.02, 0.015] }
start = 0.005
end = 0.02

[[stage]]
time = 0.04
"#;

fn load(text: &str) -> Result<Scenario, String> {
    dem_contact::link();
    dem_geometry::link();
    from_text("t.toml", text, Path::new(""), None).map_err(|e| e.to_string())
}

/// Steps `sc` to time `t` (s), inserting and deleting between steps as the runner does.
fn run_to(sc: &mut Scenario, readings: &mut Readings, t: f64) {
    if sc.sim.step_count == 0 {
        sc.insert_and_delete(readings).unwrap();
    }
    while sc.sim.time < t - 0.5 * sc.sim.dt {
        sc.sim.step().unwrap();
        sc.insert_and_delete(readings).unwrap();
    }
}

#[test]
fn one_template_feeds_two_sources_and_a_deletion_window_empties_its_box() {
    let mut sc = load(BASE).unwrap();
    assert!(sc.sim.particles.is_empty());
    // the time step and the skin come from the template's smallest bead (d = 1 mm)
    assert_eq!(sc.sim.dt, 0.2 * sc.stability_limit.0);
    assert!(sc.stability_limit.1.contains("template `beads`"), "{}", sc.stability_limit.1);
    let mean_r = sc.feed.as_ref().unwrap().plan.mean_radius();
    assert!(mean_r > 0.5e-3 && mean_r < 0.75e-3, "{mean_r}");
    assert_eq!(sc.sim.skin, 0.2 * mean_r);
    let mut rd = Readings::new();
    run_to(&mut sc, &mut rd, 0.0049);
    // nothing deleted yet; the left source is on time, the right one has its count due
    assert_eq!(rd["window_deleted_count"], 0.0);
    let left = rd["left_inserted_mass"];
    let t = sc.sim.time;
    let per_batch = 0.02 * 20.0 * sc.sim.dt;
    assert!(left <= 0.02 * t + 1e-4 && left >= 0.02 * t - per_batch - 1e-4, "{left} kg at {t} s");
    let right = rd["right_inserted_count"];
    assert!(
        (right - (10000.0 * (t - 0.002)).floor()).abs() <= 10000.0 * 20.0 * sc.sim.dt + 1.0,
        "{right}"
    );
    // ids are unique and increasing with insertion
    let mut ids = sc.sim.particles.id.clone();
    ids.sort_unstable();
    ids.dedup();
    assert_eq!(ids.len(), sc.sim.particles.len());
    assert_eq!(ids[0], 1);
    run_to(&mut sc, &mut rd, 0.0199);
    // the windows closed: the whole mass and count are in, all of both materials' particles
    assert!((rd["left_mass_rate"] / 0.02 - 1.0).abs() < 0.02, "{}", rd["left_mass_rate"]);
    assert_eq!(rd["right_inserted_count"], 100.0);
    let gone = rd["window_deleted_count"];
    assert!(gone > 0.0, "the deletion window removed nothing");
    assert!(
        sc.sim.particles.pos.iter().all(|x| x.z > 0.015),
        "a particle is left in the deletion box"
    );
    let present = sc.sim.particles.len() as f64;
    assert_eq!(present, rd["left_inserted_count"] + rd["right_inserted_count"] - gone);
    // after the deletion window the box keeps what falls into it
    run_to(&mut sc, &mut rd, 0.0205);
    let gone = rd["window_deleted_count"];
    run_to(&mut sc, &mut rd, 0.04);
    assert_eq!(rd["window_deleted_count"], gone, "deleted after the window's end");
    assert!(
        sc.sim.particles.pos.iter().any(|x| x.z < 0.015),
        "the bed settles into the old deletion box"
    );
    let m: f64 = sc.sim.particles.mass.iter().sum();
    let want = rd["left_inserted_mass"] + right_mass(&sc) - rd["window_deleted_mass"];
    assert!((m / want - 1.0).abs() < 1e-9, "{m} vs {want}");
}

fn right_mass(sc: &Scenario) -> f64 {
    sc.feed.as_ref().unwrap().state(&sc.sim).unwrap().sources[1].placed_mass
}

#[test]
fn the_state_hook_round_trips_and_refuses_corrupt_words() {
    let mut sc = load(BASE).unwrap();
    let mut rd = Readings::new();
    run_to(&mut sc, &mut rd, 0.006);
    let feed = sc.feed.as_ref().unwrap();
    let id = feed.hook;
    let words = sc.sim.hook(id).unwrap().state();
    let before = feed.state(&sc.sim).unwrap().clone();
    assert!(before.next_id > 1 && before.sources[0].placed_count > 0);
    let h = sc.sim.hook_mut(id).unwrap();
    h.set_state(&words).unwrap();
    assert_eq!(h.state, before);
    for bad in [&words[..3], &words[..words.len() - 1]] {
        assert!(h.set_state(bad).is_err());
    }
    let mut w = words.clone();
    w[2] = 5.0;
    let e = h.set_state(&w).unwrap_err().to_string();
    assert!(e.contains("5 insertion sources"), "{e}");
    assert_eq!(h.state, before, "a refused state leaves the old one");
}

#[test]
fn a_full_region_warns_defers_and_never_hangs() {
    // a box that holds a handful of beads, asked for 2 kg/s
    let t = BASE
        .replace(
            "hi = [0.01, 0.02, 0.035] }\nmass_rate = 0.02",
            "hi = [0.004, 0.004, 0.024] }\nmass_rate = 2.0",
        )
        .replace("velocity = [0.0, 0.0, -1.0]", "")
        .replace("end = 0.01\n", "end = 0.002\n")
        .replace("every = 20\n\n[[insertion]]", "every = 5\n\n[[insertion]]");
    let mut sc = load(&t).unwrap();
    let mut rd = Readings::new();
    let t0 = std::time::Instant::now();
    run_to(&mut sc, &mut rd, 0.003);
    assert!(t0.elapsed().as_secs() < 60, "{:?}", t0.elapsed());
    let st = &sc.feed.as_ref().unwrap().state(&sc.sim).unwrap().sources[0];
    assert!(st.capped && st.closed);
    assert!(rd["left_mass_rate"] < 0.5 * 2.0, "{}", rd["left_mass_rate"]);
    assert!(st.pending.len() <= 1000 && !st.pending.is_empty());
}

#[test]
fn time_steps_from_templates_and_particles_agree() {
    // a bed of large beads and a template of small ones: dt follows the small ones
    let bed = "[[particles]]\nmaterial = \"glass\"\nlattice = { lo = [0.0, 0.0, 0.0], hi = [0.02, 0.02, 0.006] }\nradius = 0.0015\n";
    let sc = load(&format!("{BASE}\n{bed}")).unwrap();
    let walls_only = BASE.split("[[template]]").next().unwrap();
    let only_bed = load(&format!("{walls_only}\n{bed}\n[[stage]]\ntime = 0.01\n")).unwrap();
    assert!(only_bed.feed.is_none());
    assert!(sc.sim.dt < only_bed.sim.dt, "{} vs {}", sc.sim.dt, only_bed.sim.dt);
    assert!((sc.sim.dt - 0.2 * sc.stability_limit.0).abs() < 1e-18);
    // a dt above the small beads' limit is refused at `dt`, unless forced
    let dt = 0.5 * (sc.stability_limit.0 + only_bed.stability_limit.0);
    let e = load(&format!("dt = {dt:e}\n{BASE}\n{bed}")).unwrap_err();
    assert!(
        e.starts_with("t.toml:1:1: key `dt`") && e.contains("template `beads`") && e.contains("force_dt"),
        "{e}"
    );
    assert!(load(&format!("dt = {dt:e}\nforce_dt = true\n{BASE}\n{bed}")).is_ok());
}
