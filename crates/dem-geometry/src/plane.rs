//! Infinite plane wall with any translational [`Motion`] (rotation is refused: an infinite
//! plane has no bounded surface speed).

use crate::motion::{Kinematics, Motion};
use dem_core::law::ParamDoc;
use dem_core::wall::{Wall, WallPoint};
use dem_core::Vec3;
use serde::{Deserialize, Serialize};

/// Scenario configuration of `type = "plane"`: the plane through `point` with unit `normal`
/// pointing into the particle side. Particles on the other side are pushed back out (the plane
/// is a half-space: the signed distance is negative behind it).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PlaneConfig {
    /// Material name.
    pub material: String,
    /// Name by which stage conditions and actions refer to this wall (optional, unique).
    #[serde(default)]
    pub name: Option<String>,
    /// A point of the plane (m).
    pub point: [f64; 3],
    /// Normal towards the particles (normalised on build; must be non-zero).
    pub normal: [f64; 3],
    /// Constant velocity of the plane (m/s); shorthand for `motion = { kind = "velocity" }`,
    /// must stay zero when `motion` is given.
    #[serde(default)]
    pub velocity: [f64; 3],
    /// Motion (default fixed); rotation is not allowed.
    #[serde(default)]
    pub motion: Motion,
    /// Time (s) from which the plane takes no part in contacts.
    #[serde(default)]
    pub remove_at: Option<f64>,
}

dem_core::plugin! {
    /// Descriptor of `plane`.
    pub const DESCRIPTOR = "plane";
    summary = "Infinite plane (half-space), fixed, translating, table-driven, servo-controlled or withdrawn";
    params = &[
        ParamDoc::required("material", "-", "\"steel\"", "material name"),
        ParamDoc::optional("name", "-", "none", "name by which stage conditions and actions refer to the wall, unique").with_example("\"platen\""),
        ParamDoc::required("point", "m", "[0, 0, 0]", "a point of the plane [x, y, z]"),
        ParamDoc::required("normal", "-", "[0, 0, 1]", "normal pointing towards the particles, non-zero"),
        ParamDoc::optional("velocity", "m/s", "[0, 0, 0]", "constant translation velocity (shorthand; zero when `motion` is given)"),
        ParamDoc::optional("motion", "-", "{ kind = \"fixed\" }", "fixed | velocity | velocity_table | position_table | servo | withdraw (no rotation)"),
        ParamDoc::optional("remove_at", "s", "none", "time from which the wall is inactive"),
    ];
    impl WallConfig for PlaneConfig {
        fn material(&self) -> &str {
            &self.material
        }
        fn name(&self) -> Option<&str> {
            self.name.as_deref()
        }
        fn build(&self, material: u16) -> anyhow::Result<Box<dyn Wall>> {
            let v = Vec3::from(self.velocity);
            if v != Vec3::zeros() && self.motion != Motion::Fixed {
                anyhow::bail!(
                    "plane: `velocity` = {:?} and `motion` are both given; allowed: one of them",
                    self.velocity
                );
            }
            let mut w = PlaneWall::new(Vec3::from(self.point), Vec3::from(self.normal), v, material)?;
            if self.motion != Motion::Fixed || self.remove_at.is_some() {
                let m = if self.motion == Motion::Fixed && v != Vec3::zeros() {
                    Motion::Velocity { velocity: self.velocity }
                } else {
                    self.motion.clone()
                };
                w = w.with_motion(m, self.remove_at)?;
            }
            Ok(Box::new(w))
        }
    }
}

/// Runtime plane wall.
#[derive(Clone, Debug)]
pub struct PlaneWall {
    /// Point of the plane at time 0 (m).
    pub point0: Vec3,
    /// Unit normal towards the particles.
    pub normal: Vec3,
    /// Material index.
    pub material: u16,
    /// Pose and motion.
    pub kin: Kinematics,
}

impl PlaneWall {
    /// A plane through `point` (m) with normal `normal` (any length > 0) moving at the constant
    /// velocity `velocity` (m/s).
    pub fn new(point: Vec3, normal: Vec3, velocity: Vec3, material: u16) -> anyhow::Result<Self> {
        let l = normal.norm();
        if !(l > 0.0 && l.is_finite()) {
            anyhow::bail!("plane: `normal` = {normal:?} must be a non-zero finite vector");
        }
        if !point.iter().chain(velocity.iter()).all(|c| c.is_finite()) {
            anyhow::bail!("plane: `point` and `velocity` must be finite");
        }
        let motion = if velocity == Vec3::zeros() {
            Motion::Fixed
        } else {
            Motion::Velocity { velocity: velocity.into() }
        };
        Ok(Self {
            point0: point,
            normal: normal / l,
            material,
            kin: Kinematics::new(motion, point, 0.0, None),
        })
    }

    /// Replaces the motion (no rotation) and sets an optional removal time (s).
    pub fn with_motion(mut self, motion: Motion, remove_at: Option<f64>) -> anyhow::Result<Self> {
        motion.validate("plane", false)?;
        Kinematics::validate_remove_at("plane", remove_at)?;
        self.kin = Kinematics::new(motion, self.point0, 0.0, remove_at);
        Ok(self)
    }

    /// Current point of the plane (m).
    pub fn point(&self) -> Vec3 {
        self.point0 + self.kin.offset
    }

    /// Current velocity (m/s).
    pub fn velocity(&self) -> Vec3 {
        self.kin.velocity
    }
}

impl Wall for PlaneWall {
    crate::motion::delegate_kinematics!();
    fn type_name(&self) -> &str {
        DESCRIPTOR.name
    }
    fn normal(&self) -> Option<Vec3> {
        Some(self.normal)
    }
    fn material(&self) -> u16 {
        self.material
    }
    #[inline]
    fn query(&self, x: &Vec3) -> WallPoint {
        WallPoint {
            distance: (x - self.point()).dot(&self.normal),
            normal: self.normal,
            velocity: self.kin.velocity,
        }
    }
    fn reference_point(&self) -> Vec3 {
        self.point()
    }
    fn mesh(&self, lo: &Vec3, hi: &Vec3) -> (Vec<Vec3>, Vec<[u32; 3]>) {
        let n = self.normal;
        let (u, v) = crate::basis(&n);
        let c = (lo + hi) * 0.5;
        let c = c - n * (c - self.point()).dot(&n);
        let h = (hi - lo).norm() * 0.5;
        let pts = vec![c + (u + v) * h, c + (v - u) * h, c - (u + v) * h, c + (u - v) * h];
        (pts, vec![[0, 1, 2], [0, 2, 3]])
    }
}
