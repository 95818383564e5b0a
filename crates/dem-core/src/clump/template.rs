//! Clump templates (see the module docs of `clump`), after clumps.md §1.
//!
//! A template is built once per shape: the mass properties of the member spheres (§2), the
//! diagonalisation of the inertia tensor J = Q diag(I1, I2, I3) Qᵀ with ascending moments and
//! det Q = +1, and the body-frame offsets b_k = Qᵀ (c_k − c̄) from the centre of mass. The
//! initial orientation q0 = quat(Q) maps body to input frame, so that c̄ + q0 b_k reproduces the
//! input centres. Degenerate moments get deterministic axes; the `paired` and `chain` templates
//! have their symmetry axis along body axis 1 (x), `tetra` has the input axes.
//!
//! Units are SI: m, kg, m³, kg m².

use super::mass::{mass_properties, MassMode, MassProperties};
use crate::Vec3;
use nalgebra::{Matrix3, Rotation3, SymmetricEigen, UnitQuaternion};
use std::fmt;

/// Why a clump (or a clump template) was refused.
#[derive(Clone, Debug, PartialEq)]
pub enum ClumpError {
    /// Fewer than two members: a single sphere is a plain sphere, not a clump.
    TooFewMembers {
        /// Number of members given.
        count: usize,
    },
    /// The centre and radius lists differ in length.
    LengthMismatch {
        /// Number of centres.
        centres: usize,
        /// Number of radii.
        radii: usize,
    },
    /// A radius that is not finite or not > 0 (m).
    BadRadius {
        /// Member index.
        member: usize,
        /// The radius given, m.
        value: f64,
    },
    /// A centre with a non-finite coordinate (m).
    BadCentre {
        /// Member index.
        member: usize,
        /// The centre given, m.
        centre: [f64; 3],
    },
    /// Two members with the same centre.
    Coincident {
        /// First member index.
        first: usize,
        /// Second member index.
        second: usize,
        /// Distance of the centres, m.
        distance: f64,
    },
    /// The overlap graph is not connected: members must overlap or touch.
    Disconnected {
        /// A member not connected to member 0.
        member: usize,
        /// Smallest gap between the group of member 0 and the rest, m.
        gap: f64,
    },
    /// A density that is not finite or not > 0 (kg/m³).
    BadDensity {
        /// The density given, kg/m³.
        value: f64,
    },
    /// A template or option parameter outside its allowed range.
    BadParameter {
        /// The parameter's name and unit.
        name: &'static str,
        /// The value given.
        value: f64,
        /// The allowed range, in words.
        allowed: &'static str,
    },
    /// The collinear quadrature was asked for members that are not collinear.
    NotCollinear {
        /// The member farthest from the line through the two most distant centres.
        member: usize,
        /// Its distance from that line, m.
        distance: f64,
    },
    /// The pairwise lens formula was asked for members whose overlap graph has a triangle.
    OverlapTriangle {
        /// Three mutually overlapping members.
        members: [usize; 3],
    },
}

impl fmt::Display for ClumpError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ClumpError::TooFewMembers { count } => write!(
                f,
                "a clump needs at least 2 member spheres, got {count} (a single sphere is a plain sphere, not a clump)"
            ),
            ClumpError::LengthMismatch { centres, radii } => {
                write!(f, "clump has {centres} centres but {radii} radii; allowed: one radius per centre")
            }
            ClumpError::BadRadius { member, value } => {
                write!(f, "clump member {member}: radius {value} m is invalid; allowed: finite and > 0 m")
            }
            ClumpError::BadCentre { member, centre } => write!(
                f,
                "clump member {member}: centre ({}, {}, {}) m is not finite; allowed: finite coordinates",
                centre[0], centre[1], centre[2]
            ),
            ClumpError::Coincident { first, second, distance } => write!(
                f,
                "clump members {first} and {second} are coincident (centres {distance} m apart); allowed: distinct centres"
            ),
            ClumpError::Disconnected { member, gap } => write!(
                f,
                "clump member {member} is not connected to member 0 (gap {gap} m); allowed: members that overlap or touch, \
                 forming one connected body"
            ),
            ClumpError::BadDensity { value } => {
                write!(f, "clump density {value} kg/m³ is invalid; allowed: finite and > 0 kg/m³")
            }
            ClumpError::BadParameter { name, value, allowed } => {
                write!(f, "clump parameter {name} = {value} is invalid; allowed: {allowed}")
            }
            ClumpError::NotCollinear { member, distance } => write!(
                f,
                "clump member {member} is {distance} m off the line of centres; the collinear quadrature needs collinear centres"
            ),
            ClumpError::OverlapTriangle { members } => write!(
                f,
                "clump members {}, {} and {} overlap mutually; the pairwise lens formula needs a triangle-free overlap graph",
                members[0], members[1], members[2]
            ),
        }
    }
}

impl std::error::Error for ClumpError {}

/// Relative tolerance below which two principal moments are treated as equal (degenerate); for
/// voxel estimates it is raised to 3× their relative error.
pub const DEGENERACY_TOLERANCE: f64 = 1e-9;

/// One member sphere of a template.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Member {
    /// Offset of the member centre from the clump COM, body (principal) frame, m.
    pub offset: Vec3,
    /// Member radius, m.
    pub radius: f64,
}

/// A symmetry known from the template's construction, used to set degenerate axes exactly.
#[derive(Clone, Copy, PartialEq)]
enum Symmetry {
    /// None known: axes from the eigenvectors.
    None,
    /// Axisymmetric about the input x axis, centred at the origin (`paired`, `chain`).
    AxialX,
    /// Cubic symmetry about the origin, so J is isotropic (`tetra`).
    Isotropic,
}

/// The shape of a rigid multi-sphere clump in its principal body frame, with its mass
/// properties (clumps.md §1.3).
#[derive(Clone, Debug, PartialEq)]
pub struct ClumpTemplate {
    members: Vec<Member>,
    mass: f64,
    volume: f64,
    moments: [f64; 3],
    orientation0: UnitQuaternion<f64>,
    com: Vec3,
    properties: MassProperties,
    max_reach: f64,
    lower_bound_mass: f64,
}

impl ClumpTemplate {
    /// A template from member `centres` (m, any input frame) and `radii` (m) at `density`
    /// (kg/m³), with the mass properties of `mode`. Refuses fewer than two members, radii that
    /// are not finite and > 0, non-finite centres, coincident members, members that do not
    /// overlap or touch into one connected body, and a density that is not finite and > 0.
    pub fn from_spheres(centres: &[Vec3], radii: &[f64], density: f64, mode: MassMode) -> Result<Self, ClumpError> {
        let properties = mass_properties(centres, radii, density, mode)?;
        Ok(Self::build(centres, radii, properties, Symmetry::None))
    }

    /// Two equal spheres of diameter `d` (m) with aspect ratio `aspect_ratio` = L/W (1 < AR ≤ 2;
    /// AR = 2: touching) at `density` (kg/m³): centre spacing s = (AR − 1) d along body axis 1.
    pub fn paired(d: f64, aspect_ratio: f64, density: f64, mode: MassMode) -> Result<Self, ClumpError> {
        check_diameter(d)?;
        if !(aspect_ratio > 1.0 && aspect_ratio <= 2.0) {
            return Err(ClumpError::BadParameter {
                name: "paired aspect ratio AR = L/W",
                value: aspect_ratio,
                allowed: "1 < AR <= 2 (AR = 2: touching spheres; above 2 they are disjoint)",
            });
        }
        let c = 0.5 * (aspect_ratio - 1.0) * d;
        let centres = [Vec3::new(-c, 0.0, 0.0), Vec3::new(c, 0.0, 0.0)];
        Self::symmetric(&centres, &[0.5 * d; 2], density, mode, Symmetry::AxialX)
    }

    /// `n` ≥ 2 equal collinear spheres of diameter `d` (m) at centre spacing `spacing` (m,
    /// 0 < s ≤ d so that neighbours overlap or touch) along body axis 1, at `density` (kg/m³);
    /// AR = 1 + (n − 1) s / d.
    pub fn chain(n: usize, d: f64, spacing: f64, density: f64, mode: MassMode) -> Result<Self, ClumpError> {
        check_diameter(d)?;
        if n < 2 {
            return Err(ClumpError::BadParameter {
                name: "chain member count n",
                value: n as f64,
                allowed: "an integer >= 2",
            });
        }
        if !(spacing > 0.0 && spacing <= d) {
            return Err(ClumpError::BadParameter {
                name: "chain spacing s (m)",
                value: spacing,
                allowed: "0 < s <= d (neighbours must overlap or touch)",
            });
        }
        let mid = 0.5 * (n - 1) as f64;
        let centres: Vec<Vec3> = (0..n).map(|k| Vec3::new((k as f64 - mid) * spacing, 0.0, 0.0)).collect();
        Self::symmetric(&centres, &vec![0.5 * d; n], density, mode, Symmetry::AxialX)
    }

    /// Four equal spheres of diameter `d` (m) at the vertices of a regular tetrahedron of edge
    /// `edge` (m, 0 < s ≤ d so that the members overlap or touch), b_k = s/(2√2) (±1, ±1, ±1)
    /// with an even number of minus signs, at `density` (kg/m³). Its inertia is isotropic.
    pub fn tetra(d: f64, edge: f64, density: f64, mode: MassMode) -> Result<Self, ClumpError> {
        check_diameter(d)?;
        if !(edge > 0.0 && edge <= d) {
            return Err(ClumpError::BadParameter {
                name: "tetra edge s (m)",
                value: edge,
                allowed: "0 < s <= d (members must overlap or touch)",
            });
        }
        let a = edge / (2.0 * std::f64::consts::SQRT_2);
        let centres = [Vec3::new(a, a, a), Vec3::new(a, -a, -a), Vec3::new(-a, a, -a), Vec3::new(-a, -a, a)];
        Self::symmetric(&centres, &[0.5 * d; 4], density, mode, Symmetry::Isotropic)
    }

    /// A template whose centres have the given symmetry about the origin: the computed COM and
    /// tensor are replaced by their symmetric parts (exact values stay as they are, voxel
    /// estimates lose their symmetry-breaking noise). User values are kept as given.
    fn symmetric(centres: &[Vec3], radii: &[f64], density: f64, mode: MassMode, symmetry: Symmetry) -> Result<Self, ClumpError> {
        let mut p = mass_properties(centres, radii, density, mode)?;
        if matches!(mode, MassMode::User { .. }) {
            return Ok(Self::build(centres, radii, p, Symmetry::None));
        }
        p.com = Vec3::zeros();
        let j = p.inertia;
        p.inertia = match symmetry {
            Symmetry::AxialX => {
                let perp = 0.5 * (j[(1, 1)] + j[(2, 2)]);
                Matrix3::from_diagonal(&Vec3::new(j[(0, 0)], perp, perp))
            }
            Symmetry::Isotropic => Matrix3::identity() * (j.trace() / 3.0),
            Symmetry::None => j,
        };
        Ok(Self::build(centres, radii, p, symmetry))
    }

    /// Diagonalises, moves the members into the principal frame and fills the template.
    fn build(centres: &[Vec3], radii: &[f64], properties: MassProperties, symmetry: Symmetry) -> Self {
        let j = properties.inertia;
        let (moments, q) = match symmetry {
            Symmetry::AxialX if j[(0, 0)] <= j[(1, 1)] => ([j[(0, 0)], j[(1, 1)], j[(2, 2)]], Matrix3::identity()),
            Symmetry::Isotropic => ([j[(0, 0)]; 3], Matrix3::identity()),
            _ => principal_frame(&j, DEGENERACY_TOLERANCE.max(3.0 * properties.relative_error)),
        };
        let orientation0 = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(q));
        let members: Vec<Member> = centres
            .iter()
            .zip(radii)
            .map(|(c, &radius)| Member {
                offset: orientation0.inverse_transform_vector(&(c - properties.com)),
                radius,
            })
            .collect();
        let max_reach = members.iter().map(|m| m.offset.norm() + m.radius).fold(0.0, f64::max);
        let max_b2 = members.iter().map(|m| m.offset.norm_squared()).fold(0.0, f64::max);
        let lower_bound_mass = 1.0 / (1.0 / properties.mass + max_b2 / moments[0]);
        ClumpTemplate {
            members,
            mass: properties.mass,
            volume: properties.volume,
            moments,
            orientation0,
            com: properties.com,
            properties,
            max_reach,
            lower_bound_mass,
        }
    }

    /// The member spheres: offsets from the COM in the body (principal) frame (m) and radii (m).
    pub fn members(&self) -> &[Member] {
        &self.members
    }

    /// Clump mass M, kg.
    pub fn mass(&self) -> f64 {
        self.mass
    }

    /// Clump volume V, m³ (for user values: M / density).
    pub fn volume(&self) -> f64 {
        self.volume
    }

    /// Principal moments [I1, I2, I3] with I1 ≤ I2 ≤ I3, kg m².
    pub fn principal_moments(&self) -> [f64; 3] {
        self.moments
    }

    /// Initial orientation q0 = quat(Q), body → input frame (det Q = +1): the input centre of
    /// member k is `com() + orientation0() * members()[k].offset`.
    pub fn orientation0(&self) -> UnitQuaternion<f64> {
        self.orientation0
    }

    /// Principal axes Q as columns (input frame), the rotation matrix of `orientation0`.
    pub fn principal_axes(&self) -> Matrix3<f64> {
        *self.orientation0.to_rotation_matrix().matrix()
    }

    /// Centre of mass in the input frame, m.
    pub fn com(&self) -> Vec3 {
        self.com
    }

    /// The mass properties (input frame) the template was built from, with method and error.
    pub fn mass_properties(&self) -> &MassProperties {
        &self.properties
    }

    /// Largest distance of a member surface from the COM, max_k |b_k| + r_k, m.
    pub fn max_reach(&self) -> f64 {
        self.max_reach
    }

    /// Smallest member radius, m.
    pub fn min_radius(&self) -> f64 {
        self.members.iter().map(|m| m.radius).fold(f64::INFINITY, f64::min)
    }

    /// Lower bound m_lb = [1/M + max_k |b_k|² / I1]⁻¹ on the effective mass felt at a member
    /// contact (clumps.md §6), kg.
    pub fn lower_bound_mass(&self) -> f64 {
        self.lower_bound_mass
    }

    /// The member centres in the input frame, com + q0 b_k, m.
    pub fn input_centres(&self) -> Vec<Vec3> {
        self.members.iter().map(|m| self.com + self.orientation0 * m.offset).collect()
    }
}

/// Refuses a diameter that is not finite and > 0.
fn check_diameter(d: f64) -> Result<(), ClumpError> {
    if d.is_finite() && d > 0.0 {
        Ok(())
    } else {
        Err(ClumpError::BadParameter {
            name: "member diameter d (m)",
            value: d,
            allowed: "finite and > 0",
        })
    }
}

/// A unit vector with its sign fixed: the component of largest magnitude is positive.
fn canonical(v: Vec3) -> Vec3 {
    let v = v.normalize();
    let k = v.iamax();
    if v[k] < 0.0 {
        -v
    } else {
        v
    }
}

/// A unit vector orthogonal to `a`: the input axis least aligned with `a` (the first on ties),
/// with its component along `a` removed.
fn perpendicular(a: &Vec3) -> Vec3 {
    let k = a.iamin();
    let mut e = Vec3::zeros();
    e[k] = 1.0;
    (e - a * a.dot(&e)).normalize()
}

/// Ascending principal moments and a right-handed frame Q (columns = axes, det +1) of the
/// symmetric tensor `j`; moments within `tol` (relative to I3) of each other are degenerate,
/// averaged, and get deterministic axes.
fn principal_frame(j: &Matrix3<f64>, tol: f64) -> ([f64; 3], Matrix3<f64>) {
    let eig = SymmetricEigen::new(*j);
    let mut idx = [0usize, 1, 2];
    idx.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
    let l = idx.map(|i| eig.eigenvalues[i]);
    let v = idx.map(|i| eig.eigenvectors.column(i).into_owned());
    let scale = l[2].abs();
    let low = l[1] - l[0] <= tol * scale;
    let high = l[2] - l[1] <= tol * scale;
    let (moments, e1, e2, e3) = match (low, high) {
        (true, true) => {
            let m = (l[0] + l[1] + l[2]) / 3.0;
            ([m; 3], Vec3::x(), Vec3::y(), Vec3::z())
        }
        (false, true) => {
            let m = 0.5 * (l[1] + l[2]);
            let e1 = canonical(v[0]);
            let e2 = perpendicular(&e1);
            ([l[0], m, m], e1, e2, e1.cross(&e2))
        }
        (true, false) => {
            let m = 0.5 * (l[0] + l[1]);
            let e3 = canonical(v[2]);
            let e1 = perpendicular(&e3);
            ([m, m, l[2]], e1, e3.cross(&e1), e3)
        }
        (false, false) => {
            let e1 = canonical(v[0]);
            let e2 = canonical(v[1] - e1 * e1.dot(&v[1]));
            (l, e1, e2, e1.cross(&e2))
        }
    };
    (moments, Matrix3::from_columns(&[e1, e2, e3]))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn principal_frame_is_right_handed_and_ascending() {
        let r = Rotation3::from_euler_angles(0.3, -1.1, 2.0);
        let j = r.matrix() * Matrix3::from_diagonal(&Vec3::new(3.0, 1.0, 2.0)) * r.matrix().transpose();
        let (m, q) = principal_frame(&j, 1e-9);
        assert!((m[0] - 1.0).abs() < 1e-12 && (m[1] - 2.0).abs() < 1e-12 && (m[2] - 3.0).abs() < 1e-12);
        assert!((q.determinant() - 1.0).abs() < 1e-12);
        let d = q.transpose() * j * q;
        assert!((d - Matrix3::from_diagonal(&Vec3::new(m[0], m[1], m[2]))).amax() < 1e-12);
    }

    #[test]
    fn degenerate_axes_are_deterministic() {
        let j = Matrix3::from_diagonal(&Vec3::new(1.0, 2.0, 2.0));
        let (m, q) = principal_frame(&j, 1e-9);
        assert_eq!(m, [1.0, 2.0, 2.0]);
        assert!((q - Matrix3::identity()).amax() < 1e-15);
        let j = Matrix3::from_diagonal(&Vec3::new(5.0, 5.0, 7.0));
        let (m, q) = principal_frame(&j, 1e-9);
        assert_eq!(m, [5.0, 5.0, 7.0]);
        assert!((q.determinant() - 1.0).abs() < 1e-15);
        assert!((q.column(2) - Vec3::z()).amax() < 1e-15);
    }
}
