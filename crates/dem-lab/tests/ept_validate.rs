//! Every key of an EPT material file is range-checked before any work (issue 13, item 8):
//! each broken file is refused with a `dem_io::ScenarioError` located at `file:line:column`,
//! naming the key and its allowed range; dt and skin problems are found by the trial build of
//! the plan, before the sweep. The shipped examples pass.
#![allow(clippy::unwrap_used)]

use std::path::Path;

const MATERIAL: &str = r#"[particles]
distribution = { kind = "uniform", min = 0.45e-3, max = 0.55e-3 }
count = 40
density = 2500.0
youngs_modulus = 1.0e7
poisson_ratio = 0.25

[law]
type = "eepa"
plasticity_ratio = 0.5
n = 1.5
x = 1.5
k_adh = 4.0e5
pull_off_force = 2.0e-4
restitution = 0.5
friction = 0.5

[platen_law]
type = "hertz_mindlin"
restitution = 0.5
friction = 0.1

[test]
die_diameter = 0.005
consolidation_stresses = [5.0e3, 20.0e3]
seeds = [1]
fill_solid_fraction = 0.2
consolidation_strain_rate = 20.0
unconfined_strain_rate = 20.0
die_speed = 0.8
hold_time = 0.001
relax_time = 0.0005
dt = 5e-6
max_settle_time = 0.02
snapshots = false
"#;

fn link() {
    dem_contact::link();
    dem_geometry::link();
}

/// The material with `from` replaced by `to` (which must occur once).
fn with(from: &str, to: &str) -> String {
    assert_eq!(MATERIAL.matches(from).count(), 1, "`{from}`");
    MATERIAL.replace(from, to)
}

#[test]
fn the_tiny_material_and_the_examples_pass() {
    link();
    dem_lab::EptMaterial::from_str_named(MATERIAL, "m.toml").unwrap();
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/ept");
    for f in [
        "material.toml",
        "small.toml",
        "material_elastic.toml",
        "material_paired.toml",
        "material_paired_spheres.toml",
    ] {
        dem_lab::EptMaterial::from_file(&root.join(f)).unwrap_or_else(|e| panic!("{f}: {e:#}"));
    }
}

#[test]
fn every_bad_key_is_refused_with_its_line_key_and_range() {
    link();
    // (replace, with, the text on the line the error must point at (default: the last line of
    // the replacement), fragments)
    let cases: &[(&str, &str, Option<&str>, &[&str])] = &[
        (
            "max_settle_time = 0.02",
            "max_settle_time = inf",
            None,
            &["test.max_settle_time", "inf", "finite value > 0"],
        ),
        ("hold_time = 0.001", "hold_time = nan", None, &["test.hold_time", "NaN", "≥ 0"]),
        ("relax_time = 0.0005", "relax_time = -1.0", None, &["test.relax_time", "≥ 0"]),
        (
            "consolidation_strain_rate = 20.0",
            "consolidation_strain_rate = -0.5",
            None,
            &["test.consolidation_strain_rate", "> 0"],
        ),
        (
            "consolidation_strain_rate = 20.0",
            "consolidation_strain_rate = 20.0\nconsolidation_inertial_number = 1e-4",
            None,
            &[
                "test.consolidation_inertial_number",
                "test.consolidation_strain_rate",
                "one of them",
            ],
        ),
        (
            "consolidation_strain_rate = 20.0",
            "consolidation_inertial_number = 0.0",
            None,
            &["test.consolidation_inertial_number", "0 < I ≤ test.max_inertial_number"],
        ),
        (
            "consolidation_strain_rate = 20.0",
            "max_inertial_number = 10.0\nconsolidation_inertial_number = 1.0",
            None,
            &["test.consolidation_inertial_number", "per step"],
        ),
        (
            "unconfined_strain_rate = 20.0",
            "unconfined_strain_rate = 0.0",
            None,
            &["test.unconfined_strain_rate"],
        ),
        ("die_speed = 0.8", "die_speed = -inf", None, &["test.die_speed"]),
        ("seeds = [1]", "seeds = [1]\ngravity = 0.0", None, &["test.gravity", "> 0"]),
        ("seeds = [1]", "seeds = [1]\ngravity = nan", None, &["test.gravity"]),
        ("seeds = [1]", "seeds = []", None, &["test.seeds", "empty"]),
        ("seeds = [1]", "seeds = [3, 3]", None, &["test.seeds[1]", "distinct"]),
        ("[5.0e3, 20.0e3]", "[]", None, &["test.consolidation_stresses", "empty"]),
        (
            "[5.0e3, 20.0e3]",
            "[5.0e3, nan]",
            None,
            &["test.consolidation_stresses[1]", "finite"],
        ),
        ("[5.0e3, 20.0e3]", "[5.0e3, -2.0]", None, &["test.consolidation_stresses[1]"]),
        (
            "[5.0e3, 20.0e3]",
            "[5.0e3, 5.0e3]",
            None,
            &["test.consolidation_stresses[1]", "1 Pa apart"],
        ),
        ("count = 40", "count = 0", None, &["particles.count", "≥ 10"]),
        ("count = 40", "count = -5", None, &["particles.count"]),
        (
            "count = 40",
            "count = 1e12",
            None,
            &["particles.count", "1000000000000 particles", "TB", "DEM_MEMORY_LIMIT"],
        ),
        ("count = 40", "count = 1000000000000", None, &["particles.count", "TB"]),
        ("count = 40", "count = 12.5", None, &["particles.count", "whole number"]),
        ("density = 2500.0", "density = 0.0", None, &["particles.density"]),
        (
            "youngs_modulus = 1.0e7",
            "youngs_modulus = inf",
            None,
            &["particles.youngs_modulus", "finite"],
        ),
        (
            "poisson_ratio = 0.25",
            "poisson_ratio = 0.7",
            None,
            &["particles.poisson_ratio", "0.5"],
        ),
        (
            "fill_solid_fraction = 0.2",
            "fill_solid_fraction = 0.9",
            None,
            &["test.fill_solid_fraction", "0.6"],
        ),
        (
            "die_diameter = 0.005",
            "die_diameter = 0.001",
            None,
            &["test.die_diameter", "largest particle"],
        ),
        (
            "snapshots = false",
            "snapshots = false\nmax_unconfined_strain = 1.5",
            None,
            &["test.max_unconfined_strain", "< 1"],
        ),
        (
            "snapshots = false",
            "snapshots = false\npost_peak_strain = nan",
            None,
            &["test.post_peak_strain"],
        ),
        (
            "snapshots = false",
            "snapshots = false\nsettle_ke = -1.0",
            None,
            &["test.settle_ke"],
        ),
        (
            "snapshots = false",
            "snapshots = false\nrecord_every = 0",
            None,
            &["test.record_every", "1 to"],
        ),
        (
            "snapshots = false",
            "snapshots = false\nsmooth_strain = 0.0",
            None,
            &["test.smooth_strain", "0 < value ≤ 0.05"],
        ),
        (
            "snapshots = false",
            "snapshots = false\nsmooth_strain = 0.2",
            None,
            &["test.smooth_strain"],
        ),
        (
            "snapshots = false",
            "snapshots = false\npeak_drop = 1.0",
            None,
            &["test.peak_drop", "< 1"],
        ),
        (
            "snapshots = false",
            "snapshots = false\npeak_drop_strain = nan",
            None,
            &["test.peak_drop_strain"],
        ),
        (
            "snapshots = false",
            "snapshots = false\nplateau_modulus_fraction = -0.1",
            None,
            &["test.plateau_modulus_fraction"],
        ),
        (
            "snapshots = false",
            "snapshots = false\nmax_inertial_number = 0.0",
            None,
            &["test.max_inertial_number", "> 0"],
        ),
        (
            "snapshots = false",
            "snapshots = false\nsettle_displacement = -1.0",
            None,
            &["test.settle_displacement", "≥ 0"],
        ),
        ("snapshots = false", "snapshots = false\nskin = -1e-4", None, &["test.skin", "≥ 0"]),
        (
            "snapshots = false",
            "snapshots = false\nskin = 1.0",
            None,
            &["test.skin", "mean particle diameters"],
        ),
        ("dt = 5e-6", "dt = 1e-3", None, &["test.dt", "stability limit"]),
        ("dt = 5e-6", "dt = 0.0", None, &["test.dt", "> 0"]),
        (
            "dt = 5e-6",
            "dt = 1e-12",
            Some("max_settle_time ="),
            &["test.max_settle_time", "steps"],
        ),
        ("die_speed = 0.8", "die_speed = 1e4", None, &["test.die_speed", "per step"]),
        (
            "consolidation_strain_rate = 20.0",
            "consolidation_strain_rate = 1e7",
            None,
            &["test.consolidation_strain_rate", "per step"],
        ),
        ("seeds = [1]", "seeds = [1]\ngravity = 1e12", None, &["test.gravity", "per step"]),
        (
            "max_settle_time = 0.02",
            "max_settle_time = 1e9",
            None,
            &["test.max_settle_time", "steps per stage"],
        ),
        (
            "restitution = 0.5\nfriction = 0.5",
            "restitution = 2.0\nfriction = 0.5",
            Some("restitution = 2.0"),
            &["law", "restitution"],
        ),
        ("type = \"eepa\"", "type = \"eepaa\"", None, &["law.type", "did you mean `eepa`"]),
        (
            "[test]",
            "[walls]\nyoungs_modulus = nan\npoisson_ratio = 0.3\n\n[test]",
            Some("youngs_modulus = nan"),
            &["walls.youngs_modulus"],
        ),
        (
            "hold_time = 0.001",
            "hold_tme = 0.001",
            None,
            &["hold_tme", "did you mean `hold_time`"],
        ),
        ("min = 0.45e-3", "min = -0.45e-3", None, &["particles.distribution", "min"]),
    ];
    let mut failed = Vec::new();
    for (from, to, needle, frags) in cases {
        let text = with(from, to);
        let needle = needle.unwrap_or_else(|| to.lines().last().unwrap());
        let line = 1 + text.lines().position(|l| l.contains(needle)).unwrap();
        match dem_lab::EptMaterial::from_str_named(&text, "m.toml") {
            Ok(_) => failed.push(format!("`{to}`: accepted")),
            Err(e) => {
                let msg = format!("{e:#}");
                let located = e.chain().any(|c| c.downcast_ref::<dem_io::ScenarioError>().is_some());
                let at = format!("m.toml:{line}:");
                if !located || !msg.contains(&at) || frags.iter().any(|f| !msg.contains(f)) {
                    failed.push(format!("`{to}`: expected {at} and {frags:?}, got: {msg}"));
                }
            }
        }
    }
    assert!(failed.is_empty(), "{}", failed.join("\n"));
}
