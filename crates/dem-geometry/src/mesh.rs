//! Triangle-mesh walls read from STL (binary or ASCII, through `stl_io`), `type = "mesh"`.
//!
//! The query returns the single nearest point of the whole surface: a bounding-volume
//! hierarchy over the triangles is searched branch-and-bound, and on each candidate triangle the
//! closest point is classified as face, edge or vertex (Ericson, *Real-Time Collision
//! Detection*, §5.1.5). A face point uses the face normal and the plane distance; an edge or
//! vertex point uses the direction from that point to the particle centre. Because only one
//! point is returned per wall, a particle near a shared edge or vertex gets exactly one
//! contact (no double counting), and the force is continuous as it rolls across: on a flat
//! mesh it equals the analytic plane force.
//!
//! Triangles are two-sided thin shells: the distance is never negative.
//!
//! A relative `file` is resolved by the scenario loader (`dem-io`) against the scenario file's
//! folder; [`read_stl`] itself takes the path as given (relative to the current directory).
//! Files that are not STL, a binary STL shorter than its header's triangle count, a mesh with no
//! triangles and non-finite vertices are refused with the file named.
//!
//! **Limitation:** a particle that touches two non-coplanar faces at once in a *concave*
//! corner (for example the floor and a side of a box made as one mesh) gets one contact, with
//! the nearer face only. Build such containers from separate walls (one mesh or plane per
//! face) so that each face contributes its own contact.

use crate::motion::{Kinematics, Motion};
use dem_core::law::ParamDoc;
use dem_core::wall::{Wall, WallPoint};
use dem_core::Vec3;
use serde::{Deserialize, Serialize};

/// Scenario configuration of `type = "mesh"`: an STL file, scaled about the origin and then
/// translated.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct MeshConfig {
    /// Material name.
    pub material: String,
    /// Name by which stage conditions and actions refer to this wall (optional, unique).
    #[serde(default)]
    pub name: Option<String>,
    /// Path of the STL file (binary or ASCII); in a scenario, relative to the scenario file.
    pub file: String,
    /// Scale factor from file units to m, > 0 (e.g. 0.001 for a file in mm). Default 1.
    #[serde(default = "one")]
    pub scale: f64,
    /// Translation applied after scaling (m).
    #[serde(default)]
    pub translate: [f64; 3],
    /// Motion (default fixed); rotation centre and torque reference default to the mesh's
    /// bounding-box centre.
    #[serde(default)]
    pub motion: Motion,
    /// Time (s) from which the mesh takes no part in contacts.
    #[serde(default)]
    pub remove_at: Option<f64>,
}

fn one() -> f64 {
    1.0
}

dem_core::plugin! {
    /// Descriptor of `mesh`.
    pub const DESCRIPTOR = "mesh";
    summary = "Triangle mesh from STL; single nearest point over all triangles (face, edge, vertex; BVH); \
                one contact per particle, so concave corners need separate walls";
    params = &[
        ParamDoc::required("material", "-", "\"steel\"", "material name"),
        ParamDoc::optional("name", "-", "none", "name by which stage conditions and actions refer to the wall, unique").with_example("\"platen\""),
        ParamDoc::required("file", "-", "\"tool.stl\"", "STL file (binary or ASCII), relative to the scenario file's folder"),
        ParamDoc::optional("scale", "m/unit", "1", "scale from file units to m, > 0"),
        ParamDoc::optional("translate", "m", "[0, 0, 0]", "translation after scaling"),
        ParamDoc::optional("motion", "-", "{ kind = \"fixed\" }", "fixed | velocity | velocity_table | position_table | rotation | servo | withdraw"),
        ParamDoc::optional("remove_at", "s", "none", "time from which the wall is inactive"),
    ];
    impl WallConfig for MeshConfig {
        fn material(&self) -> &str {
            &self.material
        }
        fn name(&self) -> Option<&str> {
            self.name.as_deref()
        }
        fn build(&self, material: u16) -> anyhow::Result<Box<dyn Wall>> {
            if !(self.scale > 0.0 && self.scale.is_finite()) {
                anyhow::bail!("mesh: `scale` = {}; allowed: a finite value > 0", self.scale);
            }
            let t = Vec3::from(self.translate);
            if !t.iter().all(|c| c.is_finite()) {
                anyhow::bail!("mesh: `translate` = {:?}; allowed: finite numbers", self.translate);
            }
            let tris: Vec<[Vec3; 3]> = read_stl(&self.file)?.into_iter().map(|tr| tr.map(|p| p * self.scale + t)).collect();
            let w = MeshWall::new(tris, material).map_err(|e| {
                let m = e.to_string();
                anyhow::anyhow!(
                    "mesh: `file` = {:?} (scaled by `scale` = {:e}): {}",
                    self.file,
                    self.scale,
                    m.strip_prefix("mesh: ").unwrap_or(&m)
                )
            })?;
            Ok(Box::new(w.with_motion(self.motion.clone(), self.remove_at)?))
        }
    }
}

/// Bytes of a binary STL's header and triangle count, and of each triangle record.
const BINARY_HEADER: u64 = 84;
const BINARY_TRIANGLE: u64 = 50;

/// Reads the triangles of a binary or ASCII STL file (coordinates in file units). Refuses, with
/// the path in the message: a file that cannot be opened, one that is neither ASCII STL nor a
/// binary STL of the length its header announces, a mesh above the memory limit (about 300
/// bytes per triangle once built), a mesh with no triangles and a non-finite vertex.
pub fn read_stl(path: &str) -> anyhow::Result<Vec<[Vec3; 3]>> {
    let f = std::fs::File::open(path).map_err(|e| anyhow::anyhow!("mesh: cannot open `file` = {path:?}: {e}"))?;
    let len = f.metadata().map(|m| m.len()).unwrap_or(0);
    let mut r = std::io::BufReader::new(f);
    let not_stl = |why: String| anyhow::anyhow!("mesh: `file` = {path:?} is not an STL file ({len} bytes): {why}");
    let reader = stl_io::create_stl_reader(&mut r).map_err(|e| not_stl(e.to_string()))?;
    // a binary reader knows its triangle count from the header: check it against the length
    let (lower, upper) = reader.size_hint();
    let triangles = match upper {
        Some(n) => {
            let need = BINARY_HEADER.saturating_add(BINARY_TRIANGLE.saturating_mul(n as u64));
            if len < need {
                return Err(not_stl(format!(
                    "not ASCII STL (no `solid ` first line), and read as binary STL its header announces {n} triangles ({need} bytes), \
                     but the file is shorter"
                )));
            }
            n as f64
        }
        None => (len as f64 / 250.0).max(lower as f64),
    };
    dem_core::guard::check_memory(format!("the STL mesh {path:?} ({triangles:.0} triangles)"), 300.0 * triangles)?;
    let mut out = Vec::new();
    for t in reader {
        let t = t.map_err(|e| anyhow::anyhow!("mesh: `file` = {path:?}: bad triangle {}: {e}", out.len()))?;
        if let Some(v) = t.vertices.iter().find(|v| !(0..3).all(|a| v[a].is_finite())) {
            anyhow::bail!(
                "mesh: `file` = {path:?}: triangle {} has a non-finite vertex [{}, {}, {}]; allowed: finite coordinates",
                out.len(),
                v[0],
                v[1],
                v[2]
            );
        }
        out.push(t.vertices.map(|v| Vec3::new(v[0] as f64, v[1] as f64, v[2] as f64)));
    }
    if out.is_empty() {
        anyhow::bail!("mesh: `file` = {path:?} holds no triangles; allowed: at least one");
    }
    Ok(out)
}

/// Writes triangles as a binary STL file (coordinates rounded to f32, as the format stores).
pub fn write_stl(path: &str, tris: &[[Vec3; 3]]) -> anyhow::Result<()> {
    let f32v = |p: &Vec3| stl_io::Vector::new([p.x as f32, p.y as f32, p.z as f32]);
    let out: Vec<stl_io::Triangle> = tris
        .iter()
        .map(|t| {
            let n = (t[1] - t[0]).cross(&(t[2] - t[0]));
            let n = if n.norm() > 0.0 { n.normalize() } else { n };
            stl_io::Triangle {
                normal: f32v(&n),
                vertices: [f32v(&t[0]), f32v(&t[1]), f32v(&t[2])],
            }
        })
        .collect();
    let mut f = std::fs::File::create(path).map_err(|e| anyhow::anyhow!("cannot create {path:?}: {e}"))?;
    stl_io::write_stl(&mut f, out.iter())?;
    Ok(())
}

#[derive(Clone, Copy, Debug)]
struct Tri {
    a: Vec3,
    b: Vec3,
    c: Vec3,
    n: Vec3,
}

#[derive(Clone, Copy, Debug)]
struct Node {
    lo: Vec3,
    hi: Vec3,
    /// Leaf: first triangle; inner: index of the left child (the right child is `left + 1`).
    first: u32,
    /// Triangles in a leaf; 0 for an inner node.
    count: u32,
}

/// Runtime triangle-mesh wall (see the module docs).
#[derive(Clone, Debug)]
pub struct MeshWall {
    tris: Vec<Tri>,
    nodes: Vec<Node>,
    /// Material index.
    pub material: u16,
    /// Pose and motion.
    pub kin: Kinematics,
}

const LEAF: usize = 4;

fn bounds(t: &[Tri]) -> (Vec3, Vec3) {
    let mut lo = Vec3::repeat(f64::INFINITY);
    let mut hi = Vec3::repeat(f64::NEG_INFINITY);
    for tr in t {
        for p in [tr.a, tr.b, tr.c] {
            lo = lo.inf(&p);
            hi = hi.sup(&p);
        }
    }
    (lo, hi)
}

fn build_node(tris: &mut [Tri], offset: usize, nodes: &mut Vec<Node>, me: usize) {
    let (lo, hi) = bounds(tris);
    if tris.len() <= LEAF {
        nodes[me] = Node {
            lo,
            hi,
            first: offset as u32,
            count: tris.len() as u32,
        };
        return;
    }
    let ext = hi - lo;
    let axis = if ext.x >= ext.y && ext.x >= ext.z {
        0
    } else if ext.y >= ext.z {
        1
    } else {
        2
    };
    let key = |t: &Tri| t.a[axis] + t.b[axis] + t.c[axis];
    let mid = tris.len() / 2;
    tris.select_nth_unstable_by(mid, |p, q| key(p).total_cmp(&key(q)));
    let left = nodes.len();
    nodes.push(Node {
        lo,
        hi,
        first: 0,
        count: 0,
    });
    nodes.push(Node {
        lo,
        hi,
        first: 0,
        count: 0,
    });
    nodes[me] = Node {
        lo,
        hi,
        first: left as u32,
        count: 0,
    };
    let (l, r) = tris.split_at_mut(mid);
    build_node(l, offset, nodes, left);
    build_node(r, offset + mid, nodes, left + 1);
}

#[inline]
fn box_dist2(x: &Vec3, n: &Node) -> f64 {
    let mut d2 = 0.0;
    for a in 0..3 {
        let v = if x[a] < n.lo[a] {
            n.lo[a] - x[a]
        } else if x[a] > n.hi[a] {
            x[a] - n.hi[a]
        } else {
            0.0
        };
        d2 += v * v;
    }
    d2
}

/// Closest point of triangle `t` to `p`: (squared distance, unit normal towards `p`).
/// Face points use the face normal, edge and vertex points the direction to `p`.
#[inline]
fn closest(t: &Tri, p: &Vec3) -> (f64, Vec3) {
    let (a, b, c) = (t.a, t.b, t.c);
    let ab = b - a;
    let ac = c - a;
    let ap = p - a;
    let d1 = ab.dot(&ap);
    let d2 = ac.dot(&ap);
    let feature = |q: Vec3| {
        let d = p - q;
        let l2 = d.norm_squared();
        if l2 > 0.0 {
            (l2, d / l2.sqrt())
        } else {
            (0.0, t.n)
        }
    };
    if d1 <= 0.0 && d2 <= 0.0 {
        return feature(a);
    }
    let bp = p - b;
    let d3 = ab.dot(&bp);
    let d4 = ac.dot(&bp);
    if d3 >= 0.0 && d4 <= d3 {
        return feature(b);
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return feature(a + ab * (d1 / (d1 - d3)));
    }
    let cp = p - c;
    let d5 = ab.dot(&cp);
    let d6 = ac.dot(&cp);
    if d6 >= 0.0 && d5 <= d6 {
        return feature(c);
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return feature(a + ac * (d2 / (d2 - d6)));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        return feature(b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6))));
    }
    // face interior: plane distance and face normal
    let h = ap.dot(&t.n);
    (h * h, if h >= 0.0 { t.n } else { -t.n })
}

impl MeshWall {
    /// A fixed mesh from triangles (m). Degenerate (zero-area) triangles are dropped; at least
    /// one must remain.
    pub fn new(triangles: Vec<[Vec3; 3]>, material: u16) -> anyhow::Result<Self> {
        let n_in = triangles.len();
        let mut tris = Vec::with_capacity(n_in);
        for (k, t) in triangles.iter().enumerate() {
            if !t.iter().all(|p| p.iter().all(|c| c.is_finite())) {
                anyhow::bail!("mesh: triangle {k} has a non-finite vertex");
            }
            let n = (t[1] - t[0]).cross(&(t[2] - t[0]));
            let l = n.norm();
            let scale = (t[1] - t[0]).norm_squared().max((t[2] - t[0]).norm_squared());
            if !(l.is_finite() && scale.is_finite()) {
                anyhow::bail!(
                    "mesh: triangle {k} is too large to compute with (its area overflows); allowed: coordinates below about 1e150 m"
                );
            }
            if l > 1e-14 * scale {
                tris.push(Tri {
                    a: t[0],
                    b: t[1],
                    c: t[2],
                    n: n / l,
                });
            }
        }
        if tris.is_empty() {
            anyhow::bail!("mesh: none of the {n_in} triangles has a non-zero area; allowed: at least one");
        }
        let mut nodes = vec![Node {
            lo: Vec3::zeros(),
            hi: Vec3::zeros(),
            first: 0,
            count: 0,
        }];
        build_node(&mut tris, 0, &mut nodes, 0);
        let (lo, hi) = (nodes[0].lo, nodes[0].hi);
        let centre = (lo + hi) * 0.5;
        let extent = (hi - lo).norm() * 0.5;
        Ok(Self {
            tris,
            nodes,
            material,
            kin: Kinematics::new(Motion::Fixed, centre, extent, None),
        })
    }

    /// Replaces the motion and sets an optional removal time (s).
    pub fn with_motion(mut self, motion: Motion, remove_at: Option<f64>) -> anyhow::Result<Self> {
        motion.validate("mesh", true)?;
        Kinematics::validate_remove_at("mesh", remove_at)?;
        self.kin = Kinematics::new(motion, self.kin.centre, self.kin.extent, remove_at);
        Ok(self)
    }

    /// Number of (non-degenerate) triangles.
    pub fn n_triangles(&self) -> usize {
        self.tris.len()
    }

    /// Nearest point in the body frame: (distance ≥ 0, unit normal towards `xb`).
    fn nearest_body(&self, xb: &Vec3) -> (f64, Vec3) {
        let mut best = (f64::INFINITY, Vec3::z());
        let mut stack: [u32; 64] = [0; 64];
        let mut sp = 1usize;
        while sp > 0 {
            sp -= 1;
            let node = &self.nodes[stack[sp] as usize];
            if box_dist2(xb, node) >= best.0 {
                continue;
            }
            if node.count > 0 {
                let s = node.first as usize;
                for t in &self.tris[s..s + node.count as usize] {
                    let c = closest(t, xb);
                    if c.0 < best.0 {
                        best = c;
                    }
                }
            } else {
                let l = node.first;
                let (dl, dr) = (box_dist2(xb, &self.nodes[l as usize]), box_dist2(xb, &self.nodes[l as usize + 1]));
                // push the farther child first so the nearer one is searched first
                if dl <= dr {
                    stack[sp] = l + 1;
                    stack[sp + 1] = l;
                } else {
                    stack[sp] = l;
                    stack[sp + 1] = l + 1;
                }
                sp += 2;
            }
        }
        (best.0.sqrt(), best.1)
    }
}

impl Wall for MeshWall {
    crate::motion::delegate_kinematics!();
    fn type_name(&self) -> &str {
        DESCRIPTOR.name
    }
    fn material(&self) -> u16 {
        self.material
    }
    fn query(&self, x: &Vec3) -> WallPoint {
        self.kin.query_with(x, |xb| self.nearest_body(xb))
    }
    fn reference_point(&self) -> Vec3 {
        self.kin.reference_point()
    }
    fn mesh(&self, _lo: &Vec3, _hi: &Vec3) -> (Vec<Vec3>, Vec<[u32; 3]>) {
        let mut pts = Vec::with_capacity(3 * self.tris.len());
        let mut tris = Vec::with_capacity(self.tris.len());
        for (k, t) in self.tris.iter().enumerate() {
            pts.extend([t.a, t.b, t.c].iter().map(|p| self.kin.to_world(p)));
            let k = 3 * k as u32;
            tris.push([k, k + 1, k + 2]);
        }
        (pts, tris)
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    /// Closed unit cube [0, 1]³ as 12 triangles, outward winding.
    fn cube() -> Vec<[Vec3; 3]> {
        let v = |i: u8| Vec3::new((i & 1) as f64, ((i >> 1) & 1) as f64, ((i >> 2) & 1) as f64);
        let quads = [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]];
        quads
            .iter()
            .flat_map(|q| [[v(q[0]), v(q[1]), v(q[2])], [v(q[0]), v(q[2]), v(q[3])]])
            .collect()
    }

    #[test]
    fn cube_distance_matches_the_box_outside() {
        let m = MeshWall::new(cube(), 0).unwrap();
        let mut s = 12345u64;
        let mut u = || {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        for _ in 0..2000 {
            let x = Vec3::new(3.0 * u() - 1.0, 3.0 * u() - 1.0, 3.0 * u() - 1.0);
            let d = x - x.sup(&Vec3::zeros()).inf(&Vec3::repeat(1.0));
            if d.norm() == 0.0 {
                continue; // inside: two-sided shell, not a box distance
            }
            let q = m.query(&x);
            assert!((q.distance - d.norm()).abs() < 1e-12, "{x:?}: {} vs {}", q.distance, d.norm());
            assert!((q.normal - d / d.norm()).norm() < 1e-9, "{x:?}");
        }
        assert_eq!(m.n_triangles(), 12);
    }
}
