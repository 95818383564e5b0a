//! A tiny powder-tester material (40 spheres, σc = 5 and 20 kPa, one seed, short stages; a
//! sweep takes under a second), shared by the `dem ept` kill test (`ept_kill.rs`) and the JSON
//! test (`ept_json.rs`).
#![allow(dead_code)]

/// The material file (TOML).
pub const MATERIAL: &str = r#"# A tiny EPT material for the command-line tests.
[particles]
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

[die_law]
type = "hertz_mindlin"
restitution = 0.5
friction = 0.0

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
snapshots = true
"#;
