//! Pouring from a particle size distribution by mass at a mass rate (`examples/pour_psd.toml`):
//! a `[[template]]` with a cumulative-passing curve by mass, an `[[insertion]]` at 0.036 kg/s
//! over [0, 0.1] s and a `[[deletion]]` outlet opened at 0.15 s.
//!
//! Checks, with the numbers printed:
//! - the inserted particles' size distribution matches the target by a Kolmogorov–Smirnov
//!   test on the masses: D = sup_d |F_m(d) − F(d)|, with F_m the mass-weighted empirical CDF of
//!   the diameters and F the table (linear between rows), is below the critical value at
//!   α = 0.05 for mass-weighted samples of that size: the 95 % quantile of D over 2000 samples
//!   drawn from the table by an independent route (a diameter from the mass curve, kept with
//!   probability (d_min/d)³; see `dem_geometry::insertion::monte_carlo_critical`). Kolmogorov's
//!   1.358/√n_eff with Kish's n_eff = (Σm)²/Σm² is printed too (it is anti-conservative for
//!   mass weights);
//! - the mass inserted by `end`, over the window, is within 2 % of the requested rate, and
//!   the mass at a step inside the window follows rate × t;
//! - the outlet removes particles, and none is left inside it;
//! - a run stopped inside the window and again at its end, and resumed both times, ends with
//!   the same bits (state hash, series.csv, readings) as one that ran through.
#![allow(clippy::unwrap_used)]

use dem::geometry::insertion::{monte_carlo_critical, weighted_ks, Rng, SizeDistribution};
use dem::io::run::{Outcome, Progress, Runner};
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicUsize;

/// The example's table: (diameter m, mass fraction passing).
const TABLE: [(f64, f64); 4] = [(1.0e-3, 0.0), (1.25e-3, 0.25), (1.6e-3, 0.7), (2.0e-3, 1.0)];
const RATE: f64 = 0.036;
const END: f64 = 0.1;

fn example() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/pour_psd.toml")
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("dem-psd-pour-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// The target: the mass fraction passing `d`, linear between the rows.
fn target(d: f64) -> f64 {
    if d <= TABLE[0].0 {
        return 0.0;
    }
    for w in TABLE.windows(2) {
        let ((d0, f0), (d1, f1)) = (w[0], w[1]);
        if d <= d1 {
            return f0 + (f1 - f0) * (d - d0) / (d1 - d0);
        }
    }
    1.0
}

/// A (diameter, mass) of the target drawn without the library's sampler: a diameter from the
/// mass curve (its inverse, linear between rows), kept with probability (d_min/d)³, so that
/// the kept diameters have the number density n(d) ∝ f_m(d)/d³.
fn independent_draw(rng: &mut Rng) -> (f64, f64) {
    loop {
        let u = rng.uniform();
        let k = (1..TABLE.len()).find(|&k| u <= TABLE[k].1).unwrap_or(TABLE.len() - 1);
        let ((d0, f0), (d1, f1)) = (TABLE[k - 1], TABLE[k]);
        let d = d0 + (d1 - d0) * (u - f0) / (f1 - f0);
        if rng.uniform() < (TABLE[0].0 / d).powi(3) {
            return (d, 2500.0 * std::f64::consts::PI / 6.0 * d * d * d);
        }
    }
}

fn run_to_end(r: &mut Runner) -> Outcome {
    r.run(&AtomicUsize::new(0), &mut |_: &Progress<'_>| {}).unwrap()
}

fn summary(out: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap()
}

fn resume(checkpoint: &Path, out: &Path) -> Runner {
    let ck = dem::io::checkpoint::read(checkpoint).unwrap();
    Runner::resume(ck, out).unwrap()
}

#[test]
fn pour_from_a_mass_psd_at_a_mass_rate_matches_and_resumes_to_the_same_bits() {
    dem::link();
    let sc = dem::io::load(&example()).unwrap_or_else(|e| panic!("{e}"));
    // the template holds the table (radii = d/2), by mass
    let plan = &sc.feed.as_ref().unwrap().plan;
    match &plan.templates[0].distribution {
        SizeDistribution::CumulativePassing { radii, passing, basis } => {
            assert_eq!(*basis, dem::geometry::insertion::Basis::Mass);
            for (k, (d, f)) in TABLE.iter().enumerate() {
                assert_eq!((2.0 * radii[k], passing[k]), (*d, *f));
            }
        }
        other => panic!("template distribution {other:?}"),
    }
    let dt = sc.sim.dt;
    // the batch that closes the window runs at the first step at or after `end`
    let k_end = (END / dt - 0.5).ceil() as u64;
    let k_mid = 4321;

    // run A: straight through
    let full = tmp("full");
    let mut a = Runner::new(sc, &example(), &full).unwrap();
    assert!(matches!(run_to_end(&mut a), Outcome::Finished(_)));
    let s = summary(&full);
    let rd = &s["readings"];
    let rate = rd["feed_mass_rate"].as_f64().unwrap();
    let rate_err = (rate / RATE - 1.0).abs();
    let deleted = rd["outlet_deleted_count"].as_f64().unwrap();
    println!(
        "run A: {} particles at the end, inserted {} ({:e} kg), rate {rate:.6e} kg/s (error {:.4} %), deleted {deleted}",
        s["particles"],
        rd["feed_inserted_count"],
        rd["feed_inserted_mass"].as_f64().unwrap(),
        100.0 * rate_err
    );
    assert!(rate_err < 0.02, "inserted mass rate {rate} kg/s vs {RATE} kg/s");
    // the outlet drained some of the bed, and holds no free particle now
    assert!(deleted >= 20.0, "outlet removed {deleted} particles");
    let outlet = &a.scenario.feed.as_ref().unwrap().plan.deletions[0].region;
    let p = &a.scenario.sim.particles;
    let d = &a.scenario.sim.domain;
    let inside = |k: usize| {
        let mut x = p.pos[k];
        d.wrap(&mut x);
        outlet.contains(&x)
    };
    assert!(!(0..p.len()).any(inside), "a particle is left inside the outlet");
    assert_eq!(
        s["particles"].as_f64().unwrap(),
        rd["feed_inserted_count"].as_f64().unwrap() - deleted,
        "inserted − deleted = present"
    );
    drop(a);

    // run B: stopped inside the window, resumed, stopped at its end, resumed
    let cut = tmp("cut");
    let sc = dem::io::load(&example()).unwrap();
    let mut b = Runner::new(sc, &example(), &cut).unwrap();
    b.stop_after(k_mid);
    let Outcome::Interrupted { checkpoint, .. } = run_to_end(&mut b) else {
        panic!("run B was not stopped at step {k_mid}")
    };
    // inside the window the inserted mass follows rate × t: one batch (100 steps) and one
    // bead at most behind or ahead
    let t_mid = b.scenario.sim.time;
    let m_mid = b.state.readings["feed_inserted_mass"];
    let batch = RATE * 100.0 * dt;
    let bead = 2500.0 * std::f64::consts::PI / 6.0 * 2e-3f64.powi(3);
    println!("at t = {t_mid:.5} s: {m_mid:e} kg inserted, rate × t = {:e} kg", RATE * t_mid);
    assert!((m_mid - RATE * t_mid).abs() <= batch + bead, "{m_mid} kg at t = {t_mid} s");
    drop(b);
    let mut b = resume(&checkpoint, &cut);
    b.stop_after(k_end);
    let Outcome::Interrupted { checkpoint, .. } = run_to_end(&mut b) else {
        panic!("run B was not stopped at step {k_end}")
    };
    // (a): the window has closed; nothing was deleted yet, so every inserted bead is here
    let p = &b.scenario.sim.particles;
    let st = b.scenario.feed.as_ref().unwrap().state(&b.scenario.sim).unwrap();
    assert!(st.sources[0].closed && st.sources[0].pending.is_empty());
    assert_eq!(p.len() as u64, st.sources[0].placed_count);
    let samples: Vec<(f64, f64)> = (0..p.len()).map(|k| (2.0 * p.radius[k], p.mass[k])).collect();
    let mass: f64 = samples.iter().map(|x| x.1).sum();
    let window_rate = mass / END;
    let ks = weighted_ks(&samples, &target, 0.05);
    let mut rng = Rng::new(2024);
    let critical = monte_carlo_critical(p.len(), &mut || independent_draw(&mut rng), &target, 0.05, 2000);
    println!(
        "(a) {} beads, {mass:e} kg by t = {:.6} s: rate {window_rate:.6e} kg/s vs {RATE} (error {:.4} %); \
         KS on the masses: D = {:.4}, critical (α = 0.05, Monte Carlo) {critical:.4}; Kolmogorov 1.358/√n_eff = {:.4} \
         with n_eff = {:.1}",
        p.len(),
        b.scenario.sim.time,
        100.0 * (window_rate / RATE - 1.0).abs(),
        ks.d,
        ks.critical,
        ks.n_eff
    );
    assert!((window_rate / RATE - 1.0).abs() < 0.02, "rate over the window {window_rate} kg/s");
    assert!(
        (window_rate / rate - 1.0).abs() < 1e-12,
        "the reading {rate} is the mass present at the end of the window over its length, {window_rate}"
    );
    assert!(ks.n_eff > 300.0, "n_eff = {}", ks.n_eff);
    assert!(ks.d <= critical, "KS D = {} > critical {critical}", ks.d);
    assert!(ks.passes(), "KS D = {} > Kolmogorov's {}", ks.d, ks.critical);
    // the sizes span the table
    let dmin = samples.iter().map(|x| x.0).fold(f64::INFINITY, f64::min);
    let dmax = samples.iter().map(|x| x.0).fold(0.0, f64::max);
    assert!(dmin >= 1.0e-3 && dmax <= 2.0e-3 && dmin < 1.05e-3 && dmax > 1.9e-3, "{dmin} {dmax}");
    drop(b);
    let mut b = resume(&checkpoint, &cut);
    assert!(matches!(run_to_end(&mut b), Outcome::Finished(_)));
    let c = summary(&cut);
    println!(
        "resume: state hash {} (through) vs {} (stopped twice)",
        s["state_hash"], c["state_hash"]
    );
    assert_eq!(c["state_hash"], s["state_hash"]);
    assert_eq!(c["readings"], s["readings"]);
    assert_eq!(c["stages"], s["stages"]);
    assert_eq!(
        std::fs::read(cut.join("series.csv")).unwrap(),
        std::fs::read(full.join("series.csv")).unwrap()
    );
    let _ = std::fs::remove_dir_all(&full);
    let _ = std::fs::remove_dir_all(&cut);
}
