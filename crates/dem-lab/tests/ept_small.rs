//! The powder-tester sequence end to end on a small sample (examples/ept/small.toml: 400 EEPA
//! spheres, σc = 5 and 20 kPa): consolidation reaches σc within 2 %, confined unloading of the
//! plastic material recovers less than 20 % of the strain, the sample stands after die removal
//! and has a finite unconfined strength that grows with σc, with the peak at a few percent strain
//! (ept.md §5.1-§5.2); σu is read by the first-peak / plateau-onset rule with its flags, and
//! every platen stage reports a finite inertial number (ept.md §5.4).
#![allow(clippy::unwrap_used)]

use std::path::Path;

#[test]
fn small_ept_sweep() {
    dem_contact::link();
    dem_geometry::link();
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/ept/small.toml");
    let m = dem_lab::EptMaterial::from_file(&path).unwrap();
    let out = std::env::temp_dir().join(format!("dem_ept_small_{}", std::process::id()));
    let s = dem_lab::ept::run_sweep(&m, Some(&out), None).unwrap();
    assert_eq!(s.runs.len(), 2);
    for r in &s.runs {
        let err = (r.sigma_c_reached - r.sigma_c).abs() / r.sigma_c;
        assert!(
            err < 0.02,
            "σc = {}: reached {} ({:.2} %)",
            r.sigma_c,
            r.sigma_c_reached,
            100.0 * err
        );
        assert!(r.recovered_fraction < 0.2, "recovered fraction {}", r.recovered_fraction);
        assert!(r.sigma_u > 0.0 && r.sigma_u.is_finite(), "σu = {}", r.sigma_u);
        assert!(
            r.strain_at_peak > 0.002 && r.strain_at_peak < 0.12,
            "peak strain {}",
            r.strain_at_peak
        );
        assert!(r.fill_porosity > 0.35 && r.fill_porosity < 0.8, "fill porosity {}", r.fill_porosity);
        assert!(r.fill_settled, "the cohesive fill settles");
        // the readings: σu is the first peak or the plateau stress, never above the global maximum
        assert!(r.sigma_u <= r.sigma_u_max && r.sigma_u_max.is_finite());
        match r.sigma_u_rule {
            "first_peak" => assert!(!r.no_peak && r.sigma_u == r.sigma_u_first_peak),
            "plateau" => assert!(r.no_peak && r.sigma_u == r.sigma_u_plateau),
            other => panic!("σu rule {other}"),
        }
        assert_eq!(r.max_at_strain_cap, r.warnings.iter().any(|w| w.contains("strain cap")));
        for i in [r.inertial_consolidation, r.inertial_unloading, r.inertial_unconfined] {
            assert!(i > 0.0 && i.is_finite(), "inertial number {i}");
        }
        assert_eq!(
            r.quasi_static,
            r.inertial_consolidation.max(r.inertial_unloading).max(r.inertial_unconfined) <= m.test.max_inertial_number
        );
        assert_eq!(!r.quasi_static, r.warnings.iter().any(|w| w.contains("not quasi-static")));
        assert!(r.k0 > 0.1 && r.k0 < 1.5, "K0 {}", r.k0);
        assert!(r.porosity_consolidated < r.fill_porosity);
    }
    let (lo, hi) = (&s.runs[0], &s.runs[1]);
    assert!(lo.sigma_c < hi.sigma_c);
    assert!(
        hi.sigma_u > lo.sigma_u,
        "σu({}) = {} ≤ σu({}) = {}",
        hi.sigma_c,
        hi.sigma_u,
        lo.sigma_c,
        lo.sigma_u
    );
    assert!(hi.porosity_consolidated < lo.porosity_consolidated);
    // the pictures' fields: after consolidation in the frictionless die the coarse-grained
    // σzz in the middle third of the sample is the platen's σc (no arching), and the lateral
    // stress is below it; the shear-strain slice at the peak has values inside the sample
    for r in &s.runs {
        let dir = out.join(dem_lab::ept::output::run_name(r.sigma_c, r.seed));
        let p = dem_lab::ept::bed_fields::height_profile(r, &dir)
            .unwrap()
            .expect("a height profile");
        let top = p.z.iter().copied().fold(0.0, f64::max);
        let mid: Vec<usize> = (0..p.z.len()).filter(|&k| p.z[k] > top / 3.0 && p.z[k] < 2.0 * top / 3.0).collect();
        assert!(mid.len() >= 3, "{} cells in the middle third", mid.len());
        let szz = mid.iter().map(|&k| p.sigma_zz[k]).sum::<f64>() / mid.len() as f64;
        let slat = mid.iter().map(|&k| p.sigma_lateral[k]).sum::<f64>() / mid.len() as f64;
        eprintln!(
            "σc = {}: CG σzz {szz:.0} Pa, lateral {slat:.0} Pa in the middle third (held {:.0} Pa, K0 {:.2})",
            r.sigma_c, r.sigma_c_reached, r.k0
        );
        assert!(
            (szz / r.sigma_c_reached - 1.0).abs() < 0.15,
            "σzz {szz} Pa against σc {} Pa",
            r.sigma_c_reached
        );
        assert!(slat > 0.0 && slat < szz, "lateral {slat} Pa");
        let b = dem_lab::ept::bed_fields::shear_band(r, &dir).unwrap().expect("a shear-band slice");
        let n = b.gamma.iter().filter(|g| g.is_finite()).count();
        let gmax = b.gamma.iter().copied().filter(|g| g.is_finite()).fold(0.0, f64::max);
        assert!(n > b.gamma.len() / 4 && gmax > 0.0, "{n} of {} nodes, γ max {gmax}", b.gamma.len());
        assert!(
            b.strain.0 < r.strain_at_peak + 0.006 && b.strain.1 > r.strain_at_peak - 0.006 && b.strain.1 - b.strain.0 < 0.025,
            "increment ε {:?} across the peak at {}",
            b.strain,
            r.strain_at_peak
        );
    }
    for f in [
        "flow_function.csv",
        "flow_function.png",
        "unconfined_stress_strain.png",
        "compressibility.png",
        "height_profile.png",
        "shear_band.png",
        "summary.json",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let csv = std::fs::read_to_string(out.join("flow_function.csv")).unwrap();
    assert!(csv.starts_with("sigma_c,sigma_u,ffc"));
    assert_eq!(csv.lines().count(), 3);
    std::fs::remove_dir_all(&out).ok();
}
