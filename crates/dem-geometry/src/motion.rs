//! Rigid-body motion shared by every wall type: fixed, constant velocity, velocity or position
//! tables, rotation about an axis, servo control to a target force or stress, withdrawal, and
//! removal at a given time.
//!
//! A wall is defined in its *body frame*, which is the world frame at time 0. Its pose at time
//! `t` maps a body point `p` to the world point `R(t)·(p − c) + c + d(t)`, where `c` is the
//! rotation centre, `d` the translation since time 0 and `R` the rotation since time 0. Wall
//! queries transform the particle centre into the body frame, find the nearest point there and
//! transform back; the surface velocity at a world point `q` is `v + ω × (q − c − d)`.

use dem_core::wall::WallLoad;
use dem_core::{UnitQuaternion, Vec3};
use serde::{Deserialize, Serialize};

/// How a wall moves, as written in a scenario (`motion = { kind = "...", ... }`).
///
/// Units: m, s, m/s, rad/s, N, Pa. Every vector is in world coordinates.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq, Default)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Motion {
    /// The wall does not move.
    #[default]
    Fixed,
    /// Constant translation velocity `velocity` (m/s).
    Velocity {
        /// Velocity (m/s).
        velocity: [f64; 3],
    },
    /// Translation velocity interpolated linearly in a time table; held at the first value
    /// before `times[0]` and at the last value after the last time.
    VelocityTable {
        /// Strictly increasing times (s).
        times: Vec<f64>,
        /// Velocities at those times (m/s).
        velocities: Vec<[f64; 3]>,
    },
    /// Translation (displacement from the initial position, m) interpolated linearly in a time
    /// table; held at the end values outside the table. The velocity is the slope of the
    /// current segment.
    PositionTable {
        /// Strictly increasing times (s).
        times: Vec<f64>,
        /// Displacements at those times (m); the first is usually `[0, 0, 0]`.
        positions: Vec<[f64; 3]>,
    },
    /// Rotation at constant angular velocity about the axis through `centre` (right-handed
    /// about `axis`, positive `angular_velocity` counter-clockwise seen from the axis tip).
    Rotation {
        /// Axis direction (normalised; non-zero).
        axis: [f64; 3],
        /// Angular velocity (rad/s).
        angular_velocity: f64,
        /// A point of the axis (m).
        centre: [f64; 3],
    },
    /// Servo control of the wall's load (see [`ServoConfig`]).
    Servo(ServoConfig),
    /// Withdrawal: at rest until `start`, then moves at `velocity` until `stop` (if given). The
    /// Edinburgh EPT model slides its die down past the sample this way (ept.md §5.1, step 4).
    Withdraw {
        /// Start time (s).
        start: f64,
        /// Velocity after `start` (m/s).
        velocity: [f64; 3],
        /// Optional end time (s), after which the wall stops again.
        #[serde(default)]
        stop: Option<f64>,
    },
}

/// Servo (PI) control of a wall along `direction` to a target normal force or stress
/// (ept.md §5.1, "a servo stage can hold σ_c").
///
/// The measured value is `F = −load.force · direction` (N): the compressive force the particles
/// exert against the direction in which the wall advances; with `target_stress` it is divided by
/// `area`. With the error `e = target − measured`, the commanded speed along `direction` is
/// `u = gain · (e + ∫e dt / integral_time)`, clipped to `±v_max`, where
/// `v_max = min(max_velocity, skin_fraction · skin / dt)`. Anti-windup: the integral is frozen
/// while the output is clipped and the error drives it further into the limit, and while the
/// wall carries no load at all (the approach before first contact).
///
/// Choosing the gain: for a bed of normal stiffness `K` (N/m) under a platen of area `A`,
/// the closed loop has the time constant `τ = A / (gain · K)` (stress target) or
/// `1 / (gain · K)` (force target); pick τ of a few hundred steps and well above the
/// bed's wave transit time, and `integral_time` of a few τ.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ServoConfig {
    /// Direction in which the wall advances to increase its load (normalised; non-zero), e.g.
    /// `[0, 0, -1]` for a top platen.
    pub direction: [f64; 3],
    /// Target force (N), > 0. Exactly one of `target_force`, `target_stress` is given.
    #[serde(default)]
    pub target_force: Option<f64>,
    /// Target stress (Pa), > 0, measured over `area`.
    #[serde(default)]
    pub target_stress: Option<f64>,
    /// Area over which the stress is measured (m²), > 0; required with `target_stress`.
    #[serde(default)]
    pub area: Option<f64>,
    /// Proportional gain: m/s per Pa (stress target) or per N (force target), > 0.
    pub gain: f64,
    /// Integral time (s), > 0; absent: proportional control only.
    #[serde(default)]
    pub integral_time: Option<f64>,
    /// Largest speed (m/s), > 0; default unlimited (the skin limit still applies).
    #[serde(default)]
    pub max_velocity: Option<f64>,
    /// Largest displacement per step as a fraction of the neighbour skin, in (0, 1];
    /// default 0.1.
    #[serde(default = "default_skin_fraction")]
    pub skin_fraction: f64,
    /// Time at which control starts (s); the wall rests before. Default 0.
    #[serde(default)]
    pub start: f64,
}

fn default_skin_fraction() -> f64 {
    0.1
}

fn finite3(key: &str, v: &[f64; 3]) -> anyhow::Result<Vec3> {
    if !v.iter().all(|c| c.is_finite()) {
        anyhow::bail!("`{key}` = {v:?}; allowed: three finite numbers");
    }
    Ok(Vec3::from(*v))
}

fn unit3(key: &str, v: &[f64; 3]) -> anyhow::Result<Vec3> {
    let x = finite3(key, v)?;
    let l = x.norm();
    if !(l > 0.0) {
        anyhow::bail!("`{key}` = {v:?}; allowed: a non-zero finite vector");
    }
    Ok(x / l)
}

fn check_table(name: &str, times: &[f64], n_values: usize) -> anyhow::Result<()> {
    if times.is_empty() {
        anyhow::bail!("motion `{name}`: `times` is empty; allowed: at least one time");
    }
    if times.len() != n_values {
        anyhow::bail!(
            "motion `{name}`: `times` has {} entries but the values have {n_values}; allowed: equal lengths",
            times.len()
        );
    }
    if !times.iter().all(|t| t.is_finite()) || times.windows(2).any(|w| w[1] <= w[0]) {
        anyhow::bail!("motion `{name}`: `times` = {times:?}; allowed: finite and strictly increasing");
    }
    Ok(())
}

impl ServoConfig {
    /// Checks every key; the message names the key and its allowed range.
    pub fn validate(&self) -> anyhow::Result<()> {
        unit3("servo.direction", &self.direction)?;
        match (self.target_force, self.target_stress) {
            (Some(f), None) => {
                if !(f > 0.0 && f.is_finite()) {
                    anyhow::bail!("`servo.target_force` = {f} N; allowed: a finite value > 0");
                }
            }
            (None, Some(s)) => {
                if !(s > 0.0 && s.is_finite()) {
                    anyhow::bail!("`servo.target_stress` = {s} Pa; allowed: a finite value > 0");
                }
                match self.area {
                    Some(a) if a > 0.0 && a.is_finite() => {}
                    Some(a) => anyhow::bail!("`servo.area` = {a} m²; allowed: a finite value > 0"),
                    None => anyhow::bail!("`servo.area` is missing; required (> 0 m²) with `target_stress`"),
                }
            }
            _ => anyhow::bail!("servo: give exactly one of `target_force` (N) and `target_stress` (Pa)"),
        }
        if !(self.gain > 0.0 && self.gain.is_finite()) {
            anyhow::bail!("`servo.gain` = {}; allowed: a finite value > 0 (m/s per Pa or per N)", self.gain);
        }
        if let Some(ti) = self.integral_time {
            if !(ti > 0.0) {
                anyhow::bail!("`servo.integral_time` = {ti} s; allowed: > 0");
            }
        }
        if let Some(v) = self.max_velocity {
            if !(v > 0.0) {
                anyhow::bail!("`servo.max_velocity` = {v} m/s; allowed: > 0");
            }
        }
        if !(self.skin_fraction > 0.0 && self.skin_fraction <= 1.0) {
            anyhow::bail!("`servo.skin_fraction` = {}; allowed: 0 < skin_fraction ≤ 1", self.skin_fraction);
        }
        if !self.start.is_finite() {
            anyhow::bail!("`servo.start` = {} s; allowed: a finite time", self.start);
        }
        Ok(())
    }

    /// The target value (N or Pa).
    pub fn target(&self) -> f64 {
        self.target_force.or(self.target_stress).unwrap_or(0.0)
    }

    /// The measured value for a wall load (N for a force target, Pa for a stress target).
    pub fn measure(&self, load: &WallLoad) -> f64 {
        let d = Vec3::from(self.direction).normalize();
        let f = -load.force.dot(&d);
        match (self.target_stress, self.area) {
            (Some(_), Some(a)) => f / a,
            _ => f,
        }
    }
}

impl Motion {
    /// Checks the parameters; `allow_rotation` is false for infinite walls (a rotating infinite
    /// plane has no bounded surface speed).
    pub fn validate(&self, wall: &str, allow_rotation: bool) -> anyhow::Result<()> {
        let ctx = |e: anyhow::Error| e.context(format!("{wall}: motion"));
        (|| -> anyhow::Result<()> {
            match self {
                Motion::Fixed => {}
                Motion::Velocity { velocity } => {
                    finite3("velocity", velocity)?;
                }
                Motion::VelocityTable { times, velocities } => {
                    check_table("velocity_table", times, velocities.len())?;
                    for v in velocities {
                        finite3("velocities", v)?;
                    }
                }
                Motion::PositionTable { times, positions } => {
                    check_table("position_table", times, positions.len())?;
                    for v in positions {
                        finite3("positions", v)?;
                    }
                }
                Motion::Rotation { axis, angular_velocity, centre } => {
                    if !allow_rotation {
                        anyhow::bail!("`kind` = \"rotation\" is not allowed for this wall type (unbounded surface); allowed: fixed, velocity, velocity_table, position_table, servo, withdraw");
                    }
                    unit3("axis", axis)?;
                    finite3("centre", centre)?;
                    if !angular_velocity.is_finite() {
                        anyhow::bail!("`angular_velocity` = {angular_velocity} rad/s; allowed: a finite value");
                    }
                }
                Motion::Servo(s) => s.validate()?,
                Motion::Withdraw { start, velocity, stop } => {
                    finite3("velocity", velocity)?;
                    if !start.is_finite() {
                        anyhow::bail!("`start` = {start} s; allowed: a finite time");
                    }
                    if let Some(e) = stop {
                        if !(*e > *start) {
                            anyhow::bail!("`stop` = {e} s; allowed: a time after `start` = {start} s");
                        }
                    }
                }
            }
            Ok(())
        })()
        .map_err(ctx)
    }
}

/// Linear interpolation in a table, held at the ends.
fn interp(times: &[f64], values: &[[f64; 3]], t: f64) -> Vec3 {
    let n = times.len();
    if t <= times[0] {
        return Vec3::from(values[0]);
    }
    if t >= times[n - 1] {
        return Vec3::from(values[n - 1]);
    }
    let k = times.partition_point(|&x| x <= t) - 1;
    let s = (t - times[k]) / (times[k + 1] - times[k]);
    Vec3::from(values[k]) * (1.0 - s) + Vec3::from(values[k + 1]) * s
}

/// The `Wall` methods that every wall type with a `kin: Kinematics` field delegates to it:
/// `as_any`, `as_any_mut`, `advance`, `prepare`, `active`, `set_active`, `servo_target`,
/// `state` and `set_state`.
macro_rules! delegate_kinematics {
    () => {
        fn as_any(&self) -> Option<&dyn std::any::Any> {
            Some(self)
        }
        fn as_any_mut(&mut self) -> Option<&mut dyn std::any::Any> {
            Some(self)
        }
        fn advance(&mut self, time: f64, dt: f64, load: &dem_core::wall::WallLoad) -> f64 {
            self.kin.advance(time, dt, load)
        }
        fn prepare(&mut self, skin: f64, dt: f64) {
            self.kin.prepare(skin, dt);
        }
        fn active(&self) -> bool {
            self.kin.active
        }
        fn set_active(&mut self, active: bool) -> anyhow::Result<()> {
            self.kin.set_active(active);
            Ok(())
        }
        fn servo_target(&self) -> Option<f64> {
            self.kin.servo_target()
        }
        fn state(&self) -> Vec<f64> {
            self.kin.state()
        }
        fn set_state(&mut self, s: &[f64]) -> anyhow::Result<()> {
            let name = dem_core::wall::Wall::type_name(self).to_string();
            self.kin.set_state(&name, s)
        }
    };
}
pub(crate) use delegate_kinematics;

/// The runtime pose, velocity and controller state of a wall (see the module docs).
#[derive(Clone, Debug)]
pub struct Kinematics {
    /// The motion law.
    pub motion: Motion,
    /// Rotation centre and torque reference point in the body frame (m).
    pub centre: Vec3,
    /// Translation since time 0 (m).
    pub offset: Vec3,
    /// Rotation since time 0 (body to world).
    pub rotation: UnitQuaternion<f64>,
    /// Translation velocity (m/s).
    pub velocity: Vec3,
    /// Angular velocity (rad/s).
    pub omega: Vec3,
    /// Servo integral of the error (N·s or Pa·s).
    pub integral: f64,
    /// Time at the end of the last advance (s).
    pub time: f64,
    /// Removal time (s): the wall becomes inactive at the first step ending at or after it.
    pub remove_at: Option<f64>,
    /// False once removed.
    pub active: bool,
    /// Largest distance of a surface point from `centre` (m), to bound rotational motion.
    pub extent: f64,
    /// Speed limit from the neighbour skin (m/s), set by [`prepare`](Self::prepare).
    pub skin_speed: f64,
}

impl Kinematics {
    /// The servo's target load (N): `target_force`, or `target_stress` × `area`; `None` when
    /// the motion is no servo.
    pub fn servo_target(&self) -> Option<f64> {
        match &self.motion {
            Motion::Servo(s) => Some(match (s.target_force, s.target_stress) {
                (Some(f), _) => f,
                (None, Some(p)) => p * s.area.unwrap_or(0.0),
                (None, None) => 0.0,
            }),
            _ => None,
        }
    }

    /// Kinematics with rotation centre `centre` (m; replaced by the rotation's own centre for a
    /// rotation), bounding radius `extent` (m) and an optional removal time (s).
    pub fn new(motion: Motion, centre: Vec3, extent: f64, remove_at: Option<f64>) -> Self {
        let extent = match &motion {
            Motion::Rotation { centre: c, .. } => extent + (centre - Vec3::from(*c)).norm(),
            _ => extent,
        };
        let (centre, omega, velocity) = match &motion {
            Motion::Rotation {
                axis,
                angular_velocity,
                centre: c,
            } => (Vec3::from(*c), Vec3::from(*axis).normalize() * *angular_velocity, Vec3::zeros()),
            Motion::Velocity { velocity } => (centre, Vec3::zeros(), Vec3::from(*velocity)),
            _ => (centre, Vec3::zeros(), Vec3::zeros()),
        };
        Self {
            motion,
            centre,
            offset: Vec3::zeros(),
            rotation: UnitQuaternion::identity(),
            velocity,
            omega,
            integral: 0.0,
            time: 0.0,
            remove_at,
            active: true,
            extent,
            skin_speed: f64::INFINITY,
        }
    }

    /// Takes the wall out of contact (`false`: it stops and no longer touches particles) or
    /// back in (`true`), as of now.
    pub fn set_active(&mut self, active: bool) {
        self.active = active;
        if !active {
            self.velocity = Vec3::zeros();
            self.omega = Vec3::zeros();
            self.motion = Motion::Fixed;
        }
    }

    /// Checks the removal time.
    pub fn validate_remove_at(wall: &str, remove_at: Option<f64>) -> anyhow::Result<()> {
        if let Some(t) = remove_at {
            if !t.is_finite() {
                anyhow::bail!("{wall}: `remove_at` = {t} s; allowed: a finite time");
            }
        }
        Ok(())
    }

    /// A body-frame point of a world point `x`.
    #[inline]
    pub fn to_body(&self, x: &Vec3) -> Vec3 {
        self.rotation.inverse_transform_vector(&(x - self.centre - self.offset)) + self.centre
    }

    /// The world direction of a body-frame direction.
    #[inline]
    pub fn dir_to_world(&self, n: &Vec3) -> Vec3 {
        self.rotation.transform_vector(n)
    }

    /// The world point of a body-frame point.
    #[inline]
    pub fn to_world(&self, p: &Vec3) -> Vec3 {
        self.rotation.transform_vector(&(p - self.centre)) + self.centre + self.offset
    }

    /// Velocity of the wall's material point at world position `q` (m/s).
    #[inline]
    pub fn velocity_at(&self, q: &Vec3) -> Vec3 {
        if self.omega == Vec3::zeros() {
            self.velocity
        } else {
            self.velocity + self.omega.cross(&(q - self.centre - self.offset))
        }
    }

    /// The nearest wall point seen from the world point `x`, for a wall whose body-frame nearest
    /// point is `nearest_body(x_body) = (signed distance, unit normal towards x_body)`: the
    /// normal is turned into the world frame and the surface velocity taken at the contact point.
    #[inline]
    pub fn query_with(&self, x: &Vec3, nearest_body: impl Fn(&Vec3) -> (f64, Vec3)) -> dem_core::wall::WallPoint {
        let (distance, nb) = nearest_body(&self.to_body(x));
        let normal = self.dir_to_world(&nb);
        let q = x - normal * distance;
        dem_core::wall::WallPoint {
            distance,
            normal,
            velocity: self.velocity_at(&q),
        }
    }

    /// Current reference point (rotation centre in the world frame, m).
    pub fn reference_point(&self) -> Vec3 {
        self.centre + self.offset
    }

    /// Receives the neighbour skin (m) and time step (s): sets the skin speed limit of servo
    /// control.
    pub fn prepare(&mut self, skin: f64, dt: f64) {
        if let Motion::Servo(s) = &self.motion {
            if skin > 0.0 && dt > 0.0 {
                self.skin_speed = s.skin_fraction * skin / dt;
            }
        }
    }

    /// The servo speed limit (m/s) in force now.
    pub fn servo_speed_limit(&self) -> f64 {
        match &self.motion {
            Motion::Servo(s) => s.max_velocity.unwrap_or(f64::INFINITY).min(self.skin_speed),
            _ => f64::INFINITY,
        }
    }

    /// Advances the pose from `time` by `dt` given last step's load; returns the largest
    /// displacement of any surface point in this step (m).
    pub fn advance(&mut self, time: f64, dt: f64, load: &WallLoad) -> f64 {
        let t1 = time + dt;
        self.time = t1;
        if !self.active {
            return 0.0;
        }
        if let Some(tr) = self.remove_at {
            if t1 >= tr {
                self.active = false;
                self.velocity = Vec3::zeros();
                self.omega = Vec3::zeros();
                return 0.0;
            }
        }
        let vlim = self.servo_speed_limit();
        match &self.motion {
            Motion::Fixed => 0.0,
            Motion::Velocity { velocity } => {
                let v = Vec3::from(*velocity);
                self.velocity = v;
                self.offset += v * dt;
                v.norm() * dt
            }
            Motion::VelocityTable { times, velocities } => {
                let v0 = interp(times, velocities, time);
                let v1 = interp(times, velocities, t1);
                let d = (v0 + v1) * (0.5 * dt);
                self.offset += d;
                self.velocity = v1;
                d.norm()
            }
            Motion::PositionTable { times, positions } => {
                let p1 = interp(times, positions, t1);
                let d = p1 - self.offset;
                self.offset = p1;
                self.velocity = d / dt;
                d.norm()
            }
            Motion::Rotation { .. } => {
                self.rotation = UnitQuaternion::from_scaled_axis(self.omega * dt) * self.rotation;
                self.omega.norm() * dt * self.extent
            }
            Motion::Servo(s) => {
                if t1 <= s.start {
                    self.velocity = Vec3::zeros();
                    return 0.0;
                }
                let dir = Vec3::from(s.direction).normalize();
                let measured = s.measure(load);
                let e = s.target() - measured;
                let inv_ti = s.integral_time.map_or(0.0, |ti| 1.0 / ti);
                // no integration before first contact: the approach would wind it up
                let i_new = if load.force == Vec3::zeros() {
                    self.integral
                } else {
                    self.integral + e * dt
                };
                let u = s.gain * (e + i_new * inv_ti);
                let v = if u.abs() > vlim {
                    // clipped: freeze the integral when the error drives further into the limit
                    if e * u <= 0.0 {
                        self.integral = i_new;
                    }
                    vlim * u.signum()
                } else {
                    self.integral = i_new;
                    u
                };
                self.velocity = dir * v;
                self.offset += self.velocity * dt;
                v.abs() * dt
            }
            Motion::Withdraw { start, velocity, stop } => {
                let moving = time >= *start && !matches!(stop, Some(s) if time >= *s);
                if moving {
                    let v = Vec3::from(*velocity);
                    self.velocity = v;
                    self.offset += v * dt;
                    v.norm() * dt
                } else {
                    self.velocity = Vec3::zeros();
                    0.0
                }
            }
        }
    }

    /// Number of values in [`state`](Self::state).
    pub const STATE_LEN: usize = 16;

    /// Dynamic state: offset (3), rotation quaternion i, j, k, w (4), velocity (3), angular
    /// velocity (3), servo integral, time, active flag (1 or 0).
    pub fn state(&self) -> Vec<f64> {
        let q = self.rotation.quaternion().coords;
        let mut s = Vec::with_capacity(Self::STATE_LEN);
        s.extend(self.offset.iter());
        s.extend(q.iter());
        s.extend(self.velocity.iter());
        s.extend(self.omega.iter());
        s.push(self.integral);
        s.push(self.time);
        s.push(if self.active { 1.0 } else { 0.0 });
        s
    }

    /// Restores what [`state`](Self::state) returned.
    pub fn set_state(&mut self, wall: &str, s: &[f64]) -> anyhow::Result<()> {
        if s.len() != Self::STATE_LEN {
            anyhow::bail!("{wall}: checkpoint state has {} values, expected {}", s.len(), Self::STATE_LEN);
        }
        self.offset = Vec3::new(s[0], s[1], s[2]);
        self.rotation = UnitQuaternion::new_normalize(nalgebra::Quaternion::new(s[6], s[3], s[4], s[5]));
        self.velocity = Vec3::new(s[7], s[8], s[9]);
        self.omega = Vec3::new(s[10], s[11], s[12]);
        self.integral = s[13];
        self.time = s[14];
        self.active = s[15] != 0.0;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn tables_interpolate_and_hold() {
        let mut k = Kinematics::new(
            Motion::PositionTable {
                times: vec![0.0, 1.0, 2.0],
                positions: vec![[0.0; 3], [1.0, 0.0, 0.0], [1.0, 2.0, 0.0]],
            },
            Vec3::zeros(),
            1.0,
            None,
        );
        let dt = 0.25;
        let mut t = 0.0;
        for _ in 0..6 {
            k.advance(t, dt, &WallLoad::default());
            t += dt;
        }
        assert!((k.offset - Vec3::new(1.0, 1.0, 0.0)).norm() < 1e-12);
        assert!((k.velocity - Vec3::new(0.0, 2.0, 0.0)).norm() < 1e-12);
        let mut k = Kinematics::new(
            Motion::VelocityTable {
                times: vec![0.0, 1.0],
                velocities: vec![[0.0; 3], [2.0, 0.0, 0.0]],
            },
            Vec3::zeros(),
            1.0,
            None,
        );
        let mut t = 0.0;
        for _ in 0..8 {
            k.advance(t, dt, &WallLoad::default());
            t += dt;
        }
        // ∫ over [0, 1] of 2t = 1, then 2 m/s for 1 s
        assert!((k.offset.x - 3.0).abs() < 1e-12, "{}", k.offset.x);
    }

    #[test]
    fn rotation_and_removal() {
        let mut k = Kinematics::new(
            Motion::Rotation {
                axis: [0.0, 0.0, 2.0],
                angular_velocity: std::f64::consts::TAU,
                centre: [1.0, 0.0, 0.0],
            },
            Vec3::zeros(),
            1.0,
            Some(0.75),
        );
        let dt = 0.01;
        for s in 0..50 {
            k.advance(s as f64 * dt, dt, &WallLoad::default());
        }
        // half a turn about (1, 0, z): the origin goes to (2, 0, 0)
        assert!((k.to_world(&Vec3::zeros()) - Vec3::new(2.0, 0.0, 0.0)).norm() < 1e-9);
        assert!((k.velocity_at(&Vec3::new(2.0, 0.0, 0.0)) - Vec3::new(0.0, std::f64::consts::TAU, 0.0)).norm() < 1e-9);
        assert!(k.active);
        for s in 50..80 {
            k.advance(s as f64 * dt, dt, &WallLoad::default());
        }
        assert!(!k.active);
        let st = k.state();
        let mut k2 = Kinematics::new(Motion::Fixed, Vec3::zeros(), 1.0, None);
        k2.set_state("w", &st).unwrap();
        assert!(
            k2.state().iter().zip(&st).all(|(a, b)| (a - b).abs() < 1e-12),
            "{:?} vs {st:?}",
            k2.state()
        );
        assert!(k2.set_state("w", &st[1..]).is_err());
    }

    #[test]
    fn servo_limits_and_anti_windup() {
        let cfg = ServoConfig {
            direction: [0.0, 0.0, -1.0],
            target_force: Some(10.0),
            target_stress: None,
            area: None,
            gain: 1.0,
            integral_time: Some(0.01),
            max_velocity: Some(0.5),
            skin_fraction: 0.1,
            start: 0.0,
        };
        cfg.validate().unwrap();
        let mut k = Kinematics::new(Motion::Servo(cfg), Vec3::zeros(), 1.0, None);
        k.prepare(1e-3, 1e-3); // skin speed 0.1 m/s
        assert!((k.servo_speed_limit() - 0.1).abs() < 1e-15);
        for s in 0..100 {
            k.advance(s as f64 * 1e-3, 1e-3, &WallLoad::default());
        }
        assert!((k.velocity.z + 0.1).abs() < 1e-15);
        assert_eq!(k.integral, 0.0, "integral wound up while clipped");
        // a load above target reverses it (force on the wall along +z)
        let load = WallLoad {
            force: Vec3::new(0.0, 0.0, 10.05),
            torque: Vec3::zeros(),
        };
        k.advance(0.1, 1e-3, &load);
        assert!(k.velocity.z > 0.0 && k.velocity.z < 0.1);
    }

    #[test]
    fn bad_parameters_name_the_key() {
        let m = Motion::Servo(ServoConfig {
            direction: [0.0, 0.0, -1.0],
            target_force: None,
            target_stress: Some(1e3),
            area: None,
            gain: 1.0,
            integral_time: None,
            max_velocity: None,
            skin_fraction: 0.1,
            start: 0.0,
        });
        let e = format!("{:#}", m.validate("disc", true).unwrap_err());
        assert!(e.contains("servo.area"), "{e}");
        let m = Motion::VelocityTable {
            times: vec![0.0, 0.0],
            velocities: vec![[0.0; 3]; 2],
        };
        let e = format!("{:#}", m.validate("plane", false).unwrap_err());
        assert!(e.contains("strictly increasing"), "{e}");
        let m = Motion::Rotation {
            axis: [0.0; 3],
            angular_velocity: 1.0,
            centre: [0.0; 3],
        };
        assert!(format!("{:#}", m.validate("plane", false).unwrap_err()).contains("not allowed"));
    }
}
