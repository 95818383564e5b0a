//! Mass properties of clumps (see the module docs of `clump`), after clumps.md §2.
//!
//! The volume, centre of mass (COM) and inertia tensor about the COM of the union of the member
//! spheres, overlaps counted once (`exact`, the default), or of the plain sum of the members
//! (`sum`, overlaps counted twice, for reproducing codes that sum), or the user's values (`user`).
//!
//! `exact` uses, in this order: the one-dimensional Gauss–Legendre quadrature of §2.1 when all
//! centres are collinear (exact to round-off, any radii); the pairwise-exact lens formula of
//! §2.4 when no member overlaps two members that overlap each other; else the voxel estimate of
//! §2.4 with a standard error from random grid offsets.
//!
//! Units are SI: m, m³, kg, kg/m³, kg m². Tensors are in the frame of the input centres.

use crate::Vec3;
use nalgebra::{Matrix3, SymmetricEigen};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

pub use super::template::ClumpError;

/// Relative tolerance of the geometric tests: coincident centres (relative to the larger
/// radius), collinear centres (relative to the largest centre distance) and touching members
/// (relative to the sum of the two radii).
pub const GEOMETRY_TOLERANCE: f64 = 1e-12;

/// How the mass properties of a clump are obtained (clumps.md §2.5).
#[derive(Clone, Copy, Debug, PartialEq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MassMode {
    /// The union of the members, overlaps counted once (the default): collinear quadrature,
    /// then pairwise lenses, then voxels.
    #[default]
    Exact,
    /// The sum of the member spheres with the parallel-axis theorem; overlaps counted twice.
    Sum,
    /// The user's values, used as given.
    User {
        /// Clump mass, kg (> 0).
        mass: f64,
        /// Centre of mass in the input frame, m.
        com: Vec3,
        /// Inertia tensor about the centre of mass in the input frame, kg m² (symmetric,
        /// positive definite).
        inertia: Matrix3<f64>,
    },
}

/// Which method produced a [`MassProperties`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MassMethod {
    /// Closed form of two equal overlapping spheres (§2.2).
    ClosedForm,
    /// One-dimensional 3-point Gauss–Legendre quadrature of a collinear set (§2.1).
    Quadrature,
    /// Members minus pairwise lenses; exact when the overlap graph has no triangle (§2.4).
    PairwiseLens,
    /// Cell-centre rule on a grid, averaged over random sub-cell offsets (§2.4).
    Voxel,
    /// Sum of the members, overlaps counted twice (§2.5).
    Sum,
    /// The user's values.
    User,
}

impl MassMethod {
    /// The method's name as written in the template table.
    pub fn as_str(self) -> &'static str {
        match self {
            MassMethod::ClosedForm => "closed_form",
            MassMethod::Quadrature => "quadrature",
            MassMethod::PairwiseLens => "pairwise_lens",
            MassMethod::Voxel => "voxel",
            MassMethod::Sum => "sum",
            MassMethod::User => "user",
        }
    }
}

/// Volume, mass, centre of mass and inertia of a clump, in the input frame.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct MassProperties {
    /// Volume, m³ (for `user`: mass / density).
    pub volume: f64,
    /// Mass, kg.
    pub mass: f64,
    /// Centre of mass in the input frame, m.
    pub com: Vec3,
    /// Inertia tensor about the centre of mass, input frame, kg m².
    pub inertia: Matrix3<f64>,
    /// Estimated relative error of the volume and principal moments (dimensionless): 0 for the
    /// exact forms, the standard error over the grid offsets for voxels.
    pub relative_error: f64,
    /// Which method gave these values.
    pub method: MassMethod,
}

/// Mass properties of a body of revolution about the x axis (§2.1, §2.2).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Axisymmetric {
    /// Volume, m³.
    pub volume: f64,
    /// Mass, kg.
    pub mass: f64,
    /// Axial position of the centre of mass, m (same origin as the input positions).
    pub com_x: f64,
    /// Moment about the symmetry axis, kg m².
    pub i_parallel: f64,
    /// Moment about any transverse axis through the centre of mass, kg m².
    pub i_perpendicular: f64,
}

/// Settings of the voxel estimate (§2.4).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct VoxelOptions {
    /// Grid cells across the smallest member diameter (≥ 2; default 100).
    pub cells: usize,
    /// Number K of random sub-cell grid offsets (≥ 4; default 8).
    pub samples: usize,
    /// Seed of the deterministic offset generator.
    pub seed: u64,
}

impl Default for VoxelOptions {
    fn default() -> Self {
        VoxelOptions {
            cells: 100,
            samples: 8,
            seed: 0x00C1_0AB5_5EED_0001,
        }
    }
}

/// Mass of a sphere of radius `r` (m) at density `density` (kg/m³), kg.
pub fn sphere_mass(r: f64, density: f64) -> f64 {
    4.0 / 3.0 * PI * density * r * r * r
}

/// Checks a member list: at least two members, one radius per centre, density, radii and
/// centres finite and positive, no coincident centres, and a connected overlap graph
/// (members overlap or touch, to [`GEOMETRY_TOLERANCE`]).
pub fn validate(centres: &[Vec3], radii: &[f64], density: f64) -> Result<(), ClumpError> {
    if centres.len() != radii.len() {
        return Err(ClumpError::LengthMismatch {
            centres: centres.len(),
            radii: radii.len(),
        });
    }
    if centres.len() < 2 {
        return Err(ClumpError::TooFewMembers { count: centres.len() });
    }
    if !(density.is_finite() && density > 0.0) {
        return Err(ClumpError::BadDensity { value: density });
    }
    for (k, &r) in radii.iter().enumerate() {
        if !(r.is_finite() && r > 0.0) {
            return Err(ClumpError::BadRadius { member: k, value: r });
        }
    }
    for (k, c) in centres.iter().enumerate() {
        if !c.iter().all(|v| v.is_finite()) {
            return Err(ClumpError::BadCentre {
                member: k,
                centre: [c.x, c.y, c.z],
            });
        }
    }
    let n = centres.len();
    for i in 0..n {
        for j in i + 1..n {
            let distance = (centres[j] - centres[i]).norm();
            if distance <= GEOMETRY_TOLERANCE * radii[i].max(radii[j]) {
                return Err(ClumpError::Coincident {
                    first: i,
                    second: j,
                    distance,
                });
            }
        }
    }
    let mut reached = vec![false; n];
    reached[0] = true;
    let mut stack = vec![0usize];
    while let Some(i) = stack.pop() {
        for (j, seen) in reached.iter_mut().enumerate() {
            if !*seen && touching(centres, radii, i, j) {
                *seen = true;
                stack.push(j);
            }
        }
    }
    if let Some(member) = reached.iter().position(|&r| !r) {
        let mut gap = f64::INFINITY;
        for i in (0..n).filter(|&i| reached[i]) {
            for j in (0..n).filter(|&j| !reached[j]) {
                gap = gap.min((centres[j] - centres[i]).norm() - radii[i] - radii[j]);
            }
        }
        return Err(ClumpError::Disconnected { member, gap });
    }
    Ok(())
}

/// Members `i` and `j` overlap or touch (to the tolerance).
fn touching(centres: &[Vec3], radii: &[f64], i: usize, j: usize) -> bool {
    (centres[j] - centres[i]).norm() <= (radii[i] + radii[j]) * (1.0 + GEOMETRY_TOLERANCE)
}

/// Members `i` and `j` overlap with a lens of positive volume (touching does not count).
fn overlapping(centres: &[Vec3], radii: &[f64], i: usize, j: usize) -> bool {
    i != j && (centres[j] - centres[i]).norm() < (radii[i] + radii[j]) * (1.0 - GEOMETRY_TOLERANCE)
}

/// Mass properties of the clump with members at `centres` (m, input frame) with `radii` (m) and
/// uniform `density` (kg/m³), by `mode`. Validates the input first (see [`validate`]).
pub fn mass_properties(centres: &[Vec3], radii: &[f64], density: f64, mode: MassMode) -> Result<MassProperties, ClumpError> {
    match mode {
        MassMode::Exact => exact(centres, radii, density),
        MassMode::Sum => {
            let summed = sum(centres, radii, density)?;
            if let Some(union) = exact_analytic(centres, radii, density)? {
                tracing::info!(
                    overcount = summed.mass / union.mass,
                    "clump mass_properties = sum: overlaps counted twice (M_sum / M_exact)"
                );
            }
            Ok(summed)
        }
        MassMode::User { mass, com, inertia } => user(centres, radii, density, mass, com, inertia),
    }
}

/// The union of the members: collinear quadrature, else pairwise lenses if the overlap graph is
/// triangle-free, else voxels with [`VoxelOptions::default`].
pub fn exact(centres: &[Vec3], radii: &[f64], density: f64) -> Result<MassProperties, ClumpError> {
    match exact_analytic(centres, radii, density)? {
        Some(p) => Ok(p),
        None => voxel(centres, radii, density, VoxelOptions::default()),
    }
}

/// The exact forms only: `None` if the members are neither collinear nor triangle-free.
fn exact_analytic(centres: &[Vec3], radii: &[f64], density: f64) -> Result<Option<MassProperties>, ClumpError> {
    validate(centres, radii, density)?;
    if collinear_axis(centres).is_ok() {
        return collinear(centres, radii, density).map(Some);
    }
    if overlap_triangle(centres, radii).is_none() {
        return pairwise_lens(centres, radii, density).map(Some);
    }
    Ok(None)
}

/// Closed form of two equal spheres of radius `r` (m) with half-spacing `c` (m, 0 ≤ c ≤ r) at
/// `density` (kg/m³), §2.2. The COM is the midpoint (`com_x` = 0).
pub fn two_equal_spheres(r: f64, c: f64, density: f64) -> Result<Axisymmetric, ClumpError> {
    if !(r.is_finite() && r > 0.0) {
        return Err(ClumpError::BadParameter {
            name: "radius r (m)",
            value: r,
            allowed: "finite and > 0",
        });
    }
    if !(c >= 0.0 && c <= r) {
        return Err(ClumpError::BadParameter {
            name: "half-spacing c (m)",
            value: c,
            allowed: "0 <= c <= r",
        });
    }
    if !(density.is_finite() && density > 0.0) {
        return Err(ClumpError::BadDensity { value: density });
    }
    let rc = r + c;
    let volume = 2.0 * PI / 3.0 * rc * rc * (2.0 * r - c);
    let i_parallel = PI * density / 15.0 * rc.powi(3) * (8.0 * r * r - 9.0 * r * c + 3.0 * c * c);
    let i_perpendicular = PI * density / 30.0 * rc.powi(3) * (16.0 * r * r - 3.0 * r * c + c * c);
    Ok(Axisymmetric {
        volume,
        mass: density * volume,
        com_x: 0.0,
        i_parallel,
        i_perpendicular,
    })
}

/// Union or intersection of spheres on one axis.
#[derive(Clone, Copy, PartialEq)]
enum Combine {
    Union,
    Intersection,
}

/// Squared slice radius at `x` (m²): the max (union) or min (intersection) over the members.
fn slice_sq(x: f64, xs: &[f64], rs: &[f64], combine: Combine) -> f64 {
    let mut acc = match combine {
        Combine::Union => f64::NEG_INFINITY,
        Combine::Intersection => f64::INFINITY,
    };
    for (&xk, &rk) in xs.iter().zip(rs) {
        let u = x - xk;
        let a2 = (rk - u) * (rk + u);
        acc = match combine {
            Combine::Union => acc.max(a2),
            Combine::Intersection => acc.min(a2),
        };
    }
    acc.max(0.0)
}

/// Body of revolution about the x axis with slice a²(x) = max or min over the members, by
/// 3-point Gauss–Legendre between the breakpoints (sphere ends and radical planes), exact.
fn axisymmetric(xs: &[f64], rs: &[f64], density: f64, combine: Combine) -> Axisymmetric {
    let zero = Axisymmetric {
        volume: 0.0,
        mass: 0.0,
        com_x: 0.0,
        i_parallel: 0.0,
        i_perpendicular: 0.0,
    };
    let Some(&x_ref) = xs.first() else { return zero };
    let local: Vec<f64> = xs.iter().map(|x| x - x_ref).collect();
    let ends = local.iter().zip(rs).map(|(x, r)| (x - r, x + r));
    let (lo, hi) = match combine {
        Combine::Union => ends.fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), (a, b)| (l.min(a), h.max(b))),
        Combine::Intersection => ends.fold((f64::NEG_INFINITY, f64::INFINITY), |(l, h), (a, b)| (l.max(a), h.min(b))),
    };
    if hi <= lo || hi.is_nan() || lo.is_nan() {
        return zero;
    }
    let mut breaks = vec![lo, hi];
    for (i, (&xi, &ri)) in local.iter().zip(rs).enumerate() {
        breaks.push(xi - ri);
        breaks.push(xi + ri);
        for (&xj, &rj) in local.iter().zip(rs).skip(i + 1) {
            if xj != xi {
                breaks.push(0.5 * (xi + xj) + (ri - rj) * (ri + rj) / (2.0 * (xj - xi)));
            }
        }
    }
    breaks.retain(|b| *b >= lo && *b <= hi);
    breaks.sort_by(f64::total_cmp);
    breaks.dedup();
    let integrate = |f: &dyn Fn(f64, f64) -> f64| -> f64 {
        const T: [f64; 3] = [-0.774_596_669_241_483_4, 0.0, 0.774_596_669_241_483_4];
        const W: [f64; 3] = [5.0 / 9.0, 8.0 / 9.0, 5.0 / 9.0];
        let mut total = 0.0;
        for w in breaks.windows(2) {
            let (mid, half) = (0.5 * (w[0] + w[1]), 0.5 * (w[1] - w[0]));
            let piece: f64 = T
                .iter()
                .zip(W)
                .map(|(t, wt)| wt * f(mid + half * t, slice_sq(mid + half * t, &local, rs, combine)))
                .sum();
            total += half * piece;
        }
        total
    };
    let a2 = integrate(&|_, a2| a2);
    let xa2 = integrate(&|x, a2| x * a2);
    let xbar = xa2 / a2;
    let a4 = integrate(&|_, a2| a2 * a2);
    let perp = integrate(&|x, a2| a2 * ((x - xbar) * (x - xbar) + 0.25 * a2));
    let volume = PI * a2;
    Axisymmetric {
        volume,
        mass: density * volume,
        com_x: x_ref + xbar,
        i_parallel: 0.5 * PI * density * a4,
        i_perpendicular: PI * density * perp,
    }
}

/// Union of spheres centred on the x axis at `xs` (m) with `radii` (m) at `density` (kg/m³),
/// §2.1: exact to round-off for any radii. No validation (radii must be > 0).
pub fn axisymmetric_union(xs: &[f64], radii: &[f64], density: f64) -> Axisymmetric {
    axisymmetric(xs, radii, density, Combine::Union)
}

/// The lens (intersection) of two spheres centred on the x axis at `xs` (m) with `radii` (m),
/// §2.4 with a² = min of the two slices; zero if they do not overlap. `com_x` is on the axis.
pub fn lens(xs: [f64; 2], radii: [f64; 2], density: f64) -> Axisymmetric {
    axisymmetric(&xs, &radii, density, Combine::Intersection)
}

/// The line through the two most distant centres, as (origin, unit direction), or the member
/// farthest from it if the centres are not collinear to [`GEOMETRY_TOLERANCE`].
fn collinear_axis(centres: &[Vec3]) -> Result<(Vec3, Vec3), ClumpError> {
    let (mut a, mut b, mut far) = (0, 0, -1.0);
    for i in 0..centres.len() {
        for j in i + 1..centres.len() {
            let d = (centres[j] - centres[i]).norm();
            if d > far {
                (a, b, far) = (i, j, d);
            }
        }
    }
    let e = (centres[b] - centres[a]) / far;
    let (mut member, mut distance) = (0, 0.0);
    for (k, c) in centres.iter().enumerate() {
        let v = c - centres[a];
        let off = (v - e * v.dot(&e)).norm();
        if off > distance {
            (member, distance) = (k, off);
        }
    }
    if distance <= GEOMETRY_TOLERANCE * far {
        Ok((centres[a], e))
    } else {
        Err(ClumpError::NotCollinear { member, distance })
    }
}

/// Inertia tensor of a body of revolution about axis `e`: I_perp 1 + (I_par − I_perp) e eᵀ.
fn axial_tensor(e: &Vec3, i_parallel: f64, i_perpendicular: f64) -> Matrix3<f64> {
    Matrix3::identity() * i_perpendicular + e * e.transpose() * (i_parallel - i_perpendicular)
}

/// Exact mass properties of collinear members (§2.1), any radii, any position and direction of
/// the line; the tensor is returned in the input frame.
pub fn collinear(centres: &[Vec3], radii: &[f64], density: f64) -> Result<MassProperties, ClumpError> {
    validate(centres, radii, density)?;
    let (origin, e) = collinear_axis(centres)?;
    let xs: Vec<f64> = centres.iter().map(|c| (c - origin).dot(&e)).collect();
    let ax = axisymmetric_union(&xs, radii, density);
    Ok(MassProperties {
        volume: ax.volume,
        mass: ax.mass,
        com: origin + e * ax.com_x,
        inertia: axial_tensor(&e, ax.i_parallel, ax.i_perpendicular),
        relative_error: 0.0,
        method: MassMethod::Quadrature,
    })
}

/// Three mutually overlapping members (lens of positive volume), if any.
fn overlap_triangle(centres: &[Vec3], radii: &[f64]) -> Option<[usize; 3]> {
    let n = centres.len();
    for i in 0..n {
        for j in (i + 1..n).filter(|&j| overlapping(centres, radii, i, j)) {
            for k in (j + 1..n).filter(|&k| overlapping(centres, radii, i, k)) {
                if overlapping(centres, radii, j, k) {
                    return Some([i, j, k]);
                }
            }
        }
    }
    None
}

/// A solid (sign +1) or a subtracted lens (sign −1): mass, centroid relative to a reference
/// point and inertia about the centroid.
struct Piece {
    sign: f64,
    mass: f64,
    centre: Vec3,
    inertia: Matrix3<f64>,
}

/// Adds the pieces with the parallel-axis theorem; `origin` is the reference point of the
/// piece centroids.
fn combine_pieces(pieces: &[Piece], origin: Vec3, density: f64, method: MassMethod) -> MassProperties {
    let mass: f64 = pieces.iter().map(|p| p.sign * p.mass).sum();
    let first: Vec3 = pieces.iter().map(|p| p.centre * (p.sign * p.mass)).sum();
    let com = first / mass;
    let mut inertia = Matrix3::zeros();
    for p in pieces {
        let d = p.centre - com;
        inertia += (p.inertia + (Matrix3::identity() * d.norm_squared() - d * d.transpose()) * p.mass) * p.sign;
    }
    MassProperties {
        volume: mass / density,
        mass,
        com: origin + com,
        inertia,
        relative_error: 0.0,
        method,
    }
}

/// The member spheres as pieces relative to `origin`.
fn member_pieces(centres: &[Vec3], radii: &[f64], density: f64, origin: Vec3) -> Vec<Piece> {
    centres
        .iter()
        .zip(radii)
        .map(|(c, &r)| {
            let mass = sphere_mass(r, density);
            Piece {
                sign: 1.0,
                mass,
                centre: c - origin,
                inertia: Matrix3::identity() * (0.4 * mass * r * r),
            }
        })
        .collect()
}

/// Members minus pairwise lenses (§2.4): exact when the overlap graph has no triangle (else
/// [`ClumpError::OverlapTriangle`]). Each lens is integrated along its line of centres and
/// shifted and rotated into the input frame; touching or disjoint pairs contribute no lens.
pub fn pairwise_lens(centres: &[Vec3], radii: &[f64], density: f64) -> Result<MassProperties, ClumpError> {
    validate(centres, radii, density)?;
    if let Some(members) = overlap_triangle(centres, radii) {
        return Err(ClumpError::OverlapTriangle { members });
    }
    let origin = centres[0];
    let mut pieces = member_pieces(centres, radii, density, origin);
    for i in 0..centres.len() {
        for j in (i + 1..centres.len()).filter(|&j| overlapping(centres, radii, i, j)) {
            let v = centres[j] - centres[i];
            let distance = v.norm();
            let e = v / distance;
            let l = lens([0.0, distance], [radii[i], radii[j]], density);
            pieces.push(Piece {
                sign: -1.0,
                mass: l.mass,
                centre: centres[i] - origin + e * l.com_x,
                inertia: axial_tensor(&e, l.i_parallel, l.i_perpendicular),
            });
        }
    }
    Ok(combine_pieces(&pieces, origin, density, MassMethod::PairwiseLens))
}

/// The sum of the member spheres with the parallel-axis theorem (§2.5): overlaps counted twice.
pub fn sum(centres: &[Vec3], radii: &[f64], density: f64) -> Result<MassProperties, ClumpError> {
    validate(centres, radii, density)?;
    let origin = centres[0];
    Ok(combine_pieces(
        &member_pieces(centres, radii, density, origin),
        origin,
        density,
        MassMethod::Sum,
    ))
}

/// The user's mass (kg), COM (m) and inertia about the COM (kg m², input frame), checked: mass
/// finite and > 0, COM finite, inertia finite, symmetric (to 1e-9 relative, then symmetrised),
/// positive definite and obeying I1 + I2 ≥ I3 (to 1e-9 relative). Volume = mass / density.
pub fn user(
    centres: &[Vec3],
    radii: &[f64],
    density: f64,
    mass: f64,
    com: Vec3,
    inertia: Matrix3<f64>,
) -> Result<MassProperties, ClumpError> {
    validate(centres, radii, density)?;
    if !(mass.is_finite() && mass > 0.0) {
        return Err(ClumpError::BadParameter {
            name: "user mass (kg)",
            value: mass,
            allowed: "finite and > 0",
        });
    }
    if let Some(v) = com.iter().find(|v| !v.is_finite()) {
        return Err(ClumpError::BadParameter {
            name: "user centre of mass (m)",
            value: *v,
            allowed: "finite coordinates",
        });
    }
    let scale = inertia.amax();
    let asym = (inertia - inertia.transpose()).amax();
    if !(scale.is_finite() && scale > 0.0) || asym > 1e-9 * scale {
        return Err(ClumpError::BadParameter {
            name: "user inertia tensor (kg m²), largest entry or asymmetry",
            value: if scale.is_finite() && scale > 0.0 { asym } else { scale },
            allowed: "finite, nonzero and symmetric to 1e-9 relative",
        });
    }
    let inertia = (inertia + inertia.transpose()) * 0.5;
    let mut eig: Vec<f64> = SymmetricEigen::new(inertia).eigenvalues.iter().copied().collect();
    eig.sort_by(f64::total_cmp);
    if eig[0] <= 0.0 || eig[0] + eig[1] < eig[2] * (1.0 - 1e-9) {
        return Err(ClumpError::BadParameter {
            name: "user inertia tensor (kg m²), smallest principal moment",
            value: eig[0],
            allowed: "positive definite with principal moments I1 + I2 >= I3",
        });
    }
    Ok(MassProperties {
        volume: mass / density,
        mass,
        com,
        inertia,
        relative_error: 0.0,
        method: MassMethod::User,
    })
}

/// splitmix64: the next pseudo-random number in [0, 1).
fn uniform(state: &mut u64) -> f64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
}

/// Raw moments of the cell centres inside the union on one grid: count, Σ x and Σ x xᵀ, with x
/// relative to the reference point.
#[derive(Clone, Copy)]
struct Moments {
    count: f64,
    first: Vec3,
    second: Matrix3<f64>,
}

impl Moments {
    /// Volume (m³), COM relative to the reference point (m) and inertia about the COM (kg m²)
    /// for cells of volume `cell` (m³).
    fn properties(&self, cell: f64, density: f64) -> (f64, Vec3, Matrix3<f64>) {
        let com = self.first / self.count;
        let central = self.second - com * com.transpose() * self.count;
        let inertia = (Matrix3::identity() * central.trace() - central) * (density * cell);
        (self.count * cell, com, inertia)
    }
}

/// One grid with spacing `h` (m) starting at `start` (m); cell centres relative to `origin`.
fn voxel_grid(centres: &[Vec3], radii: &[f64], start: Vec3, cells: [usize; 3], h: f64, origin: Vec3) -> Moments {
    let mut m = Moments {
        count: 0.0,
        first: Vec3::zeros(),
        second: Matrix3::zeros(),
    };
    let mut ranges: Vec<(i64, i64)> = Vec::with_capacity(centres.len());
    let last = cells[0] as i64 - 1;
    for kz in 0..cells[2] {
        let z = start.z + kz as f64 * h;
        for ky in 0..cells[1] {
            let y = start.y + ky as f64 * h;
            ranges.clear();
            for (c, &r) in centres.iter().zip(radii) {
                let rho2 = r * r - (y - c.y) * (y - c.y) - (z - c.z) * (z - c.z);
                if rho2 >= 0.0 {
                    let half = rho2.sqrt();
                    let i0 = (((c.x - half - start.x) / h).ceil() as i64).max(0);
                    let i1 = (((c.x + half - start.x) / h).floor() as i64).min(last);
                    if i0 <= i1 {
                        ranges.push((i0, i1));
                    }
                }
            }
            ranges.sort_unstable();
            let (mut n, mut sx, mut sxx) = (0.0, 0.0, 0.0);
            let mut run: Option<(i64, i64)> = None;
            let mut flush = |(a, b): (i64, i64)| {
                // cells a..=b: closed-form sums about the run's centre, free of cancellation
                let count = (b - a + 1) as f64;
                let mean = start.x - origin.x + 0.5 * (a + b) as f64 * h;
                n += count;
                sx += count * mean;
                sxx += count * mean * mean + h * h * count * (count * count - 1.0) / 12.0;
            };
            for &(a, b) in &ranges {
                run = match run {
                    Some((ra, rb)) if a <= rb + 1 => Some((ra, rb.max(b))),
                    Some(done) => {
                        flush(done);
                        Some((a, b))
                    }
                    None => Some((a, b)),
                };
            }
            if let Some(done) = run {
                flush(done);
            }
            let (yr, zr) = (y - origin.y, z - origin.z);
            m.count += n;
            m.first += Vec3::new(sx, n * yr, n * zr);
            let off = Matrix3::new(
                sxx,
                yr * sx,
                zr * sx,
                yr * sx,
                n * yr * yr,
                n * yr * zr,
                zr * sx,
                n * yr * zr,
                n * zr * zr,
            );
            m.second += off;
        }
    }
    m
}

/// Voxel estimate (§2.4): the cell-centre rule on grids of spacing h = 2 r_min / `cells`, each
/// shifted by a random sub-cell offset (deterministic, from `seed`); the result pools the K =
/// `samples` grids and `relative_error` is the largest standard error over the grids of V and
/// of the three principal moments, relative to the value. Each shifted grid is an unbiased
/// estimate of the raw moments.
pub fn voxel(centres: &[Vec3], radii: &[f64], density: f64, options: VoxelOptions) -> Result<MassProperties, ClumpError> {
    validate(centres, radii, density)?;
    if options.cells < 2 {
        return Err(ClumpError::BadParameter {
            name: "voxel cells across d_min",
            value: options.cells as f64,
            allowed: ">= 2",
        });
    }
    if options.samples < 4 {
        return Err(ClumpError::BadParameter {
            name: "voxel grid offsets K",
            value: options.samples as f64,
            allowed: ">= 4",
        });
    }
    let mut lo = Vec3::repeat(f64::INFINITY);
    let mut hi = Vec3::repeat(f64::NEG_INFINITY);
    for (c, &r) in centres.iter().zip(radii) {
        lo = lo.inf(&(c - Vec3::repeat(r)));
        hi = hi.sup(&(c + Vec3::repeat(r)));
    }
    let r_min = radii.iter().copied().fold(f64::INFINITY, f64::min);
    let h = 2.0 * r_min / options.cells as f64;
    let origin = (lo + hi) * 0.5;
    let extent = hi - lo;
    let cells = [0, 1, 2].map(|a| (extent[a] / h).ceil() as usize + 2);
    let mut state = options.seed;
    let mut samples = Vec::with_capacity(options.samples);
    for _ in 0..options.samples {
        let offset = Vec3::new(uniform(&mut state), uniform(&mut state), uniform(&mut state));
        let start = lo - Vec3::repeat(h) + offset * h;
        samples.push(voxel_grid(centres, radii, start, cells, h, origin));
    }
    let k = samples.len() as f64;
    let pooled = Moments {
        count: samples.iter().map(|m| m.count).sum::<f64>() / k,
        first: samples.iter().map(|m| m.first).sum::<Vec3>() / k,
        second: samples.iter().map(|m| m.second).sum::<Matrix3<f64>>() / k,
    };
    let cell = h * h * h;
    let (volume, com, inertia) = pooled.properties(cell, density);
    // per grid: V and the sorted principal moments
    let stats: Vec<[f64; 4]> = samples
        .iter()
        .map(|m| {
            let (v, _, j) = m.properties(cell, density);
            let mut e: Vec<f64> = SymmetricEigen::new(j).eigenvalues.iter().copied().collect();
            e.sort_by(f64::total_cmp);
            [v, e[0], e[1], e[2]]
        })
        .collect();
    let mut relative_error: f64 = 0.0;
    for q in 0..4 {
        let mean = stats.iter().map(|s| s[q]).sum::<f64>() / k;
        let var = stats.iter().map(|s| (s[q] - mean) * (s[q] - mean)).sum::<f64>() / (k - 1.0);
        relative_error = relative_error.max((var / k).sqrt() / mean.abs());
    }
    Ok(MassProperties {
        volume,
        mass: density * volume,
        com: origin + com,
        inertia,
        relative_error,
        method: MassMethod::Voxel,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn single_sphere_by_quadrature() {
        let a = axisymmetric_union(&[0.3], &[2.0], 1.0);
        let v = 4.0 / 3.0 * PI * 8.0;
        assert!((a.volume - v).abs() < 1e-13 * v);
        assert!((a.i_parallel - 0.4 * v * 4.0).abs() < 1e-13 * v);
        assert!((a.i_perpendicular - 0.4 * v * 4.0).abs() < 1e-13 * v);
        assert!((a.com_x - 0.3).abs() < 1e-15);
    }

    #[test]
    fn contained_lens_is_the_small_sphere() {
        let l = lens([0.0, 0.1], [1.0, 0.5], 1.0);
        let v = 4.0 / 3.0 * PI * 0.125;
        assert!((l.volume - v).abs() < 1e-13 * v);
        assert!((l.com_x - 0.1).abs() < 1e-14);
        assert_eq!(lens([0.0, 3.0], [1.0, 1.0], 1.0).volume, 0.0);
    }

    #[test]
    fn splitmix_is_in_unit_interval() {
        let mut s = 7;
        for _ in 0..1000 {
            let u = uniform(&mut s);
            assert!((0.0..1.0).contains(&u));
        }
    }
}
