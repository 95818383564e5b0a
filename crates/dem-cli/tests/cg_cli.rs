//! Coarse-graining from the command line (issue 21): `dem run examples/cg/bed.toml` settles a
//! bed and writes the contact network and the `dem cg` dumps at its last step; `dem cg` on a
//! copy of `examples/cg/cg.toml` turns them into a σzz profile that equals the weight of the
//! material above, g ∫_z^∞ ρ dz' from the same profile, within 5 % in the bulk of the bed
//! (measured: about 0.1 %). `dem heap` on the same folder gives the solid fraction of a box in
//! that band within 0.03 of the coarse-grained ρ/ρ_p.
#![allow(clippy::unwrap_used)]

use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn dem(args: &[&str]) {
    let o = Command::new(env!("CARGO_BIN_EXE_dem")).args(args).output().unwrap();
    assert!(
        o.status.success(),
        "dem {args:?}: {}\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
}

#[test]
fn dem_run_then_dem_cg_gives_the_weight_of_the_bed_above() {
    let tmp = std::env::temp_dir().join(format!("dem-cg-cli-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&tmp);
    std::fs::create_dir_all(&tmp).unwrap();
    let out = tmp.join("bed");
    let bed = root().join("examples/cg/bed.toml");
    dem(&["run", bed.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    for f in [
        "contacts_000040000.vtu",
        "contacts.pvd",
        "cg_particles_000040000.csv",
        "cg_contacts_000040000.csv",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let net = std::fs::read_to_string(out.join("contacts_000040000.vtu")).unwrap();
    for a in ["normal_force", "tangential_force", "branch", "overlap", "id_i", "id_j"] {
        assert!(net.contains(&format!("Name=\"{a}\"")), "the network lacks `{a}`");
    }
    // the shipped config, pointed at this run's folder
    let cfg = std::fs::read_to_string(root().join("examples/cg/cg.toml"))
        .unwrap()
        .replace("../../out/cg-bed/", "bed/");
    assert!(cfg.contains("bed/cg_particles_000040000.csv"));
    std::fs::write(tmp.join("cg.toml"), cfg).unwrap();
    dem(&["cg", tmp.join("cg.toml").to_str().unwrap()]);

    let text = std::fs::read_to_string(out.join("cg.csv")).unwrap();
    let mut lines = text.lines().filter(|l| !l.starts_with('#'));
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |n: &str| header.iter().position(|h| *h == n).unwrap();
    let (cz, crho, cszz) = (col("z"), col("density"), col("s_zz"));
    let rows: Vec<Vec<f64>> = lines.map(|l| l.split(',').map(|x| x.parse().unwrap()).collect()).collect();
    let h = rows[1][cz] - rows[0][cz];
    let g = 9.81;
    let mut worst: f64 = 0.0;
    let mut n = 0;
    for c in 0..rows.len() {
        let w = g * (rows[c + 1..].iter().map(|r| r[crho]).sum::<f64>() + 0.5 * rows[c][crho]) * h;
        let z = rows[c][cz];
        // the bulk: a kernel width and more from the floor and from the free surface (≈ 6 mm)
        if (0.0015..=0.0045).contains(&z) {
            worst = worst.max((rows[c][cszz] / w - 1.0).abs());
            n += 1;
        }
    }
    println!("σzz against the weight above, {n} cells between 1.5 and 4.5 mm: worst |σzz/W − 1| = {worst:.2e}");
    assert!(n >= 5, "{n} cells in the band");
    assert!(worst < 0.05, "σzz departs from the weight above by {worst:e}");

    // `dem heap` on the same folder: the solid fraction of a box inside the bed (away from the
    // periodic sides, whose spheres stick out across the boundary, and from the floor and the
    // free surface) against the coarse-grained density of the same band, ρ/ρ_p
    let band: Vec<f64> = rows
        .iter()
        .filter(|r| (0.0015..=0.0045).contains(&r[cz]))
        .map(|r| r[crho] / 2500.0)
        .collect();
    let phi_cg = band.iter().sum::<f64>() / band.len() as f64;
    let o = Command::new(env!("CARGO_BIN_EXE_dem"))
        .args([
            "heap",
            out.to_str().unwrap(),
            "--box",
            "0.002,0.002,0.0015,0.008,0.008,0.0045",
            "--json",
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "dem heap: {}", String::from_utf8_lossy(&o.stderr));
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let phi = j["solid_fraction"]["lattice"].as_f64().unwrap();
    let phi_c = j["solid_fraction"]["centres"].as_f64().unwrap();
    println!("dem heap: φ = {phi:.4} (centres {phi_c:.4}); coarse-grained ρ/ρ_p = {phi_cg:.4}");
    assert_eq!(j["spheres"].as_u64(), Some(650));
    assert!((0.5..0.68).contains(&phi), "φ = {phi}: not a settled bed of spheres");
    assert!((phi - phi_cg).abs() < 0.03, "φ = {phi} against the coarse-grained {phi_cg}");
    assert!((phi - phi_c).abs() < 0.05, "φ = {phi} against the centres estimate {phi_c}");
    let _ = std::fs::remove_dir_all(&tmp);
}

/// `dem heap` refuses what it cannot measure with exit code 2 and a message naming the flag
/// or the file.
#[test]
fn dem_heap_bad_input() {
    let tmp = std::env::temp_dir().join(format!("dem-heap-bad-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&tmp);
    std::fs::create_dir_all(&tmp).unwrap();
    let missing = tmp.join("nothing_here.vtu");
    let dir = tmp.to_str().unwrap();
    let cases: [(Vec<&str>, &str); 5] = [
        (
            vec!["heap", missing.to_str().unwrap(), "--plate-radius", "0.01"],
            "nothing_here.vtu",
        ),
        (vec!["heap", dir], "nothing to measure"),
        (vec!["heap", dir, "--box", "0,0,0"], "--box"),
        (vec!["heap", dir, "--cylinder", "0,0,0.01,0,nan"], "--cylinder"),
        (vec!["heap", dir, "--plate-radius", "0.01", "--fit", "0.2"], "--fit"),
    ];
    for (args, needle) in cases {
        let o = Command::new(env!("CARGO_BIN_EXE_dem")).args(&args).output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "dem {args:?}: {err}");
        assert!(err.contains(needle), "dem {args:?}: the message does not name `{needle}`: {err}");
        assert!(!err.contains("panicked"), "dem {args:?}: {err}");
    }
    let _ = std::fs::remove_dir_all(&tmp);
}
