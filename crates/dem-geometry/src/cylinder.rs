//! Finite open cylinder (`type = "cylinder"`): the lateral surface of radius `radius` from the
//! base centre `centre` along `axis` for `length`, touched from inside (a die) or from outside
//! (a pin). Closed-form nearest point: on the lateral surface while the particle's axial
//! coordinate lies within the cylinder, otherwise on the nearer rim circle, so the force is
//! continuous when a particle passes the end of the die (the die slides past a sample).

use crate::motion::{Kinematics, Motion};
use dem_core::law::ParamDoc;
use dem_core::wall::{Wall, WallPoint};
use dem_core::Vec3;
use serde::{Deserialize, Serialize};

/// Which side of the lateral surface the particles are on.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum CylinderSide {
    /// Particles inside (a die or container). A centre beyond the radius counts as penetrated
    /// (negative distance) and is pushed back in.
    #[default]
    Inside,
    /// Particles outside. A centre within the radius counts as penetrated and is pushed out.
    Outside,
}

/// Scenario configuration of `type = "cylinder"`.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct CylinderConfig {
    /// Material name.
    pub material: String,
    /// Name by which stage conditions and actions refer to this wall (optional, unique).
    #[serde(default)]
    pub name: Option<String>,
    /// Centre of the base circle (m).
    pub centre: [f64; 3],
    /// Axis direction from the base towards the other end (normalised; non-zero).
    pub axis: [f64; 3],
    /// Radius (m), > 0.
    pub radius: f64,
    /// Length along the axis (m), > 0.
    pub length: f64,
    /// `inside` (default) or `outside`.
    #[serde(default)]
    pub side: CylinderSide,
    /// Motion (default fixed).
    #[serde(default)]
    pub motion: Motion,
    /// Time (s) from which the cylinder takes no part in contacts.
    #[serde(default)]
    pub remove_at: Option<f64>,
}

dem_core::plugin! {
    /// Descriptor of `cylinder`.
    pub const DESCRIPTOR = "cylinder";
    summary = "Finite open cylinder (die or pin), contact from inside or outside, rim edges included; any motion";
    params = &[
        ParamDoc::required("material", "-", "\"steel\"", "material name"),
        ParamDoc::optional("name", "-", "none", "name by which stage conditions and actions refer to the wall, unique").with_example("\"platen\""),
        ParamDoc::required("centre", "m", "[0, 0, 0]", "centre of the base circle"),
        ParamDoc::required("axis", "-", "[0, 0, 1]", "axis direction, non-zero"),
        ParamDoc::required("radius", "m", "0.005", "radius > 0"),
        ParamDoc::required("length", "m", "0.02", "length along the axis > 0"),
        ParamDoc::optional("side", "-", "\"inside\"", "inside | outside: where the particles are"),
        ParamDoc::optional("motion", "-", "{ kind = \"fixed\" }", "fixed | velocity | velocity_table | position_table | rotation | servo | withdraw"),
        ParamDoc::optional("remove_at", "s", "none", "time from which the wall is inactive"),
    ];
    impl WallConfig for CylinderConfig {
        fn material(&self) -> &str {
            &self.material
        }
        fn name(&self) -> Option<&str> {
            self.name.as_deref()
        }
        fn build(&self, material: u16) -> anyhow::Result<Box<dyn Wall>> {
            let w = CylinderWall::new(
                Vec3::from(self.centre),
                Vec3::from(self.axis),
                self.radius,
                self.length,
                self.side,
                material,
            )?;
            Ok(Box::new(w.with_motion(self.motion.clone(), self.remove_at)?))
        }
    }
}

/// Runtime cylinder wall.
#[derive(Clone, Debug)]
pub struct CylinderWall {
    /// Base centre at time 0 (m).
    pub centre: Vec3,
    /// Unit axis at time 0.
    pub axis: Vec3,
    /// Radius (m).
    pub radius: f64,
    /// Length (m).
    pub length: f64,
    /// Contact side.
    pub side: CylinderSide,
    /// Material index.
    pub material: u16,
    /// Pose and motion (reference point: the middle of the axis).
    pub kin: Kinematics,
    perp: Vec3,
}

impl CylinderWall {
    /// A fixed cylinder; see [`CylinderConfig`] for the parameters.
    pub fn new(centre: Vec3, axis: Vec3, radius: f64, length: f64, side: CylinderSide, material: u16) -> anyhow::Result<Self> {
        if !centre.iter().all(|c| c.is_finite()) {
            anyhow::bail!("cylinder: `centre` = {centre:?}; allowed: finite numbers");
        }
        let l = axis.norm();
        if !(l > 0.0 && l.is_finite()) {
            anyhow::bail!("cylinder: `axis` = {axis:?}; allowed: a non-zero finite vector");
        }
        if !(radius > 0.0 && radius.is_finite()) {
            anyhow::bail!("cylinder: `radius` = {radius} m; allowed: a finite value > 0");
        }
        if !(length > 0.0 && length.is_finite()) {
            anyhow::bail!("cylinder: `length` = {length} m; allowed: a finite value > 0");
        }
        let a = axis / l;
        let mid = centre + a * (0.5 * length);
        let extent = radius.hypot(0.5 * length);
        Ok(Self {
            centre,
            axis: a,
            radius,
            length,
            side,
            material,
            kin: Kinematics::new(Motion::Fixed, mid, extent, None),
            perp: crate::basis(&a).0,
        })
    }

    /// Replaces the motion and sets an optional removal time (s).
    pub fn with_motion(mut self, motion: Motion, remove_at: Option<f64>) -> anyhow::Result<Self> {
        motion.validate("cylinder", true)?;
        Kinematics::validate_remove_at("cylinder", remove_at)?;
        self.kin = Kinematics::new(motion, self.kin.centre, self.kin.extent, remove_at);
        Ok(self)
    }

    /// Current base centre (m).
    pub fn current_centre(&self) -> Vec3 {
        self.kin.to_world(&self.centre)
    }

    /// Nearest point in the body frame: (signed distance, unit normal towards `xb`).
    #[inline]
    fn nearest_body(&self, xb: &Vec3) -> (f64, Vec3) {
        let d = xb - self.centre;
        let z = d.dot(&self.axis);
        let radial = d - self.axis * z;
        let rho = radial.norm();
        let rhat = if rho > 0.0 { radial / rho } else { self.perp };
        if (0.0..=self.length).contains(&z) {
            return match self.side {
                CylinderSide::Inside => (self.radius - rho, -rhat),
                CylinderSide::Outside => (rho - self.radius, rhat),
            };
        }
        let q = self.centre + self.axis * z.clamp(0.0, self.length) + rhat * self.radius;
        let dv = xb - q;
        let dist = dv.norm();
        if dist > 0.0 {
            (dist, dv / dist)
        } else {
            (0.0, self.axis * z.signum())
        }
    }
}

impl Wall for CylinderWall {
    crate::motion::delegate_kinematics!();
    fn type_name(&self) -> &str {
        DESCRIPTOR.name
    }
    fn material(&self) -> u16 {
        self.material
    }
    #[inline]
    fn query(&self, x: &Vec3) -> WallPoint {
        self.kin.query_with(x, |xb| self.nearest_body(xb))
    }
    fn reference_point(&self) -> Vec3 {
        self.kin.reference_point()
    }
    fn mesh(&self, _lo: &Vec3, _hi: &Vec3) -> (Vec<Vec3>, Vec<[u32; 3]>) {
        let m = 48u32;
        let u = self.perp;
        let v = self.axis.cross(&u);
        let mut pts = Vec::with_capacity(2 * m as usize);
        for k in 0..m {
            let a = std::f64::consts::TAU * k as f64 / m as f64;
            let r = (u * a.cos() + v * a.sin()) * self.radius;
            pts.push(self.kin.to_world(&(self.centre + r)));
            pts.push(self.kin.to_world(&(self.centre + r + self.axis * self.length)));
        }
        let mut tris = Vec::with_capacity(2 * m as usize);
        for k in 0..m {
            let (a, b) = (2 * k, 2 * ((k + 1) % m));
            tris.push([a, b, a + 1]);
            tris.push([b, b + 1, a + 1]);
        }
        (pts, tris)
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn inside_outside_and_rim() {
        let c = CylinderWall::new(Vec3::zeros(), Vec3::z(), 1.0, 2.0, CylinderSide::Inside, 0).unwrap();
        let q = c.query(&Vec3::new(0.3, 0.4, 1.0));
        assert!((q.distance - 0.5).abs() < 1e-15 && (q.normal + Vec3::new(0.6, 0.8, 0.0)).norm() < 1e-15);
        // above the top rim, inside the radius: distance to the rim circle
        let q = c.query(&Vec3::new(0.6, 0.0, 2.3));
        assert!((q.distance - 0.5).abs() < 1e-15, "{}", q.distance);
        assert!((q.normal - Vec3::new(-0.8, 0.0, 0.6)).norm() < 1e-15);
        // continuity at the rim plane
        for x in [Vec3::new(0.9, 0.1, 2.0), Vec3::new(0.2, -0.95, 0.0)] {
            let e = Vec3::z() * 1e-12;
            let (a, b) = (c.query(&(x - e)), c.query(&(x + e)));
            assert!((a.distance - b.distance).abs() < 1e-11 && (a.normal - b.normal).norm() < 1e-9);
        }
        let o = CylinderWall::new(Vec3::zeros(), Vec3::z(), 1.0, 2.0, CylinderSide::Outside, 0).unwrap();
        let q = o.query(&Vec3::new(0.0, 1.5, 0.5));
        assert!((q.distance - 0.5).abs() < 1e-15 && (q.normal - Vec3::y()).norm() < 1e-15);
        let q = o.query(&Vec3::new(0.0, 1.3, -0.4));
        assert!((q.distance - 0.5).abs() < 1e-15);
    }

    #[test]
    fn withdrawn_die_moves_down() {
        let c = CylinderWall::new(Vec3::zeros(), Vec3::z(), 1.0, 2.0, CylinderSide::Inside, 0)
            .unwrap()
            .with_motion(
                Motion::Withdraw {
                    start: 1.0,
                    velocity: [0.0, 0.0, -1.0],
                    stop: None,
                },
                None,
            )
            .unwrap();
        let mut c = c;
        let mut t = 0.0;
        for _ in 0..24 {
            c.advance(t, 0.125, &dem_core::wall::WallLoad::default());
            t += 0.125;
        }
        assert!((c.current_centre().z + 2.0).abs() < 1e-12, "{}", c.current_centre().z);
        // the sample at z = 0.5 is now above the die: only the rim at z = 0 is near
        let q = c.query(&Vec3::new(0.0, 0.0, 0.5));
        assert!((q.distance - 1.25f64.sqrt()).abs() < 1e-12);
        assert!((q.velocity + Vec3::z()).norm() < 1e-15);
        let e = CylinderWall::new(Vec3::zeros(), Vec3::z(), -1.0, 2.0, CylinderSide::Inside, 0).unwrap_err();
        assert!(format!("{e}").contains("radius"));
    }
}
