//! VTK XML output readable by ParaView and the VTK readers: coarse-grained fields as ImageData
//! (`.vti`, cell data) and the contact network as an UnstructuredGrid of lines (`.vtu`).
//!
//! Both writers take a [`VtkFormat`]: `ascii` (plain numbers) or `binary` (inline base64 of a
//! `UInt64` byte count followed by little-endian data, `header_type="UInt64"`, uncompressed).

use crate::fields::{Fields, Tensor};
use crate::snapshot::Snapshot;
use anyhow::Context;
use dem_core::Simulation;
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::Path;

/// Encoding of VTK data arrays.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum VtkFormat {
    /// Numbers as text.
    Ascii,
    /// Base64 of the raw little-endian bytes (smaller, exact).
    #[default]
    Binary,
}

fn base64(bytes: &[u8]) -> String {
    const T: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut s = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for ch in bytes.chunks(3) {
        let b = [ch[0], *ch.get(1).unwrap_or(&0), *ch.get(2).unwrap_or(&0)];
        let v = (b[0] as u32) << 16 | (b[1] as u32) << 8 | b[2] as u32;
        s.push(T[(v >> 18) as usize & 63] as char);
        s.push(T[(v >> 12) as usize & 63] as char);
        s.push(if ch.len() > 1 { T[(v >> 6) as usize & 63] as char } else { '=' });
        s.push(if ch.len() > 2 { T[v as usize & 63] as char } else { '=' });
    }
    s
}

/// Numeric types written to VTK arrays.
trait VtkNum: Copy + std::fmt::Display {
    const NAME: &'static str;
    fn le(self, out: &mut Vec<u8>);
}
impl VtkNum for f64 {
    const NAME: &'static str = "Float64";
    fn le(self, out: &mut Vec<u8>) {
        out.extend_from_slice(&self.to_le_bytes());
    }
}
impl VtkNum for i64 {
    const NAME: &'static str = "Int64";
    fn le(self, out: &mut Vec<u8>) {
        out.extend_from_slice(&self.to_le_bytes());
    }
}
impl VtkNum for u8 {
    const NAME: &'static str = "UInt8";
    fn le(self, out: &mut Vec<u8>) {
        out.push(self);
    }
}

fn array<T: VtkNum>(out: &mut String, name: &str, ncomp: usize, v: &[T], fmt: VtkFormat) {
    let f = match fmt {
        VtkFormat::Ascii => "ascii",
        VtkFormat::Binary => "binary",
    };
    let _ = write!(
        out,
        "        <DataArray type=\"{}\" Name=\"{name}\" NumberOfComponents=\"{ncomp}\" format=\"{f}\">\n          ",
        T::NAME
    );
    match fmt {
        VtkFormat::Ascii => {
            for (k, x) in v.iter().enumerate() {
                if k > 0 {
                    out.push(if k % 9 == 0 { '\n' } else { ' ' });
                }
                let _ = write!(out, "{x}");
            }
        }
        VtkFormat::Binary => {
            let mut bytes = Vec::with_capacity(8 + v.len() * 8);
            let mut data = Vec::with_capacity(v.len() * 8);
            for x in v {
                x.le(&mut data);
            }
            bytes.extend_from_slice(&(data.len() as u64).to_le_bytes());
            bytes.extend_from_slice(&data);
            out.push_str(&base64(&bytes));
        }
    }
    out.push_str("\n        </DataArray>\n");
}

fn tensor_flat(t: &Tensor, out: &mut Vec<f64>) {
    // VTK tensors: 9 components, row-major (xx, xy, xz, yx, ...).
    for r in 0..3 {
        for c in 0..3 {
            out.push(t[(r, c)]);
        }
    }
}

/// Writes fields as VTK ImageData (`.vti`) with cell data: `density` (kg/m³),
/// `volume_fraction` (−), `velocity` (m/s), `momentum_density` (kg/(m² s)), `stress`,
/// `contact_stress`, `kinetic_stress` (Pa, 9 components row-major, compressive positive),
/// `pressure`, `deviatoric_stress` (Pa) and `interaction_force_density` (N/m³), plus the
/// field-data `TimeValue` (s). The image has `cells` cells per axis (extent 0..n), origin at the
/// grid's lower corner (frame coordinates) and spacing the cell size (the full span on averaged
/// axes).
pub fn write_fields_vti(f: &Fields, path: &Path, fmt: VtkFormat) -> anyhow::Result<()> {
    let g = &f.grid;
    let h = g.spacing();
    let n = f.len();
    let mut s = String::new();
    let [nx, ny, nz] = g.cells;
    s.push_str(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"ImageData\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n",
    );
    let _ = writeln!(
        s,
        "  <ImageData WholeExtent=\"0 {nx} 0 {ny} 0 {nz}\" Origin=\"{} {} {}\" Spacing=\"{} {} {}\">",
        g.lo.x, g.lo.y, g.lo.z, h.x, h.y, h.z
    );
    s.push_str("    <FieldData>\n");
    let _ = writeln!(
        s,
        "        <DataArray type=\"Float64\" Name=\"TimeValue\" NumberOfTuples=\"1\" format=\"ascii\">{}</DataArray>",
        f.time
    );
    s.push_str("    </FieldData>\n");
    let _ = writeln!(
        s,
        "    <Piece Extent=\"0 {nx} 0 {ny} 0 {nz}\">\n      <PointData>\n      </PointData>"
    );
    s.push_str("      <CellData Scalars=\"density\" Vectors=\"velocity\" Tensors=\"stress\">\n");
    array(&mut s, "density", 1, &f.density, fmt);
    array(&mut s, "volume_fraction", 1, &f.volume_fraction, fmt);
    let vecs =
        |get: &dyn Fn(usize) -> dem_core::Vec3| -> Vec<f64> { (0..n).flat_map(|c| get(c).iter().copied().collect::<Vec<_>>()).collect() };
    array(&mut s, "velocity", 3, &vecs(&|c| f.velocity(c)), fmt);
    array(&mut s, "momentum_density", 3, &vecs(&|c| f.momentum[c]), fmt);
    let tens = |get: &dyn Fn(usize) -> Tensor| -> Vec<f64> {
        let mut v = Vec::with_capacity(9 * n);
        for c in 0..n {
            tensor_flat(&get(c), &mut v);
        }
        v
    };
    array(&mut s, "stress", 9, &tens(&|c| f.stress(c)), fmt);
    array(&mut s, "contact_stress", 9, &tens(&|c| f.contact_stress[c]), fmt);
    array(&mut s, "kinetic_stress", 9, &tens(&|c| f.kinetic_stress(c)), fmt);
    array(&mut s, "pressure", 1, &(0..n).map(|c| f.pressure(c)).collect::<Vec<_>>(), fmt);
    array(
        &mut s,
        "deviatoric_stress",
        1,
        &(0..n).map(|c| f.deviatoric(c)).collect::<Vec<_>>(),
        fmt,
    );
    array(&mut s, "interaction_force_density", 3, &vecs(&|c| f.interaction_force[c]), fmt);
    s.push_str("      </CellData>\n    </Piece>\n  </ImageData>\n</VTKFile>\n");
    std::fs::write(path, s).with_context(|| format!("{}: cannot write the VTI file", path.display()))
}

/// Writes the contact network of a snapshot as VTK UnstructuredGrid lines (`.vtu`): one line
/// per contact, from the centre of i to the centre of j as seen from i (rᵢ − b, the minimum
/// image, so contacts across a periodic face stay short), or from the particle centre to the
/// wall contact point. Cell data: `force_magnitude` |f| (N), `normal_force` f·b/|b| (N,
/// positive repulsive), `tangential_force` |f − (f·n̂)n̂| (N), `force` (N, on i), `branch`
/// (m, from the centre of i to the centre of j or to the wall contact point), `overlap`
/// (m, rᵢ + rⱼ − |branch| for a pair, rᵢ − |branch| for a wall; negative across an adhesive
/// gap), `kind` (0 pair, 1 wall), `id_i` (particle id) and `id_j` (particle id, or wall index).
/// Field data `TimeValue` (s).
pub fn write_contact_network(snap: &Snapshot, path: &Path, fmt: VtkFormat) -> anyhow::Result<()> {
    write_contact_network_with(snap, &[], path, fmt)
}

/// [`write_contact_network`] with extra cell arrays `(name, values)`: one value per contact,
/// the pairs first, then the wall contacts, in the snapshot's order (e.g. the contact laws'
/// history fields). A name must be new and plain (letters, digits, `_`); a length other than
/// the contact count is refused.
pub fn write_contact_network_with(snap: &Snapshot, extra: &[(String, Vec<f64>)], path: &Path, fmt: VtkFormat) -> anyhow::Result<()> {
    let n = snap.pairs.len() + snap.walls.len();
    for (name, vals) in extra {
        anyhow::ensure!(
            !name.is_empty() && name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_'),
            "contact network: extra array name `{name}`; allowed: letters, digits and `_`"
        );
        anyhow::ensure!(
            vals.len() == n,
            "contact network: array `{name}` has {} values for {n} contacts",
            vals.len()
        );
        anyhow::ensure!(
            vals.iter().all(|x| x.is_finite()),
            "contact network: array `{name}` holds a non-finite value"
        );
    }
    let mut pts = Vec::with_capacity(6 * n);
    let mut mag = Vec::with_capacity(n);
    let mut fnorm = Vec::with_capacity(n);
    let mut force = Vec::with_capacity(3 * n);
    let mut ftan = Vec::with_capacity(n);
    let mut branch = Vec::with_capacity(3 * n);
    let mut overlap = Vec::with_capacity(n);
    let mut kind = Vec::with_capacity(n);
    let mut idi = Vec::with_capacity(n);
    let mut idj = Vec::with_capacity(n);
    let mut radius: Vec<(u64, f64)> = snap.particles.iter().map(|p| (p.id, p.radius)).collect();
    radius.sort_unstable_by_key(|x| x.0);
    let r_of = |id: u64| radius.binary_search_by_key(&id, |x| x.0).map(|k| radius[k].1).unwrap_or(f64::NAN);
    let mut push = |a: dem_core::Vec3, b: dem_core::Vec3, f: dem_core::Vec3, k: u8, i: u64, j: u64, radii: f64| {
        pts.extend_from_slice(&[a.x, a.y, a.z, b.x, b.y, b.z]);
        mag.push(f.norm());
        // from i towards j (or the wall)
        let br = b - a;
        let len = br.norm();
        // the normal points from j to i: a repulsive force on i has f·(a − b) > 0
        let fn_ = if len > 0.0 { -f.dot(&br) / len } else { 0.0 };
        fnorm.push(fn_);
        let ft = if len > 0.0 { (f + br * (fn_ / len)).norm() } else { f.norm() };
        ftan.push(ft);
        branch.extend_from_slice(&[br.x, br.y, br.z]);
        overlap.push(radii - len);
        force.extend_from_slice(&[f.x, f.y, f.z]);
        kind.push(k);
        idi.push(i as i64);
        idj.push(j as i64);
    };
    for c in &snap.pairs {
        let b = snap.branch(c);
        push(c.xi, c.xi - b, c.force, 0, c.i, c.j, r_of(c.i) + r_of(c.j));
    }
    for c in &snap.walls {
        push(c.x, c.point, c.force, 1, c.id, c.wall as u64, r_of(c.id));
    }
    let conn: Vec<i64> = (0..2 * n as i64).collect();
    let offs: Vec<i64> = (1..=n as i64).map(|k| 2 * k).collect();
    let types = vec![3u8; n]; // VTK_LINE
    let mut s = String::new();
    s.push_str("<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n  <UnstructuredGrid>\n");
    s.push_str("    <FieldData>\n");
    let _ = writeln!(
        s,
        "        <DataArray type=\"Float64\" Name=\"TimeValue\" NumberOfTuples=\"1\" format=\"ascii\">{}</DataArray>",
        snap.time
    );
    s.push_str("    </FieldData>\n");
    let _ = writeln!(s, "    <Piece NumberOfPoints=\"{}\" NumberOfCells=\"{n}\">", 2 * n);
    s.push_str("      <Points>\n");
    array(&mut s, "Points", 3, &pts, fmt);
    s.push_str("      </Points>\n      <Cells>\n");
    array(&mut s, "connectivity", 1, &conn, fmt);
    array(&mut s, "offsets", 1, &offs, fmt);
    array(&mut s, "types", 1, &types, fmt);
    s.push_str("      </Cells>\n      <CellData Scalars=\"force_magnitude\" Vectors=\"force\">\n");
    array(&mut s, "force_magnitude", 1, &mag, fmt);
    array(&mut s, "normal_force", 1, &fnorm, fmt);
    array(&mut s, "tangential_force", 1, &ftan, fmt);
    array(&mut s, "force", 3, &force, fmt);
    array(&mut s, "branch", 3, &branch, fmt);
    array(&mut s, "overlap", 1, &overlap, fmt);
    array(&mut s, "kind", 1, &kind, fmt);
    array(&mut s, "id_i", 1, &idi, fmt);
    array(&mut s, "id_j", 1, &idj, fmt);
    for (name, vals) in extra {
        array(&mut s, name, 1, vals, fmt);
    }
    s.push_str("      </CellData>\n    </Piece>\n  </UnstructuredGrid>\n</VTKFile>\n");
    std::fs::write(path, s).with_context(|| format!("{}: cannot write the VTU file", path.display()))
}

/// Writes the contact network of a live simulation (see [`write_contact_network`]).
pub fn write_contact_network_vtu(sim: &Simulation, path: &Path, fmt: VtkFormat) -> anyhow::Result<()> {
    write_contact_network(&Snapshot::from_simulation(sim)?, path, fmt)
}
