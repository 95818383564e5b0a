//! VTK XML unstructured grids (`.vtu`, binary, appended raw, little endian, UInt64 headers) and
//! PVD time series, as ParaView and VTK read them.
//!
//! Particles are written in stable-id order as vertex cells with point data `id`, `radius` (m),
//! `mass` (kg), `velocity` (m/s), `angular_velocity` (rad/s), `force` (N), `material` (index
//! into the scenario's `[[material]]` list), `coordination` (contacts with positive overlap);
//! with clumps also `clump_id` (the owning clump, −1 for a free sphere), `member_index` (in the
//! clump's template, −1 for a free sphere) and `orientation` (the owning body's unit
//! quaternion q_w, q_x, q_y, q_z; a free sphere's own orientation).
//! Walls are triangle meshes with cell data `wall` (index) and `force` (N, total load on the
//! wall from the particles); an infinite plane is drawn as its cross-section with the domain
//! box ([`plane_box_polygon`]), and a plane that misses the box adds nothing.

use crate::{io_error, write_atomic};
use dem_core::wall::Wall;
use dem_core::{Simulation, Vec3};
use dem_geometry::PlaneWall;
use std::io;
use std::path::Path;

/// One data array of a VTU file.
struct Array {
    name: &'static str,
    vtk_type: &'static str,
    components: usize,
    bytes: Vec<u8>,
}

fn f64s(name: &'static str, components: usize, v: impl IntoIterator<Item = f64>) -> Array {
    let bytes = v.into_iter().flat_map(|x| x.to_le_bytes()).collect();
    Array {
        name,
        vtk_type: "Float64",
        components,
        bytes,
    }
}

fn i64s(name: &'static str, v: impl IntoIterator<Item = i64>) -> Array {
    let bytes = v.into_iter().flat_map(|x| x.to_le_bytes()).collect();
    Array {
        name,
        vtk_type: "Int64",
        components: 1,
        bytes,
    }
}

fn i32s(name: &'static str, v: impl IntoIterator<Item = i32>) -> Array {
    let bytes = v.into_iter().flat_map(|x| x.to_le_bytes()).collect();
    Array {
        name,
        vtk_type: "Int32",
        components: 1,
        bytes,
    }
}

fn vec3s<'a>(name: &'static str, v: impl IntoIterator<Item = &'a Vec3>) -> Array {
    f64s(name, 3, v.into_iter().flat_map(|x| [x.x, x.y, x.z]))
}

/// Serialises an unstructured grid with appended raw binary data.
fn grid_bytes(points: Array, cells: Cells, point_data: Vec<Array>, cell_data: Vec<Array>, time: f64) -> Vec<u8> {
    let n_points = points.bytes.len() / 24;
    let n_cells = cells.2.len();
    let (conn, offs, types) = cells;
    let cell_arrays = vec![
        i64s("connectivity", conn),
        i64s("offsets", offs),
        Array {
            name: "types",
            vtk_type: "UInt8",
            components: 1,
            bytes: types,
        },
    ];
    let time_array = f64s("TimeValue", 1, [time]);
    let mut xml = String::new();
    let mut blob: Vec<u8> = Vec::new();
    let mut decl = |a: &Array, xml: &mut String, extra: &str| {
        xml.push_str(&format!(
            "        <DataArray type=\"{}\" Name=\"{}\" NumberOfComponents=\"{}\"{extra} format=\"appended\" offset=\"{}\"/>\n",
            a.vtk_type,
            a.name,
            a.components,
            blob.len()
        ));
        blob.extend_from_slice(&(a.bytes.len() as u64).to_le_bytes());
        blob.extend_from_slice(&a.bytes);
    };
    xml.push_str("<?xml version=\"1.0\"?>\n");
    xml.push_str("<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n");
    xml.push_str("  <UnstructuredGrid>\n");
    xml.push_str("    <FieldData>\n");
    decl(&time_array, &mut xml, " NumberOfTuples=\"1\"");
    xml.push_str("    </FieldData>\n");
    xml.push_str(&format!("    <Piece NumberOfPoints=\"{n_points}\" NumberOfCells=\"{n_cells}\">\n"));
    xml.push_str("      <PointData>\n");
    for a in &point_data {
        decl(a, &mut xml, "");
    }
    xml.push_str("      </PointData>\n      <CellData>\n");
    for a in &cell_data {
        decl(a, &mut xml, "");
    }
    xml.push_str("      </CellData>\n      <Points>\n");
    decl(&points, &mut xml, "");
    xml.push_str("      </Points>\n      <Cells>\n");
    for a in &cell_arrays {
        decl(a, &mut xml, "");
    }
    xml.push_str("      </Cells>\n    </Piece>\n  </UnstructuredGrid>\n  <AppendedData encoding=\"raw\">\n   _");
    let mut out = xml.into_bytes();
    out.extend_from_slice(&blob);
    out.extend_from_slice(b"\n  </AppendedData>\n</VTKFile>\n");
    out
}

/// Finds the first non-finite value among the `Float64` arrays: (array name, tuple index).
fn first_non_finite(arrays: &[&Array]) -> Option<(&'static str, usize)> {
    for a in arrays.iter().filter(|a| a.vtk_type == "Float64") {
        let bad = a.bytes.chunks_exact(8).position(|c| {
            let mut w = [0u8; 8];
            w.copy_from_slice(c);
            !f64::from_le_bytes(w).is_finite()
        });
        if let Some(k) = bad {
            return Some((a.name, k / a.components.max(1)));
        }
    }
    None
}

/// The particle arrays in stable-id order: points, point data and the ids.
fn particle_arrays(sim: &Simulation) -> (Array, Vec<Array>, Vec<u64>) {
    let p = &sim.particles;
    let order: Vec<usize> = p.index_by_id().into_iter().map(|(_, k)| k as usize).collect();
    let points = vec3s("Points", order.iter().map(|&k| &p.pos[k]));
    let pd = vec![
        i64s("id", order.iter().map(|&k| p.id[k] as i64)),
        f64s("radius", 1, order.iter().map(|&k| p.radius[k])),
        f64s("mass", 1, order.iter().map(|&k| p.mass[k])),
        vec3s("velocity", order.iter().map(|&k| &p.vel[k])),
        vec3s("angular_velocity", order.iter().map(|&k| &p.omega[k])),
        vec3s("force", order.iter().map(|&k| &p.force[k])),
        i32s("material", order.iter().map(|&k| p.material[k] as i32)),
        i32s("coordination", order.iter().map(|&k| p.coordination[k] as i32)),
    ];
    let mut pd = pd;
    if !sim.clumps().is_empty() {
        // clump members: the owner (−1 for a free sphere), the template member index and the
        // body orientation (qw, qx, qy, qz), clumps.md §7
        pd.push(i64s(
            "clump_id",
            order.iter().map(|&k| sim.clump_of(k).map_or(-1, |c| c.index() as i64)),
        ));
        pd.push(i32s(
            "member_index",
            order
                .iter()
                .map(|&k| if sim.clump_of(k).is_some() { p.member[k] as i32 } else { -1 }),
        ));
        pd.push(f64s(
            "orientation",
            4,
            order.iter().flat_map(|&k| {
                let q = p.orientation[k];
                [q.w, q.i, q.j, q.k]
            }),
        ));
    }
    let ids = order.iter().map(|&k| p.id[k]).collect();
    (points, pd, ids)
}

fn vertex_cells(n: usize) -> Cells {
    ((0..n as i64).collect(), (1..=n as i64).collect(), vec![1u8; n])
}

/// The particles as a VTU file (bytes), in stable-id order, as vertex cells. Writes whatever
/// the state holds; [`write_particles_vtu`] refuses non-finite values.
pub fn particles_vtu(sim: &Simulation) -> Vec<u8> {
    let (points, pd, ids) = particle_arrays(sim);
    grid_bytes(points, vertex_cells(ids.len()), pd, Vec::new(), sim.time)
}

/// Writes [`particles_vtu`] to `path` atomically, refusing (with the array, the particle id
/// and the path) to write a NaN or infinite value.
pub fn write_particles_vtu(path: &Path, sim: &Simulation) -> anyhow::Result<()> {
    let (points, pd, ids) = particle_arrays(sim);
    let mut all: Vec<&Array> = vec![&points];
    all.extend(pd.iter());
    if let Some((name, k)) = first_non_finite(&all) {
        let id = ids.get(k).copied().unwrap_or(0);
        anyhow::bail!(
            "refusing to write {}: array `{name}` of particle id {id} is not finite (step {}, t = {:e} s)",
            path.display(),
            sim.step_count,
            sim.time
        );
    }
    if !sim.time.is_finite() {
        anyhow::bail!("refusing to write {}: the time is not finite", path.display());
    }
    let bytes = grid_bytes(points, vertex_cells(ids.len()), pd, Vec::new(), sim.time);
    Ok(write_atomic(path, &bytes)?)
}

/// Cells of an unstructured grid: connectivity, offsets, VTK cell types.
type Cells = (Vec<i64>, Vec<i64>, Vec<u8>);

/// The polygon in which the plane through `point` (m) with normal `normal` (any length > 0)
/// cuts the box `[lo, hi]` (m): its corners, counter-clockwise seen from the side `normal`
/// points to, each inside the box and on the plane (to rounding). They are the plane's
/// crossings of the box's 12 edges; a box corner within 10⁻¹² of the box size (and coordinate
/// magnitude) of the plane counts as on it, so a plane through a face gives that face's four
/// corners. Empty when the plane misses the box or only touches it at a corner or along an
/// edge (fewer than three distinct corners), or when `normal` is zero or not finite.
pub fn plane_box_polygon(point: &Vec3, normal: &Vec3, lo: &Vec3, hi: &Vec3) -> Vec<Vec3> {
    let len = normal.norm();
    if !(len > 0.0 && len.is_finite()) {
        return Vec::new();
    }
    let n = normal / len;
    let corner = |i: usize| Vec3::new([lo.x, hi.x][i & 1], [lo.y, hi.y][(i >> 1) & 1], [lo.z, hi.z][(i >> 2) & 1]);
    let scale = (hi - lo).norm() + lo.amax().max(hi.amax()) + point.amax();
    let tol = 1e-12 * scale;
    // signed distances of the corners, those within `tol` snapped onto the plane
    let d: Vec<f64> = (0..8)
        .map(|i| {
            let x = (corner(i) - point).dot(&n);
            if x.abs() <= tol {
                0.0
            } else {
                x
            }
        })
        .collect();
    let mut pts: Vec<Vec3> = Vec::new();
    let mut add = |p: Vec3| {
        if !pts.iter().any(|q| (q - p).amax() <= tol) {
            pts.push(p);
        }
    };
    for (i, &di) in d.iter().enumerate() {
        if di == 0.0 {
            add(corner(i));
        }
    }
    for axis in 0..3 {
        let bit = 1 << axis;
        for a in (0..8).filter(|a| a & bit == 0) {
            let (da, db) = (d[a], d[a | bit]);
            if (da < 0.0 && db > 0.0) || (da > 0.0 && db < 0.0) {
                let (pa, pb) = (corner(a), corner(a | bit));
                let mut p = pa + (pb - pa) * (da / (da - db));
                p[axis] = p[axis].max(lo[axis]).min(hi[axis]);
                add(p);
            }
        }
    }
    if pts.len() < 3 {
        return Vec::new();
    }
    let c = pts.iter().fold(Vec3::zeros(), |s, p| s + p) / pts.len() as f64;
    let (u, v) = dem_geometry::basis(&n);
    let angle = |p: &Vec3| (p - c).dot(&v).atan2((p - c).dot(&u));
    pts.sort_by(|a, b| angle(a).total_cmp(&angle(b)));
    pts
}

/// The output mesh of a wall: an infinite plane clipped to the box `[lo, hi]` (m) and
/// triangulated as a fan (empty when it misses the box), any other wall's own
/// [`Wall::mesh`].
fn wall_mesh(wall: &dyn Wall, lo: &Vec3, hi: &Vec3) -> (Vec<Vec3>, Vec<[u32; 3]>) {
    match wall.as_any().and_then(|a| a.downcast_ref::<PlaneWall>()) {
        Some(p) => {
            let poly = plane_box_polygon(&p.point(), &p.normal, lo, hi);
            let tris = (1..poly.len().saturating_sub(1) as u32).map(|k| [0, k, k + 1]).collect();
            (poly, tris)
        }
        None => wall.mesh(lo, hi),
    }
}

/// The wall mesh arrays: points, cells and cell data.
fn wall_arrays(sim: &Simulation) -> (Array, Cells, Vec<Array>) {
    let (lo, hi) = (sim.domain.lo, sim.domain.hi);
    let mut pts: Vec<Vec3> = Vec::new();
    let (mut conn, mut offs, mut types) = (Vec::new(), Vec::new(), Vec::new());
    let (mut wall_id, mut force) = (Vec::new(), Vec::new());
    for (w, wall) in sim.walls.iter().enumerate() {
        if !wall.active() {
            continue;
        }
        let (v, tris) = wall_mesh(wall.as_ref(), &lo, &hi);
        let base = pts.len() as i64;
        pts.extend_from_slice(&v);
        for t in tris {
            conn.extend(t.iter().map(|&i| base + i as i64));
            offs.push(conn.len() as i64);
            types.push(5u8);
            wall_id.push(w as i32);
            force.push(sim.wall_loads.get(w).map(|l| l.force).unwrap_or_default());
        }
    }
    let points = vec3s("Points", pts.iter());
    let cd = vec![i32s("wall", wall_id), vec3s("force", force.iter())];
    (points, (conn, offs, types), cd)
}

/// The walls as one VTU triangle mesh (bytes), clipped to the domain where unbounded.
pub fn walls_vtu(sim: &Simulation) -> Vec<u8> {
    let (points, cells, cd) = wall_arrays(sim);
    grid_bytes(points, cells, Vec::new(), cd, sim.time)
}

/// Writes [`walls_vtu`] to `path` atomically, refusing (with the array and the path) to
/// write a NaN or infinite value.
pub fn write_walls_vtu(path: &Path, sim: &Simulation) -> anyhow::Result<()> {
    let (points, cells, cd) = wall_arrays(sim);
    let mut all: Vec<&Array> = vec![&points];
    all.extend(cd.iter());
    if let Some((name, k)) = first_non_finite(&all) {
        let what = if name == "Points" { "point" } else { "triangle" };
        anyhow::bail!(
            "refusing to write {}: array `{name}` of wall {what} {k} is not finite (step {}, t = {:e} s)",
            path.display(),
            sim.step_count,
            sim.time
        );
    }
    let bytes = grid_bytes(points, cells, Vec::new(), cd, sim.time);
    Ok(write_atomic(path, &bytes)?)
}

/// Most bytes read looking for the time of a VTU file: its XML header and first array.
const TIME_READ_LIMIT: u64 = 1 << 20;

/// The simulated time (s) stored in the field data `TimeValue` of a VTU file written by this
/// module (appended raw data with `UInt64` headers, the time as the first array); only the
/// file's start is read. Errors name the path.
pub fn read_vtu_time(path: &Path) -> io::Result<f64> {
    use std::io::Read;
    let bad = |why: &str| io::Error::new(io::ErrorKind::InvalidData, format!("{}: {why}", path.display()));
    let mut head = Vec::new();
    std::fs::File::open(path)
        .and_then(|f| f.take(TIME_READ_LIMIT).read_to_end(&mut head))
        .map_err(|e| io_error("read", path, e))?;
    let find = |from: usize, pat: &[u8]| -> Option<usize> { head.get(from..)?.windows(pat.len()).position(|w| w == pat).map(|k| from + k) };
    let tag = find(0, b"Name=\"TimeValue\"").ok_or_else(|| bad("no `TimeValue` field data"))?;
    let end = find(tag, b"/>").ok_or_else(|| bad("unterminated `TimeValue` array"))?;
    let at = find(tag, b"offset=\"")
        .filter(|&k| k < end)
        .ok_or_else(|| bad("`TimeValue` is not appended data"))?;
    let digits: String = head
        .get(at + 8..end)
        .unwrap_or(&[])
        .iter()
        .take_while(|b| b.is_ascii_digit())
        .map(|&b| b as char)
        .collect();
    let offset: usize = digits.parse().map_err(|_| bad("bad `TimeValue` offset"))?;
    let marker = find(0, b"<AppendedData encoding=\"raw\">").ok_or_else(|| bad("no raw appended data"))?;
    let blob = find(marker, b"_").ok_or_else(|| bad("no raw appended data"))? + 1;
    let word = |k: usize| -> Option<u64> { Some(u64::from_le_bytes(head.get(k..k.checked_add(8)?)?.try_into().ok()?)) };
    let start = blob.checked_add(offset);
    match (start.and_then(word), start.and_then(|k| word(k.checked_add(8)?))) {
        (Some(8), Some(t)) => Ok(f64::from_bits(t)),
        _ => Err(bad("`TimeValue` is not one Float64")),
    }
}

/// Writes a PVD collection listing `(time (s), file name relative to the PVD)` entries,
/// atomically. A file listed twice is listed once (its last entry). Errors name the path.
pub fn write_pvd(path: &Path, entries: &[(f64, String)]) -> io::Result<()> {
    let parts: Vec<(f64, Vec<String>)> = entries.iter().map(|(t, f)| (*t, vec![f.clone()])).collect();
    write_pvd_parts(path, &parts)
}

/// Writes a PVD collection whose every time holds several files as parts `0, 1, ...` (e.g. the
/// particles and the bonds of one snapshot: ParaView opens them together as one multiblock
/// time series). A time whose first file repeats an earlier entry's replaces it.
pub fn write_pvd_parts(path: &Path, entries: &[(f64, Vec<String>)]) -> io::Result<()> {
    let mut seen = std::collections::HashSet::new();
    let keep: Vec<bool> = entries
        .iter()
        .rev()
        .map(|(_, f)| seen.insert(f.first().map(String::as_str).unwrap_or("")))
        .collect();
    let entries: Vec<&(f64, Vec<String>)> = entries
        .iter()
        .zip(keep.into_iter().rev())
        .filter(|(_, k)| *k)
        .map(|(e, _)| e)
        .collect();
    let mut s = String::from(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n  <Collection>\n",
    );
    for (t, files) in entries {
        for (k, f) in files.iter().enumerate() {
            s.push_str(&format!("    <DataSet timestep=\"{t:e}\" group=\"\" part=\"{k}\" file=\"{f}\"/>\n"));
        }
    }
    s.push_str("  </Collection>\n</VTKFile>\n");
    write_atomic(path, s.as_bytes())
}
