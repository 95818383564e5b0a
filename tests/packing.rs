//! Insertion and packing: no overlaps, the requested size distributions (Kolmogorov-Smirnov at
//! 5 %), and radius-expansion packing to porosity 0.37 (the concrete specimen, reduced size).
#![allow(clippy::unwrap_used)]

use dem::contact::HertzMindlinConfig;
use dem::geometry::insertion::{InsertionConfig, Region, SizeDistribution, Sphere};
use dem::geometry::packing::{pack, Container, PackingConfig};

/// Kolmogorov-Smirnov statistic D of a sample against a CDF.
fn ks(sample: &[f64], cdf: impl Fn(f64) -> f64) -> f64 {
    let mut x = sample.to_vec();
    x.sort_by(f64::total_cmp);
    let n = x.len() as f64;
    x.iter()
        .enumerate()
        .map(|(k, v)| {
            let f = cdf(*v);
            (f - k as f64 / n).abs().max(((k + 1) as f64 / n - f).abs())
        })
        .fold(0.0, f64::max)
}

fn overlaps(s: &[Sphere]) -> usize {
    let mut n = 0;
    for i in 0..s.len() {
        for j in i + 1..s.len() {
            if (s[i].pos - s[j].pos).norm() < s[i].radius + s[j].radius {
                n += 1;
            }
        }
    }
    n
}

#[test]
fn insertion_without_overlaps_follows_the_distribution() {
    let dists = [
        ("uniform", SizeDistribution::Uniform { min: 0.5e-3, max: 1.0e-3 }),
        (
            "normal",
            SizeDistribution::Normal {
                mean: 0.75e-3,
                std: 0.15e-3,
                min: 0.4e-3,
                max: 1.0e-3,
            },
        ),
        (
            "log-normal",
            SizeDistribution::LogNormal {
                median: 0.6e-3,
                sigma: 0.25,
                min: Some(0.3e-3),
                max: Some(1.2e-3),
            },
        ),
        (
            "passing (mass)",
            SizeDistribution::CumulativePassing {
                radii: vec![0.4e-3, 0.6e-3, 0.8e-3, 1.0e-3],
                passing: vec![0.0, 0.2, 0.7, 1.0],
                basis: dem::geometry::insertion::Basis::Mass,
            },
        ),
    ];
    let regions = [
        Region::Box {
            lo: [0.0; 3],
            hi: [0.04, 0.04, 0.04],
        },
        Region::Cylinder {
            centre: [0.01, 0.0, 0.0],
            axis: [0.0, 1.0, 1.0],
            radius: 0.02,
            height: 0.05,
        },
    ];
    for (name, d) in &dists {
        for (kr, region) in regions.iter().enumerate() {
            let cfg = InsertionConfig {
                region: region.clone(),
                distribution: d.clone(),
                count: Some(3000),
                mass: None,
                density: 2500.0,
                seed: 42 + kr as u64,
                max_attempts: 10_000,
            };
            let s = cfg.insert(&[]).unwrap();
            assert_eq!(s.len(), 3000);
            assert_eq!(overlaps(&s), 0, "{name}: overlapping spheres");
            // whole spheres inside the region
            for sp in &s {
                let inside = match region {
                    Region::Box { lo, hi } => (0..3).all(|a| sp.pos[a] - sp.radius >= lo[a] && sp.pos[a] + sp.radius <= hi[a]),
                    Region::Cylinder {
                        centre,
                        axis,
                        radius,
                        height,
                    } => {
                        let a = dem::core::Vec3::from(*axis).normalize();
                        let d = sp.pos - dem::core::Vec3::from(*centre);
                        let z = d.dot(&a);
                        (d - a * z).norm() + sp.radius <= radius + 1e-15 && z >= sp.radius - 1e-15 && z + sp.radius <= height + 1e-15
                    }
                };
                assert!(inside, "{name}: sphere outside the region");
            }
            let radii: Vec<f64> = s.iter().map(|x| x.radius).collect();
            let dks = ks(&radii, |r| d.cdf(r));
            let crit = 1.36 / (radii.len() as f64).sqrt();
            println!("{name:>15} region {kr}: KS D = {dks:.4}, critical (5 %) = {crit:.4}");
            assert!(dks < crit, "{name}: KS D = {dks} ≥ {crit}");
        }
    }
    // a target mass: the drawn volume crosses it by at most one particle
    let cfg = InsertionConfig {
        region: Region::Box {
            lo: [0.0; 3],
            hi: [0.03, 0.03, 0.03],
        },
        distribution: SizeDistribution::Uniform { min: 0.5e-3, max: 1.0e-3 },
        count: None,
        mass: Some(0.01),
        density: 2500.0,
        seed: 1,
        max_attempts: 10_000,
    };
    let s = cfg.insert(&[]).unwrap();
    let m: f64 = s.iter().map(|x| 2500.0 * dem::geometry::insertion::sphere_volume(x.radius)).sum();
    let m_last = 2500.0 * dem::geometry::insertion::sphere_volume(1.0e-3);
    assert!(m >= 0.01 && m < 0.01 + m_last, "mass {m}");
    // determinism: the same seed gives the same spheres
    assert_eq!(cfg.insert(&[]).unwrap(), s);
}

#[test]
fn radius_expansion_reaches_porosity_037() {
    // the concrete specimen (bond-model.md §5.1) at 0.46 of its size: ~1 900 spheres with
    // radii uniform in [1.28, 3.02] mm in a 46 mm × 92 mm cylinder
    let sc = 0.46;
    let cfg = PackingConfig::new(
        Container::Cylinder {
            radius: 0.05 * sc,
            height: 0.2 * sc,
        },
        SizeDistribution::Uniform {
            min: 1.28e-3,
            max: 3.02e-3,
        },
        0.37,
    );
    let (p, r) = pack(&cfg, &|e, mu| {
        Box::new(HertzMindlinConfig {
            restitution: e,
            friction: mu,
            rolling: Default::default(),
            tangential_history: dem_contact::TangentialHistory::Total,
        })
    })
    .unwrap();
    println!("{r:#?}");
    assert_eq!(p.len(), r.n);
    assert!(r.n > 1500 && r.n < 2500, "n = {}", r.n);
    assert!(
        (r.porosity - 0.37).abs() <= 0.01,
        "interior porosity {} not in 0.37 ± 0.01",
        r.porosity
    );
    assert!(
        r.mean_stress > 0.0 && r.mean_stress <= cfg.max_stress,
        "locked-in stress {} Pa, limit {}",
        r.mean_stress,
        cfg.max_stress
    );
    // the radii stay within 2 % of the requested range
    assert!(
        r.radius_range.0 > 0.98 * 1.28e-3 && r.radius_range.1 < 1.02 * 3.02e-3,
        "{:?}",
        r.radius_range
    );
    // few floaters (fewer than 3 contacts, walls included)
    assert!(r.rattler_fraction < 0.2, "rattlers {}", r.rattler_fraction);
    // no deep overlaps: every pair overlap below 1 % of the smaller radius
    let mut worst: f64 = 0.0;
    let s: Vec<Sphere> = dem::geometry::insertion::spheres_of(&p);
    let mut order: Vec<usize> = (0..s.len()).collect();
    order.sort_by(|&a, &b| s[a].pos.z.total_cmp(&s[b].pos.z));
    for (k, &i) in order.iter().enumerate() {
        for &j in &order[k + 1..] {
            if s[j].pos.z - s[i].pos.z > 7e-3 {
                break;
            }
            let d = s[i].radius + s[j].radius - (s[i].pos - s[j].pos).norm();
            worst = worst.max(d / s[i].radius.min(s[j].radius));
        }
    }
    assert!(worst < 0.01, "largest overlap {worst} of the smaller radius");
}
