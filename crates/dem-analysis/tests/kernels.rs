#![allow(clippy::unwrap_used)]
//! Kernel normalisation and the exactness of the marginals.

use dem_analysis::kernel::gauss_legendre_01;
use dem_analysis::Kernel;

fn kernels() -> Vec<Kernel> {
    vec![
        Kernel::Gaussian {
            width: 0.7e-3,
            cutoff_factor: 3.0,
        },
        Kernel::Lucy { cutoff: 1.3e-3 },
        Kernel::Heaviside { half_width: 0.9e-3 },
    ]
}

/// Composite Gauss-Legendre nodes on [-c, c]: `cells` intervals of `pts` points.
fn nodes(c: f64, cells: usize, pts: usize) -> Vec<(f64, f64)> {
    let gl = gauss_legendre_01(pts);
    let h = 2.0 * c / cells as f64;
    (0..cells)
        .flat_map(|k| gl.iter().map(move |&(t, w)| (-c + (k as f64 + t) * h, w * h)))
        .collect()
}

#[test]
fn gauss_legendre_is_exact_for_polynomials() {
    for n in [1usize, 2, 3, 5, 8, 16, 48] {
        let r = gauss_legendre_01(n);
        let wsum: f64 = r.iter().map(|p| p.1).sum();
        assert!((wsum - 1.0).abs() < 1e-15, "n = {n}: Σw = {wsum}");
        for deg in 0..(2 * n) {
            let q: f64 = r.iter().map(|&(x, w)| w * x.powi(deg as i32)).sum();
            let exact = 1.0 / (deg as f64 + 1.0);
            assert!((q - exact).abs() < 1e-13, "n = {n}, degree {deg}: {q} vs {exact}");
        }
    }
}

#[test]
fn every_kernel_integrates_to_one_in_1d_2d_3d() {
    for k in kernels() {
        let c = k.support();
        // 1-D: 400 cells × 5 points
        let n1 = nodes(c, 400, 5);
        let i1: f64 = n1.iter().map(|&(x, w)| w * k.value_1d(x)).sum();
        // 2-D: 120² cells × 4² points
        let n2 = nodes(c, 120, 4);
        let mut i2 = 0.0;
        for &(x, wx) in &n2 {
            for &(y, wy) in &n2 {
                i2 += wx * wy * k.value_2d(x, y);
            }
        }
        // 3-D: 50³ cells × 3³ points
        let n3 = nodes(c, 50, 3);
        let mut i3 = 0.0;
        for &(x, wx) in &n3 {
            for &(y, wy) in &n3 {
                let wxy = wx * wy;
                for &(z, wz) in &n3 {
                    i3 += wxy * wz * k.value_3d(x, y, z);
                }
            }
        }
        println!(
            "{k:?}: ∫φ₁ − 1 = {:.2e}, ∫φ₂ − 1 = {:.2e}, ∫φ₃ − 1 = {:.2e}",
            i1 - 1.0,
            i2 - 1.0,
            i3 - 1.0
        );
        assert!((i1 - 1.0).abs() < 1e-6, "{k:?}: 1-D integral {i1}");
        assert!((i2 - 1.0).abs() < 1e-6, "{k:?}: 2-D integral {i2}");
        assert!((i3 - 1.0).abs() < 1e-6, "{k:?}: 3-D integral {i3}");
        // the CDF is the integral of the 1-D marginal
        for &x in &[-0.9 * c, -0.3 * c, 0.0, 0.41 * c, 0.95 * c] {
            // ∫ from −c to x of the marginal, composite Gauss-Legendre
            let gl = gauss_legendre_01(12);
            let exact: f64 = (0..200)
                .flat_map(|j| {
                    let (a, b) = (-c + (x + c) * j as f64 / 200.0, -c + (x + c) * (j + 1) as f64 / 200.0);
                    gl.iter().map(move |&(t, w)| (a + t * (b - a), w * (b - a))).collect::<Vec<_>>()
                })
                .map(|(t, w)| w * k.value_1d(t))
                .sum();
            assert!(
                (k.cdf_1d(x) - exact).abs() < 1e-9,
                "{k:?}: cdf({x}) = {} vs ∫ = {exact}",
                k.cdf_1d(x)
            );
        }
        assert_eq!(k.cdf_1d(-c), 0.0);
        assert_eq!(k.cdf_1d(c), 1.0);
    }
}

#[test]
fn lucy_marginals_equal_the_integrated_3d_kernel() {
    let k = Kernel::Lucy { cutoff: 1.0 };
    let peak = k.value_3d(0.0, 0.0, 0.0);
    // φ₂(x, z) = ∫ φ dy ; φ₁(z) = ∫∫ φ dx dy, by Gauss-Legendre on the exact chord lengths
    let gl = gauss_legendre_01(40);
    let mut worst: f64 = 0.0;
    for &(x, z) in &[(0.0, 0.0), (0.2, 0.1), (0.5, 0.3), (0.05, 0.9), (0.7, 0.6)] {
        let rho2: f64 = x * x + z * z;
        let h = (1.0 - rho2).sqrt();
        // symmetric in y: twice the integral over [0, h] (the integrand's |y|³ term is not smooth at 0)
        let num: f64 = gl.iter().map(|&(t, w)| 2.0 * h * w * k.value_3d(x, h * t, z)).sum();
        let err = (num - k.value_2d(x, z)).abs() / peak;
        worst = worst.max(err);
        assert!(err < 1e-10, "φ₂({x}, {z}) = {} vs ∫φ dy = {num}", k.value_2d(x, z));
    }
    for &z in &[0.0f64, 0.25, 0.5, 0.8, 0.99] {
        // ∫∫ φ dx dy = ∫ φ₂(x, z) dx over the chord
        let hx = (1.0 - z * z).sqrt();
        let num: f64 = gl.iter().map(|&(t, w)| 2.0 * hx * w * k.value_2d(hx * t, z)).sum();
        let err = (num - k.value_1d(z)).abs() / k.value_1d(0.0);
        worst = worst.max(err);
        assert!(err < 1e-8, "φ₁({z}) = {} vs ∫φ₂ dx = {num}", k.value_1d(z));
    }
    println!("Lucy marginals: worst relative error {worst:.2e}");
    // closed-form normalisation of the polynomial: 105/(16π) · 4π ∫ (1 − 6s² + 8s³ − 3s⁴) s² ds = 1
    let radial: f64 = gl
        .iter()
        .map(|&(s, w)| w * 4.0 * std::f64::consts::PI * s * s * k.value_3d(s, 0.0, 0.0))
        .sum();
    assert!((radial - 1.0).abs() < 1e-13, "radial integral {radial}");
}

#[test]
fn kernel_parameters_are_validated() {
    assert!(Kernel::Gaussian {
        width: 0.0,
        cutoff_factor: 3.0
    }
    .validate()
    .is_err());
    assert!(Kernel::Lucy { cutoff: f64::NAN }.validate().is_err());
    assert!(Kernel::Heaviside { half_width: -1.0 }.validate().is_err());
    assert!(Kernel::Lucy { cutoff: 1e-3 }.validate().is_ok());
    let k: Kernel = toml::from_str("type = \"gaussian\"\nwidth = 5e-4\n").unwrap();
    assert_eq!(
        k,
        Kernel::Gaussian {
            width: 5e-4,
            cutoff_factor: 3.0
        }
    );
}
