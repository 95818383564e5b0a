//! Tests of the calibration report ([`super`]): the canvases, their determinism and the files.
#![allow(clippy::unwrap_used)]
use super::super::outcome::{chi2_95, ParameterResult, ScaledParameter, ScalingResult};
use super::*;

/// Keys, bounds and scales of the parameters of the synthetic studies.
const PARAMS: [(&str, [f64; 2], &str); 3] = [
    ("law.pull_off_force", [1e-8, 1e-6], "log"),
    ("law.friction", [0.1, 0.9], "linear"),
    ("law.rolling_friction", [0.0, 0.3], "linear"),
];

/// The value at unit coordinate `u` of parameter `k`.
fn value(k: usize, u: f64) -> f64 {
    let (_, [lo, hi], scale) = PARAMS[k];
    if scale == "log" {
        lo * (hi / lo).powf(u)
    } else {
        lo + u * (hi - lo)
    }
}

/// A synthetic study of `n` parameters: 12 evaluations (8 initial, number 5 failed), 200
/// acceptable samples along the valley u0 + u1 = 1, 5 σu readings (2 predicted) and a bulk
/// density in the confirmation.
pub(super) fn study(n: usize) -> (StudyResult, Vec<Evaluation>, Vec<Vec<f64>>) {
    let evaluations: Vec<Evaluation> = (0..12)
        .map(|i| {
            let unit: Vec<f64> = (0..n).map(|k| (0.13 + 0.618 * i as f64 + 0.37 * k as f64).fract()).collect();
            Evaluation {
                index: i,
                batch: if i < 8 { 0 } else { 1 + (i - 8) / 2 },
                params: unit.iter().enumerate().map(|(k, &u)| value(k, u)).collect(),
                unit,
                readings: Vec::new(),
                objective: if i == 5 { f64::NAN } else { 4.0 + 300.0 / (1.0 + i as f64).powi(2) },
                failure: (i == 5).then(|| "the consolidation did not settle".to_string()),
            }
        })
        .collect();
    let acceptable: Vec<Vec<f64>> = (0..200)
        .map(|s| {
            let (t, jitter) = (s as f64 / 199.0, 0.04 * (s as f64 * 1.7).sin());
            let u = [0.2 + 0.6 * t, 0.8 - 0.6 * t + jitter, 0.5 + jitter];
            (0..n).map(|k| value(k, u[k])).collect()
        })
        .collect();
    let mut confirmation: Vec<ReadingValue> = (1..=5)
        .map(|k| ReadingValue {
            label: format!("sigma_u@{}", 5000 * k),
            reading: "sigma_u".into(),
            sigma_c: Some(5e3 * k as f64),
            mean: (600.0 * k as f64 + 300.0) * (1.0 + 0.02 * k as f64),
            std_error: 25.0,
            std: 120.0,
            measured: 600.0 * k as f64 + 300.0,
            measured_std: 150.0,
            fit: k <= 3,
            term: 0.3,
        })
        .collect();
    let mut density = confirmation[0].clone();
    (density.label, density.reading) = ("bulk_density@5000".into(), "bulk_density".into());
    (density.mean, density.std, density.measured, density.measured_std) = (612.0, 3.5, 600.0, 10.0);
    confirmation.push(density);
    let parameters = (0..n)
        .map(|k| ParameterResult {
            key: PARAMS[k].0.into(),
            bounds: PARAMS[k].1,
            scale: PARAMS[k].2.into(),
            best: value(k, [0.45, 0.55, 0.5][k]),
            range: [value(k, 0.2), value(k, 0.8)],
            sensitivity: [250.0, 0.8, 12.0][k],
        })
        .collect();
    let scaled = ScaledParameter {
        key: PARAMS[0].0.into(),
        value: 1e-7,
        rule: "adhesion".into(),
        scaled: 4e-7,
    };
    let best_objective = 4.0 + 300.0 / 121.0;
    let result = StudyResult {
        test: "ept".into(),
        stop: "budget".into(),
        evaluations: 12,
        fitted_readings: 4,
        best_index: 10,
        best_objective,
        acceptable_threshold: best_objective + chi2_95(n),
        acceptable_points: 200,
        parameters,
        confirmation,
        confirmation_seeds: vec![101, 102, 103],
        fit_error: 0.034,
        prediction_error: 0.09,
        scaling: Some(ScalingResult {
            factor: 2.0,
            parameters: vec![scaled],
        }),
    };
    (result, evaluations, acceptable)
}

/// A synthetic concrete study of `n` parameters: that of [`study`] with the four readings of the
/// concrete tests (no σc; `poisson_ratio` predicted) in the confirmation.
fn concrete_study(n: usize) -> (StudyResult, Vec<Evaluation>, Vec<Vec<f64>>) {
    let (mut r, e, a) = study(n);
    let readings = [
        ("ucs", 32.0e6, 30.5e6, 1.2e6, 0.9e6, true),
        ("sigma_t", 3.1e6, 3.4e6, 0.25e6, 0.3e6, true),
        ("youngs_modulus", 30.0e9, 28.2e9, 1.5e9, 0.8e9, true),
        ("poisson_ratio", 0.2, 0.23, 0.02, 0.015, false),
    ];
    r.confirmation = readings
        .iter()
        .map(|&(name, measured, mean, measured_std, std, fit)| ReadingValue {
            label: name.into(),
            reading: name.into(),
            sigma_c: None,
            mean,
            std_error: std / 3f64.sqrt(),
            std,
            measured,
            measured_std,
            fit,
            term: 0.5,
        })
        .collect();
    (r.test, r.fitted_readings, r.scaling) = ("concrete".into(), 3, None);
    (r, e, a)
}

/// The files of the report of `r` in a fresh folder named after `tag`, and report.md (also
/// written to `DEM_LAB_READINGS_PNG` when set).
fn report_files(tag: &str, r: &StudyResult, e: &[Evaluation], a: &[Vec<f64>]) -> (Vec<String>, String) {
    let dir = std::env::temp_dir().join(format!("dem_lab_report_{tag}_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let input = ReportInput {
        title: "a study",
        result: r,
        evaluations: e,
        acceptable: a,
        wall_seconds: 10.0,
    };
    write_report(&dir, &input).unwrap();
    let mut files: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|f| f.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    files.sort();
    let md = std::fs::read_to_string(dir.join("report.md")).unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    if let Some(look) = std::env::var_os("DEM_LAB_READINGS_PNG") {
        std::fs::write(std::path::PathBuf::from(look).join(format!("report_{tag}.md")), &md).unwrap();
    }
    (files, md)
}

/// The five canvases of a study of `n` parameters, with their names and sizes.
fn canvases(n: usize) -> Vec<(&'static str, (u32, u32), Canvas)> {
    let (r, e, a) = study(n);
    let (fs, cs, ps, ss) = (FLOW_FUNCTION_SIZE, CONVERGENCE_SIZE, pairs_size(n), sensitivity_size(n));
    vec![
        ("readings", READINGS_SIZE, readings_canvas(&r, READINGS_SIZE).unwrap()),
        ("flow_function", fs, flow_function_canvas(&r, fs).unwrap()),
        ("convergence", cs, convergence_canvas(&r, &e, cs).unwrap()),
        ("pairs", ps, pairs_canvas(&r, &e, &a, ps).unwrap()),
        ("sensitivity", ss, sensitivity_canvas(&r, ss).unwrap()),
    ]
}

/// Every plot has its size and marks (dark pixels) inside the data area, the left part of
/// the image (the legend stands right of it); its data in their colours; the same bytes
/// when drawn twice.
#[test]
fn plots_render_and_are_deterministic() {
    let colours = [
        (CALIBRATED, 400),
        (CALIBRATED, 400),
        (RUNNING, 300),
        (LIGHT, 1000),
        (CALIBRATED, 5000),
    ];
    for (((name, (w, h), c), (_, _, d)), (col, min)) in canvases(2).into_iter().zip(canvases(2)).zip(colours) {
        assert_eq!(c.size(), (w, h), "{name}");
        let dark = c.dark_pixels(w / 8..w * 3 / 5, h / 5..h * 4 / 5);
        assert!(dark > 300, "{name}: {dark} dark pixels in the data area");
        let coloured = c.count_pixels(0..w, 0..h, |p| p == [col.0, col.1, col.2]);
        assert!(coloured > min, "{name}: {coloured} pixels of {col:?}");
        let png = c.png().unwrap();
        assert_eq!(&png[1..4], b"PNG");
        assert_eq!(png, d.png().unwrap(), "{name} is not deterministic");
    }
}

/// One and three parameters draw (a strip; three panels), and so do a study without σu
/// readings or parameters and one without evaluations.
#[test]
fn other_parameter_counts_draw() {
    for n in [1, 3] {
        for (name, size, c) in canvases(n) {
            assert_eq!(c.size(), size, "{name}, {n} parameters");
            assert!(c.dark_pixels(0..size.0, 0..size.1) > 500, "{name}, {n} parameters");
        }
    }
    let (mut r, _, _) = study(1);
    r.confirmation.retain(|c| c.reading != "sigma_u");
    r.parameters.clear();
    assert!(flow_function_canvas(&r, FLOW_FUNCTION_SIZE).is_ok());
    assert!(readings_canvas(&r, READINGS_SIZE).is_ok());
    r.confirmation.clear();
    assert!(readings_canvas(&r, READINGS_SIZE).is_ok());
    assert!(pairs_canvas(&r, &[], &[], pairs_size(0)).is_ok());
    assert!(sensitivity_canvas(&r, sensitivity_size(0)).is_ok());
    assert!(convergence_canvas(&r, &[], CONVERGENCE_SIZE).is_ok());
}

/// The report folder of an ept study gets its six files, the flow function among them;
/// report.md names the parameters, the predicted readings, the failure, the seeds, the scaling
/// and the plots, and writes no NaN.
#[test]
fn write_report_writes_six_files() {
    let (mut r, e, a) = study(2);
    r.prediction_error = f64::NAN;
    let dir = std::env::temp_dir().join(format!("dem_lab_report_test_{}", std::process::id()));
    let title = "cohesive powder: pull-off force and friction from the flow function";
    let input = ReportInput {
        title,
        result: &r,
        evaluations: &e,
        acceptable: &a,
        wall_seconds: 1234.5,
    };
    write_report(&dir, &input).unwrap();
    for f in [
        "report.md",
        "readings.png",
        "flow_function.png",
        "convergence.png",
        "pairs.png",
        "sensitivity.png",
    ] {
        assert!(std::fs::read(dir.join(f)).unwrap().len() > 100, "{f}");
    }
    let md = std::fs::read_to_string(dir.join("report.md")).unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    let keys = ["law.pull_off_force", "law.friction", "predicted", "did not settle", "Thakur", title];
    let more = [
        "](flow_function.png)",
        "](readings.png)",
        "](pairs.png)",
        "101, 102, 103",
        "wall time: 1234 s",
    ];
    for s in keys.iter().chain(&more) {
        assert!(md.contains(s), "report.md lacks {s}");
    }
    assert!(!md.contains("NaN") && !md.contains("inf"), "{md}");
    assert!(md.contains("— (every reading was fitted)"));
    assert_eq!([num(f64::NAN), num(0.012345), num(2.5e-7)], ["—", "0.01235", "2.500e-7"]);
    assert_eq!([sig3(316.2278), sig3(3.16228e-8), pct(0.0912)], ["316", "3.16e-8", "9.12 %"]);
}

/// A concrete study (readings without σc) gets readings.png and no flow_function.png; its
/// report names the units of the readings and describes only the plots written.
#[test]
fn concrete_report_has_readings_and_no_flow_function() {
    let (r, e, a) = concrete_study(2);
    let (files, md) = report_files("concrete", &r, &e, &a);
    let want = ["convergence.png", "pairs.png", "readings.png", "report.md", "sensitivity.png"];
    assert_eq!(files, want);
    for (reading, unit) in [("ucs", "Pa"), ("sigma_t", "Pa"), ("youngs_modulus", "Pa"), ("poisson_ratio", "−")] {
        assert!(md.contains(&format!("| `{reading}` | {unit} |")), "{reading}: {md}");
    }
    assert!(md.contains("virtual test: `concrete`") && md.contains("](readings.png)"));
    assert!(!md.contains("flow_function.png") && !md.contains("σu against σc"), "{md}");
    assert!(!md.contains("NaN") && !md.contains("inf"), "{md}");
    // an ept study still has its flow function
    let (r, e, a) = study(2);
    let (files, md) = report_files("ept", &r, &e, &a);
    assert!(files.iter().any(|f| f == "flow_function.png") && md.contains("](flow_function.png)"));
    assert_eq!([unit("sigma_u"), unit("bulk_density"), unit("strain")], ["Pa", "kg/m³", "−"]);
}

/// The readings plot of a concrete study: its size, the calibrated points (blue) and the
/// measurements (black squares) in the data area left of the legend, the same bytes twice; with
/// `DEM_LAB_READINGS_PNG` set, the PNG is written there to look at.
#[test]
fn readings_plot_of_concrete_readings() {
    let (r, _, _) = concrete_study(2);
    let (w, h) = READINGS_SIZE;
    let c = readings_canvas(&r, READINGS_SIZE).unwrap();
    assert_eq!(c.size(), (w, h));
    let blue = c.count_pixels(0..w * 3 / 4, 0..h, |p| p == [CALIBRATED.0, CALIBRATED.1, CALIBRATED.2]);
    assert!(blue > 300, "{blue} blue pixels");
    assert!(c.dark_pixels(w / 8..w * 3 / 5, h / 5..h * 4 / 5) > 300);
    let png = c.png().unwrap();
    assert_eq!(png, readings_canvas(&r, READINGS_SIZE).unwrap().png().unwrap());
    if let Some(dir) = std::env::var_os("DEM_LAB_READINGS_PNG") {
        let dir = std::path::PathBuf::from(dir);
        std::fs::write(dir.join("readings_concrete.png"), &png).unwrap();
        let (ept, _, _) = study(2);
        readings_canvas(&ept, READINGS_SIZE)
            .unwrap()
            .save(&dir.join("readings_ept.png"))
            .unwrap();
        let (mut many, _, _) = study(2);
        let more: Vec<ReadingValue> = many.confirmation.iter().cycle().take(30).cloned().collect();
        many.confirmation = more;
        readings_canvas(&many, READINGS_SIZE)
            .unwrap()
            .save(&dir.join("readings_many.png"))
            .unwrap();
    }
}

/// Readings whose values are not finite (NaN mean, std or measurement, a measurement of 0, an
/// infinite s.d.) are left out of the readings plot, which still draws (written to
/// `DEM_LAB_READINGS_PNG` when set).
#[test]
fn readings_plot_skips_values_that_are_not_finite() {
    let (mut r, _, _) = concrete_study(2);
    r.confirmation[0].mean = f64::NAN;
    r.confirmation[1].measured = f64::NAN;
    r.confirmation[2].measured = 0.0;
    r.confirmation[3].std = f64::INFINITY;
    r.confirmation[3].measured_std = f64::NAN;
    let c = readings_canvas(&r, READINGS_SIZE).unwrap();
    assert_eq!(c.size(), READINGS_SIZE);
    if let Some(dir) = std::env::var_os("DEM_LAB_READINGS_PNG") {
        c.save(&std::path::PathBuf::from(dir).join("readings_not_finite.png")).unwrap();
    }
    for c in &mut r.confirmation {
        (c.mean, c.std, c.measured, c.measured_std) = (f64::NAN, f64::NAN, f64::NAN, f64::NAN);
    }
    assert!(readings_canvas(&r, READINGS_SIZE).is_ok());
    assert!(readings_canvas(&r, (200, 150)).is_ok());
}
