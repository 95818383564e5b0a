//! Stage actions that drive the walls of this crate between steps: `set_motion`, `servo` and
//! `move_wall` (see [`dem_core::stage`] for how stages run actions).
//!
//! Every action finds its wall by name and changes it through
//! [`Simulation::wall_dyn_mut`](dem_core::Simulation::wall_dyn_mut), whose guard re-prepares the
//! wall for the current skin and time step; `move_wall` also schedules a neighbour rebuild, so
//! a teleported wall is never missed by the contact search, while `set_motion` and `servo`
//! (which move nothing when they run) keep the lists.
//!
//! Times inside a motion law (`withdraw.start`, table times) are simulation times (s since the
//! start of the run), not times since the stage started.

use crate::motion::{Kinematics, Motion, ServoConfig};
use crate::{CylinderWall, MeshWall, PlaneWall, PlatenWall};
use anyhow::{bail, Context};
use dem_core::law::ParamDoc;
use dem_core::stage::{ActionContext, WallProbe};
use dem_core::{Simulation, Vec3, Wall};
use serde::{Deserialize, Serialize};

/// The motion state of a wall of this crate (plane, disc or rectangle platen, cylinder,
/// mesh); `None` for a wall type from elsewhere.
pub fn kinematics_mut(w: &mut dyn Wall) -> Option<&mut Kinematics> {
    let a = w.as_any_mut()?;
    if a.is::<PlaneWall>() {
        return a.downcast_mut::<PlaneWall>().map(|x| &mut x.kin);
    }
    if a.is::<PlatenWall>() {
        return a.downcast_mut::<PlatenWall>().map(|x| &mut x.kin);
    }
    if a.is::<CylinderWall>() {
        return a.downcast_mut::<CylinderWall>().map(|x| &mut x.kin);
    }
    a.downcast_mut::<MeshWall>().map(|x| &mut x.kin)
}

/// Read-only form of [`kinematics_mut`].
pub fn kinematics(w: &dyn Wall) -> Option<&Kinematics> {
    let a = w.as_any()?;
    if let Some(x) = a.downcast_ref::<PlaneWall>() {
        return Some(&x.kin);
    }
    if let Some(x) = a.downcast_ref::<PlatenWall>() {
        return Some(&x.kin);
    }
    if let Some(x) = a.downcast_ref::<CylinderWall>() {
        return Some(&x.kin);
    }
    a.downcast_ref::<MeshWall>().map(|x| &x.kin)
}

fn wall_index(sim: &Simulation, name: &str) -> anyhow::Result<usize> {
    let i = sim.wall_named(name).context("key `wall`")?;
    if kinematics(sim.walls[i].as_ref()).is_none() {
        bail!(
            "key `wall`: wall `{name}` is a `{}`, which this action cannot move (allowed: plane, disc, rectangle, cylinder, mesh)",
            sim.walls[i].type_name()
        );
    }
    Ok(i)
}

/// Changes the motion law of `k` to `motion` as of now. A rotation keeps the current pose:
/// its axis point `centre` (world, m) becomes the rotation centre; refused once the wall has
/// rotated (its body frame no longer matches the world).
pub fn set_motion(k: &mut Kinematics, motion: Motion) -> anyhow::Result<()> {
    match &motion {
        Motion::Rotation {
            axis,
            angular_velocity,
            centre,
        } => {
            if k.rotation.angle() != 0.0 {
                bail!("a wall that has already rotated cannot be given a new rotation");
            }
            let c_world = Vec3::from(*centre);
            let c_body = c_world - k.offset;
            k.extent += (k.centre - c_body).norm();
            k.centre = c_body;
            k.omega = Vec3::from(*axis).normalize() * *angular_velocity;
            k.velocity = Vec3::zeros();
        }
        Motion::Velocity { velocity } => {
            k.velocity = Vec3::from(*velocity);
            k.omega = Vec3::zeros();
        }
        _ => {
            k.velocity = Vec3::zeros();
            k.omega = Vec3::zeros();
        }
    }
    k.integral = 0.0;
    k.motion = motion;
    Ok(())
}

/// `set_motion = { wall, motion = { kind = ..., ... } }`: a new motion law for the wall, as
/// in a wall's `motion` key (kinds: fixed, velocity, velocity_table, position_table,
/// rotation, servo, withdraw).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SetMotion {
    /// Name of the wall.
    pub wall: String,
    /// The new motion law.
    pub motion: Motion,
}

dem_core::plugin! {
    /// Descriptor of `set_motion`.
    pub const SET_MOTION = "set_motion";
    summary = "A new motion law for the wall from now on, as in a wall's `motion` key; times inside it are simulation times.";
    params = &[
        ParamDoc::required("wall", "-", "\"platen\"", "name of the wall"),
        ParamDoc::required("motion", "-", "{ kind = \"velocity\", velocity = [0, 0, -0.01] }", "{ kind = \"fixed\" | \"velocity\" | \"velocity_table\" | \"position_table\" | \"rotation\" | \"servo\" | \"withdraw\", ... }"),
    ];
    impl StageAction for SetMotion {
        fn check(&self, sim: &Simulation) -> anyhow::Result<()> {
            let i = wall_index(sim, &self.wall)?;
            let rotation = !matches!(sim.walls[i].type_name(), "plane");
            self.motion.validate(sim.walls[i].type_name(), rotation).context("key `motion`")
        }
        fn apply(&self, sim: &mut Simulation, _ctx: &mut ActionContext<'_>) -> anyhow::Result<()> {
            let i = wall_index(sim, &self.wall)?;
            // a new law moves nothing: no neighbour rebuild
            let mut w = sim.wall_dyn_mut(i)?.keep_neighbours();
            let k = kinematics_mut(&mut *w).context("wall kinematics")?;
            set_motion(k, self.motion.clone()).with_context(|| format!("wall `{}`", self.wall))
        }
    }
}

fn default_skin_fraction() -> f64 {
    0.1
}

/// `servo = { wall, target_stress | target_force, gain | (stiffness, time_constant),
/// integral_time?, max_velocity?, skin_fraction?, direction?, area? }`: PI control of the wall
/// to a compressive stress (Pa) or force (N), starting now with a zero integral (see
/// [`ServoConfig`] for the control law and the choice of gain). Instead of a `gain` the servo
/// may be tuned to the bed: `stiffness` names a reading holding the bed's loading stiffness
/// (Pa/m for a stress target, N/m for a force target — e.g. the `_slope` of a `wall_stress`
/// monitor of the loading stage) and `time_constant` (s) the closed-loop time constant τ;
/// then gain = 1/(τ · stiffness), so an error decays as e^(−t/τ). `direction` defaults to the wall's normal (the wall advances into
/// the particles to raise its load) and `area` to the wall's area.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Servo {
    /// Name of the wall.
    pub wall: String,
    /// Target force (N), > 0.
    #[serde(default)]
    pub target_force: Option<f64>,
    /// Target stress (Pa), > 0.
    #[serde(default)]
    pub target_stress: Option<f64>,
    /// Proportional gain (m/s per Pa or per N), > 0 (or `stiffness` and `time_constant`).
    #[serde(default)]
    pub gain: Option<f64>,
    /// Name of the reading holding the bed's loading stiffness (Pa/m or N/m), > 0.
    #[serde(default)]
    pub stiffness: Option<String>,
    /// Closed-loop time constant (s), > 0, with `stiffness`.
    #[serde(default)]
    pub time_constant: Option<f64>,
    /// Never faster than the wall moved when the servo took over (a platen that was driven at
    /// a strain rate keeps that speed as its limit; recorded as the reading
    /// `<wall>_servo_speed_limit`, m/s); default false.
    #[serde(default)]
    pub limit_to_current_speed: bool,
    /// Integral time (s), > 0; absent: proportional only.
    #[serde(default)]
    pub integral_time: Option<f64>,
    /// Largest speed (m/s), > 0; default only the skin limit.
    #[serde(default)]
    pub max_velocity: Option<f64>,
    /// Largest displacement per step as a fraction of the skin, in (0, 1]; default 0.1.
    #[serde(default = "default_skin_fraction")]
    pub skin_fraction: f64,
    /// Direction of advance (normalised); default the wall's normal.
    #[serde(default)]
    pub direction: Option<[f64; 3]>,
    /// Area for `target_stress` (m²); default the wall's area.
    #[serde(default)]
    pub area: Option<f64>,
}

impl Servo {
    /// The proportional gain: `gain`, or 1/(τ k) from the stiffness reading (1 while checking,
    /// before the reading exists: `readings = None`).
    fn gain(&self, readings: Option<&dem_core::stage::Readings>) -> anyhow::Result<f64> {
        match (self.gain, &self.stiffness, self.time_constant) {
            (Some(g), None, None) => Ok(g),
            (None, Some(name), Some(tau)) => {
                if !(tau > 0.0 && tau.is_finite()) {
                    bail!("key `time_constant` = {tau} s; allowed: a finite value > 0");
                }
                let Some(rd) = readings else { return Ok(1.0) };
                let k = *rd.get(name.as_str()).with_context(|| {
                    format!("key `stiffness`: no reading `{name}` has been recorded yet; record it (or a monitor's `_slope`) in an earlier stage")
                })?;
                if !(k > 0.0 && k.is_finite()) {
                    bail!("key `stiffness`: the reading `{name}` is {k}; allowed: a finite stiffness > 0 (did the loading stage load the bed?)");
                }
                Ok(1.0 / (tau * k))
            }
            (None, None, None) => bail!("key `gain` is missing; allowed: `gain`, or `stiffness` with `time_constant`"),
            _ => bail!("keys `gain`, `stiffness`, `time_constant`: give `gain` alone, or `stiffness` with `time_constant`"),
        }
    }

    /// The servo's configuration; `current_speed` is the speed limit of
    /// `limit_to_current_speed` (m/s) when applying.
    fn config(
        &self,
        sim: &Simulation,
        readings: Option<&dem_core::stage::Readings>,
        current_speed: Option<f64>,
    ) -> anyhow::Result<ServoConfig> {
        let probe = WallProbe {
            wall: self.wall.clone(),
            normal: self.direction,
            area: self.area,
        };
        let n = probe.normal(sim).map_err(|e| {
            anyhow::anyhow!(
                "{}",
                format!("{e:#}")
                    .replace("key `normal`", "key `direction`")
                    .replace("normal = ", "direction = ")
            )
        })?;
        let area = match self.target_stress {
            Some(_) => Some(probe.area(sim)?),
            None => self.area,
        };
        let mut max_velocity = self.max_velocity;
        if let Some(v) = current_speed {
            max_velocity = Some(max_velocity.map_or(v, |m| m.min(v)));
        }
        let cfg = ServoConfig {
            direction: [n.x, n.y, n.z],
            target_force: self.target_force,
            target_stress: self.target_stress,
            area,
            gain: self.gain(readings)?,
            integral_time: self.integral_time,
            max_velocity,
            skin_fraction: self.skin_fraction,
            start: sim.time,
        };
        cfg.validate()
            .map_err(|e| anyhow::anyhow!("{}", format!("{e:#}").replace("servo.", "")))?;
        Ok(cfg)
    }
}

dem_core::plugin! {
    /// Descriptor of `servo`.
    pub const SERVO = "servo";
    summary = "PI control of the wall to a compressive stress or force from now on (integral reset); u = gain·(e + ∫e dt/integral_time), clipped to min(max_velocity, skin_fraction·skin/dt).";
    params = &[
        ParamDoc::required("wall", "-", "\"platen\"", "name of the wall"),
        ParamDoc::alternative("target_stress", "Pa", "2e4", "target compressive stress, > 0 (or target_force)"),
        ParamDoc::alternative("target_force", "N", "", "target compressive force, > 0 (or target_stress)"),
        ParamDoc::alternative("gain", "m/s per Pa or N", "1e-6", "proportional gain, > 0 (or stiffness with time_constant)"),
        ParamDoc::optional("stiffness", "-", "none", "name of the reading holding the bed's loading stiffness (Pa/m or N/m, e.g. a wall_stress monitor's `_slope`): gain = 1/(time_constant · stiffness)").with_example("\"k_bed\""),
        ParamDoc::optional("time_constant", "s", "none", "closed-loop time constant, > 0, with stiffness").with_example("0.01"),
        ParamDoc::optional("limit_to_current_speed", "-", "false", "never faster than the wall moved when the servo took over").with_example("true"),
        ParamDoc::optional("integral_time", "s", "none", "integral time, > 0").with_example("0.01"),
        ParamDoc::optional("max_velocity", "m/s", "unlimited", "largest speed, > 0").with_example("0.1"),
        ParamDoc::optional("skin_fraction", "-", "0.1", "largest step as a fraction of the skin, in (0, 1]"),
        ParamDoc::optional("direction", "-", "the wall's normal", "direction of advance").with_example("[0, 0, -1]"),
        ParamDoc::optional("area", "m²", "the wall's area", "area for target_stress, > 0").with_example("1e-4"),
    ];
    impl StageAction for Servo {
        fn check(&self, sim: &Simulation) -> anyhow::Result<()> {
            wall_index(sim, &self.wall)?;
            self.config(sim, None, None).map(|_| ())
        }
        fn apply(&self, sim: &mut Simulation, ctx: &mut ActionContext<'_>) -> anyhow::Result<()> {
            let i = wall_index(sim, &self.wall)?;
            let speed = if self.limit_to_current_speed {
            // the wall's speed now, recorded (`<wall>_servo_speed_limit`, m/s) so that the
            // replay on resume uses it
            let v = crate::drive::measured(sim, ctx, &format!("{}_servo_speed_limit", self.wall), |sim| {
                Ok(kinematics(sim.walls[i].as_ref()).map_or(0.0, |k| k.velocity.norm()))
            })?;
            if v.is_nan() || v <= 0.0 {
                bail!("key `limit_to_current_speed`: wall `{}` is at rest; allowed only for a moving wall", self.wall);
            }
            Some(v)
        } else {
            None
        };
        let cfg = self.config(sim, Some(ctx.readings), speed)?;
            let mut w = sim.wall_dyn_mut(i)?.keep_neighbours();
            let k = kinematics_mut(&mut *w).context("wall kinematics")?;
            set_motion(k, Motion::Servo(cfg))
        }
    }
}

/// `move_wall = { wall, by }` or `move_wall = { wall, along, by_reading, offset? }`: teleports
/// the wall now, without changing its motion law (e.g. lowering a lid onto a sample, or a
/// blade to a depth below a measured bed surface); the neighbour lists are rebuilt before the
/// next force pass.
///
/// The displacement is `by` (m), or `along · (R + offset)` for the reading `R` named
/// `by_reading` (m, recorded by an earlier `record` action or monitor), the unit vector `along`
/// and `offset` (m, default 0): a wall modelled with its reference edge at 0 along `along`
/// lands with that edge at `R + offset` (e.g. a blade's lower edge 3 mm below the recorded bed
/// surface: `along = [0, 0, 1]`, `by_reading = "bed_surface"`, `offset = -0.003`). On resume
/// the replay reads the checkpointed reading, so the wall lands where it did.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct MoveWall {
    /// Name of the wall.
    pub wall: String,
    /// Displacement (m), finite (or `by_reading`).
    #[serde(default)]
    pub by: Option<[f64; 3]>,
    /// Direction of a displacement given by a reading: a unit vector (normalised when read).
    #[serde(default)]
    pub along: Option<[f64; 3]>,
    /// Name of the reading holding the length of the displacement along `along` (m).
    #[serde(default)]
    pub by_reading: Option<String>,
    /// Added to the reading (m), finite; default 0.
    #[serde(default)]
    pub offset: f64,
}

impl MoveWall {
    /// The unit direction of a displacement by a reading.
    fn direction(&self) -> anyhow::Result<Vec3> {
        let a = self
            .along
            .context("key `along` is missing; allowed: a non-zero direction [x, y, z] with `by_reading`")?;
        let v = Vec3::from(a);
        let n = v.norm();
        if !(n > 0.0 && n.is_finite()) {
            bail!("key `along` = {a:?}; allowed: a finite, non-zero direction");
        }
        Ok(v / n)
    }
}

dem_core::plugin! {
    /// Descriptor of `move_wall`.
    pub const MOVE_WALL = "move_wall";
    summary = "Teleports the wall by a displacement now (`by`, or `along` × (reading `by_reading` + `offset`)), keeping its motion law; the neighbour lists are rebuilt.";
    params = &[
        ParamDoc::required("wall", "-", "\"platen\"", "name of the wall"),
        ParamDoc::required("by", "m", "[0, 0, -0.001]", "displacement, finite (or along with by_reading)"),
        ParamDoc::optional("along", "-", "none", "direction of a displacement by a reading, non-zero (normalised)"),
        ParamDoc::optional("by_reading", "-", "none", "name of the reading (m) that gives the displacement along `along`"),
        ParamDoc::optional("offset", "m", "0", "added to the reading, finite"),
    ];
    impl StageAction for MoveWall {
        fn check(&self, sim: &Simulation) -> anyhow::Result<()> {
            wall_index(sim, &self.wall)?;
            match (&self.by, &self.by_reading) {
                (Some(by), None) => {
                    if !by.iter().all(|c| c.is_finite()) {
                        bail!("key `by` = {by:?} m; allowed: three finite numbers");
                    }
                    if self.along.is_some() || self.offset != 0.0 {
                        bail!("keys `along` and `offset` go with `by_reading`, not with `by`");
                    }
                }
                (None, Some(r)) => {
                    if r.is_empty() {
                        bail!("key `by_reading` is empty; allowed: the name of a recorded reading");
                    }
                    self.direction()?;
                    if !self.offset.is_finite() {
                        bail!("key `offset` = {} m; allowed: a finite number", self.offset);
                    }
                }
                (Some(_), Some(_)) => bail!("keys `by` and `by_reading` are both given; allowed: one of them"),
                (None, None) => bail!("key `by` (a displacement) or `by_reading` (a reading, with `along`) is missing"),
            }
            Ok(())
        }
        fn apply(&self, sim: &mut Simulation, ctx: &mut ActionContext<'_>) -> anyhow::Result<()> {
            let i = wall_index(sim, &self.wall)?;
            let by = match (&self.by, &self.by_reading) {
                (Some(by), _) => Vec3::from(*by),
                (None, Some(r)) => {
                    let v = *ctx.readings.get(r.as_str()).with_context(|| {
                        let known: Vec<String> = ctx.readings.keys().map(|k| format!("`{k}`")).collect();
                        format!(
                            "key `by_reading`: no reading `{r}` has been recorded yet (recorded: {}); record it in an earlier stage",
                            if known.is_empty() { "none".to_string() } else { known.join(", ") }
                        )
                    })?;
                    let l = v + self.offset;
                    if !l.is_finite() {
                        bail!("key `by_reading`: reading `{r}` + offset = {l} m; allowed: finite");
                    }
                    self.direction()? * l
                }
                (None, None) => bail!("key `by` (a displacement) or `by_reading` (a reading, with `along`) is missing"),
            };
            let mut w = sim.wall_dyn_mut(i)?;
            let k = kinematics_mut(&mut *w).context("wall kinematics")?;
            k.offset += by;
            Ok(())
        }
    }
}
