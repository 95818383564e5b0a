//! Scenario-level checks of issue 13: relative wall files, material pairs, particle counts
//! against the memory limit, `[domain] lost_particles`.
#![allow(clippy::unwrap_used)]

use super::from_text;
use dem_core::{LostPolicy, Vec3};
use std::path::{Path, PathBuf};

const BASE: &str = r#"
[domain]
lo = [0.0, 0.0, 0.0]
hi = [0.01, 0.01, 0.01]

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

[[particles]]
material = "glass"
lattice = { lo = [0.0, 0.0, 0.0], hi = [0.01, 0.01, 0.005] }
radius = 0.001

[[stage]]
time = 0.001
"#;

fn link() {
    dem_contact::link();
    dem_geometry::link();
}

fn load(text: &str) -> Result<super::Scenario, String> {
    link();
    from_text("t.toml", text, Path::new(""), None).map_err(|e| e.to_string())
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("dem-io-scenario-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn the_base_scenario_loads_with_the_default_lost_policy() {
    let sc = load(BASE).unwrap();
    assert_eq!(sc.sim.particles.len(), 32);
    assert_eq!(sc.lost_particles, LostPolicy::Warn);
    assert_eq!(sc.sim.lost_policy(), LostPolicy::Warn);
}

#[test]
fn lost_particles_is_parsed_and_set_on_the_simulation() {
    for (v, p) in [
        ("warn", LostPolicy::Warn),
        ("remove", LostPolicy::Remove),
        ("stop", LostPolicy::Stop),
    ] {
        let t = BASE.replace(
            "hi = [0.01, 0.01, 0.01]",
            &format!("hi = [0.01, 0.01, 0.01]\nlost_particles = \"{v}\""),
        );
        let sc = load(&t).unwrap();
        assert_eq!((sc.lost_particles, sc.sim.lost_policy()), (p, p));
    }
    let t = BASE.replace("hi = [0.01, 0.01, 0.01]", "hi = [0.01, 0.01, 0.01]\nlost_particles = \"drop\"");
    let e = load(&t).unwrap_err();
    assert!(
        e.starts_with("t.toml:5:1: key `lost_particles` = \"drop\"") && e.contains("\"stop\""),
        "{e}"
    );
}

#[test]
fn a_pair_without_a_law_is_an_error_unless_declared_not_to_interact() {
    let no_wall_law = BASE.replace(
        "[[interaction]]\nmaterials = [\"glass\", \"steel\"]\nlaw = { type = \"hertz_mindlin\", restitution = 0.5, friction = 0.5 }\n",
        "",
    );
    let e = load(&no_wall_law).unwrap_err();
    assert!(
        e.contains("no [[interaction]]") && e.contains("wall[0]") && e.contains("interact = false"),
        "{e}"
    );
    assert!(e.starts_with("t.toml:25:1: key `material`"), "{e}");
    let declared = format!("{no_wall_law}\n[[interaction]]\nmaterials = [\"steel\", \"glass\"]\ninteract = false\n");
    let sc = load(&declared).unwrap();
    assert_eq!(sc.sim.laws.len(), 1);
    // a material no particle uses needs nothing; one a particle source uses does
    let sand = "[[material]]\nname = \"sand\"\ndensity = 2650.0\nyoungs_modulus = 1e7\npoisson_ratio = 0.25\n";
    assert!(load(&format!("{BASE}\n{sand}")).is_ok());
    let with_sand = format!(
        "{BASE}\n{sand}\n[[particles]]\nmaterial = \"sand\"\nlattice = {{ lo = [0.0, 0.0, 0.006], hi = [0.01, 0.01, 0.01] }}\nradius = 0.001\n"
    );
    let e = load(&with_sand).unwrap_err();
    assert!(
        e.contains("`glass` and `sand`") && e.contains("`sand`-`sand`") && e.contains("`sand`-`steel`"),
        "{e}"
    );
}

#[test]
fn particle_counts_are_checked_before_anything_is_generated() {
    let big = BASE.replace("hi = [0.01, 0.01, 0.01]", "hi = [1.0, 1.0, 1.0]");
    let random = big.replace(
        "lattice = { lo = [0.0, 0.0, 0.0], hi = [0.01, 0.01, 0.005] }",
        "random = { lo = [0.0, 0.0, 0.0], hi = [1.0, 1.0, 1.0], count = 1e12 }",
    );
    let t0 = std::time::Instant::now();
    let e = load(&random).unwrap_err();
    assert!(
        e.contains("1000000000000 particles") && e.contains("TB") && e.contains("DEM_MEMORY_LIMIT"),
        "{e}"
    );
    let lattice = big
        .replace("hi = [0.01, 0.01, 0.005] }", "hi = [1.0, 1.0, 1.0], spacing = 1e-5 }")
        .replace("radius = 0.001", "radius = 4e-6");
    let e = load(&lattice).unwrap_err();
    assert!(
        e.contains("key `lattice`") && e.contains("sites") && e.contains("would need about"),
        "{e}"
    );
    assert!(t0.elapsed().as_secs_f64() < 1.0, "refusals must come before generation");
    // a whole count written as a float is accepted; fractions are not
    let ok = random.replace("count = 1e12", "count = 2e1");
    assert_eq!(load(&ok).unwrap().sim.particles.len(), 20);
    let e = load(&random.replace("count = 1e12", "count = 2.5")).unwrap_err();
    assert!(e.contains("whole number"), "{e}");
}

#[test]
fn the_overlap_grid_of_a_huge_box_does_not_overflow() {
    // the largest box allowed (corners within ±1e9 m), a particle near its far corner
    let t = BASE
        .replace("hi = [0.01, 0.01, 0.01]", "hi = [1e9, 1e9, 1e9]")
        .replace("lattice = { lo = [0.0, 0.0, 0.0], hi = [0.01, 0.01, 0.005] }", "file = \"bed.csv\"");
    let dir = scratch("huge");
    std::fs::write(
        dir.join("bed.csv"),
        "1,0.005,0.005,0.002\n2,9e8,0.005,0.002\n3,0.0075,0.005,0.002\n",
    )
    .unwrap();
    link();
    let sc = from_text("t.toml", &t, &dir, None).unwrap();
    assert_eq!(sc.sim.particles.len(), 3);
    assert!(sc.sim.particles.pos.iter().any(|p| *p == Vec3::new(9e8, 0.005, 0.002)));
    // a box beyond that is refused at its key
    let t = BASE.replace("hi = [0.01, 0.01, 0.01]", "hi = [1e300, 1e300, 1e300]");
    let e = from_text("t.toml", &t, &dir, None).unwrap_err().to_string();
    assert!(e.contains("`hi`") && e.contains("1e9"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_relative_wall_file_is_read_from_the_scenario_folder() {
    let dir = scratch("stl");
    let l = 0.01;
    let tris = vec![
        [Vec3::zeros(), Vec3::new(l, 0.0, 0.0), Vec3::new(l, l, 0.0)],
        [Vec3::zeros(), Vec3::new(l, l, 0.0), Vec3::new(0.0, l, 0.0)],
    ];
    dem_geometry::mesh::write_stl(&dir.join("floor.stl").display().to_string(), &tris).unwrap();
    let t = BASE.replace(
        "type = \"plane\"\nmaterial = \"steel\"\npoint = [0.0, 0.0, 0.0]\nnormal = [0.0, 0.0, 1.0]",
        "type = \"mesh\"\nmaterial = \"steel\"\nfile = \"floor.stl\"",
    );
    link();
    // the current folder (the crate's) holds no floor.stl: only the scenario folder does
    assert!(!Path::new("floor.stl").exists());
    let sc = from_text("t.toml", &t, &dir, None).unwrap();
    assert_eq!(sc.sim.walls.len(), 1);
    let e = from_text("t.toml", &t, &dir.join("elsewhere"), None).unwrap_err().to_string();
    assert!(
        e.contains("key `file`") && e.contains("elsewhere/floor.stl") && e.contains("cannot open"),
        "{e}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// `largest_first`: the radii come out in non-increasing order of insertion (ids), from the
/// same distribution; a packing that jams in draw order is reached.
#[test]
fn random_insertion_largest_first_sorts_the_radii_and_packs_denser() {
    let text = |flag: &str, count: usize| {
        BASE.replace(
            "lattice = { lo = [0.0, 0.0, 0.0], hi = [0.01, 0.01, 0.005] }\nradius = 0.001",
            &format!(
                "random = {{ lo = [0.0, 0.0, 0.0], hi = [0.01, 0.01, 0.005], count = {count}{flag} }}\nradius_range = [0.0002, 0.0008]"
            ),
        )
    };
    let sc = load(&text(", largest_first = true", 200)).unwrap();
    let p = &sc.sim.particles;
    let mut by_id: Vec<(u64, f64)> = p.id.iter().copied().zip(p.radius.iter().copied()).collect();
    by_id.sort_by_key(|x| x.0);
    assert_eq!(by_id.len(), 200);
    assert!(by_id.windows(2).all(|w| w[0].1 >= w[1].1), "radii not sorted largest first");
    assert!(by_id.iter().all(|x| (0.0002..=0.0008).contains(&x.1)));
    // the draw order jams below the count that largest-first reaches
    let mut n_sorted = 0;
    for count in (50..=400).step_by(10) {
        if load(&text(", largest_first = true", count)).is_ok() {
            n_sorted = count;
        }
    }
    let mut n_plain = 0;
    for count in (50..=400).step_by(10) {
        if load(&text("", count)).is_ok() {
            n_plain = count;
        }
    }
    println!("random insertion fits {n_plain} in draw order, {n_sorted} largest first");
    assert!(
        n_plain >= 50 && n_sorted as f64 >= 1.5 * n_plain as f64,
        "largest first {n_sorted}, draw order {n_plain}"
    );
}
