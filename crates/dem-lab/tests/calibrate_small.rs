//! Calibration through small powder testers: synthetic recovery of two EEPA parameters
//! (pull-off force, adhesive-branch stiffness) from bounds a decade either side of the known
//! values on 200 spheres (about 2 minutes on 2 cores), and, on 40 spheres (a sweep in about a
//! second), a study stopped twice that continues to the `result.json` of the uninterrupted
//! study. Bad study files are refused before any run, naming the key.
#![allow(clippy::unwrap_used)]

use dem_lab::calibrate::{run_study, Evaluation, Study, StudyProgress, StudyState};
use dem_lab::ept::run_sweep;
use std::fmt::Write as _;
use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};

/// The known values: `law.pull_off_force` (N) and `law.k_adh` (N/m^1.5).
const TRUTH: [f64; 2] = [2.0e-4, 4.0e5];

/// The tiny tester (40 spheres, fast stages: plumbing, not physics).
fn material(pull_off: f64, k_adh: f64, seeds: &str) -> String {
    format!(
        r#"[particles]
distribution = {{ kind = "uniform", min = 0.45e-3, max = 0.55e-3 }}
count = 40
density = 2500.0
youngs_modulus = 1.0e7
poisson_ratio = 0.25

[law]
type = "eepa"
plasticity_ratio = 0.5
n = 1.5
x = 1.5
k_adh = {k_adh:e}
pull_off_force = {pull_off:e}
restitution = 0.5
friction = 0.5

[die_law]
type = "hertz_mindlin"
restitution = 0.5
friction = 0.0

[test]
die_diameter = 0.005
consolidation_stresses = [5.0e3, 20.0e3]
seeds = {seeds}
fill_solid_fraction = 0.2
consolidation_strain_rate = 20.0
unconfined_strain_rate = 20.0
die_speed = 0.8
hold_time = 0.001
relax_time = 0.0005
dt = 2e-6
max_settle_time = 0.02
snapshots = false
"#
    )
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("dem_calibrate_{name}_{}", std::process::id()));
    std::fs::remove_dir_all(&d).ok();
    d
}

fn link() {
    dem_contact::link();
    dem_geometry::link();
}

/// The small tester of the recovery (200 spheres in a 6.3 mm die, σc = 10 and 40 kPa; σu
/// scatters by 15-20 % over seeds, the fill bulk density by 1.5 %).
fn small_material(pull_off: f64, k_adh: f64, seeds: &str) -> String {
    format!(
        r#"[particles]
distribution = {{ kind = "uniform", min = 0.45e-3, max = 0.55e-3 }}
count = 200
density = 2500.0
youngs_modulus = 5.0e7
poisson_ratio = 0.25

[law]
type = "eepa"
plasticity_ratio = 0.5
n = 1.5
x = 1.5
k_adh = {k_adh:e}
pull_off_force = {pull_off:e}
restitution = 0.5
friction = 0.5
rolling = {{ model = "epsd", mu_r = 0.05 }}

[platen_law]
type = "hertz_mindlin"
restitution = 0.5
friction = 0.1

[die_law]
type = "hertz_mindlin"
restitution = 0.5
friction = 0.0

[test]
die_diameter = 0.0063
consolidation_stresses = [10.0e3, 40.0e3]
seeds = {seeds}
consolidation_strain_rate = 4.0
unconfined_strain_rate = 2.0
die_speed = 0.4
dt = 2.0e-6
max_settle_time = 0.2
snapshots = false
pictures = false
"#
    )
}

/// A study of synthetic readings: σu at both σc and the fill bulk density, the means of the
/// truth's sweep with seeds 11, 12, 13 and their seed s.d. times `std_factor` (the
/// measurement noise); evaluated with seeds 1 and 2, confirmed with 21 and 22.
fn synthetic_study(mat: fn(f64, f64, &str) -> String, budget: usize, std_factor: f64, early_stop: bool) -> (String, String) {
    let truth = dem_lab::EptMaterial::from_str_named(&mat(TRUTH[0], TRUTH[1], "[11, 12, 13]"), "truth.toml").unwrap();
    let sweep = run_sweep(&truth, None, None).unwrap();
    let mut s = String::from(
        "description = \"synthetic recovery: pull-off force and adhesive stiffness\"\n\
         test = \"ept\"\nmaterial = \"material.toml\"\nseeds = [1, 2]\nconfirm_seeds = [21, 22]\nseed = 5\n\n\
         [[parameter]]\nkey = \"law.pull_off_force\"\nlower = 2.0e-5\nupper = 2.0e-3\nscale = \"log\"\n\n\
         [[parameter]]\nkey = \"law.k_adh\"\nlower = 4.0e4\nupper = 4.0e6\nscale = \"log\"\n\n",
    );
    for f in &sweep.flow_function {
        writeln!(
            s,
            "[[measurement]]\nreading = \"sigma_u\"\nsigma_c = {:e}\nvalue = {:e}\nstd = {:e}\n",
            f.sigma_c,
            f.sigma_u,
            std_factor * f.sigma_u_std
        )
        .unwrap();
    }
    let rho: Vec<f64> = sweep
        .runs
        .iter()
        .filter(|r| r.sigma_c == sweep.runs[0].sigma_c)
        .map(|r| r.bulk_density)
        .collect();
    let (mean, sd) = dem_lab::ept::mean_std(&rho);
    writeln!(
        s,
        "[[measurement]]\nreading = \"fill_bulk_density\"\nvalue = {mean:e}\nstd = {:e}\n",
        std_factor * sd
    )
    .unwrap();
    writeln!(
        s,
        "[budget]\nevaluations = {budget}\ninitial = 8\nbatch = 2\nstop_within_noise = {early_stop}\n"
    )
    .unwrap();
    // the study's material file holds other values: the truth is not in it
    (s, mat(1.0e-3, 1.0e5, "[1]"))
}

#[test]
fn synthetic_readings_are_recovered_within_the_reported_ranges() {
    link();
    let (study_text, material_text) = synthetic_study(small_material, 14, 1.0, true);
    let study = Study::new(&study_text, "study.toml", &material_text, "material.toml").unwrap();
    let out = tmp("recovery");
    let r = match run_study(&study, &out, None, None).unwrap() {
        StudyState::Complete(r) => r,
        s => panic!("{s:?}"),
    };
    eprintln!("{}", serde_json::to_string_pretty(&r).unwrap());
    for (p, truth) in r.parameters.iter().zip(TRUTH) {
        assert!(
            p.range[0] <= truth && truth <= p.range[1],
            "{}: the known value {truth:e} is outside the reported range {:?} (best {:e})",
            p.key,
            p.range,
            p.best
        );
        assert!(p.range[0] <= p.best && p.best <= p.range[1], "{p:?}");
    }
    // the readings identify something: the acceptable set is not the whole box
    let width = |p: &dem_lab::calibrate::outcome::ParameterResult| (p.range[1] / p.range[0]).ln() / (p.bounds[1] / p.bounds[0]).ln();
    assert!(r.parameters.iter().any(|p| width(p) < 0.8), "{:?}", r.parameters);
    // the best point fits within the noise of the measurements and the seeds
    assert!(r.best_objective <= 2.0 * r.fitted_readings as f64, "best J {}", r.best_objective);
    assert!(r.evaluations <= 14 && r.evaluations >= 8);
    for f in [
        "evaluations.csv",
        "proposals.json",
        "result.json",
        "report.md",
        "flow_function.png",
        "convergence.png",
        "pairs.png",
        "sensitivity.png",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let csv = std::fs::read_to_string(out.join("evaluations.csv")).unwrap();
    assert_eq!(csv.lines().count(), r.evaluations + 1, "{csv}");
    assert!(
        csv.starts_with("index,batch,law.pull_off_force,law.k_adh,objective,sigma_u@10000,sigma_u@40000,fill_bulk_density,failure"),
        "{csv}"
    );
    assert_eq!(r.confirmation.len(), 3);
    assert_eq!(r.confirmation_seeds, vec![21, 22]);
    std::fs::remove_dir_all(&out).ok();
}

/// Sets the stop flag once `after` evaluations have finished.
struct StopAfter<'a> {
    flag: &'a AtomicUsize,
    seen: AtomicUsize,
    after: usize,
}

impl StudyProgress for StopAfter<'_> {
    fn evaluation(&self, _e: &Evaluation, _reused: bool, _total: usize) {
        if self.seen.fetch_add(1, Ordering::SeqCst) + 1 >= self.after {
            self.flag.store(15, Ordering::SeqCst);
        }
    }
    fn note(&self, _line: &str) {}
}

#[test]
fn a_stopped_study_continues_to_the_uninterrupted_result() {
    link();
    let (study_text, material_text) = synthetic_study(material, 12, 1.0, false);
    let study = Study::new(&study_text, "study.toml", &material_text, "material.toml").unwrap();
    let full = tmp("full");
    assert!(matches!(run_study(&study, &full, None, None).unwrap(), StudyState::Complete(_)));
    let want = std::fs::read(full.join("result.json")).unwrap();

    let out = tmp("stopped");
    // stopped twice: in the initial design and in the first infill batch
    for after in [3, 10] {
        let flag = AtomicUsize::new(0);
        let p = StopAfter {
            flag: &flag,
            seen: AtomicUsize::new(0),
            after,
        };
        match run_study(&study, &out, Some(&flag), Some(&p)).unwrap() {
            StudyState::Interrupted { signal, finished } => {
                assert_eq!(signal, 15);
                assert!(finished < 12, "{finished}");
            }
            s => panic!("not stopped: {s:?}"),
        }
    }
    let again = Study::from_folder(&out).unwrap();
    assert!(matches!(run_study(&again, &out, None, None).unwrap(), StudyState::Complete(_)));
    assert_eq!(
        String::from_utf8(std::fs::read(out.join("result.json")).unwrap()).unwrap(),
        String::from_utf8(want).unwrap(),
        "the continued study's result.json differs from the uninterrupted one"
    );
    assert_eq!(
        std::fs::read(out.join("evaluations.csv")).unwrap(),
        std::fs::read(full.join("evaluations.csv")).unwrap()
    );
    std::fs::remove_dir_all(&full).ok();
    std::fs::remove_dir_all(&out).ok();
}

#[test]
fn bad_studies_are_refused_before_any_run_naming_the_key() {
    link();
    let m = material(2.0e-4, 4.0e5, "[1]");
    let good = "test = \"ept\"\nmaterial = \"material.toml\"\n\n\
                [[parameter]]\nkey = \"law.pull_off_force\"\nlower = 2.0e-5\nupper = 2.0e-3\nscale = \"log\"\n\n\
                [[parameter]]\nkey = \"law.plasticity_ratio\"\nlower = 0.1\nupper = 0.9\n\n\
                [[measurement]]\nreading = \"sigma_u\"\nsigma_c = 5.0e3\nvalue = 800.0\nstd = 80.0\n\n\
                [budget]\nevaluations = 20\ninitial = 10\n";
    Study::new(good, "s.toml", &m, "material.toml").unwrap();
    let cases: &[(&str, &str, &[&str])] = &[
        (
            "key = \"law.pull_off_force\"",
            "key = \"law.pul_off_force\"",
            &["s.toml:", "parameter[0].key", "law.pul_off_force"],
        ),
        ("upper = 0.9", "upper = 1.2", &["s.toml:", "parameter[1].upper", "plasticity_ratio"]),
        ("lower = 2.0e-5", "lower = -2.0e-5", &["parameter[0].lower", "> 0 (log scale)"]),
        ("upper = 2.0e-3", "upper = 1.0e-5", &["parameter[0].upper", "upper > lower"]),
        (
            "evaluations = 20",
            "evaluations = 5",
            &["budget.evaluations", "initial design of 10"],
        ),
        ("initial = 10", "initial = 2", &["budget.initial", "parameters + 1 = 3"]),
        ("initial = 10", "initial = 10\nbatch = 0", &["budget.batch", "1 to 64"]),
        ("sigma_c = 5.0e3\n", "", &["measurement[0].sigma_c", "is missing"]),
        ("std = 80.0", "std = -1.0", &["measurement[0].std", "> 0"]),
        ("std = 80.0", "std = 80.0\nweight = 0.0", &["measurement", "weight > 0"]),
        (
            "reading = \"sigma_u\"",
            "reading = \"sigma_v\"",
            &["s.toml:", "unknown variant", "sigma_v"],
        ),
        ("scale = \"log\"", "scale = \"logarithmic\"", &["s.toml:", "logarithmic"]),
        ("[budget]", "[budjet]", &["s.toml:", "budjet"]),
    ];
    for (from, to, want) in cases {
        assert!(good.contains(from), "{from}");
        let text = good.replacen(from, to, 1);
        let e = format!("{:#}", Study::new(&text, "s.toml", &m, "material.toml").unwrap_err());
        for w in *want {
            assert!(e.contains(w), "{from} -> {to}: `{w}` missing in: {e}");
        }
    }
    // no measurement at all
    let i = good.find("[[measurement]]").unwrap();
    let j = good.find("[budget]").unwrap();
    let none = format!("{}{}", &good[..i], &good[j..]);
    let e = format!("{:#}", Study::new(&none, "s.toml", &m, "material.toml").unwrap_err());
    assert!(e.contains("no `measurement`"), "{e}");
    // no parameter
    let i = good.find("[[parameter]]").unwrap();
    let j = good.find("[[measurement]]").unwrap();
    let none = format!("{}{}", &good[..i], &good[j..]);
    let e = format!("{:#}", Study::new(&none, "s.toml", &m, "material.toml").unwrap_err());
    assert!(e.contains("no `parameter`"), "{e}");
}
