//! "No non-finite number in any output file": a scan of every file below a folder, shared by
//! the bad-input corpus runner (`bad_inputs.rs`) and the mutation test (`mutations.rs`).
//!
//! What is checked, by file kind:
//!
//! - **Checkpoints** (files starting with the checkpoint magic `DEMCKPT\n`): read with
//!   `dem_io::checkpoint::read` (so a half-written or corrupt checkpoint fails too), then the
//!   time, the time step, every particle's position, velocity, angular velocity, force, torque,
//!   orientation, radius and mass and every wall load must be finite. Other fields (e.g. the
//!   next output time, which is infinite when an output is off) are not checked.
//! - **VTK XML** (`.vtu`, `.vti`, `.pvd`, ...: files starting with `<?xml` or `<VTKFile`): every
//!   `Float32`/`Float64` `DataArray` is decoded, whether `ascii`, inline `binary` (base64) or
//!   `appended` raw data (with the file's `header_type`, UInt32 or UInt64), and every value must
//!   be finite; the XML text itself gets the token scan below (PVD `timestep="NaN"`).
//! - **Other text files** (valid UTF-8: CSV, JSON, logs): the text is split into tokens at
//!   every character that cannot be part of a number or a word (`[A-Za-z0-9_.+-]`), and no
//!   token may parse as a non-finite `f64` (`NaN`, `nan`, `inf`, `-inf`, `+Infinity`,
//!   `1e999`, ...). Words that merely contain such letters (`info`, `nanosecond`) pass.
//!   serde_json writes a non-finite number as `null`, which this scan cannot tell from a
//!   legitimate null: JSON is only as safe as its writer.
//! - **TOML files** are skipped: they are copies of the input (`scenario.toml`), where
//!   `youngs_modulus = inf` is legitimate.
//! - **Other binary files** (PNG plots, ...) are skipped.
#![allow(dead_code)]

use std::path::{Path, PathBuf};

/// Every problem found below `dir`: one line per file, "path: what".
pub fn scan_dir(dir: &Path) -> Vec<String> {
    let mut files = Vec::new();
    collect(dir, &mut files);
    files.sort();
    let mut problems = Vec::new();
    for f in files {
        if let Some(p) = scan_file(&f) {
            problems.push(format!("{}: {p}", f.display()));
        }
    }
    problems
}

fn collect(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(rd) = std::fs::read_dir(dir) else { return };
    for e in rd.flatten() {
        let Ok(t) = e.file_type() else { continue };
        if t.is_dir() {
            collect(&e.path(), out);
        } else if t.is_file() {
            out.push(e.path());
        }
    }
}

/// The first problem in one file, if any.
pub fn scan_file(path: &Path) -> Option<String> {
    if path.extension().is_some_and(|e| e.eq_ignore_ascii_case("toml")) {
        return None;
    }
    let bytes = match std::fs::read(path) {
        Ok(b) => b,
        Err(e) => return Some(format!("cannot read: {e}")),
    };
    if bytes.starts_with(dem_io::checkpoint::MAGIC) {
        return scan_checkpoint(path);
    }
    if bytes.starts_with(b"<?xml") || bytes.starts_with(b"<VTKFile") {
        return scan_vtk(&bytes);
    }
    match std::str::from_utf8(&bytes) {
        Ok(text) => scan_text(text),
        Err(_) => None,
    }
}

/// The first token of `text` that parses as a non-finite number.
pub fn scan_text(text: &str) -> Option<String> {
    let is_part = |c: char| c.is_ascii_alphanumeric() || matches!(c, '_' | '.' | '+' | '-');
    for (k, line) in text.lines().enumerate() {
        for tok in line.split(|c: char| !is_part(c)) {
            if tok.is_empty() || !tok.chars().any(|c| c.is_ascii_alphanumeric()) {
                continue;
            }
            if let Ok(x) = tok.parse::<f64>() {
                if !x.is_finite() {
                    return Some(format!("line {}: non-finite number `{tok}` in `{}`", k + 1, clip(line, 160)));
                }
            }
        }
    }
    None
}

fn clip(s: &str, n: usize) -> String {
    if s.chars().count() <= n {
        s.to_string()
    } else {
        format!("{}…", s.chars().take(n).collect::<String>())
    }
}

fn scan_checkpoint(path: &Path) -> Option<String> {
    let ck = match dem_io::checkpoint::read(path) {
        Ok(c) => c,
        Err(e) => return Some(format!("checkpoint cannot be read back: {e:#}")),
    };
    if !ck.time.is_finite() || !ck.dt.is_finite() {
        return Some(format!("checkpoint time {} or dt {} is not finite", ck.time, ck.dt));
    }
    let p = &ck.particles;
    let vecs = [
        ("position", &p.pos),
        ("velocity", &p.vel),
        ("angular velocity", &p.omega),
        ("force", &p.force),
        ("torque", &p.torque),
    ];
    for (name, v) in vecs {
        if let Some(k) = v.iter().position(|x| !(x.x.is_finite() && x.y.is_finite() && x.z.is_finite())) {
            return Some(format!("checkpoint: particle id {} has {name} {:?}", id_of(&p.id, k), v[k]));
        }
    }
    for (name, v) in [("radius", &p.radius), ("mass", &p.mass)] {
        if let Some(k) = v.iter().position(|x| !x.is_finite()) {
            return Some(format!("checkpoint: particle id {} has {name} {}", id_of(&p.id, k), v[k]));
        }
    }
    if let Some(k) = p.orientation.iter().position(|q| !q.coords.iter().all(|c| c.is_finite())) {
        return Some(format!("checkpoint: particle id {} has a non-finite orientation", id_of(&p.id, k)));
    }
    if let Some(k) = ck.wall_loads.iter().position(|l| !l.iter().all(|c| c.is_finite())) {
        return Some(format!("checkpoint: wall {k} has load {:?}", ck.wall_loads[k]));
    }
    None
}

fn id_of(ids: &[u64], k: usize) -> String {
    ids.get(k).map_or_else(|| format!("#{k}"), |i| i.to_string())
}

/// An XML attribute's value in one tag.
fn attr<'a>(tag: &'a str, name: &str) -> Option<&'a str> {
    let key = format!(" {name}=\"");
    let start = tag.find(&key)? + key.len();
    let len = tag[start..].find('"')?;
    Some(&tag[start..start + len])
}

fn scan_vtk(bytes: &[u8]) -> Option<String> {
    // the XML part ends where raw appended data begins (after `<AppendedData ...>` and `_`)
    let (xml_end, blob) = match find(bytes, b"<AppendedData") {
        Some(a) => match bytes[a..].iter().position(|&b| b == b'_') {
            Some(u) => (a, Some(&bytes[a + u + 1..])),
            None => return Some("AppendedData without its `_` marker".into()),
        },
        None => (bytes.len(), None),
    };
    let Ok(xml) = std::str::from_utf8(&bytes[..xml_end]) else {
        return Some("the XML part is not UTF-8".into());
    };
    if let Some(p) = scan_text(xml) {
        return Some(p);
    }
    let header64 = !xml.contains("header_type=\"UInt32\"");
    let mut rest = xml;
    while let Some(s) = rest.find("<DataArray") {
        let after = &rest[s..];
        let Some(e) = after.find('>') else {
            return Some("unterminated DataArray tag".into());
        };
        let tag = &after[..e];
        rest = &after[e + 1..];
        let name = attr(tag, "Name").unwrap_or("?");
        let width = match attr(tag, "type") {
            Some("Float64") => 8,
            Some("Float32") => 4,
            _ => continue,
        };
        let data: Vec<u8> = match attr(tag, "format") {
            Some("appended") => {
                let Some(blob) = blob else {
                    return Some(format!("array `{name}`: appended without AppendedData"));
                };
                let Some(off) = attr(tag, "offset").and_then(|o| o.parse::<usize>().ok()) else {
                    return Some(format!("array `{name}`: no offset"));
                };
                match block(blob, off, header64) {
                    Some(d) => d.to_vec(),
                    None => return Some(format!("array `{name}`: appended block at offset {off} runs past the file")),
                }
            }
            Some("binary") => {
                let body = &rest[..rest.find("</DataArray>").unwrap_or(rest.len())];
                let Some(raw) = base64(body.trim()) else {
                    return Some(format!("array `{name}`: bad base64"));
                };
                match block(&raw, 0, header64) {
                    Some(d) => d.to_vec(),
                    None => return Some(format!("array `{name}`: binary block shorter than its header says")),
                }
            }
            _ => continue, // ascii: covered by the token scan
        };
        let bad = data.chunks_exact(width).position(|c| {
            if width == 8 {
                let mut w = [0u8; 8];
                w.copy_from_slice(c);
                !f64::from_le_bytes(w).is_finite()
            } else {
                let mut w = [0u8; 4];
                w.copy_from_slice(c);
                !f32::from_le_bytes(w).is_finite()
            }
        });
        if let Some(k) = bad {
            return Some(format!("array `{name}`: value {k} is not finite"));
        }
    }
    None
}

/// The data of one VTK binary block (length header, then the bytes).
fn block(b: &[u8], off: usize, header64: bool) -> Option<&[u8]> {
    let h = if header64 { 8 } else { 4 };
    let head = b.get(off..off.checked_add(h)?)?;
    let len = if header64 {
        let mut w = [0u8; 8];
        w.copy_from_slice(head);
        usize::try_from(u64::from_le_bytes(w)).ok()?
    } else {
        let mut w = [0u8; 4];
        w.copy_from_slice(head);
        u32::from_le_bytes(w) as usize
    };
    let start = off + h;
    b.get(start..start.checked_add(len)?)
}

fn find(hay: &[u8], needle: &[u8]) -> Option<usize> {
    hay.windows(needle.len()).position(|w| w == needle)
}

/// Standard base64 (with padding, whitespace ignored).
fn base64(s: &str) -> Option<Vec<u8>> {
    let val = |c: u8| -> Option<u32> {
        Some(match c {
            b'A'..=b'Z' => (c - b'A') as u32,
            b'a'..=b'z' => (c - b'a' + 26) as u32,
            b'0'..=b'9' => (c - b'0' + 52) as u32,
            b'+' => 62,
            b'/' => 63,
            _ => return None,
        })
    };
    let clean: Vec<u8> = s.bytes().filter(|c| !c.is_ascii_whitespace()).collect();
    let mut out = Vec::with_capacity(clean.len() / 4 * 3);
    for chunk in clean.chunks(4) {
        let pad = chunk.iter().filter(|&&c| c == b'=').count();
        let mut acc = 0u32;
        for (k, &c) in chunk.iter().enumerate() {
            let v = if c == b'=' { 0 } else { val(c)? };
            acc |= v << (18 - 6 * k);
        }
        let n = chunk.len().saturating_sub(1).saturating_sub(pad);
        for k in 0..n {
            out.push((acc >> (16 - 8 * k)) as u8);
        }
    }
    Some(out)
}

#[cfg(test)]
mod self_test {
    use super::*;

    #[test]
    fn the_token_scan_finds_non_finite_numbers_only() {
        assert!(scan_text("step,time\n0,1.5e-3\n").is_none());
        assert!(scan_text("info: nanosecond inference").is_none());
        assert!(scan_text("{\"x\": 1.0, \"name\": \"infinite\"}").is_none());
        for bad in ["1,NaN,2", "x = inf", "[-inf]", "t=\"nan\"", "1e999", "+Infinity"] {
            assert!(scan_text(bad).is_some(), "{bad}");
        }
    }

    #[test]
    fn base64_round_trips() {
        assert_eq!(base64("aGVsbG8=").unwrap(), b"hello");
        assert_eq!(base64("aGVsbG8h").unwrap(), b"hello!");
        assert_eq!(base64("aGk=").unwrap(), b"hi");
    }
}
