//! The powder tester with rigid clumps (issue 20): a tiny material of Thakur-style paired
//! spheres (`[particles] shape = { kind = "paired", aspect_ratio = 1.5 }`, 30 clumps of 1 mm
//! members) runs the whole sweep (fill by the scenario's `[[insertion]]`, consolidation,
//! unloading, die removal, unconfined compression); the fill mass is the count times the
//! clump's union mass (the members' overlap counted once, clumps.md §2.2: V = 9/4 π r³ for
//! AR 1.5), the fill density and porosity are read with it, every reading is finite, and the
//! run is the same bit for bit on 1 and 2 threads.
#![allow(clippy::unwrap_used)]

use std::f64::consts::PI;
use std::path::{Path, PathBuf};

const MATERIAL: &str = r#"
[particles]
distribution = { kind = "constant", radius = 0.5e-3 }   # member radius (m)
count = 30                                              # clumps
density = 2500.0
youngs_modulus = 1.0e7
poisson_ratio = 0.25
shape = { kind = "paired", aspect_ratio = 1.5 }
mass_properties = "exact"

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

[die_law]
type = "hertz_mindlin"
restitution = 0.5
friction = 0.0

[test]
die_diameter = 0.005
consolidation_stresses = [5.0e3]
seeds = [1]
consolidation_strain_rate = 20.0
unconfined_strain_rate = 20.0
die_speed = 0.8
hold_time = 0.001
relax_time = 0.0005
dt = 5e-6
max_settle_time = 0.03
max_unconfined_strain = 0.1
snapshots = false
pictures = false
"#;

fn sweep(threads: usize, tag: &str) -> (dem_lab::ept::Sweep, PathBuf) {
    let m = dem_lab::EptMaterial::from_str_named(MATERIAL, "paired.toml").unwrap();
    let out = std::env::temp_dir().join(format!("dem_ept_clumps_{tag}_{}", std::process::id()));
    std::fs::remove_dir_all(&out).ok();
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    let s = pool.install(|| dem_lab::ept::run_sweep(&m, Some(&out), None)).unwrap();
    (s, out)
}

fn read(dir: &Path, name: &str) -> String {
    std::fs::read_to_string(dir.join(name)).unwrap()
}

#[test]
fn paired_spheres_sweep() {
    dem_contact::link();
    dem_geometry::link();
    let (s, out) = sweep(1, "t1");
    assert_eq!(s.runs.len(), 1);
    let r = &s.runs[0];
    let run = out.join(dem_lab::ept::output::run_name(r.sigma_c, r.seed));
    // the deck inserts the clumps; no particle file
    let deck = read(&run, dem_lab::ept::PROGRAM_FILE);
    assert!(deck.contains("[[template]]") && deck.contains("[[insertion]]") && !deck.contains("[[particles]]"));
    let summary: serde_json::Value = serde_json::from_str(&read(&run, "summary.json")).unwrap();
    let rd = |k: &str| summary["readings"][k].as_f64().unwrap();
    assert_eq!(rd("fill_inserted_count"), 30.0, "every clump placed at step 0");
    // the union of two spheres of radius r at AR 1.5: V = 9/4 π r³ (clumps.md §2.2)
    let r_m: f64 = 0.5e-3;
    let union = 2500.0 * 2.25 * PI * r_m.powi(3);
    let mass = rd("fill_inserted_mass");
    assert!(
        (mass - 30.0 * union).abs() <= 1e-12 * mass,
        "fill mass {mass:e} kg, 30 union masses {:e} kg",
        30.0 * union
    );
    let area = PI * 0.25 * 0.005f64.powi(2);
    let rho_b = mass / (area * r.fill_height);
    assert!(
        (r.bulk_density - rho_b).abs() <= 1e-12 * rho_b,
        "bulk density {} vs {rho_b}",
        r.bulk_density
    );
    let eta = 1.0 - 30.0 * union / 2500.0 / (area * r.fill_height);
    assert!((r.fill_porosity - eta).abs() <= 1e-12, "fill porosity {} vs {eta}", r.fill_porosity);
    assert!(r.fill_porosity > 0.2 && r.fill_porosity < 0.9, "fill porosity {}", r.fill_porosity);
    for (k, v) in [
        ("fill_height", r.fill_height),
        ("bulk_density", r.bulk_density),
        ("sigma_c_reached", r.sigma_c_reached),
        ("porosity_consolidated", r.porosity_consolidated),
        ("sigma_u", r.sigma_u),
        ("strain_at_peak", r.strain_at_peak),
        ("sigma_u_max", r.sigma_u_max),
        ("coordination_at_peak", r.coordination_at_peak),
        ("inertial_unconfined", r.inertial_unconfined),
    ] {
        assert!(v.is_finite(), "{k} = {v}");
    }
    assert!(r.sigma_u > 0.0, "σu = {}", r.sigma_u);
    assert!(r.porosity_consolidated < r.fill_porosity);
    // the same bits on two threads
    let (s2, out2) = sweep(2, "t2");
    let run2 = out2.join(dem_lab::ept::output::run_name(r.sigma_c, r.seed));
    assert_eq!(read(&run, "series.csv"), read(&run2, "series.csv"), "series.csv on 1 and 2 threads");
    let r2 = &s2.runs[0];
    assert_eq!(r.sigma_u.to_bits(), r2.sigma_u.to_bits());
    assert_eq!(r.bulk_density.to_bits(), r2.bulk_density.to_bits());
    std::fs::remove_dir_all(&out).ok();
    std::fs::remove_dir_all(&out2).ok();
}
