//! The Timoshenko-beam bond (Brown, Chen & Ooi 2014), in the total co-rotational form of
//! bond-model.md §2.1.
//!
//! * Section: bond radius r_b = λ·min(r_a, r_b), A = π r_b², I = π r_b⁴/4, J = π r_b⁴/2.
//! * Stiffness: the 12×12 local matrix of §1.3 ([`stiffness_matrix`]), with the shear parameter
//!   Φ = 12 E I/(κ G A L²) and the shear coefficient κ as a parameter.
//! * Kinematics (§2.1): end frames E_a = Q_a E_a0, E_b = Q_b E_b0; mid frame
//!   E_m = E_a exp(½ log(E_aᵀ E_b)); chord frame E_c = R_min(E_m e1 → n) E_m with its axis on the
//!   current bond axis n; local end rotations θ_a = log(E_cᵀ E_a), θ_b = log(E_cᵀ E_b);
//!   d = [0,0,0, θ_a, L − L0,0,0, θ_b]; f = K(L0) d. The transverse shear forces are taken from
//!   moment equilibrium with the current length, so angular momentum is conserved to round-off.
//!   No history is integrated: the forces are exactly objective (path independent).
//! * Damping (optional, §1.6): viscous, channel by channel, `−2 β √(m* k_c) ḋ_c` on the axial,
//!   transverse, twisting and bending relative rates (objective: zero for a rigid motion).
//! * Stresses (§1.8): σ_t = N/A + M r_b/I, σ_c = −N/A + M r_b/I, τ = c_V V/A + T r_b/J at each
//!   end (c_V = 4/3 by default).

use dem_core::bond::{BondForces, BondModel, BondReference, BondState, BondStiffness, BondStress};
use dem_core::Vec3;
use nalgebra::{Quaternion, SMatrix, UnitQuaternion};
use std::f64::consts::PI;

/// Cross-section of a solid circular bond.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Section {
    /// Bond radius r_b (m).
    pub radius: f64,
    /// Area A = π r_b² (m²).
    pub area: f64,
    /// Second moment I = π r_b⁴/4 about either transverse axis (m⁴).
    pub inertia: f64,
    /// Polar moment J = π r_b⁴/2 (m⁴).
    pub polar: f64,
}

impl Section {
    /// The solid circular section of radius `rb` (m).
    pub fn circle(rb: f64) -> Self {
        let r2 = rb * rb;
        Self {
            radius: rb,
            area: PI * r2,
            inertia: PI * r2 * r2 / 4.0,
            polar: PI * r2 * r2 / 2.0,
        }
    }
}

/// The six stiffness coefficients of §1.3 for one bond.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Coefficients {
    /// Axial k_A = E A/L (N/m).
    pub ka: f64,
    /// Torsion k_T = G J/L (N·m/rad).
    pub kt: f64,
    /// Transverse shear k_S = 12 E I/((1+Φ) L³) (N/m).
    pub ks: f64,
    /// Shear-bending coupling k_C = 6 E I/((1+Φ) L²) (N/rad).
    pub kc: f64,
    /// Bending, same end k_B1 = (4+Φ) E I/((1+Φ) L) (N·m/rad).
    pub kb1: f64,
    /// Bending, opposite end k_B2 = (2−Φ) E I/((1+Φ) L) (N·m/rad).
    pub kb2: f64,
    /// Shear-deformation parameter Φ = 12 E I/(κ G A L²) (-).
    pub phi: f64,
    /// Length the coefficients were evaluated at (m).
    pub length: f64,
}

impl Coefficients {
    /// Coefficients for Young's modulus `e` (Pa), Poisson ratio `nu`, shear coefficient `kappa`,
    /// section `s` and length `l` (m).
    pub fn new(e: f64, nu: f64, kappa: f64, s: &Section, l: f64) -> Self {
        let g = e / (2.0 * (1.0 + nu));
        let ei = e * s.inertia;
        let phi = 12.0 * ei / (kappa * g * s.area * l * l);
        Self::with_phi(e * s.area, g * s.polar, ei, phi, l)
    }

    /// Coefficients from the rigidities E A (N), G J (N·m²), E I (N·m²), an explicit Φ and the
    /// length `l` (m); Φ = 0 gives the Euler-Bernoulli beam.
    pub fn with_phi(ea: f64, gj: f64, ei: f64, phi: f64, l: f64) -> Self {
        let c = ei / (1.0 + phi);
        Self {
            ka: ea / l,
            kt: gj / l,
            ks: 12.0 * c / (l * l * l),
            kc: 6.0 * c / (l * l),
            kb1: (4.0 + phi) * c / l,
            kb2: (2.0 - phi) * c / l,
            phi,
            length: l,
        }
    }
}

/// The 12×12 local stiffness matrix of §1.3 (rows: end forces/moments applied to the beam,
/// columns: local DOFs `[u_a, v_a, w_a, θx_a, θy_a, θz_a, u_b, v_b, w_b, θx_b, θy_b, θz_b]`).
pub fn stiffness_matrix(c: &Coefficients) -> SMatrix<f64, 12, 12> {
    let Coefficients {
        ka, kt, ks, kc, kb1, kb2, ..
    } = *c;
    #[rustfmt::skip]
    let k = SMatrix::<f64, 12, 12>::from_row_slice(&[
        ka,  0.0, 0.0, 0.0, 0.0, 0.0, -ka, 0.0, 0.0, 0.0, 0.0, 0.0,
        0.0, ks,  0.0, 0.0, 0.0, kc,  0.0, -ks, 0.0, 0.0, 0.0, kc,
        0.0, 0.0, ks,  0.0, -kc, 0.0, 0.0, 0.0, -ks, 0.0, -kc, 0.0,
        0.0, 0.0, 0.0, kt,  0.0, 0.0, 0.0, 0.0, 0.0, -kt, 0.0, 0.0,
        0.0, 0.0, -kc, 0.0, kb1, 0.0, 0.0, 0.0, kc,  0.0, kb2, 0.0,
        0.0, kc,  0.0, 0.0, 0.0, kb1, 0.0, -kc, 0.0, 0.0, 0.0, kb2,
        -ka, 0.0, 0.0, 0.0, 0.0, 0.0, ka,  0.0, 0.0, 0.0, 0.0, 0.0,
        0.0, -ks, 0.0, 0.0, 0.0, -kc, 0.0, ks,  0.0, 0.0, 0.0, -kc,
        0.0, 0.0, -ks, 0.0, kc,  0.0, 0.0, 0.0, ks,  0.0, kc,  0.0,
        0.0, 0.0, 0.0, -kt, 0.0, 0.0, 0.0, 0.0, 0.0, kt,  0.0, 0.0,
        0.0, 0.0, -kc, 0.0, kb2, 0.0, 0.0, 0.0, kc,  0.0, kb1, 0.0,
        0.0, kc,  0.0, 0.0, 0.0, kb2, 0.0, -kc, 0.0, 0.0, 0.0, kb1,
    ]);
    k
}

/// Below this value of tan²(φ/2) (φ the rotation angle, here φ < 0.063 rad) the SO(3)
/// logarithm uses the series of atan(t)/t instead of atan2.
const LOG_SERIES_LIMIT: f64 = 1e-3;

/// Rotation vector (rad) of the quaternion (w, v) of any positive norm: axis × angle with the
/// angle 2 atan2(|v|, |w|) ∈ [0, π], on the short way round (the sign of w is divided out).
#[inline(always)]
fn log_quat(w: f64, v: Vec3) -> Vec3 {
    let s2 = v.norm_squared();
    if s2 < LOG_SERIES_LIMIT * (w * w) {
        // 2 atan(t)/(t w) with t = |v|/|w|: atan(t)/t = Σ (−x)ᵏ/(2k+1), x = t² < 1e-3; the series
        // alternates, so the first omitted term x⁵/11 < 1e-16 bounds the relative error. A
        // negative w flips the vector, as the short way round requires.
        let iw = 1.0 / w;
        let x = s2 * iw * iw;
        let f = 1.0 + x * (-1.0 / 3.0 + x * (1.0 / 5.0 + x * (-1.0 / 7.0 + x * (1.0 / 9.0))));
        v * (2.0 * f * iw)
    } else {
        let s = s2.sqrt();
        let a = 2.0 * s.atan2(w.abs()) / s;
        v * if w < 0.0 { -a } else { a }
    }
}

/// Rotation vector (rad; axis × angle, |angle| ≤ π) of a unit quaternion: the SO(3) logarithm.
#[inline]
pub fn log_so3(q: &UnitQuaternion<f64>) -> Vec3 {
    log_quat(q.w, q.imag())
}

/// The unit quaternion of the smallest rotation taking unit vector `p` onto unit vector `q`
/// (well conditioned for nearly parallel vectors; undefined for exactly opposite ones).
#[inline]
pub fn min_rotation(p: &Vec3, q: &Vec3) -> UnitQuaternion<f64> {
    let c = p.cross(q);
    UnitQuaternion::new_normalize(Quaternion::new(1.0 + p.dot(q), c.x, c.y, c.z))
}

/// The bond frame E0 = [e1 e2 e3] for the axis `e1`: e2 = unit(e1 × g) with g the global axis
/// least aligned with e1, e3 = e1 × e2.
pub fn initial_frame(e1: &Vec3) -> UnitQuaternion<f64> {
    let a = e1.abs();
    let g = if a.x <= a.y && a.x <= a.z {
        Vec3::x()
    } else if a.y <= a.z {
        Vec3::y()
    } else {
        Vec3::z()
    };
    let e2 = e1.cross(&g).normalize();
    let e3 = e1.cross(&e2);
    let m = nalgebra::Matrix3::from_columns(&[*e1, e2, e3]);
    UnitQuaternion::from_rotation_matrix(&nalgebra::Rotation3::from_matrix_unchecked(m))
}

/// Runtime Timoshenko-beam bond model (material constants shared by all its bonds).
#[derive(Clone, Debug, PartialEq)]
pub struct TimoshenkoBond {
    /// Bond Young's modulus E_b (Pa).
    pub youngs_modulus: f64,
    /// Bond Poisson ratio ν_b (-).
    pub poisson_ratio: f64,
    /// Timoshenko shear coefficient κ (-).
    pub shear_coefficient: f64,
    /// Bond radius multiplier λ: r_b = λ·min(r_a, r_b) (-).
    pub radius_multiplier: f64,
    /// Viscous damping ratio β per channel (-), 0 = undamped.
    pub damping: f64,
    /// Factor c_V of the transverse shear stress c_V·V/A (4/3 for a solid circle; 1 for the
    /// spring-bond family).
    pub shear_stress_factor: f64,
}

impl TimoshenkoBond {
    /// A bond model with E_b (Pa), ν_b, κ = 0.9, λ, no damping, c_V = 4/3.
    pub fn new(youngs_modulus: f64, poisson_ratio: f64, radius_multiplier: f64) -> Self {
        Self {
            youngs_modulus,
            poisson_ratio,
            shear_coefficient: 0.9,
            radius_multiplier,
            damping: 0.0,
            shear_stress_factor: 4.0 / 3.0,
        }
    }

    /// Stiffness coefficients of a bond with reference `r` (evaluated at L0).
    pub fn coefficients(&self, r: &BondReference) -> Coefficients {
        Coefficients::new(
            self.youngs_modulus,
            self.poisson_ratio,
            self.shear_coefficient,
            &Section::circle(r.radius),
            r.length,
        )
    }

    /// Local end rotations (θ_a, θ_b) (rad) relative to the chord frame, the chord frame itself
    /// (local to global) and the current length (m), for state `s` of a bond with reference `r`.
    ///
    /// The §2.1 kinematics without angles in between: the half rotation h = √(E_aᵀ E_b) is
    /// (|q| + q) for q = E_aᵀ E_b on the short way round (w ≥ 0), so E_m = E_a h; the chord frame
    /// is E_c = E_m g with g the minimal rotation taking e1 onto the axis seen in the mid frame,
    /// u = E_mᵀ d, i.e. g = (|u| + u_x, 0, −u_z, u_y); then θ_a = log(gᵀ hᵀ), θ_b = log(gᵀ h).
    /// The logarithm does not depend on the quaternions' norms, so h and g are never normalised
    /// (only the returned E_c is); the trigonometric functions are needed only for rotations
    /// above 0.063 rad (see `log_quat`).
    #[inline]
    pub fn local_rotations(s: &BondState, r: &BondReference) -> (Vec3, Vec3, UnitQuaternion<f64>, f64) {
        let d = s.d;
        let l = d.norm();
        let qa = s.a.orientation.into_inner() * r.frame_a.into_inner();
        let qb = s.b.orientation.into_inner() * r.frame_b.into_inner();
        let na2 = qa.norm_squared();
        // q = E_aᵀ E_b with |q| = |E_a| |E_b| (1 up to the drift of the orientations' norms)
        let q = qa.conjugate() * qb;
        let m = (na2 * qb.norm_squared()).sqrt();
        let (hw, hv) = if q.w < 0.0 { (m - q.w, -q.imag()) } else { (m + q.w, q.imag()) };
        // E_m = E_a h, |h|² = 2 |q| (|q| + |q_w|)
        let qm = qa * Quaternion::from_parts(hw, hv);
        // u = E_mᵀ d (scaled by |E_m|²), |u| = |E_a|² |h|² L
        let (w, v) = (qm.w, qm.imag());
        let u = d * (w * w - v.norm_squared()) + v * (2.0 * v.dot(&d)) - v.cross(&d) * (2.0 * w);
        let un = na2 * 2.0 * m * hw * l;
        let g = Quaternion::new(un + u.x, 0.0, -u.z, u.y);
        let qc = qm * g;
        let qc = UnitQuaternion::new_unchecked(qc * (1.0 / qc.norm()));
        // gᵀ h^∓1 ∝ gᵀ h_w ∓ gᵀ (0, h_v): one product shared by both ends
        let gc = g.conjugate();
        let p = gc * hw;
        let t = gc * Quaternion::from_imag(hv);
        let (ta, tb) = (p - t, p + t);
        (log_quat(ta.w, ta.imag()), log_quat(tb.w, tb.imag()), qc, l)
    }
}

impl BondModel for TimoshenkoBond {
    type History = ();

    fn name(&self) -> &str {
        "timoshenko"
    }

    fn reference(&self, d: Vec3, ra: f64, rb: f64, qa: &UnitQuaternion<f64>, qb: &UnitQuaternion<f64>) -> BondReference {
        let l = d.norm();
        let e0 = initial_frame(&(d / l));
        BondReference {
            length: l,
            radius: self.radius_multiplier * ra.min(rb),
            frame_a: qa.inverse() * e0,
            frame_b: qb.inverse() * e0,
        }
    }

    #[inline]
    fn forces(&self, s: &BondState, r: &BondReference, _history: &mut ()) -> BondForces {
        let sec = Section::circle(r.radius);
        let k = self.coefficients(r);
        let (ta, tb, qc, l) = Self::local_rotations(s, r);
        // local end forces/moments applied to the beam (f = K d, shear from moment balance at L)
        let axial = k.ka * (l - r.length);
        let mxa = k.kt * (ta.x - tb.x);
        let mya = k.kb1 * ta.y + k.kb2 * tb.y;
        let myb = k.kb2 * ta.y + k.kb1 * tb.y;
        let mza = k.kb1 * ta.z + k.kb2 * tb.z;
        let mzb = k.kb2 * ta.z + k.kb1 * tb.z;
        let fyb = -(mza + mzb) / l;
        let fzb = (mya + myb) / l;
        let fb_loc = Vec3::new(axial, fyb, fzb);
        let mut force_b = -(qc * fb_loc);
        let mut torque_a = -(qc * Vec3::new(mxa, mya, mza));
        let mut torque_b = -(qc * Vec3::new(-mxa, myb, mzb));

        // stresses at both ends (elastic forces)
        let v = (fyb * fyb + fzb * fzb).sqrt();
        let t = mxa.abs();
        let ma = (mya * mya + mza * mza).sqrt();
        let mb = (myb * myb + mzb * mzb).sqrt();
        let na = axial / sec.area;
        let bend = sec.radius / sec.inertia;
        let tau = self.shear_stress_factor * v / sec.area + t * sec.radius / sec.polar;
        let stress = BondStress {
            tensile: [na + ma * bend, na + mb * bend],
            compressive: [-na + ma * bend, -na + mb * bend],
            shear: [tau, tau],
        };

        if self.damping > 0.0 {
            let beta2 = 2.0 * self.damping;
            let n = s.d / l;
            let inv_m = s.a.inv_mass + s.b.inv_mass;
            let inv_i = s.a.inv_inertia + s.b.inv_inertia;
            if inv_m > 0.0 {
                let mstar = 1.0 / inv_m;
                let dv = s.b.vel - s.a.vel;
                let wbar = (s.a.omega + s.b.omega) * 0.5;
                let vn = dv.dot(&n);
                let vt = dv - n * vn - wbar.cross(&s.d);
                let fd = -(n * (beta2 * (mstar * k.ka).sqrt() * vn) + vt * (beta2 * (mstar * k.ks).sqrt()));
                // applied at the bond mid-point: both particles get the same lever-arm torque
                let arm = -s.d.cross(&fd) * 0.5;
                force_b += fd;
                torque_a += arm;
                torque_b += arm;
            }
            if inv_i > 0.0 {
                let istar = 1.0 / inv_i;
                let dw = s.b.omega - s.a.omega;
                let wn = dw.dot(&n);
                let kbend = (k.kb1 - k.kb2) * 0.5;
                let md = -(n * (beta2 * (istar * k.kt).sqrt() * wn) + (dw - n * wn) * (beta2 * (istar * kbend).sqrt()));
                torque_b += md;
                torque_a -= md;
            }
        }
        BondForces {
            force_a: -force_b,
            torque_a,
            force_b,
            torque_b,
            axial,
            stress,
        }
    }

    fn stiffness(&self, r: &BondReference) -> BondStiffness {
        let k = self.coefficients(r);
        BondStiffness {
            translational: k.ka + k.ks,
            rotational: k.kb1 + k.kb2.abs() + k.kc * k.length * 0.5,
        }
    }

    fn damping_ratio(&self) -> f64 {
        self.damping
    }
}
