//! End-to-end check of the bonded-concrete test of `dem_lab::concrete` (what `dem concrete` runs)
//! (bond-model.md §5) on a very small cylinder (30 mm × 60 mm, the §5.1 radii, ~450 spheres):
//! radius-expansion packing, bonding to the §5.1 coordination, uniaxial compression past the
//! peak as a stage program run in its folder, with the particle and bond snapshots (VTU; bonds
//! as lines) at the start and the end. Then the same test stopped mid-loading (as by SIGTERM)
//! and continued from its checkpoint gives the same readings, bit for bit, and the same
//! `series.csv` and `events.csv`. Runs in about a minute in the optimised test profile on 2
//! cores.

#![allow(clippy::unwrap_used)]

use dem_lab::concrete as pipeline;

use dem_io::run::Progress;
use pipeline::{Params, TestOutcome};
use std::sync::atomic::{AtomicUsize, Ordering};

#[test]
fn small_cylinder_packs_bonds_peaks_and_softens() {
    let mut params = Params {
        // higher platen speed than the example (0.05 m/s): the specimen is 3.3× shorter, so
        // the time to peak is still > 50 P-wave transit times; stop at 70 % after the peak
        speed: 0.1,
        stop_fraction: 0.7,
        max_strain: 0.01,
        ..Params::default()
    };
    params.sample_every = 50;
    let dir = std::env::temp_dir().join(format!("dem_lab_concrete_small_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    params.vtu = true;
    let (p, rep) = pipeline::pack_cylinder(0.015, 0.06, &params, 7).unwrap();
    // porosity 0.37 ± 0.02 in the interior (a specimen only 5 diameters wide: a wider band
    // than the example's ± 0.01)
    assert!((rep.porosity - pipeline::POROSITY).abs() <= 0.02, "porosity {}", rep.porosity);
    let (mu, z) = pipeline::choose_multiplier(&p, &params, pipeline::TARGET_Z).unwrap();
    // bonds per particle within ± 0.3 of 9.58 (the bisection resolves one bond)
    assert!((z - pipeline::TARGET_Z).abs() < 0.3, "Z = {z} at μ_c = {mu}");
    assert!((1.0..=1.5).contains(&mu), "μ_c = {mu}");
    let c = pipeline::compression(p.clone(), &params, mu, &dir, &mut |s| println!("{s}")).unwrap();
    println!(
        "UCS {:.2} MPa, E_gauge {:.2} GPa, E_platen {:.2} GPa, ν {:.3}, balance max {:.3}, broken peak {:?} end {:?}, min after peak {:.3}, {} steps, {:.1} s",
        c.ucs / 1e6,
        c.e_gauge / 1e9,
        c.e_platen / 1e9,
        c.nu,
        c.balance_max,
        c.broken_at_peak,
        c.broken_end,
        c.min_after_peak,
        c.steps,
        c.wall_time
    );
    // a peak followed by softening below 80 % of it
    assert!(c.ucs > 1e6, "UCS {} Pa", c.ucs);
    assert!(c.i_peak + 1 < c.samples.len());
    assert!(c.min_after_peak < 0.8, "lowest post-peak stress {} of the peak", c.min_after_peak);
    // E from the 10-40 % chord: positive and within [0.1, 1.5] of the affine estimate (§5.6)
    let (e_aff, _) = params.affine_estimate(c.z, 1.0 - rep.porosity);
    for e in [c.e_gauge, c.e_platen] {
        assert!(e > 0.0 && e > 0.1 * e_aff && e < 1.5 * e_aff, "E = {e} Pa, affine {e_aff} Pa");
    }
    // tensile breaks dominate (σ_c is unbreakable; shear strength is twice the tensile)
    let [t, _, s] = c.broken_end;
    assert!(t > 0 && t > 2 * s, "broken: tensile {t}, shear {s}");
    // particle and bond snapshots: at the start (step 0) and at the end, listed in the PVDs
    let pvd = std::fs::read_to_string(dir.join("bonds.pvd")).unwrap();
    let files: Vec<&str> = pvd.split("file=\"").skip(1).map(|x| &x[..x.find('"').unwrap()]).collect();
    assert_eq!(files.len(), 2, "{pvd}");
    assert_eq!(files[0], "bonds_000000000.vtu");
    assert_eq!(files[1], format!("bonds_{:09}.vtu", c.steps));
    for f in &files {
        let head = std::fs::read(dir.join(f)).unwrap();
        let head = String::from_utf8_lossy(&head[..2000.min(head.len())]).to_string();
        assert!(
            head.contains(&format!("NumberOfCells=\"{}\"", c.n_bonds)),
            "{f}: one line per bond, broken ones too"
        );
        assert!(
            dir.join(f.replace("bonds_", "particles_")).is_file(),
            "{f}: a particle snapshot beside it"
        );
    }

    // stopped mid-loading (after a third of its steps) and continued: the same bits
    let dir2 = std::env::temp_dir().join(format!("dem_lab_concrete_small_resumed_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir2);
    let stop = AtomicUsize::new(0);
    let at = c.steps / 3;
    let mut first = |pr: &Progress<'_>| {
        if pr.step >= at {
            stop.store(15, Ordering::SeqCst);
        }
    };
    match pipeline::run_compression(&p, &params, mu, &dir2, &stop, &mut first).unwrap() {
        TestOutcome::Stopped { signal } => assert_eq!(signal, 15),
        TestOutcome::Done(_) => panic!("the run should have stopped at step {at}"),
    }
    let ck = std::fs::read_to_string(dir2.join("summary.json")).unwrap();
    assert!(ck.contains("\"interrupted\": true"), "{ck}");
    let stop = AtomicUsize::new(0);
    let c2 = match pipeline::run_compression(&p, &params, mu, &dir2, &stop, &mut |_: &Progress<'_>| {}).unwrap() {
        TestOutcome::Done(c2) => c2,
        TestOutcome::Stopped { .. } => panic!("not stopped this time"),
    };
    assert_eq!(c.ucs.to_bits(), c2.ucs.to_bits(), "UCS {} vs {}", c.ucs, c2.ucs);
    assert_eq!(c.samples, c2.samples);
    assert_eq!(c.broken_end, c2.broken_end);
    for f in ["series.csv", "events.csv"] {
        assert_eq!(
            std::fs::read(dir.join(f)).unwrap(),
            std::fs::read(dir2.join(f)).unwrap(),
            "{f} differs after the resume"
        );
    }
    let hash = |d: &std::path::Path| -> String {
        let s: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(d.join("summary.json")).unwrap()).unwrap();
        s["state_hash"].to_string()
    };
    assert_eq!(hash(&dir), hash(&dir2));
    println!(
        "stopped at step {at} of {}, resumed: UCS {:.4} MPa both, state hash {}",
        c.steps,
        c2.ucs / 1e6,
        hash(&dir2)
    );
    std::fs::remove_dir_all(&dir).unwrap();
    std::fs::remove_dir_all(&dir2).unwrap();
}
