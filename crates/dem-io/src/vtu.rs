//! VTK XML unstructured grids (`.vtu`, binary, appended raw, little endian, UInt64 headers) and
//! PVD time series, as ParaView and VTK read them.
//!
//! Particles are written in stable-id order as vertex cells with point data `id`, `radius` (m),
//! `mass` (kg), `velocity` (m/s), `angular_velocity` (rad/s), `force` (N), `material` (index
//! into the scenario's `[[material]]` list), `coordination` (contacts with positive overlap).
//! Walls are triangle meshes with cell data `wall` (index) and `force` (N, total load on the
//! wall from the particles).

use crate::write_atomic;
use dem_core::{Simulation, Vec3};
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
        let (v, tris) = wall.mesh(&lo, &hi);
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

/// Writes a PVD collection listing `(time (s), file name relative to the PVD)` entries,
/// atomically. A file listed twice is listed once (its last entry). Errors name the path.
pub fn write_pvd(path: &Path, entries: &[(f64, String)]) -> io::Result<()> {
    let mut seen = std::collections::HashSet::new();
    let keep: Vec<bool> = entries.iter().rev().map(|(_, f)| seen.insert(f.as_str())).collect();
    let entries: Vec<&(f64, String)> = entries
        .iter()
        .zip(keep.into_iter().rev())
        .filter(|(_, k)| *k)
        .map(|(e, _)| e)
        .collect();
    let mut s = String::from(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n  <Collection>\n",
    );
    for (t, f) in entries {
        s.push_str(&format!("    <DataSet timestep=\"{t:e}\" group=\"\" part=\"0\" file=\"{f}\"/>\n"));
    }
    s.push_str("  </Collection>\n</VTKFile>\n");
    write_atomic(path, s.as_bytes())
}
