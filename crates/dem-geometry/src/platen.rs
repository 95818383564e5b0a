//! Finite platens: a disc (`type = "disc"`) and a rectangle (`type = "rectangle"`), thin
//! two-sided plates with rounded-off rims: the nearest point is on the face when the particle
//! centre projects inside the outline, otherwise on the rim (edge or corner), so the force is
//! continuous when a particle slides over the rim.

use crate::motion::{Kinematics, Motion};
use dem_core::law::ParamDoc;
use dem_core::wall::{Wall, WallLoad, WallPoint};
use dem_core::Vec3;
use serde::{Deserialize, Serialize};

/// Outline of a platen in its plane.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PlatenShape {
    /// Disc of radius (m).
    Disc {
        /// Radius (m).
        radius: f64,
    },
    /// Rectangle with half side lengths along the in-plane axes u and v (m).
    Rect {
        /// Half length along u (m).
        half_u: f64,
        /// Half length along v (m).
        half_v: f64,
    },
}

/// Scenario configuration of `type = "disc"`: a disc platen of `radius` centred at `centre`
/// with `normal` towards the particles (the side used for [`PlatenWall::normal_stress`]).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct DiscConfig {
    /// Material name.
    pub material: String,
    /// Name by which stage conditions and actions refer to this wall (optional, unique).
    #[serde(default)]
    pub name: Option<String>,
    /// Centre (m).
    pub centre: [f64; 3],
    /// Normal towards the particles (normalised; non-zero).
    pub normal: [f64; 3],
    /// Radius (m), > 0.
    pub radius: f64,
    /// Motion (default fixed).
    #[serde(default)]
    pub motion: Motion,
    /// Time (s) from which the platen takes no part in contacts.
    #[serde(default)]
    pub remove_at: Option<f64>,
}

/// Scenario configuration of `type = "rectangle"`: a rectangular platen centred at `centre`
/// with sides `size[0]` along `u_axis` (projected into the plane) and `size[1]` along
/// `normal × u_axis`.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RectangleConfig {
    /// Material name.
    pub material: String,
    /// Name by which stage conditions and actions refer to this wall (optional, unique).
    #[serde(default)]
    pub name: Option<String>,
    /// Centre (m).
    pub centre: [f64; 3],
    /// Normal towards the particles (normalised; non-zero).
    pub normal: [f64; 3],
    /// Direction of the first side (not parallel to `normal`).
    pub u_axis: [f64; 3],
    /// Side lengths along u and v (m), > 0.
    pub size: [f64; 2],
    /// Motion (default fixed).
    #[serde(default)]
    pub motion: Motion,
    /// Time (s) from which the platen takes no part in contacts.
    #[serde(default)]
    pub remove_at: Option<f64>,
}

const MOTION_DOC: &str = "fixed | velocity | velocity_table | position_table | rotation | servo | withdraw";

dem_core::plugin! {
    /// Descriptor of `disc`.
    pub const DISC_DESCRIPTOR = "disc";
    summary = "Finite disc platen (thin, two-sided, rim contact), with any motion incl. servo control";
    params = &[
        ParamDoc::required("material", "-", "\"steel\"", "material name"),
        ParamDoc::optional("name", "-", "none", "name by which stage conditions and actions refer to the wall, unique").with_example("\"platen\""),
        ParamDoc::required("centre", "m", "[0, 0, 0.01]", "centre of the disc"),
        ParamDoc::required("normal", "-", "[0, 0, -1]", "normal towards the particles, non-zero"),
        ParamDoc::required("radius", "m", "0.005", "radius > 0"),
        ParamDoc::optional("motion", "-", "{ kind = \"fixed\" }", MOTION_DOC),
        ParamDoc::optional("remove_at", "s", "none", "time from which the wall is inactive"),
    ];
    impl WallConfig for DiscConfig {
        fn material(&self) -> &str {
            &self.material
        }
        fn name(&self) -> Option<&str> {
            self.name.as_deref()
        }
        fn build(&self, material: u16) -> anyhow::Result<Box<dyn Wall>> {
            let w = PlatenWall::disc(Vec3::from(self.centre), Vec3::from(self.normal), self.radius, material)?;
            Ok(Box::new(w.with_motion(self.motion.clone(), self.remove_at)?))
        }
    }
}

dem_core::plugin! {
    /// Descriptor of `rectangle`.
    pub const RECT_DESCRIPTOR = "rectangle";
    summary = "Finite rectangular platen (thin, two-sided, edge and corner contact), with any motion incl. servo control";
    params = &[
        ParamDoc::required("material", "-", "\"steel\"", "material name"),
        ParamDoc::optional("name", "-", "none", "name by which stage conditions and actions refer to the wall, unique").with_example("\"platen\""),
        ParamDoc::required("centre", "m", "[0, 0, 0.01]", "centre of the rectangle"),
        ParamDoc::required("normal", "-", "[0, 0, -1]", "normal towards the particles, non-zero"),
        ParamDoc::required("u_axis", "-", "[1, 0, 0]", "direction of the first side, not parallel to the normal"),
        ParamDoc::required("size", "m", "[0.01, 0.01]", "side lengths [along u, along normal × u], > 0"),
        ParamDoc::optional("motion", "-", "{ kind = \"fixed\" }", MOTION_DOC),
        ParamDoc::optional("remove_at", "s", "none", "time from which the wall is inactive"),
    ];
    impl WallConfig for RectangleConfig {
        fn material(&self) -> &str {
            &self.material
        }
        fn name(&self) -> Option<&str> {
            self.name.as_deref()
        }
        fn build(&self, material: u16) -> anyhow::Result<Box<dyn Wall>> {
            let w = PlatenWall::rectangle(
                Vec3::from(self.centre),
                Vec3::from(self.normal),
                Vec3::from(self.u_axis),
                self.size,
                material,
            )?;
            Ok(Box::new(w.with_motion(self.motion.clone(), self.remove_at)?))
        }
    }
}

/// Runtime disc or rectangular platen.
#[derive(Clone, Debug)]
pub struct PlatenWall {
    /// Outline.
    pub shape: PlatenShape,
    /// Centre at time 0 (m).
    pub centre: Vec3,
    /// Unit normal at time 0, towards the particles.
    pub normal: Vec3,
    /// First in-plane axis at time 0.
    pub u: Vec3,
    /// Second in-plane axis `normal × u` at time 0.
    pub v: Vec3,
    /// Material index.
    pub material: u16,
    /// Pose and motion.
    pub kin: Kinematics,
}

fn check_vec(key: &str, v: &Vec3) -> anyhow::Result<()> {
    if !v.iter().all(|c| c.is_finite()) {
        anyhow::bail!("`{key}` = {v:?}; allowed: finite numbers");
    }
    Ok(())
}

impl PlatenWall {
    /// A fixed disc of `radius` (m) at `centre` (m) with `normal` towards the particles.
    pub fn disc(centre: Vec3, normal: Vec3, radius: f64, material: u16) -> anyhow::Result<Self> {
        if !(radius > 0.0 && radius.is_finite()) {
            anyhow::bail!("disc: `radius` = {radius} m; allowed: a finite value > 0");
        }
        Self::make("disc", PlatenShape::Disc { radius }, centre, normal, None, material)
    }

    /// A fixed rectangle with side lengths `size` (m) along `u_axis` and `normal × u_axis`.
    pub fn rectangle(centre: Vec3, normal: Vec3, u_axis: Vec3, size: [f64; 2], material: u16) -> anyhow::Result<Self> {
        if !size.iter().all(|s| *s > 0.0 && s.is_finite()) {
            anyhow::bail!("rectangle: `size` = {size:?} m; allowed: two finite values > 0");
        }
        Self::make(
            "rectangle",
            PlatenShape::Rect {
                half_u: 0.5 * size[0],
                half_v: 0.5 * size[1],
            },
            centre,
            normal,
            Some(u_axis),
            material,
        )
    }

    fn make(name: &str, shape: PlatenShape, centre: Vec3, normal: Vec3, u_axis: Option<Vec3>, material: u16) -> anyhow::Result<Self> {
        check_vec(&format!("{name}.centre"), &centre)?;
        check_vec(&format!("{name}.normal"), &normal)?;
        let l = normal.norm();
        if !(l > 0.0) {
            anyhow::bail!("{name}: `normal` = {normal:?}; allowed: a non-zero vector");
        }
        let n = normal / l;
        let (u, v) = match u_axis {
            Some(a) => {
                check_vec(&format!("{name}.u_axis"), &a)?;
                let up = a - n * a.dot(&n);
                if !(up.norm() > 1e-9 * a.norm().max(1e-300)) || a.norm() == 0.0 {
                    anyhow::bail!("{name}: `u_axis` = {a:?}; allowed: a non-zero vector not parallel to `normal`");
                }
                let u = up.normalize();
                (u, n.cross(&u))
            }
            None => crate::basis(&n),
        };
        let extent = match shape {
            PlatenShape::Disc { radius } => radius,
            PlatenShape::Rect { half_u, half_v } => half_u.hypot(half_v),
        };
        Ok(Self {
            shape,
            centre,
            normal: n,
            u,
            v,
            material,
            kin: Kinematics::new(Motion::Fixed, centre, extent, None),
        })
    }

    /// Replaces the motion and sets an optional removal time (s).
    pub fn with_motion(mut self, motion: Motion, remove_at: Option<f64>) -> anyhow::Result<Self> {
        let name = self.type_name().to_string();
        motion.validate(&name, true)?;
        Kinematics::validate_remove_at(&name, remove_at)?;
        self.kin = Kinematics::new(motion, self.centre, self.kin.extent, remove_at);
        Ok(self)
    }

    /// Area of the face (m²).
    pub fn area(&self) -> f64 {
        match self.shape {
            PlatenShape::Disc { radius } => std::f64::consts::PI * radius * radius,
            PlatenShape::Rect { half_u, half_v } => 4.0 * half_u * half_v,
        }
    }

    /// Current unit normal towards the particles (world frame).
    pub fn current_normal(&self) -> Vec3 {
        self.kin.dir_to_world(&self.normal)
    }

    /// Current centre (m).
    pub fn current_centre(&self) -> Vec3 {
        self.kin.to_world(&self.centre)
    }

    /// Compressive normal stress (Pa, positive when the particles push against the face) of
    /// a load on this platen over its own face area: `−load.force · normal / area`.
    pub fn normal_stress(&self, load: &WallLoad) -> f64 {
        crate::load::normal_stress(load, &self.current_normal(), self.area())
    }

    /// Nearest point in the body frame: (distance ≥ 0, unit normal towards `xb`).
    #[inline]
    fn nearest_body(&self, xb: &Vec3) -> (f64, Vec3) {
        let d = xb - self.centre;
        let h = d.dot(&self.normal);
        let (s, t) = (d.dot(&self.u), d.dot(&self.v));
        let (s2, t2, inside) = match self.shape {
            PlatenShape::Disc { radius } => {
                let rho = s.hypot(t);
                if rho <= radius {
                    (s, t, true)
                } else {
                    (s * radius / rho, t * radius / rho, false)
                }
            }
            PlatenShape::Rect { half_u, half_v } => {
                let (s2, t2) = (s.clamp(-half_u, half_u), t.clamp(-half_v, half_v));
                (s2, t2, s2 == s && t2 == t)
            }
        };
        if inside {
            return (h.abs(), if h >= 0.0 { self.normal } else { -self.normal });
        }
        let q = self.centre + self.u * s2 + self.v * t2;
        let dv = xb - q;
        let dist = dv.norm();
        if dist > 0.0 {
            (dist, dv / dist)
        } else {
            (0.0, self.normal)
        }
    }
}

impl Wall for PlatenWall {
    crate::motion::delegate_kinematics!();
    fn normal(&self) -> Option<Vec3> {
        Some(self.current_normal())
    }
    fn area(&self) -> Option<f64> {
        Some(PlatenWall::area(self))
    }
    fn type_name(&self) -> &str {
        match self.shape {
            PlatenShape::Disc { .. } => DISC_DESCRIPTOR.name,
            PlatenShape::Rect { .. } => RECT_DESCRIPTOR.name,
        }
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
        let c = self.centre;
        let body: Vec<Vec3> = match self.shape {
            PlatenShape::Disc { radius } => {
                let m = 48;
                std::iter::once(c)
                    .chain((0..m).map(|k| {
                        let a = std::f64::consts::TAU * k as f64 / m as f64;
                        c + (self.u * a.cos() + self.v * a.sin()) * radius
                    }))
                    .collect()
            }
            PlatenShape::Rect { half_u, half_v } => vec![
                c,
                c + self.u * half_u + self.v * half_v,
                c - self.u * half_u + self.v * half_v,
                c - self.u * half_u - self.v * half_v,
                c + self.u * half_u - self.v * half_v,
            ],
        };
        let m = body.len() as u32 - 1;
        let tris = (0..m).map(|k| [0, 1 + k, 1 + (k + 1) % m]).collect();
        (body.iter().map(|p| self.kin.to_world(p)).collect(), tris)
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn disc_face_and_rim() {
        let d = PlatenWall::disc(Vec3::new(0.0, 0.0, 1.0), Vec3::new(0.0, 0.0, -2.0), 0.5, 0).unwrap();
        let q = d.query(&Vec3::new(0.1, 0.2, 0.9));
        assert!((q.distance - 0.1).abs() < 1e-15 && (q.normal - Vec3::new(0.0, 0.0, -1.0)).norm() < 1e-15);
        // beyond the rim: distance to the rim circle
        let q = d.query(&Vec3::new(0.8, 0.0, 0.6));
        assert!((q.distance - 0.5).abs() < 1e-15, "{}", q.distance);
        assert!((q.normal - Vec3::new(0.6, 0.0, -0.8)).norm() < 1e-15);
        // continuity across the rim
        let a = d.query(&Vec3::new(0.5 - 1e-12, 0.0, 0.99));
        let b = d.query(&Vec3::new(0.5 + 1e-12, 0.0, 0.99));
        assert!((a.distance - b.distance).abs() < 1e-11 && (a.normal - b.normal).norm() < 1e-9);
        assert!((d.area() - std::f64::consts::PI * 0.25).abs() < 1e-15);
    }

    #[test]
    fn rectangle_corner_and_motion() {
        let r = PlatenWall::rectangle(Vec3::zeros(), Vec3::z(), Vec3::x(), [2.0, 1.0], 0)
            .unwrap()
            .with_motion(Motion::Velocity { velocity: [0.0, 0.0, 1.0] }, None)
            .unwrap();
        let q = r.query(&Vec3::new(2.0, 1.5, 1.0));
        assert!((q.distance - 3f64.sqrt()).abs() < 1e-15);
        assert!((q.velocity - Vec3::z()).norm() < 1e-15);
        let mut r = r;
        r.advance(0.0, 0.5, &WallLoad::default());
        let q = r.query(&Vec3::new(0.3, 0.2, 1.0));
        assert!((q.distance - 0.5).abs() < 1e-15);
        let e = PlatenWall::rectangle(Vec3::zeros(), Vec3::z(), Vec3::z(), [1.0, 1.0], 0).unwrap_err();
        assert!(format!("{e}").contains("u_axis"));
    }

    #[test]
    fn rotating_rectangle_surface_velocity() {
        let r = PlatenWall::rectangle(Vec3::zeros(), Vec3::z(), Vec3::x(), [2.0, 2.0], 0)
            .unwrap()
            .with_motion(
                Motion::Rotation {
                    axis: [0.0, 0.0, 1.0],
                    angular_velocity: 2.0,
                    centre: [0.0; 3],
                },
                None,
            )
            .unwrap();
        let q = r.query(&Vec3::new(0.5, 0.0, 0.1));
        assert!((q.velocity - Vec3::new(0.0, 1.0, 0.0)).norm() < 1e-14);
    }
}
