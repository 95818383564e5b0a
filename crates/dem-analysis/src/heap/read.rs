//! Reading a run's snapshot for the heap analysis: the particle VTU (`particles_SSSSSSSSS.vtu`,
//! VTK XML unstructured grid, appended raw binary, little endian, `UInt64` headers, as dem-io
//! writes it) and, when present, the clump table of the same step (`clumps_SSSSSSSSS.csv`).
//!
//! Only the arrays the analysis needs are decoded: `Points` (m), `radius` (m), `id`, and with
//! clumps `clump_id` (−1 for a free sphere); the clump table gives each clump's centre of mass
//! `x_m, y_m, z_m` (m) and `mass_kg` (kg). Every problem is a
//! [`CgInputError`](crate::validate::CgInputError) naming the file.

use super::{Bed, ClumpRow, Member};
use crate::validate::bad;
use dem_core::Vec3;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// One `<DataArray>` declaration of the XML header.
struct Decl {
    name: String,
    vtk_type: String,
    components: usize,
    offset: usize,
}

fn attr(tag: &str, key: &str) -> Option<String> {
    let pat = format!(" {key}=\"");
    let k = tag.find(&pat)? + pat.len();
    let end = tag[k..].find('"')? + k;
    Some(tag[k..end].to_string())
}

/// The particle snapshot `path` (members of clumps and free spheres), the simulated time (s)
/// from its `TimeValue` field data when present (else NaN).
pub(super) fn read_particles_vtu(path: &Path) -> anyhow::Result<(f64, Vec<Member>)> {
    let name = path.display();
    let bytes = std::fs::read(path).map_err(|e| bad(format!("{name}: cannot read the particle snapshot: {e}")))?;
    let find =
        |from: usize, pat: &[u8]| -> Option<usize> { bytes.get(from..)?.windows(pat.len()).position(|w| w == pat).map(|k| k + from) };
    let marker = find(0, b"<AppendedData encoding=\"raw\">")
        .ok_or_else(|| bad(format!("{name}: not a VTU file with raw appended data (as `dem run` writes them)")))?;
    let blob = find(marker, b"_").ok_or_else(|| bad(format!("{name}: no `_` marker in the appended data")))? + 1;
    let xml = String::from_utf8_lossy(&bytes[..marker]);
    if !xml.contains("type=\"UnstructuredGrid\"") || !xml.contains("header_type=\"UInt64\"") {
        return Err(bad(format!(
            "{name}: not an UnstructuredGrid with UInt64 headers (as `dem run` writes particle snapshots)"
        )));
    }
    let n: usize = xml
        .find("<Piece ")
        .and_then(|k| attr(&xml[k..], "NumberOfPoints"))
        .and_then(|s| s.parse().ok())
        .ok_or_else(|| bad(format!("{name}: no <Piece NumberOfPoints=...>")))?;
    let mut decls = Vec::new();
    for tag in xml.split("<DataArray").skip(1) {
        let tag = tag.split('>').next().unwrap_or("");
        let (Some(nm), Some(t), Some(off)) = (attr(tag, "Name"), attr(tag, "type"), attr(tag, "offset")) else {
            continue;
        };
        let components = attr(tag, "NumberOfComponents").and_then(|c| c.parse().ok()).unwrap_or(1);
        let offset = off
            .parse()
            .map_err(|_| bad(format!("{name}: array `{nm}` has a bad offset `{off}`")))?;
        decls.push(Decl {
            name: nm,
            vtk_type: t,
            components,
            offset,
        });
    }
    let array = |want: &str, comps: usize, n: usize| -> anyhow::Result<Option<Vec<f64>>> {
        let Some(d) = decls.iter().find(|d| d.name == want) else {
            return Ok(None);
        };
        if d.components != comps {
            return Err(bad(format!(
                "{name}: array `{want}` has {} components, {comps} expected",
                d.components
            )));
        }
        let start = blob
            .checked_add(d.offset)
            .filter(|s| s.checked_add(8).is_some_and(|e| e <= bytes.len()))
            .ok_or_else(|| bad(format!("{name}: array `{want}` lies past the end of the file")))?;
        let mut w = [0u8; 8];
        w.copy_from_slice(&bytes[start..start + 8]);
        let len = u64::from_le_bytes(w) as usize;
        let width = match d.vtk_type.as_str() {
            "Float64" | "Int64" => 8,
            "Int32" => 4,
            other => {
                return Err(bad(format!(
                    "{name}: array `{want}` has type {other}; Float64, Int64 or Int32 expected"
                )))
            }
        };
        if len != n * comps * width || start + 8 + len > bytes.len() {
            return Err(bad(format!(
                "{name}: array `{want}` holds {len} bytes, {} expected for {n} points (truncated file?)",
                n * comps * width
            )));
        }
        let raw = &bytes[start + 8..start + 8 + len];
        let v = raw
            .chunks_exact(width)
            .map(|c| match (d.vtk_type.as_str(), c.len()) {
                ("Float64", 8) => f64::from_le_bytes(c.try_into().unwrap_or([0; 8])),
                ("Int64", 8) => i64::from_le_bytes(c.try_into().unwrap_or([0; 8])) as f64,
                _ => i32::from_le_bytes(c.try_into().unwrap_or([0; 4])) as f64,
            })
            .collect();
        Ok(Some(v))
    };
    let pts = array("Points", 3, n)?.ok_or_else(|| bad(format!("{name}: no `Points` array")))?;
    let radius = array("radius", 1, n)?.ok_or_else(|| bad(format!("{name}: no `radius` array (not a particle snapshot?)")))?;
    let ids = array("id", 1, n)?;
    let clump = array("clump_id", 1, n)?;
    let time = array("TimeValue", 1, 1)
        .ok()
        .flatten()
        .and_then(|t| t.first().copied())
        .unwrap_or(f64::NAN);
    let mut members = Vec::with_capacity(n);
    for k in 0..n {
        let pos = Vec3::new(pts[3 * k], pts[3 * k + 1], pts[3 * k + 2]);
        let r = radius[k];
        if !(pos.iter().all(|c| c.is_finite()) && r.is_finite() && r > 0.0) {
            return Err(bad(format!(
                "{name}: particle {k} has a non-finite position or a radius ≤ 0 ({r} m)"
            )));
        }
        members.push(Member {
            id: ids.as_ref().map_or(k as u64, |v| v[k] as u64),
            pos,
            radius: r,
            clump: clump.as_ref().and_then(|c| (c[k] >= 0.0).then_some(c[k] as u64)),
        });
    }
    Ok((time, members))
}

/// The clump table `path` (header row with `clump_id`, `x_m`, `y_m`, `z_m`, `mass_kg`).
pub(super) fn read_clump_table(path: &Path) -> anyhow::Result<Vec<ClumpRow>> {
    let name = path.display();
    let text = std::fs::read_to_string(path).map_err(|e| bad(format!("{name}: cannot read the clump table: {e}")))?;
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty() && !l.starts_with('#'));
    let (_, head) = lines.next().ok_or_else(|| bad(format!("{name}: empty clump table")))?;
    let cols: Vec<&str> = head.split(',').map(str::trim).collect();
    let col = |c: &str| {
        cols.iter()
            .position(|h| *h == c)
            .ok_or_else(|| bad(format!("{name}: the clump table has no column `{c}` (header: {head})")))
    };
    let idx = [col("clump_id")?, col("x_m")?, col("y_m")?, col("z_m")?, col("mass_kg")?];
    let mut rows = Vec::new();
    for (ln, line) in lines {
        let f: Vec<&str> = line.split(',').map(str::trim).collect();
        let get = |j: usize| -> anyhow::Result<f64> {
            let s = f.get(idx[j]).copied().unwrap_or("");
            s.parse::<f64>().ok().filter(|v| v.is_finite()).ok_or_else(|| {
                bad(format!(
                    "{name}:{}: column `{}` = `{s}` is not a finite number",
                    ln + 1,
                    cols[idx[j]]
                ))
            })
        };
        let id = get(0)?;
        if id < 0.0 || id.fract() != 0.0 {
            return Err(bad(format!("{name}:{}: `clump_id` = {id}: not a clump index", ln + 1)));
        }
        let mass = get(4)?;
        if mass <= 0.0 {
            return Err(bad(format!("{name}:{}: `mass_kg` = {mass}: allowed > 0", ln + 1)));
        }
        rows.push(ClumpRow {
            id: id as u64,
            com: Vec3::new(get(1)?, get(2)?, get(3)?),
            mass,
        });
    }
    Ok(rows)
}

/// The last particle snapshot of a run's output folder: the `particles_SSSSSSSSS.vtu` of the
/// largest step, with the clump table of that step when it exists.
pub(super) fn final_snapshot(dir: &Path) -> anyhow::Result<(PathBuf, Option<PathBuf>)> {
    let rd = std::fs::read_dir(dir).map_err(|e| bad(format!("{}: cannot read the output folder: {e}", dir.display())))?;
    let mut best: Option<(u64, String)> = None;
    for e in rd.flatten() {
        let f = e.file_name().to_string_lossy().to_string();
        let Some(step) = f
            .strip_prefix("particles_")
            .and_then(|s| s.strip_suffix(".vtu"))
            .filter(|s| !s.is_empty() && s.bytes().all(|b| b.is_ascii_digit()))
            .and_then(|s| s.parse::<u64>().ok())
        else {
            continue;
        };
        if best.as_ref().is_none_or(|(b, _)| step > *b) {
            best = Some((step, f));
        }
    }
    let (step, f) = best.ok_or_else(|| {
        bad(format!(
            "{}: no particle snapshot `particles_SSSSSSSSS.vtu` in this folder (the output folder of `dem run`?)",
            dir.display()
        ))
    })?;
    let table = dir.join(format!("clumps_{step:09}.csv"));
    Ok((dir.join(f), table.is_file().then_some(table)))
}

/// Reads the snapshot and the optional clump table into a [`Bed`], checking that every clump
/// of the members has a row when a table is given.
pub(super) fn read_bed(vtu: &Path, clumps: Option<&Path>) -> anyhow::Result<Bed> {
    let (time, members) = read_particles_vtu(vtu)?;
    let clumps = match clumps {
        Some(p) => {
            let rows = read_clump_table(p)?;
            let ids: HashMap<u64, ()> = rows.iter().map(|r| (r.id, ())).collect();
            if let Some(m) = members.iter().find(|m| m.clump.is_some_and(|c| !ids.contains_key(&c))) {
                return Err(bad(format!(
                    "{}: clump {} (member id {} of {}) has no row: a clump table of another step?",
                    p.display(),
                    m.clump.unwrap_or_default(),
                    m.id,
                    vtu.display()
                )));
            }
            rows
        }
        None => Vec::new(),
    };
    Ok(Bed { time, members, clumps })
}
