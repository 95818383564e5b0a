//! Tests of insertion: size distributions, regions, placement and pouring.
#![allow(clippy::unwrap_used)]
use super::*;

#[test]
fn quantile_inverts_cdf() {
    let ds = [
        SizeDistribution::Uniform { min: 1.0, max: 2.0 },
        SizeDistribution::Normal {
            mean: 1.5,
            std: 0.2,
            min: 1.0,
            max: 1.8,
        },
        SizeDistribution::LogNormal {
            median: 1.0,
            sigma: 0.3,
            min: Some(0.5),
            max: None,
        },
        SizeDistribution::CumulativePassing {
            radii: vec![1.0, 2.0, 3.0],
            passing: vec![0.0, 0.3, 1.0],
            basis: Basis::Mass,
        },
        SizeDistribution::CumulativePassing {
            radii: vec![1.0, 2.0, 3.0],
            passing: vec![0.0, 0.3, 1.0],
            basis: Basis::Number,
        },
    ];
    for d in &ds {
        d.validate().unwrap();
        for k in 1..100 {
            let u = k as f64 / 100.0;
            let r = d.quantile(u);
            assert!((d.cdf(r) - u).abs() < 1e-6, "{d:?} u={u} r={r} F={}", d.cdf(r));
        }
    }
}

#[test]
fn mass_basis_table_gives_mass_fractions() {
    // 30 % of the mass at radius ≤ 2 m
    let d = SizeDistribution::CumulativePassing {
        radii: vec![1.0, 2.0, 3.0],
        passing: vec![0.0, 0.3, 1.0],
        basis: Basis::Mass,
    };
    let mut rng = Rng::new(7);
    let (mut small, mut all) = (0.0, 0.0);
    for _ in 0..200_000 {
        let r = d.sample(&mut rng);
        let v = r * r * r;
        all += v;
        if r <= 2.0 {
            small += v;
        }
    }
    assert!((small / all - 0.3).abs() < 0.005, "{}", small / all);
    let d = SizeDistribution::Discrete {
        radii: vec![1.0, 2.0],
        weights: vec![1.0, 8.0],
        basis: Basis::Mass,
    };
    // equal numbers
    assert!((d.cdf(1.5) - 0.5).abs() < 1e-12);
}

#[test]
fn errors_name_keys() {
    let e = SizeDistribution::Uniform { min: 2.0, max: 1.0 }.validate().unwrap_err();
    assert!(format!("{e}").contains("`max`"));
    let c = InsertionConfig {
        region: Region::Box {
            lo: [0.0; 3],
            hi: [1.0; 3],
        },
        distribution: SizeDistribution::Constant { radius: 0.1 },
        count: Some(3),
        mass: Some(1.0),
        density: 1.0,
        seed: 0,
        max_attempts: 10,
    };
    assert!(format!("{}", c.validate().unwrap_err()).contains("`count`"));
}

fn mass_psd() -> SizeDistribution {
    SizeDistribution::CumulativePassing {
        radii: vec![0.5e-3, 0.625e-3, 0.8e-3, 1.0e-3],
        passing: vec![0.0, 0.25, 0.7, 1.0],
        basis: Basis::Mass,
    }
}

/// The mass fraction passing radius `r` of [`mass_psd`]: the table, linear between rows.
fn mass_target(r: f64) -> f64 {
    let t = [(0.5e-3, 0.0), (0.625e-3, 0.25), (0.8e-3, 0.7), (1.0e-3, 1.0)];
    if r <= t[0].0 {
        return 0.0;
    }
    for w in t.windows(2) {
        if r <= w[1].0 {
            return w[0].1 + (w[1].1 - w[0].1) * (r - w[0].0) / (w[1].0 - w[0].0);
        }
    }
    1.0
}

/// Draws (radius, volume) from [`mass_psd`] by an independent route: a radius from the mass
/// distribution (the inverse of the table), kept with probability (r_min/r)³, so that the
/// kept radii have the number density ∝ f_m(r)/r³.
fn independent_draw(rng: &mut Rng) -> (f64, f64) {
    let t = [(0.5e-3, 0.0), (0.625e-3, 0.25), (0.8e-3, 0.7), (1.0e-3, 1.0)];
    loop {
        let u = rng.uniform();
        let k = (1..t.len()).find(|&k| u <= t[k].1).unwrap_or(t.len() - 1);
        let r = t[k - 1].0 + (t[k].0 - t[k - 1].0) * (u - t[k - 1].1) / (t[k].1 - t[k - 1].1);
        if rng.uniform() < (0.5e-3 / r).powi(3) {
            return (r, sphere_volume(r));
        }
    }
}

#[test]
fn weighted_ks_critical_values_on_mass_weights() {
    // samples of the target itself: a calibrated test rejects about α of them
    let d = mass_psd();
    let mut rng = Rng::new(11);
    let n = 400;
    let mut indep = Rng::new(5);
    let mc = monte_carlo_critical(n, &mut || independent_draw(&mut indep), &mass_target, 0.05, 1000);
    let reps = 400;
    let (mut kish, mut exact) = (0, 0);
    let mut n_eff = 0.0;
    for _ in 0..reps {
        let s: Vec<(f64, f64)> = (0..n)
            .map(|_| {
                let r = d.sample(&mut rng);
                (r, sphere_volume(r))
            })
            .collect();
        let ks = weighted_ks(&s, &mass_target, 0.05);
        n_eff = ks.n_eff;
        kish += !ks.passes() as usize;
        exact += (ks.d > mc) as usize;
    }
    let (fk, fm) = (kish as f64 / reps as f64, exact as f64 / reps as f64);
    println!(
        "samples of {n} from the target, α = 0.05: 1.358/√n_eff = {:.4} (n_eff ≈ {n_eff:.0}) rejects {fk}; the Monte Carlo \
         critical value {mc:.4} rejects {fm}",
        1.358 / n_eff.sqrt()
    );
    assert!((0.02..=0.09).contains(&fm), "Monte Carlo critical value rejects {fm}");
    assert!(fk >= fm && fk < 0.2, "Kish approximation rejects {fk}");
    // a wrong basis (the table read as number fractions) is rejected by both
    let wrong = SizeDistribution::CumulativePassing {
        radii: vec![0.5e-3, 0.625e-3, 0.8e-3, 1.0e-3],
        passing: vec![0.0, 0.25, 0.7, 1.0],
        basis: Basis::Number,
    };
    let s: Vec<(f64, f64)> = (0..n)
        .map(|_| {
            let r = wrong.sample(&mut rng);
            (r, sphere_volume(r))
        })
        .collect();
    let ks = weighted_ks(&s, &mass_target, 0.05);
    println!("the table read by number instead: {ks:?}");
    assert!(!ks.passes() && ks.d > mc, "{ks:?}");
    // equal weights: n_eff = n and the textbook critical value
    let ks = weighted_ks(&[(1.0, 1.0), (2.0, 1.0), (3.0, 1.0), (4.0, 1.0)], &|x| x / 4.0, 0.05);
    assert!((ks.n_eff - 4.0).abs() < 1e-12 && (ks.critical - 1.358 / 2.0).abs() < 1e-3 && (ks.d - 0.25).abs() < 1e-12);
}

fn source(rate: Rate, region: Region) -> RateSource {
    RateSource {
        region,
        distribution: mass_psd(),
        density: 2500.0,
        rate,
        start: 0.01,
        end: 0.05,
        every: 10,
        max_attempts: 50,
        max_pending: 0,
        seed: 3,
    }
}

/// Runs `src` batch by batch over [0, t_end] with step `dt`, keeping every placed sphere.
fn pour(src: &RateSource, dt: f64, t_end: f64) -> (RateState, Vec<Sphere>, Vec<Batch>) {
    let mut st = RateState::default();
    let mut all = Vec::new();
    let mut batches = Vec::new();
    let mut step = 0u64;
    loop {
        let t = step as f64 * dt;
        if t > t_end {
            break;
        }
        if src.is_batch_step(&st, step, t, dt) {
            let b = src.batch(&mut st, step, t, dt, &all, &|_, _| true).unwrap();
            all.extend_from_slice(&b.spheres);
            batches.push(b);
        }
        step += 1;
    }
    (st, all, batches)
}

#[test]
fn rate_source_meets_the_mass_rate_and_the_psd() {
    let region = Region::Box {
        lo: [0.0; 3],
        hi: [0.05, 0.05, 0.05],
    };
    let src = source(Rate::Mass(0.1), region);
    src.validate().unwrap();
    let dt = 1e-5;
    let (st, all, batches) = pour(&src, dt, 0.06);
    // no batch before start; one closing batch
    assert_eq!(batches.iter().filter(|b| b.closing).count(), 1);
    assert!(st.closed && st.pending.is_empty());
    let m: f64 = all.iter().map(|s| 2500.0 * sphere_volume(s.radius)).sum();
    let want = 0.1 * 0.04;
    let biggest = 2500.0 * sphere_volume(1e-3);
    assert!(m >= want && m < want + biggest, "{m} kg for {want} kg");
    assert_eq!(st.window_mass, st.placed_mass);
    let s: Vec<(f64, f64)> = all.iter().map(|s| (s.radius, sphere_volume(s.radius))).collect();
    let ks = weighted_ks(&s, &mass_target, 0.05);
    assert!(ks.passes(), "{ks:?}");
    // no overlaps
    for (i, a) in all.iter().enumerate() {
        for b in &all[..i] {
            assert!((a.pos - b.pos).norm() >= a.radius + b.radius);
        }
    }
    // the same seed gives the same spheres; the state survives the word round trip
    let (st2, all2, _) = pour(&src, dt, 0.06);
    assert_eq!((st2, all2), (st.clone(), all));
    let mut w = Vec::new();
    st.to_words(&mut w);
    w.push(42.0);
    let (back, rest) = RateState::from_words(&w).unwrap();
    assert_eq!((back, rest), (st, &[42.0][..]));
    assert!(RateState::from_words(&w[..3]).is_err());
    let mut bad = w.clone();
    bad[7] = 1e9;
    assert!(RateState::from_words(&bad).is_err());
    bad[7] = -1.0;
    assert!(RateState::from_words(&bad).is_err());
}

#[test]
fn number_rate_counts_and_a_full_region_defers_without_hanging() {
    let region = Region::Box {
        lo: [0.0; 3],
        hi: [0.05, 0.05, 0.05],
    };
    let (st, all, _) = pour(&source(Rate::Number(10_000.0), region), 1e-5, 0.06);
    assert_eq!((st.placed_count, all.len()), (400, 400));
    // a box for about a dozen spheres asked for 10⁵ of them: the spheres that do not fit wait
    // (at most the pending limit), drawing stops, and the shortfall shows
    let tiny = Region::Box {
        lo: [0.0; 3],
        hi: [0.004, 0.004, 0.004],
    };
    let src = source(Rate::Number(2.5e6), tiny);
    let t0 = std::time::Instant::now();
    let (st, all, batches) = pour(&src, 1e-5, 0.06);
    assert!(t0.elapsed().as_secs() < 30, "took {:?}", t0.elapsed());
    assert!(st.capped && batches.iter().any(|b| b.capped));
    assert!(st.pending.len() <= src.pending_limit(1e-5), "{} waiting", st.pending.len());
    assert!(all.len() < 100 && (st.placed_count as usize) == all.len());
    assert!((st.drawn_count as usize) == all.len() + st.pending.len());
}

#[test]
fn mean_radius_and_volume_of_a_uniform_distribution() {
    // uniform on [1, 3] m: E[R] = 2, E[4/3 π R³] = 4/3 π (3⁴ − 1⁴)/(4 · 2) = 4/3 π · 10
    let d = SizeDistribution::Uniform { min: 1.0, max: 3.0 };
    assert!((d.mean_radius() - 2.0).abs() < 1e-12, "{}", d.mean_radius());
    let v = 4.0 / 3.0 * std::f64::consts::PI * 10.0;
    assert!((d.mean_volume() - v).abs() < 1e-6 * v, "{}", d.mean_volume());
    assert_eq!(SizeDistribution::Constant { radius: 0.5e-3 }.mean_radius(), 0.5e-3);
}
