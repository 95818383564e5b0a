#![allow(clippy::unwrap_used)]
//! Bad input to `dem cg` (the library side): configs with keys out of range, hostile cell
//! counts and kernels, broken dumps. Every refusal is a `CgInputError` or a `MemoryLimit`
//! naming the file and key (or line and column), comes before any output is written, and a
//! success writes only finite numbers.

use dem_analysis::{cg_from_config_file, CgConfig, CgInputError, Kernel, Snapshot};
use dem_core::MemoryLimit;
use std::path::{Path, PathBuf};
use std::time::Instant;

const P_HEAD: &str = "# time = 0.5\n# domain = 0 0 0 0.01 0.01 0.01 1 1 0\nid,x,y,z,vx,vy,vz,radius,mass\n";
const C_HEAD: &str = "# time = 0.5\n# domain = 0 0 0 0.01 0.01 0.01 1 1 0\nkind,i,j,xi,yi,zi,xj,yj,zj,fx,fy,fz\n";
const P_ROWS: &str =
    "1,0.004,0.005,0.002,0,0,0.1,0.0005,1e-6\n2,0.005,0.005,0.0029,0,0,0,0.0005,1e-6\n3,0.006,0.005,0.0005,0,0,0,0.0005,inf\n";
const C_ROWS: &str = "pair,2,1,0.005,0.005,0.0029,0.004,0.005,0.002,0,0,1e-3\nwall,3,0,0.006,0.005,0.0005,0.006,0.005,0,0,0,2e-3\n";
const CG: &str = "[cg]\nkernel = { type = \"gaussian\", width = 5e-4 }\ncells = [1, 1, 10]\naverage = [true, true, false]\nlo = [0.0, 0.0, 0.0]\nhi = [0.01, 0.01, 0.01]\n";

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("dem-analysis-validation-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A case folder with the dumps and a config of `cg` and `output` tables.
fn case(name: &str, particles: &str, contacts: &str, cg: &str, output: &str) -> PathBuf {
    let d = tmp(name);
    std::fs::write(d.join("p.csv"), particles).unwrap();
    std::fs::write(d.join("c.csv"), contacts).unwrap();
    let cfg = format!("[[snapshots]]\nparticles = \"p.csv\"\ncontacts = \"c.csv\"\n\n{cg}\n{output}");
    std::fs::write(d.join("cg.toml"), cfg).unwrap();
    d
}

fn good_case(name: &str) -> PathBuf {
    case(
        name,
        &format!("{P_HEAD}{P_ROWS}"),
        &format!("{C_HEAD}{C_ROWS}"),
        CG,
        "[output]\ncsv = \"out/cg.csv\"\n",
    )
}

/// Runs the case and returns the message of a refusal that is marked as bad input.
fn refused(d: &Path) -> String {
    let e = cg_from_config_file(&d.join("cg.toml")).unwrap_err();
    let msg = format!("{e:#}");
    let typed = e
        .chain()
        .any(|c| c.downcast_ref::<CgInputError>().is_some() || c.downcast_ref::<MemoryLimit>().is_some());
    assert!(typed, "not marked as bad input: {msg}");
    assert!(!d.join("out").exists(), "an output folder was created for bad input: {msg}");
    msg
}

fn has(msg: &str, parts: &[&str]) {
    for p in parts {
        assert!(msg.contains(p), "`{p}` missing from: {msg}");
    }
}

#[test]
fn a_good_config_creates_its_output_folder_and_writes_finite_fields() {
    let d = good_case("good");
    let f = cg_from_config_file(&d.join("cg.toml")).unwrap();
    assert!(f.total_mass() > 0.0);
    let text = std::fs::read_to_string(d.join("out/cg.csv")).unwrap();
    assert!(!text.contains("NaN") && !text.contains("inf"), "{text}");
    // the fixed particle (mass inf) is read and left out of the fields
    let snap = Snapshot::read_csv(&d.join("p.csv"), &d.join("c.csv")).unwrap();
    assert_eq!(snap.particles.len(), 3);
    assert!((snap.total_mass() - 2e-6).abs() < 1e-20);
}

#[test]
fn non_finite_and_negative_dump_values_are_refused_with_line_and_column() {
    let rows = [
        ("1,nan,0.005,0.002,0,0,0,0.0005,1e-6\n", "column `x`", "not finite"),
        ("1,0.004,0.005,inf,0,0,0,0.0005,1e-6\n", "column `z`", "not finite"),
        ("1,0.004,0.005,0.002,0,-inf,0,0.0005,1e-6\n", "column `vy`", "not finite"),
        ("1,0.004,0.005,0.002,0,0,0,-0.0005,1e-6\n", "column `radius`", "> 0"),
        ("1,0.004,0.005,0.002,0,0,0,0,1e-6\n", "column `radius`", "> 0"),
        ("1,0.004,0.005,0.002,0,0,0,NaN,1e-6\n", "column `radius`", "> 0"),
        ("1,0.004,0.005,0.002,0,0,0,0.0005,-1e-6\n", "column `mass`", "> 0"),
        ("1,0.004,0.005,0.002,0,0,0,0.0005,nan\n", "column `mass`", "> 0"),
        ("1,0.004,0.005,0.002,0,0,0,0.0005,-inf\n", "column `mass`", "> 0"),
        ("1,0.004,0.005,0.002,0,0,0,0.0005\n", "expected 9 fields", "found 8"),
        ("-1,0.004,0.005,0.002,0,0,0,0.0005,1e-6\n", "column `id`", "not an id"),
        (
            "1,0.004,0.005,0.002,0,0,0,0.0005,1e-6\n1,0.004,0.005,0.002,0,0,0,0.0005,1e-6\n",
            "already given on line 4",
            "id 1",
        ),
    ];
    for (k, (row, what, why)) in rows.iter().enumerate() {
        let d = case(
            &format!("p{k}"),
            &format!("{P_HEAD}{row}"),
            C_HEAD,
            CG,
            "[output]\ncsv = \"out/cg.csv\"\n",
        );
        let m = refused(&d);
        has(&m, &["p.csv:", what, why]);
        if !what.starts_with("already") {
            has(&m, &["p.csv:4"]);
        }
    }
}

#[test]
fn contacts_naming_unknown_particles_and_bad_contact_rows_are_refused() {
    let rows = [
        (
            "pair,1,9,0,0,0,0,0,0,0,0,0\n",
            "column `j`",
            "particle id 9 is not in the particle dump",
        ),
        ("wall,7,0,0,0,0,0,0,0,0,0,0\n", "column `i`", "particle id 7"),
        ("pair,1,1,0,0,0,0,0,0,0,0,0\n", "with itself", "i ≠ j"),
        ("pair,1,2,0,0,0,0,0,0,nan,0,0\n", "column `fx`", "not finite"),
        ("wall,1,0,0,0,0,0,0,inf,0,0,0\n", "column `zj`", "not finite"),
        ("wall,1,4294967296,0,0,0,0,0,0,0,0,0\n", "column `j`", "wall index"),
        ("bond,1,2,0,0,0,0,0,0,0,0,0\n", "column `kind`", "allowed: pair, wall"),
        ("pair,1,2,0,0,0\n", "expected 12 fields", "found 6"),
    ];
    for (k, (row, what, why)) in rows.iter().enumerate() {
        let d = case(
            &format!("c{k}"),
            &format!("{P_HEAD}{P_ROWS}"),
            &format!("{C_HEAD}{row}"),
            CG,
            "[output]\ncsv = \"out/cg.csv\"\n",
        );
        let m = refused(&d);
        has(&m, &["c.csv:4", what, why]);
    }
}

#[test]
fn broken_dump_headers_are_refused() {
    let heads = [
        ("# time = nan\n# domain = 0 0 0 0.01 0.01 0.01 1 1 0\n", "is not a time"),
        (
            "# time = 0.5\n# domain = 0 0 0 -0.01 0.01 0.01 1 1 0\n",
            "hi must be greater than lo",
        ),
        ("# time = 0.5\n# domain = 0 0 0 inf 0.01 0.01 1 1 0\n", "finite"),
        ("# time = 0.5\n# domain = 0 0 0 0.01 0.01 0.01 2 1 0\n", "periodic flags"),
        ("# time = 0.5\n# domain = 0 0 0 0.01 0.01\n", "nine numbers"),
        ("# time = 0.5\n", "missing `# time = ...` or `# domain = ...`"),
    ];
    for (k, (head, why)) in heads.iter().enumerate() {
        let d = case(
            &format!("h{k}"),
            &format!("{head}id,x,y,z,vx,vy,vz,radius,mass\n{P_ROWS}"),
            &format!("{C_HEAD}{C_ROWS}"),
            CG,
            "[output]\ncsv = \"out/cg.csv\"\n",
        );
        has(&refused(&d), &["p.csv", why]);
    }
    // a contact dump of another instant
    let d = case(
        "hmix",
        &format!("{P_HEAD}{P_ROWS}"),
        &format!("{}{C_ROWS}", C_HEAD.replace("time = 0.5", "time = 0.7")),
        CG,
        "[output]\ncsv = \"out/cg.csv\"\n",
    );
    has(&refused(&d), &["c.csv", "differs from that of the particle dump"]);
    // missing dump: the path is named
    let d = good_case("missing");
    std::fs::remove_file(d.join("c.csv")).unwrap();
    has(&refused(&d), &["c.csv: cannot read the contact dump"]);
}

#[test]
fn config_keys_out_of_range_are_refused_naming_file_and_key() {
    let out = "[output]\ncsv = \"out/cg.csv\"\n";
    let cases: Vec<(String, &str, Vec<&str>)> = vec![
        (CG.replace("width = 5e-4", "width = -5e-4"), out, vec!["kernel.width", "allowed"]),
        (CG.replace("width = 5e-4", "width = nan"), out, vec!["kernel.width"]),
        (
            CG.replace("width = 5e-4", "width = 5e-4, cutoff_factor = inf"),
            out,
            vec!["kernel.cutoff_factor"],
        ),
        (
            CG.replace("{ type = \"gaussian\", width = 5e-4 }", "{ type = \"lucy\", cutoff = 1e-300 }"),
            out,
            vec!["kernel.cutoff"],
        ),
        (
            CG.replace("cells = [1, 1, 10]", "cells = [1, 0, 10]"),
            out,
            vec!["cells[1] = 0", "≥ 1"],
        ),
        (
            CG.replace("cells = [1, 1, 10]", "cells = [1, -3, 10]"),
            out,
            vec!["invalid cg config", "cells"],
        ),
        (
            CG.replace("hi = [0.01, 0.01, 0.01]", "hi = [0.01, 0.01, -0.01]"),
            out,
            vec!["[cg] lo", "axis z"],
        ),
        (
            CG.replace("lo = [0.0, 0.0, 0.0]", "lo = [0.0, 0.0, nan]"),
            out,
            vec!["[cg] lo", "finite"],
        ),
        (format!("{CG}frame_offset = [inf, 0, 0]\n"), out, vec!["frame_offset", "finite"]),
        (CG.to_string(), "", vec!["[output]", "nothing to write"]),
        (
            CG.to_string(),
            "[output]\npng = \"out/p.png\"\npng_quantities = [\"szz\"]\n",
            vec!["png_quantities", "`szz`", "s_zz"],
        ),
        (
            CG.replace("average = [true, true, false]", "average = [false, true, false]")
                .replace("cells = [1, 1, 10]", "cells = [4, 1, 10]"),
            "[output]\npng = \"out/p.png\"\n",
            vec!["[output] png", "exactly one axis"],
        ),
        (
            CG.to_string(),
            "[output]\ncsv = \"p.csv\"\n",
            vec!["[output] csv", "overwrite an input dump"],
        ),
        (CG.to_string(), "[output]\ncsv = \"x.csv\"\nvti = \"x.csv\"\n", vec!["both write"]),
        (format!("{CG}bogus = 1\n"), out, vec!["invalid cg config", "bogus"]),
    ];
    for (k, (cg, output, parts)) in cases.iter().enumerate() {
        let d = case(
            &format!("k{k}"),
            &format!("{P_HEAD}{P_ROWS}"),
            &format!("{C_HEAD}{C_ROWS}"),
            cg,
            output,
        );
        let m = refused(&d);
        has(&m, &["cg.toml"]);
        has(&m, parts);
    }
}

#[test]
fn huge_cell_counts_are_refused_with_the_estimate_not_wrapped() {
    let out = "[output]\ncsv = \"out/cg.csv\"\n";
    for cells in [
        "[4294967296, 4294967296, 1]",
        "[1000000, 1000000, 1000000]",
        "[9223372036854775807, 3, 1]",
    ] {
        let cg = CG
            .replace("cells = [1, 1, 10]", &format!("cells = {cells}"))
            .replace("average = [true, true, false]", "average = [false, false, false]");
        let d = case("huge", &format!("{P_HEAD}{P_ROWS}"), &format!("{C_HEAD}{C_ROWS}"), &cg, out);
        let t = Instant::now();
        let e = cg_from_config_file(&d.join("cg.toml")).unwrap_err();
        assert!(t.elapsed().as_secs_f64() < 5.0);
        let m = format!("{e:#}");
        assert!(e.chain().any(|c| c.downcast_ref::<MemoryLimit>().is_some()), "{m}");
        has(&m, &["cg.toml", "[cg] cells", "DEM_MEMORY_LIMIT"]);
    }
    // beyond what TOML integers hold: a parse error naming the line
    let cg = CG.replace("cells = [1, 1, 10]", "cells = [18446744073709551615, 1, 1]");
    let d = case("toml-huge", &format!("{P_HEAD}{P_ROWS}"), &format!("{C_HEAD}{C_ROWS}"), &cg, out);
    has(&refused(&d), &["cg.toml", "line 7", "too large"]);
    // the library path refuses a wrapping count too (checked multiplication)
    let cfg = CgConfig::new(Kernel::Lucy { cutoff: 1e-3 }, [1 << 32, 1 << 32, 1]);
    let d = good_case("lib3");
    let snap = Snapshot::read_csv(&d.join("p.csv"), &d.join("c.csv")).unwrap();
    let e = dem_analysis::compute_fields(&snap, &cfg).unwrap_err();
    assert!(e.chain().any(|c| c.downcast_ref::<MemoryLimit>().is_some()), "{e:#}");
}

#[test]
fn kernels_far_wider_than_the_cells_are_refused_not_run_for_hours() {
    let out = "[output]\ncsv = \"out/cg.csv\"\n";
    // periodic x and y: every periodic image would be visited
    let cg = CG
        .replace("width = 5e-4", "width = 1e3")
        .replace("average = [true, true, false]", "average = [false, false, false]")
        .replace("cells = [1, 1, 10]", "cells = [10, 10, 10]");
    let d = case("wide", &format!("{P_HEAD}{P_ROWS}"), &format!("{C_HEAD}{C_ROWS}"), &cg, out);
    let t = Instant::now();
    has(
        &refused(&d),
        &["p.csv", "[cg]", "one kernel deposit", "narrower kernel or fewer cells"],
    );
    assert!(t.elapsed().as_secs_f64() < 5.0);
}

#[test]
fn a_particle_far_outside_a_non_periodic_grid_costs_nothing() {
    let far = "4,0.005,0.005,1e300,0,0,0,0.0005,1e-6\n";
    let d = case(
        "far",
        &format!("{P_HEAD}{P_ROWS}{far}"),
        &format!("{C_HEAD}{C_ROWS}"),
        &CG.replace("width = 5e-4", "width = 1e-3"),
        "[output]\ncsv = \"out/cg.csv\"\n",
    );
    let t = Instant::now();
    let f = cg_from_config_file(&d.join("cg.toml")).unwrap();
    assert!(t.elapsed().as_secs_f64() < 5.0);
    assert!(f.density.iter().all(|x| x.is_finite()));
}

#[test]
fn finite_dumps_whose_sums_overflow_are_refused_and_nothing_is_written() {
    let rows = "1,0.004,0.005,0.002,1e200,0,0,0.0005,1e200\n";
    let d = case(
        "overflow",
        &format!("{P_HEAD}{rows}"),
        C_HEAD,
        CG,
        "[output]\ncsv = \"out/cg.csv\"\nvti = \"out/cg.vti\"\n",
    );
    let e = cg_from_config_file(&d.join("cg.toml")).unwrap_err();
    let m = format!("{e:#}");
    assert!(e.chain().any(|c| c.downcast_ref::<CgInputError>().is_some()), "{m}");
    has(&m, &["nothing was written", "overflow"]);
    assert!(!d.join("out/cg.csv").exists() && !d.join("out/cg.vti").exists());
}

#[test]
fn an_output_folder_that_cannot_be_created_is_named() {
    let d = good_case("nofolder");
    std::fs::write(d.join("blocker"), "a file, not a folder").unwrap();
    let cfg = format!("[[snapshots]]\nparticles = \"p.csv\"\ncontacts = \"c.csv\"\n\n{CG}\n[output]\ncsv = \"blocker/sub/cg.csv\"\n");
    std::fs::write(d.join("cg.toml"), cfg).unwrap();
    let e = cg_from_config_file(&d.join("cg.toml")).unwrap_err();
    let m = format!("{e:#}");
    has(&m, &["blocker", "cannot create the output folder"]);
}
