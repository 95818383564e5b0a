//! Every scenario in `examples/` validates and builds (particles generated, laws built, time step
//! within the stability limit), so the files a newcomer runs first never rot.
#![allow(clippy::unwrap_used)]

/// Examples written ahead of the scenario format, with what they need; each must still fail to
/// load (so that it is taken off this list as soon as the format supports it).
const PENDING: &[(&str, &str)] = &[];

#[test]
fn every_example_scenario_validates() {
    dem::link();
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("examples");
    let mut n = 0;
    for e in std::fs::read_dir(&dir).unwrap() {
        let p = e.unwrap().path();
        if p.extension().and_then(|x| x.to_str()) != Some("toml") {
            continue;
        }
        let name = p.file_name().unwrap().to_string_lossy().to_string();
        let res = dem::io::load(&p);
        if let Some((_, why)) = PENDING.iter().find(|(f, _)| *f == name) {
            match res {
                Ok(_) => {
                    panic!("{name} now validates: remove it from PENDING in tests/scenarios.rs")
                }
                Err(e) => println!(
                    "pending: {name}: {why}
  {e}"
                ),
            }
            continue;
        }
        let sc = res.unwrap_or_else(|e| panic!("{e}"));
        // a scenario may start empty and pour its particles in ([[insertion]])
        let pours = sc.feed.as_ref().is_some_and(|f| !f.plan.insertions.is_empty());
        assert!(!sc.sim.particles.is_empty() || pours, "{}", p.display());
        assert!(sc.sim.dt <= sc.stability_limit.0, "{}: dt above the stability limit", p.display());
        n += 1;
    }
    assert!(n >= 1, "no example scenarios found in {}", dir.display());
}

#[test]
fn pour_example_is_a_few_thousand_spheres_in_a_box() {
    dem::link();
    let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/pour.toml");
    let sc = dem::io::load(&p).unwrap_or_else(|e| panic!("{e}"));
    assert!(sc.sim.particles.len() >= 1000);
    assert!(sc.sim.walls.len() >= 5, "floor and four sides");
    let steps: u64 = sc.stages.iter().map(|s| s.max_steps(sc.sim.dt)).sum();
    assert!((steps as f64) * (sc.sim.particles.len() as f64) < 1.5e8, "runs in under a minute");
}
