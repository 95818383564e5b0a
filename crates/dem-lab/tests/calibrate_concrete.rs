//! Calibration through the bonded-concrete test on a tiny specimen (a 25 mm × 50 mm cylinder
//! of about 300 spheres, a 25 mm × 12.5 mm disc): the UCS of a known bond tensile strength is
//! the measurement, the study recovers the strength from bounds a decade wide and predicts the
//! disc's σt; each evaluation runs `dem concrete`'s suite in its own folder. Bad concrete
//! studies are refused before any run, naming the key.
#![allow(clippy::unwrap_used)]

use dem_lab::calibrate::{run_study, Study, StudyState};
use dem_lab::concrete::material::{ConcreteMaterial, TestKind};
use dem_lab::concrete::suite::{self, SuiteOutcome, SuiteProgress};
use std::path::PathBuf;
use std::sync::atomic::AtomicUsize;

/// The known bond tensile strength (Pa).
const TRUTH: f64 = 6.0e7;

/// The tiny specimen with bond tensile strength `tensile` (Pa) and seed `seed`.
fn material(tensile: f64, seed: u64) -> String {
    format!(
        r#"description = "a tiny concrete specimen for the calibration test"
[specimen]
diameter = 0.025
height = 0.05
disc_diameter = 0.025
disc_thickness = 0.0125
seed = {seed}
[bonds]
tensile_strength = {tensile:e}
shear_strength = 1.2e8
[loading]
speed = 0.1
stop_fraction = 0.7
max_strain = 0.01
sample_every = 50
[output]
vtu = false
pictures = false
"#
    )
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("dem_calibrate_concrete_{name}_{}", std::process::id()));
    std::fs::remove_dir_all(&d).ok();
    d
}

fn link() {
    dem_contact::link();
    dem_geometry::link();
    dem_bond::link();
}

struct Quiet;
impl SuiteProgress for Quiet {
    fn log(&mut self, _line: &str) {}
    fn steps(&mut self, _t: TestKind, _p: &dem_io::run::Progress<'_>) {}
}

/// UCS and σt (Pa) of the tiny specimen at the known strength, seed 3.
fn truth_readings() -> (f64, f64) {
    let m = ConcreteMaterial::from_str_named(&material(TRUTH, 3), "truth").unwrap();
    let out = tmp("truth");
    let s = match suite::run(&m, &out, &AtomicUsize::new(0), &mut Quiet).unwrap() {
        SuiteOutcome::Done(s) => s,
        o => panic!("{o:?}"),
    };
    std::fs::remove_dir_all(&out).ok();
    (
        s["compression"]["readings"]["ucs_pa"].as_f64().unwrap(),
        s["brazilian"]["readings"]["sigma_t_pa"].as_f64().unwrap(),
    )
}

#[test]
fn a_bond_strength_is_recovered_from_the_ucs_and_the_disc_is_predicted() {
    link();
    let (ucs, sigma_t) = truth_readings();
    eprintln!("truth: UCS {ucs:e} Pa, σt {sigma_t:e} Pa");
    let study = format!(
        r#"test = "concrete"
material = "material.toml"
seeds = [3]
confirm_seeds = [4]
[[parameter]]
key = "bonds.tensile_strength"
lower = 2.0e7
upper = 2.0e8
scale = "log"
[[measurement]]
reading = "ucs"
value = {ucs:e}
std = {:e}
[[measurement]]
reading = "sigma_t"
value = {sigma_t:e}
std = {:e}
fit = false
[budget]
evaluations = 10
initial = 3
batch = 1
"#,
        0.05 * ucs,
        0.2 * sigma_t
    );
    // the study's material starts elsewhere: the free key replaces it
    let s = Study::new(&study, "study.toml", &material(1.0e8, 3), "material.toml").unwrap();
    let out = tmp("recovery");
    let r = match run_study(&s, &out, None, None).unwrap() {
        StudyState::Complete(r) => r,
        o => panic!("{o:?}"),
    };
    eprintln!("{}", serde_json::to_string_pretty(&r).unwrap());
    assert_eq!(r.test, "concrete");
    let p = &r.parameters[0];
    assert!(
        p.range[0] <= TRUTH && TRUTH <= p.range[1],
        "the known strength {TRUTH:e} is outside the range {:?} (best {:e})",
        p.range,
        p.best
    );
    // within the 5 % noise of the UCS: the strength within about that (UCS ∝ strength)
    assert!(r.best_objective <= 1.0, "best J {}", r.best_objective);
    assert!((p.best / TRUTH - 1.0).abs() < 0.15, "best {:e}", p.best);
    // evaluations ran the cylinder only (the disc is not fitted); the confirmation both
    assert!(out.join("evals/e0000/seed_3/compression/summary.json").is_file());
    assert!(!out.join("evals/e0000/seed_3/brazilian").exists());
    assert!(out.join("confirm/seed_4/brazilian/summary.json").is_file());
    let labels: Vec<(&str, bool)> = r.confirmation.iter().map(|c| (c.label.as_str(), c.fit)).collect();
    assert_eq!(labels, vec![("ucs", true), ("sigma_t", false)]);
    assert!(r.confirmation.iter().all(|c| c.mean.is_finite() && c.mean > 0.0));
    let csv = std::fs::read_to_string(out.join("evaluations.csv")).unwrap();
    assert!(csv.starts_with("index,batch,bonds.tensile_strength,objective,ucs,failure"), "{csv}");
    for f in ["result.json", "report.md", "readings.png", "convergence.png"] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    assert!(!out.join("flow_function.png").exists());
    std::fs::remove_dir_all(&out).ok();
}

#[test]
fn bad_concrete_studies_are_refused_before_any_run() {
    link();
    let m = material(5.0e7, 3);
    let good = "test = \"concrete\"\nmaterial = \"material.toml\"\n\n\
                [[parameter]]\nkey = \"bonds.tensile_strength\"\nlower = 2.0e7\nupper = 2.0e8\nscale = \"log\"\n\n\
                [[measurement]]\nreading = \"ucs\"\nvalue = 38.0e6\nstd = 4.9e6\n\n\
                [budget]\nevaluations = 10\ninitial = 3\n";
    Study::new(good, "s.toml", &m, "material.toml").unwrap();
    let cases: &[(&str, &str, &[&str])] = &[
        (
            "reading = \"ucs\"",
            "reading = \"sigma_u\"\nsigma_c = 2.0e4",
            &["s.toml:", "measurement[0].reading", "ept test", "youngs_modulus"],
        ),
        ("std = 4.9e6", "std = 4.9e6\nsigma_c = 1.0e4", &["measurement[0].sigma_c", "ucs"]),
        (
            "[budget]",
            "[scaling]\nfactor = 2.0\n\n[budget]",
            &["s.toml:", "scaling", "only for test"],
        ),
        (
            "key = \"bonds.tensile_strength\"",
            "key = \"bonds.tensile_strenght\"",
            &["parameter[0].key", "tensile_strenght"],
        ),
        ("upper = 2.0e8", "upper = 2.0e13", &["parameter[0].upper", "bonds.tensile_strength"]),
    ];
    for (from, to, want) in cases {
        assert!(good.contains(from), "{from}");
        let text = good.replacen(from, to, 1);
        let e = format!("{:#}", Study::new(&text, "s.toml", &m, "material.toml").unwrap_err());
        for w in *want {
            assert!(e.contains(w), "{from} -> {to}: `{w}` missing in: {e}");
        }
    }
    // a concrete material in a powder-tester study is refused as the powder tester's material
    let ept = good.replace("test = \"concrete\"", "test = \"ept\"");
    assert!(Study::new(&ept, "s.toml", &m, "material.toml").is_err());
}

#[test]
fn the_shipped_studies_are_valid() {
    link();
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/calibrate");
    for name in ["study_synthetic.toml", "study_iron_ore.toml", "study_concrete.toml"] {
        let s = Study::from_file(&dir.join(name)).unwrap_or_else(|e| panic!("{name}: {e:#}"));
        assert!(s.file.budget.evaluations >= s.file.initial(), "{name}");
    }
}
