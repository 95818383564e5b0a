//! Clump mass properties and templates against clumps.md §2.2, §2.3, §6 and §8(a).
#![allow(clippy::unwrap_used)]

use dem_core::clump::mass::{
    axisymmetric_union, collinear, lens, mass_properties, pairwise_lens, sphere_mass, sum, two_equal_spheres, voxel, ClumpError,
    MassMethod, MassMode, MassProperties, VoxelOptions,
};
use dem_core::clump::template::ClumpTemplate;
use dem_core::Vec3;
use nalgebra::{Matrix3, Rotation3, SymmetricEigen};
use proptest::prelude::*;
use std::f64::consts::PI;

const D: f64 = 1e-3;
const R: f64 = 0.5e-3;
const RHO: f64 = 1e4;

fn rel(a: f64, b: f64) -> f64 {
    ((a - b) / b).abs()
}

/// `value` rounds to the 4 significant digits of `table`.
fn digits4(what: &str, value: f64, table: f64) {
    let half_unit = 0.5 * 10f64.powf(table.abs().log10().floor() - 3.0);
    assert!(
        (value - table).abs() <= half_unit * (1.0 + 1e-9),
        "{what}: {value:e} does not round to {table:e}"
    );
}

/// Moment about unit axis `e` through the COM.
fn moment(p: &MassProperties, e: &Vec3) -> f64 {
    (e.transpose() * p.inertia * e)[(0, 0)]
}

/// Ascending eigenvalues of the inertia tensor.
fn eigen(p: &MassProperties) -> [f64; 3] {
    let mut e: Vec<f64> = SymmetricEigen::new(p.inertia).eigenvalues.iter().copied().collect();
    e.sort_by(f64::total_cmp);
    [e[0], e[1], e[2]]
}

/// A unit vector perpendicular to `e`.
fn transverse(e: &Vec3) -> Vec3 {
    e.cross(&Vec3::new(0.3, -0.7, 0.2)).normalize()
}

fn rotation() -> Rotation3<f64> {
    Rotation3::from_euler_angles(0.4, -0.9, 1.7)
}

/// The Thakur dimer (d = 1 mm, AR 1.5) along a rotated axis, away from the origin.
fn dimer_centres() -> (Vec<Vec3>, Vec3) {
    let e = rotation() * Vec3::x();
    let mid = Vec3::new(0.012, -0.004, 0.027);
    (vec![mid - e * (0.25 * D), mid + e * (0.25 * D)], e)
}

#[test]
fn closed_form_matches_quadrature() {
    for f in [0.0, 0.25, 0.5, 0.75, 1.0] {
        let c = f * R;
        let cf = two_equal_spheres(R, c, RHO).unwrap();
        let q = axisymmetric_union(&[-c, c], &[R, R], RHO);
        assert!(rel(q.volume, cf.volume) < 1e-12, "c/r = {f}: V");
        assert!(rel(q.mass, cf.mass) < 1e-12, "c/r = {f}: M");
        assert!(rel(q.i_parallel, cf.i_parallel) < 1e-12, "c/r = {f}: I_par");
        assert!(rel(q.i_perpendicular, cf.i_perpendicular) < 1e-12, "c/r = {f}: I_perp");
        assert!(q.com_x.abs() < 1e-12 * R);
        if c > 0.0 {
            // the same pair in 3-D, rotated and shifted
            let e = rotation() * Vec3::x();
            let mid = Vec3::new(-0.3, 0.1, 0.05);
            let p = collinear(&[mid - e * c, mid + e * c], &[R, R], RHO).unwrap();
            assert_eq!(p.method, MassMethod::Quadrature);
            assert!(rel(p.volume, cf.volume) < 1e-12);
            assert!(rel(moment(&p, &e), cf.i_parallel) < 1e-12);
            assert!(rel(moment(&p, &transverse(&e)), cf.i_perpendicular) < 1e-12);
            assert!((p.com - mid).norm() < 1e-12 * mid.norm());
        }
    }
    // the limits of §2.2
    let ms = sphere_mass(R, RHO);
    let one = two_equal_spheres(R, 0.0, RHO).unwrap();
    assert!(rel(one.mass, ms) < 1e-14);
    assert!(rel(one.i_parallel, 0.4 * ms * R * R) < 1e-14 && rel(one.i_perpendicular, 0.4 * ms * R * R) < 1e-14);
    let two = two_equal_spheres(R, R, RHO).unwrap();
    assert!(rel(two.mass, 2.0 * ms) < 1e-14);
    assert!(rel(two.i_parallel, 2.0 * 0.4 * ms * R * R) < 1e-14);
    assert!(rel(two.i_perpendicular, 2.0 * 1.4 * ms * R * R) < 1e-14);
}

#[test]
fn ar15_closed_form_fractions() {
    let cf = two_equal_spheres(R, 0.5 * R, RHO).unwrap();
    assert!(rel(cf.volume, 2.25 * PI * R.powi(3)) < 1e-14);
    assert!(rel(cf.i_parallel, 17.0 / 40.0 * cf.mass * R * R) < 1e-14);
    assert!(rel(cf.i_perpendicular, 59.0 / 80.0 * cf.mass * R * R) < 1e-14);
    let l = lens([0.0, R], [R, R], RHO);
    assert!(rel(l.volume / (2.0 * 4.0 / 3.0 * PI * R.powi(3)), 5.0 / 32.0) < 1e-13);
    assert!(rel(l.volume, PI * (2.0 * R - R).powi(2) * (4.0 * R + R) / 12.0) < 1e-13);
}

#[test]
fn thakur_dimer_exact_table() {
    let t = ClumpTemplate::paired(D, 1.5, RHO, MassMode::Exact).unwrap();
    assert_eq!(t.mass_properties().method, MassMethod::Quadrature);
    assert_eq!(t.mass_properties().relative_error, 0.0);
    digits4("V", t.volume(), 8.836e-10);
    digits4("M", t.mass(), 8.836e-6);
    let [i1, i2, i3] = t.principal_moments();
    digits4("I_par", i1, 9.388e-13);
    digits4("I_perp", i2, 1.629e-12);
    assert_eq!(i2, i3);
    assert!(
        rel(i1, 9.387962e-13) < 5e-7 && rel(i2, 1.629088e-12) < 5e-7,
        "§8(c) seven-digit values"
    );
    assert!(rel(i1 / i2, 34.0 / 59.0) < 1e-12);
    digits4("d_v", (6.0 * t.volume() / PI).cbrt(), 1.191e-3);
    digits4("m_s", sphere_mass(R, RHO), 5.236e-6);
    // symmetry axis along body axis 1, members at ±s/2
    assert!(t.orientation0().angle() < 1e-15);
    assert!((t.members()[0].offset - Vec3::new(-0.25e-3, 0.0, 0.0)).norm() < 1e-18);
    assert!((t.members()[1].offset - Vec3::new(0.25e-3, 0.0, 0.0)).norm() < 1e-18);
    // the same dimer from an explicit list, rotated and shifted
    let (centres, e) = dimer_centres();
    let p = mass_properties(&centres, &[R, R], RHO, MassMode::Exact).unwrap();
    assert_eq!(p.method, MassMethod::Quadrature);
    assert!(rel(moment(&p, &e), i1) < 1e-12 && rel(moment(&p, &transverse(&e)), i2) < 1e-12);
}

#[test]
fn thakur_dimer_sum_table() {
    let exact = ClumpTemplate::paired(D, 1.5, RHO, MassMode::Exact).unwrap();
    let t = ClumpTemplate::paired(D, 1.5, RHO, MassMode::Sum).unwrap();
    assert_eq!(t.mass_properties().method, MassMethod::Sum);
    digits4("V_sum", t.volume(), 1.047e-9);
    digits4("M_sum", t.mass(), 1.047e-5);
    let [s1, s2, s3] = t.principal_moments();
    digits4("I_par_sum", s1, 1.047e-12);
    digits4("I_perp_sum", s2, 1.702e-12);
    assert!(rel(s2, s3) < 1e-14);
    assert!(rel(t.mass() / exact.mass(), 32.0 / 27.0) < 1e-12);
    assert!(rel(t.volume() / exact.volume(), 32.0 / 27.0) < 1e-12);
    let [e1, e2, _] = exact.principal_moments();
    assert!((s1 / e1 - 1.115).abs() <= 5e-4 && rel(s1 / e1, 512.0 / 459.0) < 1e-12);
    assert!((s2 / e2 - 1.045).abs() <= 5e-4 && rel(s2 / e2, 1664.0 / 1593.0) < 1e-12);
    // the plain function agrees with the template
    let (centres, _) = dimer_centres();
    let p = sum(&centres, &[R, R], RHO).unwrap();
    assert!(rel(p.mass, t.mass()) < 1e-14);
}

#[test]
fn voxel_dimer_within_1e3_of_exact() {
    let (centres, e) = dimer_centres();
    let exact = collinear(&centres, &[R, R], RHO).unwrap();
    let v = voxel(&centres, &[R, R], RHO, VoxelOptions::default()).unwrap();
    assert_eq!(v.method, MassMethod::Voxel);
    assert_eq!(VoxelOptions::default().cells, 100);
    let errs = [
        rel(v.volume, exact.volume),
        rel(moment(&v, &e), moment(&exact, &e)),
        rel(moment(&v, &transverse(&e)), moment(&exact, &transverse(&e))),
    ];
    eprintln!(
        "voxel dimer n=100: rel. errors V, I_par, I_perp = {errs:?}, stated standard error {:e}",
        v.relative_error
    );
    for err in errs {
        assert!(err < 1e-3);
        assert!(
            err < 5.0 * v.relative_error.max(1e-6),
            "error {err:e} vs stated {:e}",
            v.relative_error
        );
    }
    assert!(v.relative_error > 0.0 && v.relative_error < 1e-3);
    assert!((v.com - exact.com).norm() < 1e-3 * R);
    // deterministic: same seed, same result
    assert_eq!(v, voxel(&centres, &[R, R], RHO, VoxelOptions::default()).unwrap());
}

#[test]
fn tetra_touching_is_isotropic_and_exact() {
    let t = ClumpTemplate::tetra(D, D, RHO, MassMode::Exact).unwrap();
    assert_eq!(t.mass_properties().method, MassMethod::PairwiseLens);
    let ms = sphere_mass(R, RHO);
    let expect = 4.0 * ms * (0.4 * R * R + 0.25 * D * D);
    digits4("I_tetra", expect, 7.330e-12);
    let [i1, i2, i3] = t.principal_moments();
    for i in [i1, i2, i3] {
        assert!(rel(i, expect) < 1e-12);
    }
    let raw = eigen(t.mass_properties());
    assert!((raw[2] - raw[0]) / raw[0] < 1e-12, "unsymmetrised tensor isotropic too");
    assert!(rel(t.mass(), 4.0 * ms) < 1e-12);
    assert!(t.orientation0().angle() < 1e-15);
}

#[test]
fn tetra_overlapping_voxel_spread_below_1e3() {
    for edge in [0.6e-3, 0.8e-3] {
        let a = edge / (2.0 * std::f64::consts::SQRT_2);
        let centres = [Vec3::new(a, a, a), Vec3::new(a, -a, -a), Vec3::new(-a, a, -a), Vec3::new(-a, -a, a)];
        let p = mass_properties(&centres, &[R; 4], RHO, MassMode::Exact).unwrap();
        assert_eq!(p.method, MassMethod::Voxel);
        let e = eigen(&p);
        let spread = (e[2] - e[0]) / e[1];
        eprintln!("tetra s = {edge:e} m voxel: spread {spread:e}, stated error {:e}", p.relative_error);
        assert!(spread < 1e-3);
        assert!(p.relative_error < 1e-3);
        let t = ClumpTemplate::tetra(D, edge, RHO, MassMode::Exact).unwrap();
        let [i1, i2, i3] = t.principal_moments();
        assert!(i1 == i2 && i2 == i3);
        assert!(t.mass() < 4.0 * sphere_mass(R, RHO));
    }
}

/// A bent trimer with unequal radii: 0–1 and 1–2 overlap, 0–2 do not (triangle-free).
fn bent_trimer() -> (Vec<Vec3>, Vec<f64>) {
    let rot = rotation();
    let shift = Vec3::new(0.2, -0.1, 0.35);
    let local = [Vec3::new(-0.6e-3, 0.0, 0.0), Vec3::zeros(), Vec3::new(0.3e-3, 0.5e-3, 0.1e-3)];
    (local.iter().map(|c| shift + rot * c).collect(), vec![0.5e-3, 0.4e-3, 0.35e-3])
}

#[test]
fn principal_frame_right_handed_and_reproduces_input() {
    let (centres, radii) = bent_trimer();
    let t = ClumpTemplate::from_spheres(&centres, &radii, RHO, MassMode::Exact).unwrap();
    assert_eq!(t.mass_properties().method, MassMethod::PairwiseLens);
    let q = t.principal_axes();
    assert!((q.determinant() - 1.0).abs() < 1e-12);
    let [i1, i2, i3] = t.principal_moments();
    assert!(i1 < i2 && i2 < i3);
    let d = q.transpose() * t.mass_properties().inertia * q;
    assert!((d - Matrix3::from_diagonal(&Vec3::new(i1, i2, i3))).amax() < 1e-12 * i3);
    for (k, c) in centres.iter().enumerate() {
        let back = t.com() + t.orientation0() * t.members()[k].offset;
        assert!((back - c).norm() <= 1e-12 * c.norm(), "member {k}");
        assert_eq!(t.members()[k].radius, radii[k]);
    }
    assert!(t
        .input_centres()
        .iter()
        .zip(&centres)
        .all(|(a, b)| (a - b).norm() <= 1e-12 * b.norm()));
    // COM at the origin of the body frame
    let first: Vec3 = t.members().iter().map(|m| m.offset).sum();
    assert!(first.norm() > 0.0); // unequal radii: the mean offset is not the COM
    let reach = t.members().iter().map(|m| m.offset.norm() + m.radius).fold(0.0, f64::max);
    assert_eq!(t.max_reach(), reach);
    // the rotated dimer: symmetric axis is body axis 1, input reproduced
    let (dc, e) = dimer_centres();
    let t = ClumpTemplate::from_spheres(&dc, &[R, R], RHO, MassMode::Exact).unwrap();
    assert!((t.principal_axes().determinant() - 1.0).abs() < 1e-12);
    assert!((t.principal_axes().column(0).into_owned() - e).norm() < 1e-12 || (t.principal_axes().column(0) + e).norm() < 1e-12);
    for (k, c) in dc.iter().enumerate() {
        assert!((t.com() + t.orientation0() * t.members()[k].offset - c).norm() <= 1e-12 * c.norm());
    }
}

#[test]
fn unequal_pair_quadrature_matches_lens() {
    let e = rotation() * Vec3::new(0.0, 1.0, 1.0).normalize();
    let base = Vec3::new(1.0e-2, 3.0e-3, -2.0e-3);
    for (distance, r2) in [(0.6e-3, 0.3e-3), (0.75e-3, 0.25e-3), (0.1e-3, 0.3e-3), (0.2e-3, 0.5e-3)] {
        let centres = [base, base + e * distance];
        let radii = [0.5e-3, r2];
        let q = collinear(&centres, &radii, RHO).unwrap();
        let l = pairwise_lens(&centres, &radii, RHO).unwrap();
        assert_eq!(
            mass_properties(&centres, &radii, RHO, MassMode::Exact).unwrap().method,
            MassMethod::Quadrature
        );
        assert!(rel(q.volume, l.volume) < 1e-12, "D = {distance}: V");
        assert!((q.com - l.com).norm() < 1e-12 * base.norm());
        assert!((q.inertia - l.inertia).amax() < 1e-12 * q.inertia.amax(), "D = {distance}: J");
        assert!(rel(moment(&q, &e), moment(&l, &e)) < 1e-12);
    }
}

#[test]
fn bent_trimer_lens_matches_voxel() {
    let (centres, radii) = bent_trimer();
    let exact = pairwise_lens(&centres, &radii, RHO).unwrap();
    let v = voxel(&centres, &radii, RHO, VoxelOptions::default()).unwrap();
    let (a, b) = (eigen(&exact), eigen(&v));
    let errs = [rel(v.volume, exact.volume), rel(b[0], a[0]), rel(b[1], a[1]), rel(b[2], a[2])];
    eprintln!(
        "voxel bent trimer n=100: rel. errors V, I1, I2, I3 = {errs:?}, stated {:e}",
        v.relative_error
    );
    for err in errs {
        assert!(err < 1e-3 && err < 5.0 * v.relative_error.max(1e-6));
    }
}

#[test]
fn chain_templates() {
    let pair = ClumpTemplate::paired(D, 1.5, RHO, MassMode::Exact).unwrap();
    let chain2 = ClumpTemplate::chain(2, D, 0.5 * D, RHO, MassMode::Exact).unwrap();
    assert!(rel(chain2.mass(), pair.mass()) < 1e-14);
    assert!((0..3).all(|i| rel(chain2.principal_moments()[i], pair.principal_moments()[i]) < 1e-14));
    // touching chain of three: the sum of the spheres
    let ms = sphere_mass(R, RHO);
    let c3 = ClumpTemplate::chain(3, D, D, RHO, MassMode::Exact).unwrap();
    assert!(rel(c3.mass(), 3.0 * ms) < 1e-12);
    assert!(rel(c3.principal_moments()[0], 3.0 * 0.4 * ms * R * R) < 1e-12);
    assert!(rel(c3.principal_moments()[1], 3.0 * 0.4 * ms * R * R + 2.0 * ms * D * D) < 1e-12);
    // a dense chain: the overlap graph has triangles, but it is collinear
    let c4 = ClumpTemplate::chain(4, D, 0.4 * D, RHO, MassMode::Exact).unwrap();
    assert_eq!(c4.mass_properties().method, MassMethod::Quadrature);
    let [i1, i2, i3] = c4.principal_moments();
    assert!(i1 < i2 && i2 == i3);
    assert!(c4.orientation0().angle() < 1e-15);
    assert!(c4.members().iter().all(|m| m.offset.y == 0.0 && m.offset.z == 0.0));
    assert!(rel(c4.max_reach(), 1.5 * 0.4 * D + R) < 1e-14);
    // voxel agrees with the quadrature on the dense chain
    let centres: Vec<Vec3> = c4.members().iter().map(|m| m.offset).collect();
    let v = voxel(&centres, &[R; 4], RHO, VoxelOptions::default()).unwrap();
    assert!(rel(v.volume, c4.volume()) < 1e-3);
    let ev = eigen(&v);
    assert!(rel(ev[0], i1) < 1e-3 && rel(ev[2], i3) < 1e-3);
}

#[test]
fn dimer_lower_bound_mass() {
    let t = ClumpTemplate::paired(D, 1.5, RHO, MassMode::Exact).unwrap();
    digits4("m_lb", t.lower_bound_mass(), 5.563e-6);
    assert!(rel(t.max_reach(), 0.75e-3) < 1e-14);
    assert_eq!(t.min_radius(), R);
    // m_eff over contact normals through a member centre: minimum 6.599e-6 kg, never below m_lb
    let [i1, i2, i3] = t.principal_moments();
    let jinv = Matrix3::from_diagonal(&Vec3::new(1.0 / i1, 1.0 / i2, 1.0 / i3));
    let b = t.members()[1].offset;
    let mut min_eff = f64::INFINITY;
    for k in 0..=90 {
        let th = (k as f64).to_radians();
        let n = Vec3::new(th.cos(), th.sin(), 0.0);
        let bn = b.cross(&n);
        let eff = 1.0 / (1.0 / t.mass() + (bn.transpose() * jinv * bn)[(0, 0)]);
        assert!(eff >= t.lower_bound_mass());
        min_eff = min_eff.min(eff);
    }
    digits4("m_eff,min", min_eff, 6.599e-6);
}

#[test]
fn user_mode_is_used_as_given() {
    let inertia = Matrix3::from_diagonal(&Vec3::new(1e-12, 2e-12, 2.5e-12));
    let com = Vec3::new(1e-5, 0.0, 0.0);
    let mode = MassMode::User { mass: 9e-6, com, inertia };
    let (centres, _) = (vec![Vec3::new(-0.25e-3, 0.0, 0.0), Vec3::new(0.25e-3, 0.0, 0.0)], ());
    let p = mass_properties(&centres, &[R, R], RHO, mode).unwrap();
    assert_eq!(p.method, MassMethod::User);
    assert_eq!((p.mass, p.com, p.inertia), (9e-6, com, inertia));
    assert!(rel(p.volume, 9e-10) < 1e-14);
    let t = ClumpTemplate::from_spheres(&centres, &[R, R], RHO, mode).unwrap();
    assert_eq!(t.principal_moments(), [1e-12, 2e-12, 2.5e-12]);
    assert!((t.members()[0].offset - Vec3::new(-0.26e-3, 0.0, 0.0)).norm() < 1e-18);
    assert_eq!(MassMode::default(), MassMode::Exact);
}

/// The error of `result`, and its message containing every one of `words`.
fn refused<T: std::fmt::Debug>(result: Result<T, ClumpError>, words: &[&str]) -> ClumpError {
    let err = result.unwrap_err();
    let msg = err.to_string();
    for w in words {
        assert!(msg.contains(w), "message {msg:?} lacks {w:?}");
    }
    let _: &dyn std::error::Error = &err;
    err
}

#[test]
fn refusals_name_what_is_wrong() {
    let ex = MassMode::Exact;
    let pair = [Vec3::zeros(), Vec3::new(0.5e-3, 0.0, 0.0)];
    let e = refused(ClumpTemplate::from_spheres(&pair[..1], &[R], RHO, ex), &["at least 2", "got 1"]);
    assert_eq!(e, ClumpError::TooFewMembers { count: 1 });
    for bad in [0.0, -1e-3, f64::NAN, f64::INFINITY] {
        let e = refused(
            ClumpTemplate::from_spheres(&pair, &[R, bad], RHO, ex),
            &["member 1", "radius", "> 0"],
        );
        assert!(matches!(e, ClumpError::BadRadius { member: 1, .. }));
    }
    let nan = [Vec3::new(0.0, f64::NAN, 0.0), pair[1]];
    let e = refused(ClumpTemplate::from_spheres(&nan, &[R, R], RHO, ex), &["member 0", "not finite"]);
    assert!(matches!(e, ClumpError::BadCentre { member: 0, .. }));
    let e = refused(
        ClumpTemplate::from_spheres(&[pair[1], pair[0], pair[1]], &[R, R, 0.3e-3], RHO, ex),
        &["0 and 2", "coincident"],
    );
    assert!(matches!(e, ClumpError::Coincident { first: 0, second: 2, .. }));
    let apart = [Vec3::zeros(), Vec3::new(0.5e-3, 0.0, 0.0), Vec3::new(2.5e-3, 0.0, 0.0)];
    let e = refused(
        ClumpTemplate::from_spheres(&apart, &[R; 3], RHO, ex),
        &["member 2", "overlap or touch"],
    );
    match e {
        ClumpError::Disconnected { member, gap } => assert!(member == 2 && rel(gap, 1e-3) < 1e-9),
        other => panic!("{other:?}"),
    }
    for bad in [0.0, -5.0, f64::NAN] {
        refused(ClumpTemplate::from_spheres(&pair, &[R, R], bad, ex), &["density", "> 0"]);
    }
    refused(ClumpTemplate::from_spheres(&pair, &[R], RHO, ex), &["2 centres but 1 radii"]);
    for ar in [1.0, 0.5, 2.0 + 1e-9, 3.0, f64::NAN] {
        let e = refused(ClumpTemplate::paired(D, ar, RHO, ex), &["aspect ratio", "1 < AR <= 2"]);
        assert!(matches!(e, ClumpError::BadParameter { .. }));
    }
    assert!(ClumpTemplate::paired(D, 2.0, RHO, ex).is_ok(), "AR = 2 (touching) is allowed");
    refused(ClumpTemplate::paired(-D, 1.5, RHO, ex), &["diameter", "> 0"]);
    refused(ClumpTemplate::chain(1, D, 0.5 * D, RHO, ex), &["count n", ">= 2"]);
    refused(ClumpTemplate::chain(3, D, 1.01 * D, RHO, ex), &["spacing", "0 < s <= d"]);
    refused(ClumpTemplate::chain(3, D, 0.0, RHO, ex), &["spacing"]);
    refused(ClumpTemplate::tetra(D, 1.2 * D, RHO, ex), &["edge", "0 < s <= d"]);
    // user values
    let j = Matrix3::from_diagonal(&Vec3::new(1e-12, 2e-12, 2e-12));
    refused(
        mass_properties(
            &pair,
            &[R, R],
            RHO,
            MassMode::User {
                mass: -1.0,
                com: Vec3::zeros(),
                inertia: j,
            },
        ),
        &["user mass"],
    );
    let flat = Matrix3::from_diagonal(&Vec3::new(1e-12, 1e-12, 3e-12));
    refused(
        mass_properties(
            &pair,
            &[R, R],
            RHO,
            MassMode::User {
                mass: 1e-6,
                com: Vec3::zeros(),
                inertia: flat,
            },
        ),
        &["I1 + I2 >= I3"],
    );
    let mut skew = j;
    skew[(0, 1)] = 1e-13;
    refused(
        mass_properties(
            &pair,
            &[R, R],
            RHO,
            MassMode::User {
                mass: 1e-6,
                com: Vec3::zeros(),
                inertia: skew,
            },
        ),
        &["symmetric"],
    );
    // method preconditions
    let opts = VoxelOptions {
        samples: 2,
        ..VoxelOptions::default()
    };
    refused(voxel(&pair, &[R, R], RHO, opts), &["offsets K", ">= 4"]);
    let (tri, radii) = bent_trimer();
    refused(collinear(&tri, &radii, RHO), &["collinear"]);
    let a = 0.8e-3 / (2.0 * std::f64::consts::SQRT_2);
    let tet = [Vec3::new(a, a, a), Vec3::new(a, -a, -a), Vec3::new(-a, a, -a), Vec3::new(-a, -a, a)];
    let e = refused(pairwise_lens(&tet, &[R; 4], RHO), &["triangle-free"]);
    assert_eq!(e, ClumpError::OverlapTriangle { members: [0, 1, 2] });
    refused(two_equal_spheres(R, 1.5 * R, RHO), &["0 <= c <= r"]);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    /// Random collinear pairs: quadrature == pairwise lens (== closed form for equal radii),
    /// mass positive, max member volume <= V <= sum of member volumes.
    #[test]
    fn random_pairs_agree(
        r1 in 0.1e-3f64..1e-3,
        r2_frac in 0.2f64..1.0,
        equal in any::<bool>(),
        d_frac in 0.01f64..1.0,
        angles in (0.0f64..6.3, -1.5f64..1.5, 0.0f64..6.3),
        shift in (-1.0f64..1.0, -1.0f64..1.0, -1.0f64..1.0),
    ) {
        let r2 = if equal { r1 } else { r1 * r2_frac };
        let distance = d_frac * (r1 + r2);
        prop_assume!(distance > 1e-9 * r1);
        let e = Rotation3::from_euler_angles(angles.0, angles.1, angles.2) * Vec3::x();
        let base = Vec3::new(shift.0, shift.1, shift.2) * 1e-2;
        let centres = [base, base + e * distance];
        let radii = [r1, r2];
        let q = collinear(&centres, &radii, RHO).unwrap();
        let l = pairwise_lens(&centres, &radii, RHO).unwrap();
        let scale = base.norm().max(r1);
        prop_assert!(rel(q.volume, l.volume) < 1e-11);
        prop_assert!((q.com - l.com).norm() < 1e-11 * scale);
        prop_assert!((q.inertia - l.inertia).amax() < 1e-10 * q.inertia.amax());
        let v1 = 4.0 / 3.0 * PI * r1.powi(3);
        let v2 = 4.0 / 3.0 * PI * r2.powi(3);
        prop_assert!(q.mass > 0.0);
        prop_assert!(q.volume <= (v1 + v2) * (1.0 + 1e-12));
        prop_assert!(q.volume >= v1.max(v2) * (1.0 - 1e-12));
        if equal {
            let cf = two_equal_spheres(r1, 0.5 * distance, RHO).unwrap();
            prop_assert!(rel(q.volume, cf.volume) < 1e-12);
            prop_assert!(rel(moment(&q, &e), cf.i_parallel) < 1e-11);
            prop_assert!(rel(moment(&q, &transverse(&e)), cf.i_perpendicular) < 1e-11);
        }
        let t = ClumpTemplate::from_spheres(&centres, &radii, RHO, MassMode::Exact).unwrap();
        let [i1, i2, i3] = t.principal_moments();
        prop_assert!(i1 <= i2 && i2 <= i3);
        prop_assert!((t.principal_axes().determinant() - 1.0).abs() < 1e-12);
        for (k, c) in centres.iter().enumerate() {
            prop_assert!((t.com() + t.orientation0() * t.members()[k].offset - c).norm() <= 1e-12 * scale);
        }
    }
}
