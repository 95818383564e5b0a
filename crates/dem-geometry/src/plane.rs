//! Infinite plane wall, optionally translating at a constant velocity.

use dem_core::law::{LawDescriptor, ParamDoc};
use dem_core::wall::{Wall, WallConfig, WallLoad, WallPoint};
use dem_core::Vec3;
use serde::{Deserialize, Serialize};

/// Scenario configuration of `type = "plane"`: the plane through `point` with unit `normal`
/// pointing into the particle side. Particles on the other side are pushed back out.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PlaneConfig {
    /// Material name.
    pub material: String,
    /// A point of the plane (m).
    pub point: [f64; 3],
    /// Normal towards the particles (normalised on build; must be non-zero).
    pub normal: [f64; 3],
    /// Constant velocity of the plane (m/s).
    #[serde(default)]
    pub velocity: [f64; 3],
}

/// Parameters of `plane`.
pub const PARAMS: &[ParamDoc] = &[
    ParamDoc { name: "material", unit: "-", default: "", doc: "material name" },
    ParamDoc { name: "point", unit: "m", default: "", doc: "a point of the plane [x, y, z]" },
    ParamDoc { name: "normal", unit: "-", default: "", doc: "normal pointing towards the particles, non-zero" },
    ParamDoc { name: "velocity", unit: "m/s", default: "[0, 0, 0]", doc: "constant translation velocity" },
];

/// Descriptor of `plane`.
pub const DESCRIPTOR: LawDescriptor = LawDescriptor {
    kind: "wall",
    name: "plane",
    summary: "Infinite plane, fixed or translating at a constant velocity",
    params: PARAMS,
};
dem_core::register_descriptor!(DESCRIPTOR);

#[typetag::serde(name = "plane")]
impl WallConfig for PlaneConfig {
    fn material(&self) -> &str {
        &self.material
    }
    fn build(&self, material: u16) -> anyhow::Result<Box<dyn Wall>> {
        Ok(Box::new(PlaneWall::new(
            Vec3::from(self.point),
            Vec3::from(self.normal),
            Vec3::from(self.velocity),
            material,
        )?))
    }
}

/// Runtime plane wall.
#[derive(Clone, Debug)]
pub struct PlaneWall {
    /// Current point of the plane (m).
    pub point: Vec3,
    /// Unit normal towards the particles.
    pub normal: Vec3,
    /// Velocity (m/s).
    pub velocity: Vec3,
    /// Material index.
    pub material: u16,
}

impl PlaneWall {
    /// A plane through `point` with normal `normal` (any length > 0).
    pub fn new(point: Vec3, normal: Vec3, velocity: Vec3, material: u16) -> anyhow::Result<Self> {
        let l = normal.norm();
        if !(l > 0.0 && l.is_finite()) {
            anyhow::bail!("plane: `normal` = {normal:?} must be a non-zero finite vector");
        }
        if !point.iter().chain(velocity.iter()).all(|c| c.is_finite()) {
            anyhow::bail!("plane: `point` and `velocity` must be finite");
        }
        Ok(Self { point, normal: normal / l, velocity, material })
    }
}

impl Wall for PlaneWall {
    fn type_name(&self) -> &str {
        "plane"
    }
    fn material(&self) -> u16 {
        self.material
    }
    #[inline]
    fn query(&self, x: &Vec3) -> WallPoint {
        WallPoint {
            distance: (x - self.point).dot(&self.normal),
            normal: self.normal,
            velocity: self.velocity,
        }
    }
    fn reference_point(&self) -> Vec3 {
        self.point
    }
    fn advance(&mut self, _time: f64, dt: f64, _load: &WallLoad) -> f64 {
        self.point += self.velocity * dt;
        self.velocity.norm() * dt
    }
    fn state(&self) -> Vec<f64> {
        self.point.iter().copied().collect()
    }
    fn set_state(&mut self, s: &[f64]) -> anyhow::Result<()> {
        if s.len() != 3 {
            anyhow::bail!("plane: checkpoint state has {} values, expected 3", s.len());
        }
        self.point = Vec3::new(s[0], s[1], s[2]);
        Ok(())
    }
    fn mesh(&self, lo: &Vec3, hi: &Vec3) -> (Vec<Vec3>, Vec<[u32; 3]>) {
        let n = self.normal;
        let a = if n.x.abs() < 0.9 { Vec3::x() } else { Vec3::y() };
        let u = (a - n * a.dot(&n)).normalize();
        let v = n.cross(&u);
        let c = (lo + hi) * 0.5;
        let c = c - n * (c - self.point).dot(&n);
        let h = (hi - lo).norm() * 0.5;
        let pts = vec![c + (u + v) * h, c + (v - u) * h, c - (u + v) * h, c + (u - v) * h];
        (pts, vec![[0, 1, 2], [0, 2, 3]])
    }
}
