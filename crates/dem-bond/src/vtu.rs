//! Bonds as a VTK XML unstructured grid (`.vtu`), intact and broken, for crack maps, and PVD
//! collections of such files.
//!
//! Cell `k` is bond `k` of the [`BondSet`] (bonds sorted by id pair): a line (VTK_LINE, cell
//! type 3) between the *current* centres of its two particles, whether the bond is intact or
//! broken. On periodic axes the line follows the minimum image: when it crosses the box, its
//! end b is an extra image point at x_a + d (d the minimum-image separation) instead of x_b.
//!
//! * Points: every bonded particle once, in stable-id order, then the periodic image points.
//!   Point data `id` (Int64, stable particle id) and `image` (UInt8, 1 for an image point).
//! * Cell data: `id_a`, `id_b` (Int64, the particle ids, smaller first); `intact` (UInt8, 1/0);
//!   `mode` (Int32: 0 intact, 1 tensile, 2 compressive, 3 shear, −1 broken with no recorded
//!   failure, as after a checkpoint restart); `break_time` (Float64, s, −1 unless a failure is
//!   recorded); `axial_force` (Float64, N, tension positive, elastic axial force of the last
//!   force pass: 0 before the first step and for broken bonds); `radius` (Float64, m, bond
//!   cross-section radius r_b).
//! * Field data `TimeValue` (Float64, s).
//!
//! Data are written as text ([`VtuEncoding::Ascii`]) or as one raw little-endian appended
//! block with UInt64 size headers ([`VtuEncoding::Binary`]).

use crate::runtime::{BondSet, BreakEvent, FailureMode};
use dem_core::bond::{BondModel, FailureRule};
use dem_core::{Domain, Particles, Vec3};
use std::collections::HashMap;
use std::fmt::Write as _;
use std::path::Path;

pub use dem_io::vtu::write_pvd;
pub use dem_io::write_atomic;

/// How the data arrays of a `.vtu` file are stored.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum VtuEncoding {
    /// Text inside each `DataArray` (shortest round-trip decimal form: values read back exactly).
    Ascii,
    /// Raw little-endian binary, appended after the XML with a UInt64 byte count per array.
    #[default]
    Binary,
}

/// The `mode` cell value of a bond: 0 intact, 1 tensile, 2 compressive, 3 shear, −1 broken
/// without a recorded failure.
pub fn mode_code(broken: bool, mode: Option<FailureMode>) -> i32 {
    match (broken, mode) {
        (false, _) => 0,
        (true, Some(FailureMode::Tensile)) => 1,
        (true, Some(FailureMode::Compressive)) => 2,
        (true, Some(FailureMode::Shear)) => 3,
        (true, None) => -1,
    }
}

/// Values of one data array.
enum Values {
    F64(Vec<f64>),
    I64(Vec<i64>),
    I32(Vec<i32>),
    U8(Vec<u8>),
}

/// One named data array with its number of components.
struct Array {
    name: &'static str,
    components: usize,
    values: Values,
}

impl Array {
    fn new(name: &'static str, components: usize, values: Values) -> Self {
        Self { name, components, values }
    }

    fn vtk_type(&self) -> &'static str {
        match self.values {
            Values::F64(_) => "Float64",
            Values::I64(_) => "Int64",
            Values::I32(_) => "Int32",
            Values::U8(_) => "UInt8",
        }
    }

    fn bytes(&self) -> Vec<u8> {
        match &self.values {
            Values::F64(v) => v.iter().flat_map(|x| x.to_le_bytes()).collect(),
            Values::I64(v) => v.iter().flat_map(|x| x.to_le_bytes()).collect(),
            Values::I32(v) => v.iter().flat_map(|x| x.to_le_bytes()).collect(),
            Values::U8(v) => v.clone(),
        }
    }

    /// The values as text, one tuple per line.
    fn ascii(&self, out: &mut String) {
        fn put<T>(out: &mut String, v: &[T], c: usize, f: impl Fn(&mut String, &T)) {
            for (k, x) in v.iter().enumerate() {
                out.push(if k % c == 0 { '\n' } else { ' ' });
                f(out, x);
            }
            out.push('\n');
        }
        let c = self.components.max(1);
        match &self.values {
            Values::F64(v) => put(out, v, c, |o, x| {
                let _ = write!(o, "{x:e}");
            }),
            Values::I64(v) => put(out, v, c, |o, x| {
                let _ = write!(o, "{x}");
            }),
            Values::I32(v) => put(out, v, c, |o, x| {
                let _ = write!(o, "{x}");
            }),
            Values::U8(v) => put(out, v, c, |o, x| {
                let _ = write!(o, "{x}");
            }),
        }
    }
}

/// Serialises an unstructured grid of `points` (3 components) and `cells` (connectivity,
/// offsets, types) with its point and cell data.
fn grid_bytes(points: Array, cells: [Array; 3], point_data: &[Array], cell_data: &[Array], time: f64, enc: VtuEncoding) -> Vec<u8> {
    let n_points = match &points.values {
        Values::F64(v) => v.len() / 3,
        _ => 0,
    };
    let n_cells = match &cells[2].values {
        Values::U8(v) => v.len(),
        _ => 0,
    };
    let mut xml = String::new();
    let mut blob: Vec<u8> = Vec::new();
    let mut decl = |a: &Array, xml: &mut String, extra: &str| {
        let head = format!(
            "        <DataArray type=\"{}\" Name=\"{}\" NumberOfComponents=\"{}\"{extra}",
            a.vtk_type(),
            a.name,
            a.components
        );
        match enc {
            VtuEncoding::Binary => {
                let _ = writeln!(xml, "{head} format=\"appended\" offset=\"{}\"/>", blob.len());
                let bytes = a.bytes();
                blob.extend_from_slice(&(bytes.len() as u64).to_le_bytes());
                blob.extend_from_slice(&bytes);
            }
            VtuEncoding::Ascii => {
                let _ = write!(xml, "{head} format=\"ascii\">");
                a.ascii(xml);
                xml.push_str("        </DataArray>\n");
            }
        }
    };
    let header = match enc {
        VtuEncoding::Binary => " byte_order=\"LittleEndian\" header_type=\"UInt64\"",
        VtuEncoding::Ascii => "",
    };
    xml.push_str("<?xml version=\"1.0\"?>\n");
    let _ = writeln!(xml, "<VTKFile type=\"UnstructuredGrid\" version=\"1.0\"{header}>");
    xml.push_str("  <UnstructuredGrid>\n    <FieldData>\n");
    decl(
        &Array::new("TimeValue", 1, Values::F64(vec![time])),
        &mut xml,
        " NumberOfTuples=\"1\"",
    );
    xml.push_str("    </FieldData>\n");
    let _ = writeln!(xml, "    <Piece NumberOfPoints=\"{n_points}\" NumberOfCells=\"{n_cells}\">");
    xml.push_str("      <PointData>\n");
    for a in point_data {
        decl(a, &mut xml, "");
    }
    xml.push_str("      </PointData>\n      <CellData>\n");
    for a in cell_data {
        decl(a, &mut xml, "");
    }
    xml.push_str("      </CellData>\n      <Points>\n");
    decl(&points, &mut xml, "");
    xml.push_str("      </Points>\n      <Cells>\n");
    for a in &cells {
        decl(a, &mut xml, "");
    }
    xml.push_str("      </Cells>\n    </Piece>\n  </UnstructuredGrid>\n");
    match enc {
        VtuEncoding::Binary => {
            xml.push_str("  <AppendedData encoding=\"raw\">\n   _");
            let mut out = xml.into_bytes();
            out.extend_from_slice(&blob);
            out.extend_from_slice(b"\n  </AppendedData>\n</VTKFile>\n");
            out
        }
        VtuEncoding::Ascii => {
            xml.push_str("</VTKFile>\n");
            xml.into_bytes()
        }
    }
}

/// The bonds of `set` as a `.vtu` file (bytes): one line cell per bond, intact or broken,
/// between the current centres (m) of its particles in `particles`, at simulated time `time`
/// (s); `domain` gives the periodic axes (minimum-image lines). See the module documentation
/// for the arrays and their units. Fails when a bonded particle no longer exists.
pub fn bonds_vtu<M: BondModel, R: FailureRule<M>>(
    set: &BondSet<M, R>,
    particles: &Particles,
    domain: &Domain,
    time: f64,
    encoding: VtuEncoding,
) -> anyhow::Result<Vec<u8>> {
    let by_id = particles.index_by_id();
    let find = |id: u64| -> anyhow::Result<usize> {
        match by_id.binary_search_by_key(&id, |x| x.0) {
            Ok(k) => Ok(by_id[k].1 as usize),
            Err(_) => anyhow::bail!("bonds output: particle {id} of a bond no longer exists"),
        }
    };
    // every bonded particle once, in id order
    let mut ids: Vec<u64> = set.id_a.iter().chain(&set.id_b).copied().collect();
    ids.sort_unstable();
    ids.dedup();
    let mut pos: Vec<Vec3> = Vec::with_capacity(ids.len());
    for &id in &ids {
        pos.push(particles.pos[find(id)?]);
    }
    let mut point_id: Vec<i64> = ids.iter().map(|&id| id as i64).collect();
    let mut image = vec![0u8; ids.len()];
    let point_of = |id: u64| ids.binary_search(&id).unwrap_or_default() as i64;
    let periodic = domain.periodic.iter().any(|p| *p);
    let len = domain.lengths();
    let inv_len = Vec3::new(1.0 / len.x, 1.0 / len.y, 1.0 / len.z);
    let events: HashMap<(u64, u64), &BreakEvent> = set.events.iter().map(|e| (e.ids, e)).collect();
    let n = set.len();
    let mut conn = Vec::with_capacity(2 * n);
    let (mut intact, mut mode, mut break_time, mut axial, mut radius) = (
        Vec::with_capacity(n),
        Vec::with_capacity(n),
        Vec::with_capacity(n),
        Vec::with_capacity(n),
        Vec::with_capacity(n),
    );
    for k in 0..n {
        let (a, b) = (set.id_a[k], set.id_b[k]);
        let (pa, pb) = (point_of(a), point_of(b));
        conn.push(pa);
        let raw = pos[pb as usize] - pos[pa as usize];
        let d = if periodic { domain.min_image(raw, &len, &inv_len) } else { raw };
        if d != raw {
            // the bond crosses a periodic boundary: end b at its image next to a
            conn.push(pos.len() as i64);
            pos.push(pos[pa as usize] + d);
            point_id.push(b as i64);
            image.push(1);
        } else {
            conn.push(pb);
        }
        let broken = set.broken[k];
        let event = if broken { events.get(&(a, b)) } else { None };
        intact.push(u8::from(!broken));
        mode.push(mode_code(broken, event.map(|e| e.mode)));
        break_time.push(event.map_or(-1.0, |e| e.time));
        axial.push(if broken { 0.0 } else { set.forces.get(k).map_or(0.0, |f| f.axial) });
        radius.push(set.reference[k].radius);
    }
    let points = Array::new("Points", 3, Values::F64(pos.iter().flat_map(|x| [x.x, x.y, x.z]).collect()));
    let cells = [
        Array::new("connectivity", 1, Values::I64(conn)),
        Array::new("offsets", 1, Values::I64((1..=n as i64).map(|c| 2 * c).collect())),
        Array::new("types", 1, Values::U8(vec![3u8; n])),
    ];
    let point_data = [
        Array::new("id", 1, Values::I64(point_id)),
        Array::new("image", 1, Values::U8(image)),
    ];
    let cell_data = [
        Array::new("id_a", 1, Values::I64(set.id_a.iter().map(|&x| x as i64).collect())),
        Array::new("id_b", 1, Values::I64(set.id_b.iter().map(|&x| x as i64).collect())),
        Array::new("intact", 1, Values::U8(intact)),
        Array::new("mode", 1, Values::I32(mode)),
        Array::new("break_time", 1, Values::F64(break_time)),
        Array::new("axial_force", 1, Values::F64(axial)),
        Array::new("radius", 1, Values::F64(radius)),
    ];
    Ok(grid_bytes(points, cells, &point_data, &cell_data, time, encoding))
}

/// Writes [`bonds_vtu`] to `path` atomically (see [`write_atomic`]).
pub fn write_bonds_vtu<M: BondModel, R: FailureRule<M>>(
    path: &Path,
    set: &BondSet<M, R>,
    particles: &Particles,
    domain: &Domain,
    time: f64,
    encoding: VtuEncoding,
) -> anyhow::Result<()> {
    let bytes = bonds_vtu(set, particles, domain, time, encoding)?;
    // write_atomic's errors name the path already
    Ok(write_atomic(path, &bytes)?)
}
