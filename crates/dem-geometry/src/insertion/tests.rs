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
