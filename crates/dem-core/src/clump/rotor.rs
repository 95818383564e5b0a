//! Rigid-body state of a clump and its integration (clumps.md §3): kick–rotate–kick with the
//! split free rotor of Dullweber, Leimkuhler & McLachlan (1997), in the quaternion form known as
//! NO_SQUISH (Miller et al. 2002; LAMMPS `fix rigid/nve`).
//!
//! # State and conventions
//!
//! A [`RigidBody`] carries the centre of mass `x` (m) and its velocity `v` (m/s) in the world
//! frame, the orientation `q` (a unit quaternion mapping **body to world**: a body-frame vector
//! `b` is `R(q) b` in the world frame) and the angular momentum about the centre of mass in the
//! **body frame**, `l_body` = `L_b` (kg m²/s). The body frame is the principal frame, so the
//! inertia tensor is `diag(I_1, I_2, I_3)` there and
//!
//! - `ω_b = (L_b,1/I_1, L_b,2/I_2, L_b,3/I_3)` (rad/s, body frame), `ω = R ω_b` (world frame);
//! - `L_w = R L_b` (world frame), constant when no torque acts;
//! - `E_rot = ½ Σ L_b,i²/I_i`, `E_tr = ½ M |v|²` (J).
//!
//! Integrating the body-frame angular momentum with exact sub-rotations, rather than a world
//! angular velocity as for spheres, keeps the gyroscopic term of Euler's equations and the
//! rotation of the world inertia tensor: the update for spheres is wrong for clumps (§3.1).
//!
//! # One time step
//!
//! The scheme fits the framework's velocity-Verlet step. With `F` the total force and `τ` the
//! total torque about the centre of mass (both world frame) from the last force pass:
//!
//! 1. [`RigidBody::half_kick`]`(F_old, τ_old, Δt/2)`: `v += Δt/2 F/M`, `L_b += Δt/2 Rᵀ τ`;
//! 2. [`RigidBody::drift`]`(Δt)`: `x += Δt v`, then the free-rotor flow `Φ(Δt)` on `(q, L_b)`;
//! 3. refresh the members from the new state, [`RigidBody::member_position`] and
//!    [`RigidBody::member_velocity`] (§4.1);
//! 4. force pass on the members and reduction to `F_new`, `τ_new` (§4.3);
//! 5. [`RigidBody::half_kick`]`(F_new, τ_new, Δt/2)`, rotated with the new `q`.
//!
//! Properties (§3.2): with zero torque every sub-flow conserves `L_w` exactly, so `L_w` is
//! conserved to round-off; the energy error is bounded, of order `(|ω| Δt)²`, without drift;
//! the scheme is symplectic and time-reversible (`drift(Δt)` then `drift(-Δt)` is the identity up
//! to round-off).

use nalgebra::{Quaternion, UnitQuaternion};
use serde::{Deserialize, Serialize};

use crate::Vec3;

/// The state of one rigid body (a clump) and its constant mass properties.
///
/// Units: SI (m, m/s, kg, kg m², kg m²/s). The orientation `q` maps body to world; the body
/// frame is the principal frame of inertia. The public fields are the dynamic state; mass and
/// principal moments are constants, fixed at construction and read through
/// [`mass`](Self::mass) and [`inertia`](Self::inertia).
///
/// Serialisation (serde) stores every field as written: `f64` values round-trip bit for bit
/// through a lossless format, and `q` is not renormalised on reading, so a restart continues
/// the trajectory exactly (clumps.md §7, restart).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RigidBody {
    /// Centre of mass, world frame (m).
    pub x: Vec3,
    /// Velocity of the centre of mass, world frame (m/s).
    pub v: Vec3,
    /// Orientation, body → world: a body-frame vector `b` is `q * b` in the world frame.
    pub q: UnitQuaternion<f64>,
    /// Angular momentum about the centre of mass, body (principal) frame (kg m²/s).
    pub l_body: Vec3,
    /// Mass `M` (kg), > 0.
    mass: f64,
    /// Principal moments `(I_1, I_2, I_3)` about the centre of mass (kg m²), each > 0, in the
    /// order of the body axes (the templates sort them ascending; this type does not require it).
    inertia: [f64; 3],
}

fn check_constants(mass: f64, inertia: [f64; 3]) {
    assert!(
        mass.is_finite() && mass > 0.0,
        "RigidBody: the mass must be finite and positive, got {mass}"
    );
    for (k, i) in inertia.iter().enumerate() {
        assert!(
            i.is_finite() && *i > 0.0,
            "RigidBody: principal moment I_{} must be finite and positive, got {i}",
            k + 1
        );
    }
}

impl RigidBody {
    /// A rigid body from a **world-frame** angular velocity `omega_world` (rad/s), converted to
    /// the body-frame angular momentum `L_b = diag(I) Rᵀ ω0` (clumps.md §3.2, initial
    /// conditions).
    ///
    /// - `mass`: `M` (kg);
    /// - `inertia`: principal moments `(I_1, I_2, I_3)` (kg m²) along the body axes;
    /// - `x`, `v`: centre of mass (m) and its velocity (m/s), world frame;
    /// - `q`: orientation, body → world.
    ///
    /// # Panics
    /// If `mass` or a principal moment is not finite and positive.
    pub fn new(mass: f64, inertia: [f64; 3], x: Vec3, v: Vec3, q: UnitQuaternion<f64>, omega_world: Vec3) -> Self {
        let mut body = Self::from_body_momentum(mass, inertia, x, v, q, Vec3::zeros());
        body.set_omega_world(omega_world);
        body
    }

    /// A rigid body from the **body-frame** angular momentum `l_body` (kg m²/s) directly, e.g.
    /// from a restart. Other arguments as in [`new`](Self::new).
    ///
    /// # Panics
    /// If `mass` or a principal moment is not finite and positive.
    pub fn from_body_momentum(mass: f64, inertia: [f64; 3], x: Vec3, v: Vec3, q: UnitQuaternion<f64>, l_body: Vec3) -> Self {
        check_constants(mass, inertia);
        Self {
            x,
            v,
            q,
            l_body,
            mass,
            inertia,
        }
    }

    /// A body at rest at `x` (m) with orientation `q` (body → world).
    ///
    /// # Panics
    /// If `mass` or a principal moment is not finite and positive.
    pub fn at_rest(mass: f64, inertia: [f64; 3], x: Vec3, q: UnitQuaternion<f64>) -> Self {
        Self::from_body_momentum(mass, inertia, x, Vec3::zeros(), q, Vec3::zeros())
    }

    /// Mass `M` (kg).
    pub fn mass(&self) -> f64 {
        self.mass
    }

    /// Principal moments `(I_1, I_2, I_3)` about the centre of mass (kg m²), body frame.
    pub fn inertia(&self) -> [f64; 3] {
        self.inertia
    }

    /// Sets the angular velocity from a **world-frame** value `omega_world` (rad/s):
    /// `L_b = diag(I) Rᵀ ω` with the current `q`.
    pub fn set_omega_world(&mut self, omega_world: Vec3) {
        let wb = self.q.inverse_transform_vector(&omega_world);
        self.l_body = Vec3::new(self.inertia[0] * wb.x, self.inertia[1] * wb.y, self.inertia[2] * wb.z);
    }

    /// Sets the angular momentum from a **world-frame** value `l_world` (kg m²/s):
    /// `L_b = Rᵀ L_w` with the current `q`.
    pub fn set_l_world(&mut self, l_world: Vec3) {
        self.l_body = self.q.inverse_transform_vector(&l_world);
    }

    /// Rotation matrix `R(q)`, body → world.
    pub fn rotation_matrix(&self) -> nalgebra::Matrix3<f64> {
        self.q.to_rotation_matrix().into_inner()
    }

    /// Angular velocity in the body frame, `ω_b,i = L_b,i / I_i` (rad/s).
    pub fn omega_body(&self) -> Vec3 {
        omega_body(&self.l_body, &self.inertia)
    }

    /// Angular velocity in the world frame, `ω = R ω_b` (rad/s); right-handed about its
    /// direction.
    pub fn omega_world(&self) -> Vec3 {
        self.q * self.omega_body()
    }

    /// Angular momentum about the centre of mass in the world frame, `L_w = R L_b` (kg m²/s).
    pub fn l_world(&self) -> Vec3 {
        self.q * self.l_body
    }

    /// Rotational kinetic energy `½ Σ L_b,i²/I_i` (J).
    pub fn rotational_energy(&self) -> f64 {
        let l = &self.l_body;
        0.5 * (l.x * l.x / self.inertia[0] + l.y * l.y / self.inertia[1] + l.z * l.z / self.inertia[2])
    }

    /// Translational kinetic energy `½ M |v|²` (J).
    pub fn translational_energy(&self) -> f64 {
        0.5 * self.mass * self.v.norm_squared()
    }

    /// Total kinetic energy, translational plus rotational (J).
    pub fn kinetic_energy(&self) -> f64 {
        self.translational_energy() + self.rotational_energy()
    }

    /// World position of a member whose centre sits at `offset_body` (m, body frame, from the
    /// centre of mass): `x_k = x + R b_k` (clumps.md §4.1).
    pub fn member_position(&self, offset_body: Vec3) -> Vec3 {
        self.x + self.q * offset_body
    }

    /// World velocity of the material point at `offset_body` (m, body frame, from the centre of
    /// mass), e.g. a member centre: `v_k = v + ω × R b_k` (m/s, clumps.md §4.1). The member's
    /// angular velocity is the body's, [`omega_world`](Self::omega_world).
    pub fn member_velocity(&self, offset_body: Vec3) -> Vec3 {
        self.v + self.omega_world().cross(&(self.q * offset_body))
    }

    /// Half kick (clumps.md §3.2, steps 1 and 4): `v += h F/M` and `L_b += h Rᵀ τ`.
    ///
    /// - `force_world`: total force on the body `F` (N), world frame;
    /// - `torque_world`: total torque `τ` (N m) about the **centre of mass**, world frame;
    /// - `h`: the kick length (s), normally `Δt/2`.
    ///
    /// The torque is rotated into the body frame with the current `q`, so in the world frame the
    /// kick is exact: `L_w += h τ` up to round-off.
    pub fn half_kick(&mut self, force_world: Vec3, torque_world: Vec3, h: f64) {
        self.v += force_world * (h / self.mass);
        self.l_body += self.q.inverse_transform_vector(&torque_world) * h;
    }

    /// Drift (clumps.md §3.2, step 2): `x += dt v`, then the free-rotor flow `Φ(dt)` on
    /// `(q, L_b)`, see [`free_rotor`]. `dt` (s) may be negative (time reversal).
    ///
    /// After a drift the member positions and velocities must be refreshed
    /// ([`member_position`](Self::member_position), [`member_velocity`](Self::member_velocity)).
    pub fn drift(&mut self, dt: f64) {
        self.x += self.v * dt;
        let (q, l) = free_rotor(self.q, self.l_body, self.inertia, dt);
        self.q = q;
        self.l_body = l;
    }
}

/// `ω_b,i = L_b,i / I_i` (rad/s) from the body-frame angular momentum (kg m²/s) and the
/// principal moments (kg m²).
fn omega_body(l_body: &Vec3, inertia: &[f64; 3]) -> Vec3 {
    Vec3::new(l_body.x / inertia[0], l_body.y / inertia[1], l_body.z / inertia[2])
}

/// Largest |x| (rad) for which [`half_angle_sin_cos`] uses its polynomial: there the first
/// left-out terms, x¹¹/11! of the sine and x¹⁰/10! of the cosine, are below 3e-17 relative,
/// under half a unit in the last place.
const SMALL_ANGLE: f64 = 0.1;

/// Largest |x| (rad) for which [`half_angle_sin_cos`] uses the shorter polynomials (to x⁵ and
/// x⁴): the usual case, a body turning by less than 0.01 rad per step.
const TINY_ANGLE: f64 = 5e-3;

/// `(sin x, cos x)` of a sub-rotation's half angle `x` (rad). A step turns a body by far less
/// than 0.2 rad about any axis (the time step resolves its rotation), so the Taylor polynomials
/// to x⁹ and x⁸ in Horner form give the sine and cosine to round-off (about 1 ulp, so
/// `s² + c² = 1` to round-off as well) at a fraction of the cost of the library's `sin_cos`,
/// which the rotor would call five times per body and step; larger angles use `sin_cos`. The
/// sine is odd and the cosine even in `x` exactly, so the rotor stays time-reversible. Below
/// [`TINY_ANGLE`] shorter polynomials reach the same accuracy.
#[inline]
fn half_angle_sin_cos(x: f64) -> (f64, f64) {
    let x2 = x * x;
    if x.abs() <= TINY_ANGLE {
        // left out: x⁷/7! (sine) and x⁶/6! (cosine), below 2.2e-17 relative
        const T3: f64 = -1.0 / 6.0;
        const T5: f64 = 1.0 / 120.0;
        const U4: f64 = 1.0 / 24.0;
        return (x + x * x2 * (T3 + x2 * T5), 1.0 + x2 * (-0.5 + x2 * U4));
    }
    if x.abs() > SMALL_ANGLE {
        return x.sin_cos();
    }
    const S3: f64 = -1.0 / 6.0;
    const S5: f64 = 1.0 / 120.0;
    const S7: f64 = -1.0 / 5040.0;
    const S9: f64 = 1.0 / 362_880.0;
    const C2: f64 = -0.5;
    const C4: f64 = 1.0 / 24.0;
    const C6: f64 = -1.0 / 720.0;
    const C8: f64 = 1.0 / 40_320.0;
    let s = x + x * x2 * (S3 + x2 * (S5 + x2 * (S7 + x2 * S9)));
    let c = 1.0 + x2 * (C2 + x2 * (C4 + x2 * (C6 + x2 * C8)));
    (s, c)
}

/// One exact sub-rotation `R_k(h)` of the split free rotor about body axis `e_k` (`k` = 0, 1, 2
/// for axes 1, 2, 3): `φ = h L_b,k / I_k`, `q ← q ⊗ (cos φ/2, sin φ/2 e_k)` and
/// `L_b ← Rot(e_k, −φ) L_b`. `L_b,k` is unchanged and `R(q) L_b` is invariant.
///
/// The axis is a const parameter so that the cyclic indices are known at compile time (five
/// calls per body and step sit in the step's integrate phase).
#[inline(always)]
fn sub_rotation<const K: usize>(q: &mut Quaternion<f64>, l: &mut Vec3, h_over_inertia: &[f64; 3]) {
    let k = K;
    let phi = l[k] * h_over_inertia[k];
    let (s, c) = half_angle_sin_cos(0.5 * phi);
    // Full-angle cosine and sine from the half angle, so that q and L_b turn by the same angle.
    let (cos_phi, sin_phi) = (c * c - s * s, 2.0 * s * c);
    let mut axis = [0.0; 3];
    axis[k] = s;
    *q *= Quaternion::new(c, axis[0], axis[1], axis[2]);
    // Rot(e_k, −φ) on the two components (i, j) cyclic after k.
    let (i, j) = const { ((K + 1) % 3, (K + 2) % 3) };
    let (li, lj) = (l[i], l[j]);
    l[i] = cos_phi * li + sin_phi * lj;
    l[j] = cos_phi * lj - sin_phi * li;
}

/// The free-rotor flow `Φ(dt) = R_3(dt/2) R_2(dt/2) R_1(dt) R_2(dt/2) R_3(dt/2)` (clumps.md §3.2)
/// applied to the orientation `q` (body → world) and the body-frame angular momentum `l_body`
/// (kg m²/s) of a body with principal moments `inertia` (kg m²), for a time `dt` (s, may be
/// negative). Each sub-rotation is exact about a body axis; `q` is renormalised at the end to
/// remove round-off only.
///
/// Returns the new `(q, l_body)`. With zero torque `R(q) L_b` is conserved to round-off, and the
/// map is symmetric: `free_rotor(·, −dt)` inverts `free_rotor(·, dt)` up to round-off.
pub fn free_rotor(q: UnitQuaternion<f64>, l_body: Vec3, inertia: [f64; 3], dt: f64) -> (UnitQuaternion<f64>, Vec3) {
    let mut qq = q.into_inner();
    let mut l = l_body;
    // the step lengths over the moments, outside the chain of dependent sub-rotations
    let full = [dt / inertia[0], dt / inertia[1], dt / inertia[2]];
    let half = [0.5 * full[0], 0.5 * full[1], 0.5 * full[2]];
    sub_rotation::<2>(&mut qq, &mut l, &half);
    sub_rotation::<1>(&mut qq, &mut l, &half);
    sub_rotation::<0>(&mut qq, &mut l, &full);
    sub_rotation::<1>(&mut qq, &mut l, &half);
    sub_rotation::<2>(&mut qq, &mut l, &half);
    (UnitQuaternion::new_normalize(qq), l)
}

/// [`free_rotor`] on four bodies at once, with the same bits as four calls: each of the five
/// sub-rotations is applied to the four bodies in turn before the next, so the four independent
/// chains of dependent operations overlap in the processor instead of running one after another
/// (a body's rotor is a chain of about 250 cycles of latency). Arguments and results as in
/// [`free_rotor`], one entry per body.
pub fn free_rotor4(
    q: [UnitQuaternion<f64>; 4],
    l_body: [Vec3; 4],
    inertia: [[f64; 3]; 4],
    dt: f64,
) -> ([UnitQuaternion<f64>; 4], [Vec3; 4]) {
    let mut qq = q.map(|q| q.into_inner());
    let mut l = l_body;
    let full = inertia.map(|i| [dt / i[0], dt / i[1], dt / i[2]]);
    let half = full.map(|f| [0.5 * f[0], 0.5 * f[1], 0.5 * f[2]]);
    for b in 0..4 {
        sub_rotation::<2>(&mut qq[b], &mut l[b], &half[b]);
    }
    for b in 0..4 {
        sub_rotation::<1>(&mut qq[b], &mut l[b], &half[b]);
    }
    for b in 0..4 {
        sub_rotation::<0>(&mut qq[b], &mut l[b], &full[b]);
    }
    for b in 0..4 {
        sub_rotation::<1>(&mut qq[b], &mut l[b], &half[b]);
    }
    for b in 0..4 {
        sub_rotation::<2>(&mut qq[b], &mut l[b], &half[b]);
    }
    (qq.map(UnitQuaternion::new_normalize), l)
}

impl RigidBody {
    /// [`drift`](Self::drift) of four bodies by `dt` (s), with the same bits as four calls
    /// (see [`free_rotor4`]).
    pub fn drift4(bodies: [&mut RigidBody; 4], dt: f64) {
        let q = bodies.each_ref().map(|b| b.q);
        let l = bodies.each_ref().map(|b| b.l_body);
        let inertia = bodies.each_ref().map(|b| b.inertia);
        let (q, l) = free_rotor4(q, l, inertia, dt);
        for (k, b) in bodies.into_iter().enumerate() {
            b.x += b.v * dt;
            b.q = q[k];
            b.l_body = l[k];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn four_bodies_at_once_give_the_bits_of_one_at_a_time() {
        // an asymmetric top per body, turning slowly (the polynomials), fast (sin_cos) and
        // backwards in time
        let make = |k: usize| {
            let inertia = [1.0 + k as f64, 2.5 + 0.3 * k as f64, 4.0 + k as f64];
            let q = UnitQuaternion::from_euler_angles(0.3 * k as f64, -0.2, 1.1 + k as f64);
            let l = Vec3::new(0.7 - 0.1 * k as f64, -1.3, 0.4 + 2.0 * k as f64) * (1.0 + 40.0 * (k == 3) as u8 as f64);
            RigidBody::from_body_momentum(2.0, inertia, Vec3::new(k as f64, 0.0, 1.0), Vec3::new(0.1, -0.2, k as f64), q, l)
        };
        for dt in [1e-4, 3e-3, 0.05, -0.02] {
            let mut one: Vec<RigidBody> = (0..4).map(make).collect();
            let mut four = one.clone();
            for _ in 0..50 {
                for b in one.iter_mut() {
                    b.drift(dt);
                }
                let [a, b, c, d] = &mut four[..] else { unreachable!() };
                RigidBody::drift4([a, b, c, d], dt);
            }
            assert_eq!(one, four, "dt = {dt}");
        }
    }

    #[test]
    fn half_angle_sin_cos_is_the_library_value_to_round_off() {
        let mut worst = (0.0f64, 0.0f64);
        let wide = (-2000..=2000).map(|k| SMALL_ANGLE * k as f64 / 2000.0);
        for x in wide.chain((-500..=500).map(|k| TINY_ANGLE * k as f64 / 500.0)) {
            let (s, c) = half_angle_sin_cos(x);
            let (s0, c0) = x.sin_cos();
            worst.0 = worst.0.max((s - s0).abs() / s0.abs().max(f64::MIN_POSITIVE));
            worst.1 = worst.1.max((c - c0).abs());
            assert!((s * s + c * c - 1.0).abs() <= 4.0 * f64::EPSILON, "x = {x}");
            assert_eq!(half_angle_sin_cos(-x), (-s, c), "x = {x}: odd sine, even cosine");
        }
        assert!(worst.0 <= 2.0 * f64::EPSILON && worst.1 <= 2.0 * f64::EPSILON, "{worst:?}");
        assert_eq!(half_angle_sin_cos(0.3), 0.3f64.sin_cos());
    }

    #[test]
    fn sub_rotation_keeps_world_momentum() {
        let inertia = [1.0, 2.0, 3.0];
        let q0 = UnitQuaternion::from_euler_angles(0.3, -0.2, 1.1);
        let l0 = Vec3::new(0.7, -1.3, 0.4);
        type Turn = fn(&mut Quaternion<f64>, &mut Vec3, &[f64; 3]);
        let turns: [Turn; 3] = [sub_rotation::<0>, sub_rotation::<1>, sub_rotation::<2>];
        for (k, turn) in turns.iter().enumerate() {
            let mut q = q0.into_inner();
            let mut l = l0;
            turn(&mut q, &mut l, &inertia.map(|i| 0.37 / i));
            let q = UnitQuaternion::new_normalize(q);
            assert!((q * l - q0 * l0).norm() < 1e-14);
            assert_eq!(l[k], l0[k]);
        }
    }

    #[test]
    fn sub_rotation_turns_about_body_axis() {
        // ω_b = L_1/I_1 e_1: after h the body has turned by φ = h ω about its own axis 1.
        let inertia = [2.0, 3.0, 4.0];
        let mut q = Quaternion::identity();
        let mut l = Vec3::new(2.0 * 0.5, 0.0, 0.0);
        sub_rotation::<0>(&mut q, &mut l, &inertia.map(|i| 1.2 / i));
        let expect = UnitQuaternion::from_axis_angle(&Vec3::x_axis(), 0.6);
        assert!((UnitQuaternion::new_normalize(q).angle_to(&expect)).abs() < 1e-15);
    }
}
