//! Broken scenarios: each one exits with code 2 and a message naming the file, the line and the
//! key; none panics; and a failed run leaves an existing output folder untouched.
#![allow(clippy::unwrap_used)]

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const BASE: &str = r#"gravity = [0.0, 0.0, -9.81]
skin = 1e-4
seed = 1

[domain]
lo = [0.0, 0.0, 0.0]
hi = [0.01, 0.01, 0.01]
periodic = [false, false, false]

[[material]]
name = "glass"
density = 2500.0
youngs_modulus = 1e7
poisson_ratio = 0.3

[[interaction]]
materials = ["glass", "glass"]
law = { type = "hertz_mindlin", restitution = 0.5, friction = 0.5 }

[[wall]]
type = "plane"
material = "glass"
point = [0.0, 0.0, 0.0]
normal = [0.0, 0.0, 1.0]

[[particles]]
material = "glass"
lattice = { lo = [0.0, 0.0, 0.0], hi = [0.01, 0.01, 0.005] }
radius = 0.001

[[stage]]
time = 0.001

[output]
csv_every = 10
"#;

const LAW: &str = r#"law = { type = "hertz_mindlin", restitution = 0.5, friction = 0.5 }"#;
const LATTICE: &str = "lattice = { lo = [0.0, 0.0, 0.0], hi = [0.01, 0.01, 0.005] }";

/// Where the error must point.
enum Loc {
    /// The scenario line carrying the `#!` marker.
    Marker,
    /// A line of another file in the case's folder.
    File(&'static str, usize),
    /// A line of the scenario.
    Line(usize),
}

struct Case {
    name: &'static str,
    edits: &'static [(&'static str, &'static str)],
    files: &'static [(&'static str, &'static str)],
    expect: &'static [&'static str],
    at: Loc,
}

const fn case(name: &'static str, edits: &'static [(&'static str, &'static str)], expect: &'static [&'static str]) -> Case {
    Case {
        name,
        edits,
        files: &[],
        expect,
        at: Loc::Marker,
    }
}

fn cases() -> Vec<Case> {
    vec![
        case("unknown_top_level_key", &[("seed = 1", "sede = 1 #!")], &["unknown field `sede`", "did you mean `seed`?"]),
        case(
            "misspelt_law_name",
            &[(LAW, r#"law = { type = "hertz_mindlinn", restitution = 0.5, friction = 0.5 } #!"#)],
            &["unknown variant `hertz_mindlinn`", "did you mean `hertz_mindlin`?"],
        ),
        case(
            "unknown_law_parameter",
            &[(LAW, r#"law = { type = "hertz_mindlin", restitution = 0.5, frction = 0.5 } #!"#)],
            &["frction", "did you mean `friction`?"],
        ),
        case("wrong_type", &[("skin = 1e-4", "skin = \"small\" #!")], &["key `skin`", "invalid type"]),
        case(
            "wrong_type_in_law",
            &[(LAW, r#"law = { type = "hertz_mindlin", restitution = "high", friction = 0.5 } #!"#)],
            &["key `interaction[0].law.restitution`", "invalid type"],
        ),
        case("negative_radius", &[("radius = 0.001", "radius = -0.001 #!")], &["key `radius` = -0.001", "> 0"]),
        case("poisson_ratio_too_large", &[("poisson_ratio = 0.3", "poisson_ratio = 0.6 #!")], &["key `poisson_ratio` = 0.6", "-1 < ν < 0.5"]),
        case("missing_particle_file", &[(LATTICE, "file = \"missing.csv\" #!")], &["key `file`", "missing.csv", "cannot read"]),
        case("dt_above_stability_limit", &[("skin = 1e-4", "skin = 1e-4\ndt = 1e-3 #!")], &["dt", "stability limit", "force_dt"]),
        Case {
            name: "overlapping_listed_particles",
            edits: &[(LATTICE, "file = \"bed.csv\"")],
            files: &[("bed.csv", "id,x,y,z\n1,0.005,0.005,0.002\n2,0.0055,0.005,0.002\n")],
            expect: &["overlap", "id 1", "id 2"],
            at: Loc::File("bed.csv", 3),
        },
        case(
            "overlapping_generated_particles",
            &[("[output]", "[[particles]]\nmaterial = \"glass\"\nlattice = { lo = [0.0, 0.0, 0.0], hi = [0.01, 0.01, 0.003] } #!\nradius = 0.001\n\n[output]")],
            &["overlap", "lattice"],
        ),
        case("empty_domain", &[("hi = [0.01, 0.01, 0.01]", "hi = [0.01, 0.01, 0.0] #!")], &["key `hi`", "hi > lo"]),
        case(
            "unknown_material_in_interaction",
            &[("materials = [\"glass\", \"glass\"]", "materials = [\"glass\", \"glas\"] #!")],
            &["unknown material `glas`", "did you mean `glass`?"],
        ),
        case(
            "restitution_out_of_range",
            &[(LAW, r#"law = { type = "hertz_mindlin", restitution = 1.5, friction = 0.5 } #!"#)],
            &["key `restitution` = 1.5", "restitution ≤ 1"],
        ),
        case("missing_required_key", &[("[[material]]", "[[material]] #!"), ("youngs_modulus = 1e7\n", "")], &["missing field `youngs_modulus`"]),
        case("wall_normal_zero", &[("normal = [0.0, 0.0, 1.0]", "normal = [0.0, 0.0, 0.0] #!")], &["key `normal`", "non-zero"]),
        case("negative_skin", &[("skin = 1e-4", "skin = -1e-4 #!")], &["key `skin` = -0.0001", "≥ 0"]),
        case(
            "periodic_axis_too_short",
            &[
                ("periodic = [false, false, false]", "periodic = [true, false, false] #!"),
                ("hi = [0.01, 0.01, 0.01]", "hi = [0.005, 0.01, 0.01]"),
                ("hi = [0.01, 0.01, 0.005]", "hi = [0.005, 0.01, 0.005]"),
            ],
            &["key `periodic`", "periodic axis x", "at least"],
        ),
        case("stage_without_bound", &[("[[stage]]\ntime = 0.001", "[[stage]] #!\nkinetic_energy_below = 1e-9")], &["`time`", "`steps`"]),
        case("unknown_wall_type", &[("type = \"plane\"", "type = \"plain\" #!")], &["unknown variant `plain`", "did you mean `plane`?"]),
        Case {
            name: "particle_file_bad_number",
            edits: &[(LATTICE, "file = \"bed.csv\"")],
            files: &[("bed.csv", "# a comment\nid,x,y,z\n1,0.005,abc,0.002\n")],
            expect: &["column `y`", "not a number"],
            at: Loc::File("bed.csv", 3),
        },
        case("output_every_and_interval", &[("csv_every = 10", "csv_every = 10\ncsv_interval = 0.001 #!")], &["`csv_every`", "`csv_interval`"]),
        case(
            "random_insertion_too_dense",
            &[(LATTICE, "random = { lo = [0.0, 0.0, 0.0], hi = [0.01, 0.01, 0.005], count = 1000 } #!")],
            &["key `count` = 1000", "could only insert"],
        ),
        case("unknown_particle_material", &[("[[particles]]\nmaterial = \"glass\"", "[[particles]]\nmaterial = \"sand\" #!")], &["unknown material `sand`"]),
        case("toml_syntax_error", &[("seed = 1", "seed = = 1 #!")], &["key `seed`"]),
        case("lattice_outside_domain", &[(LATTICE, "lattice = { lo = [0.0, 0.0, 0.0], hi = [0.02, 0.01, 0.005] } #!")], &["outside the domain"]),
        case(
            "missing_wall_interaction",
            &[(
                "[[wall]]\ntype = \"plane\"\nmaterial = \"glass\"",
                "[[material]]\nname = \"steel\"\ndensity = 7800.0\nyoungs_modulus = inf\npoisson_ratio = 0.3\n\n[[wall]]\ntype = \"plane\"\nmaterial = \"steel\" #!",
            )],
            &["key `material`", "no [[interaction]]", "wall[0]", "`steel`", "interact = false"],
        ),
        case(
            "interact_false_with_a_law",
            &[("materials = [\"glass\", \"glass\"]", "materials = [\"glass\", \"glass\"]\ninteract = false #!")],
            &["key `interact` = false", "`law`"],
        ),
        case(
            "lost_particles_unknown_value",
            &[("periodic = [false, false, false]", "periodic = [false, false, false]\nlost_particles = \"keep\" #!")],
            &["key `lost_particles` = \"keep\"", "\"warn\"", "\"remove\"", "\"stop\""],
        ),
        case(
            "count_not_a_whole_number",
            &[(LATTICE, "random = { lo = [0.0, 0.0, 0.0], hi = [0.01, 0.01, 0.005], count = 2.5 } #!")],
            &["key `particles[0].random.count`", "whole number"],
        ),
        case(
            "count_above_the_memory_limit",
            &[
                ("hi = [0.01, 0.01, 0.01]", "hi = [1.0, 1.0, 1.0]"),
                (LATTICE, "random = { lo = [0.0, 0.0, 0.0], hi = [1.0, 1.0, 1.0], count = 1e12 } #!"),
            ],
            &["key `count` = 1000000000000", "1000000000000 particles", "TB", "DEM_MEMORY_LIMIT"],
        ),
        Case {
            name: "no_stage",
            edits: &[("[[stage]]\ntime = 0.001\n", "")],
            files: &[],
            expect: &["[[stage]]"],
            at: Loc::Line(1),
        },
    ]
}

fn dem(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_dem"))
        .args(args)
        .env("RUST_LOG", "warn")
        .output()
        .unwrap()
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("dem-cli-broken-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn snapshot(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let e = e.unwrap();
            (e.file_name().to_string_lossy().to_string(), std::fs::read(e.path()).unwrap())
        })
        .collect()
}

#[test]
fn every_broken_scenario_is_refused_with_file_line_and_key() {
    let cases = cases();
    assert!(cases.len() >= 15);
    let mut failures = Vec::new();
    for c in &cases {
        let dir = tmp(c.name);
        let mut text = BASE.to_string();
        for (from, to) in c.edits {
            assert!(
                text.contains(from),
                "case {}: edit target `{from}` not in the base scenario",
                c.name
            );
            text = text.replacen(from, to, 1);
        }
        for (f, content) in c.files {
            std::fs::write(dir.join(f), content).unwrap();
        }
        let path = dir.join(format!("{}.toml", c.name));
        std::fs::write(&path, &text).unwrap();
        let p = path.display().to_string();
        let loc = match c.at {
            Loc::Marker => {
                let line = text
                    .lines()
                    .position(|l| l.contains("#!"))
                    .unwrap_or_else(|| panic!("case {}: no marker", c.name))
                    + 1;
                format!("{p}:{line}:")
            }
            Loc::File(f, line) => format!("{}:{line}:", dir.join(f).display()),
            Loc::Line(line) => format!("{p}:{line}:"),
        };
        // dem check
        let out = dem(&["check", &p]);
        let stderr = String::from_utf8_lossy(&out.stderr).to_string();
        let code = out.status.code();
        let mut bad = Vec::new();
        if code != Some(2) {
            bad.push(format!("exit code {code:?}, expected 2"));
        }
        if stderr.contains("panicked") {
            bad.push("panicked".to_string());
        }
        let first = stderr.lines().next().unwrap_or("");
        if !first.starts_with(&format!("error: {loc}")) {
            bad.push(format!("first line does not start with `error: {loc}`"));
        }
        for e in c.expect {
            if !first.contains(e) {
                bad.push(format!("message lacks `{e}`"));
            }
        }
        // dem run into an existing output folder that claims to be this scenario's: untouched
        let out_dir = dir.join("out");
        std::fs::create_dir_all(&out_dir).unwrap();
        std::fs::write(out_dir.join("scenario.toml"), &text).unwrap();
        std::fs::write(out_dir.join("series.csv"), "old series\n").unwrap();
        std::fs::write(out_dir.join("particles_000000.vtu"), "old snapshot").unwrap();
        std::fs::write(out_dir.join("notes.txt"), "keep me").unwrap();
        let before = snapshot(&out_dir);
        let run = dem(&["run", &p, "--out", &out_dir.display().to_string(), "--quiet"]);
        let run_err = String::from_utf8_lossy(&run.stderr).to_string();
        if run.status.code() != Some(2) || run_err.contains("panicked") {
            bad.push(format!("dem run: exit code {:?}: {run_err}", run.status.code()));
        }
        if snapshot(&out_dir) != before {
            bad.push("dem run changed the existing output folder".into());
        }
        if !bad.is_empty() {
            failures.push(format!(
                "case {}: {}\n--- scenario ---\n{text}\n--- stderr ---\n{stderr}",
                c.name,
                bad.join("; ")
            ));
        } else {
            println!("{}: {first}", c.name);
            let _ = std::fs::remove_dir_all(&dir);
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {} cases failed:\n{}",
        failures.len(),
        cases.len(),
        failures.join("\n\n")
    );
}

#[test]
fn the_base_scenario_is_valid() {
    let dir = tmp("base");
    let path = dir.join("base.toml");
    std::fs::write(&path, BASE).unwrap();
    let out = dem(&["check", &path.display().to_string()]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{stdout}\n{}", String::from_utf8_lossy(&out.stderr));
    assert!(stdout.contains("particles: 32"), "{stdout}");
    assert!(stdout.contains("stability limit"), "{stdout}");
    assert!(stdout.contains("particle-steps"), "{stdout}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_foreign_output_folder_is_refused_unless_forced() {
    let dir = tmp("foreign");
    let path = dir.join("base.toml");
    std::fs::write(&path, BASE).unwrap();
    let p = path.display().to_string();
    let out_dir = dir.join("out");
    std::fs::create_dir_all(&out_dir).unwrap();
    std::fs::write(out_dir.join("scenario.toml"), "# another scenario\n").unwrap();
    std::fs::write(out_dir.join("notes.txt"), "keep me").unwrap();
    let before = snapshot(&out_dir);
    let o = out_dir.display().to_string();
    let r = dem(&["run", &p, "--out", &o, "--quiet"]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(2), "{err}");
    assert!(err.contains("different scenario") && err.contains("--force"), "{err}");
    assert_eq!(snapshot(&out_dir), before);
    // the same scenario's own folder may be rerun; --force takes a foreign one
    let r = dem(&["run", &p, "--out", &o, "--quiet", "--force"]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let after = snapshot(&out_dir);
    assert_eq!(after["notes.txt"], b"keep me");
    assert_eq!(after["scenario.toml"], BASE.as_bytes());
    // snapshots are named by step; the zero-padded width is the writer's business
    assert!(
        after.keys().any(|f| f.starts_with("particles_0") && f.ends_with(".vtu")),
        "no step-0 particle snapshot in {:?}",
        after.keys().collect::<Vec<_>>()
    );
    for f in ["particles.pvd", "walls.pvd", "series.csv", "summary.json", "checkpoint.ckpt"] {
        assert!(after.contains_key(f), "{f} missing");
    }
    let r = dem(&["run", &p, "--out", &o, "--quiet"]);
    assert!(
        r.status.success(),
        "rerun into its own folder: {}",
        String::from_utf8_lossy(&r.stderr)
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// A binary STL of a 1 cm × 1 cm floor at z = 0 (two triangles).
fn floor_stl() -> Vec<u8> {
    let mut b = vec![0u8; 80];
    b.extend_from_slice(&2u32.to_le_bytes());
    let l = 0.01f32;
    for t in [
        [[0.0, 0.0, 0.0], [l, 0.0, 0.0], [l, l, 0.0]],
        [[0.0, 0.0, 0.0], [l, l, 0.0], [0.0, l, 0.0]],
    ] {
        for c in [0.0f32, 0.0, 1.0] {
            b.extend_from_slice(&c.to_le_bytes());
        }
        for v in t {
            for c in v {
                b.extend_from_slice(&c.to_le_bytes());
            }
        }
        b.extend_from_slice(&[0, 0]);
    }
    b
}

fn dem_in(cwd: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_dem"))
        .args(args)
        .current_dir(cwd)
        .env("RUST_LOG", "warn")
        .output()
        .unwrap()
}

#[test]
fn stl_paths_resolve_against_the_scenario_folder_and_resume_works_from_anywhere() {
    let dir = tmp("stl");
    std::fs::create_dir_all(dir.join("cases")).unwrap();
    std::fs::write(dir.join("cases/floor.stl"), floor_stl()).unwrap();
    let text = BASE
        .replace(
            "type = \"plane\"\nmaterial = \"glass\"\npoint = [0.0, 0.0, 0.0]\nnormal = [0.0, 0.0, 1.0]",
            "type = \"mesh\"\nmaterial = \"glass\"\nfile = \"floor.stl\"",
        )
        .replace("time = 0.001", "steps = 20")
        .replace("csv_every = 10", "csv_every = 10\ncheckpoint_every = 10");
    assert!(text.contains("floor.stl"));
    std::fs::write(dir.join("cases/mesh.toml"), &text).unwrap();
    // named relative to the current folder, which is not the scenario's
    let r = dem_in(&dir, &["run", "cases/mesh.toml", "--out", "out", "--quiet"]);
    assert!(r.status.success(), "run: {}", String::from_utf8_lossy(&r.stderr));
    // resumed from a third folder: the mesh is found through the checkpoint's scenario folder
    let ck = dir.join("out/checkpoint.ckpt").display().to_string();
    let other = tmp("stl-elsewhere");
    let r = dem_in(&other, &["resume", &ck, "--quiet"]);
    assert!(
        r.status.success(),
        "resume from another folder: {}",
        String::from_utf8_lossy(&r.stderr)
    );
    // and a missing mesh is named with the path it was looked for at
    std::fs::remove_file(dir.join("cases/floor.stl")).unwrap();
    let r = dem_in(&other, &["check", &dir.join("cases/mesh.toml").display().to_string()]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(2), "{err}");
    assert!(
        err.contains(&dir.join("cases/floor.stl").display().to_string()) && err.contains("key `file`"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
    let _ = std::fs::remove_dir_all(&other);
}

/// Must-show 3: `dem check` of a 1 m³ box with 200 spheres (r = 1 mm) finishes in under a
/// second within 500 MB of address space (the cell grid scales with the particles, not the box).
#[test]
fn check_of_a_cubic_metre_with_200_spheres_is_quick_and_small() {
    let dir = tmp("cubic-metre");
    let text = BASE
        .replace("hi = [0.01, 0.01, 0.01]", "hi = [1.0, 1.0, 1.0]")
        .replace(LATTICE, "random = { lo = [0.0, 0.0, 0.0], hi = [1.0, 1.0, 1.0], count = 200 }");
    let path = dir.join("box.toml");
    std::fs::write(&path, &text).unwrap();
    let t0 = std::time::Instant::now();
    let out = Command::new("sh")
        .arg("-c")
        .arg(format!(
            "ulimit -v 500000 && exec \"{}\" check \"{}\"",
            env!("CARGO_BIN_EXE_dem"),
            path.display()
        ))
        .env("MALLOC_ARENA_MAX", "2")
        .env("RAYON_NUM_THREADS", "2")
        .output()
        .unwrap();
    let secs = t0.elapsed().as_secs_f64();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{stdout}\n{}", String::from_utf8_lossy(&out.stderr));
    assert!(stdout.contains("particles: 200"), "{stdout}");
    assert!(secs < 1.0, "dem check took {secs:.2} s");
    let _ = std::fs::remove_dir_all(&dir);
}
