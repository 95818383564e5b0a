//! CSV tables of fields and PNG plots of 1-D profiles.
//!
//! The PNG plots use `plotters` with its bitmap backend only and **no font backend**: the
//! `ttf` feature needs system fonts and `ab_glyph` needs a font file, neither of which a build
//! may rely on, and plotters' fallback font panics when asked to draw text. So nothing is drawn
//! through plotters' text path; tick values are drawn with a small built-in digit glyph table
//! (0-9, `.`, `-`, `e`), and the names and units of the curves go into the CSV written beside
//! the plot.

use crate::fields::Fields;
use anyhow::{bail, Context};
use plotters::prelude::*;
use std::fmt::Write as _;
use std::path::Path;

/// Names of the CSV columns (and of the quantities [`column_value`] knows), after the cell
/// columns `i,j,k,x,y,z`: density (kg/m³), volume_fraction (−), vx, vy, vz (m/s), pressure,
/// deviatoric_stress (Pa), total stress s_rc, contact stress sc_rc, kinetic stress sk_rc (Pa,
/// compressive positive; r = force component, c = branch component), and the interaction force
/// density tx, ty, tz (N/m³).
pub fn columns() -> Vec<String> {
    let mut v: Vec<String> = ["density", "volume_fraction", "vx", "vy", "vz", "pressure", "deviatoric_stress"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    for p in ["s", "sc", "sk"] {
        for r in ["x", "y", "z"] {
            for c in ["x", "y", "z"] {
                v.push(format!("{p}_{r}{c}"));
            }
        }
    }
    v.extend(["tx", "ty", "tz"].iter().map(|s| s.to_string()));
    v
}

/// The value of quantity `name` (one of [`columns`]) in cell `c`, in the units listed there;
/// `None` for an unknown name.
pub fn column_value(f: &Fields, name: &str, c: usize) -> Option<f64> {
    let ax = |ch: u8| match ch {
        b'x' => Some(0),
        b'y' => Some(1),
        b'z' => Some(2),
        _ => None,
    };
    Some(match name {
        "density" => f.density[c],
        "volume_fraction" => f.volume_fraction[c],
        "vx" | "vy" | "vz" => f.velocity(c)[ax(name.as_bytes()[1])?],
        "tx" | "ty" | "tz" => f.interaction_force[c][ax(name.as_bytes()[1])?],
        "pressure" => f.pressure(c),
        "deviatoric_stress" => f.deviatoric(c),
        _ => {
            let (p, rc) = name.split_once('_')?;
            let b = rc.as_bytes();
            if b.len() != 2 {
                return None;
            }
            let (r, col) = (ax(b[0])?, ax(b[1])?);
            match p {
                "s" => f.stress(c)[(r, col)],
                "sc" => f.contact_stress[c][(r, col)],
                "sk" => f.kinetic_stress(c)[(r, col)],
                _ => return None,
            }
        }
    })
}

/// Writes the fields as CSV: `#` lines with the grid and the units, a header row
/// `i,j,k,x,y,z,` + [`columns`], one row per cell (x fastest), cell centres in m (frame
/// coordinates), numbers in shortest round-trip form.
pub fn write_fields_csv(f: &Fields, path: &Path) -> anyhow::Result<()> {
    let g = &f.grid;
    let cols = columns();
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# dem-analysis coarse-grained fields: cell averages over {} snapshot(s), mean time {} s",
        f.snapshots, f.time
    );
    let _ = writeln!(
        s,
        "# grid lo = {} {} {} m, hi = {} {} {} m, cells = {:?}, averaged axes = {:?}",
        g.lo.x, g.lo.y, g.lo.z, g.hi.x, g.hi.y, g.hi.z, g.cells, g.average
    );
    let _ = writeln!(s, "# units: density kg/m^3, volume_fraction -, v m/s, stresses Pa (compressive positive; s_rc: force component r, branch component c), t N/m^3");
    let _ = writeln!(s, "i,j,k,x,y,z,{}", cols.join(","));
    for c in 0..f.len() {
        let [i, j, k] = g.ijk(c);
        let x = g.centre(c);
        let _ = write!(s, "{i},{j},{k},{},{},{}", x.x, x.y, x.z);
        for n in &cols {
            let _ = write!(s, ",{}", column_value(f, n, c).unwrap_or(f64::NAN));
        }
        s.push('\n');
    }
    std::fs::write(path, s).with_context(|| format!("{}: cannot write the fields CSV", path.display()))
}

/// 3×5 glyphs, rows top to bottom, 3 bits each (bit 2 = left column).
fn glyph(ch: char) -> Option<[u8; 5]> {
    Some(match ch {
        '0' => [7, 5, 5, 5, 7],
        '1' => [2, 6, 2, 2, 7],
        '2' => [7, 1, 7, 4, 7],
        '3' => [7, 1, 7, 1, 7],
        '4' => [5, 5, 7, 1, 1],
        '5' => [7, 4, 7, 1, 7],
        '6' => [7, 4, 7, 5, 7],
        '7' => [7, 1, 1, 1, 1],
        '8' => [7, 5, 7, 5, 7],
        '9' => [7, 5, 7, 1, 7],
        '.' => [0, 0, 0, 0, 2],
        '-' => [0, 0, 7, 0, 0],
        'e' => [0, 7, 7, 4, 7],
        _ => return None,
    })
}

/// Pixel size of one glyph cell.
const PX: i32 = 2;

fn text_width(s: &str) -> i32 {
    s.chars().count() as i32 * 4 * PX
}

fn draw_text<DB: DrawingBackend>(area: &DrawingArea<DB, plotters::coord::Shift>, s: &str, x: i32, y: i32) -> anyhow::Result<()> {
    for (n, ch) in s.chars().enumerate() {
        let Some(g) = glyph(ch) else { continue };
        for (r, bits) in g.iter().enumerate() {
            for col in 0..3 {
                if bits >> (2 - col) & 1 == 1 {
                    let x0 = x + (n as i32 * 4 + col) * PX;
                    let y0 = y + r as i32 * PX;
                    area.draw(&Rectangle::new([(x0, y0), (x0 + PX, y0 + PX)], BLACK.filled()))
                        .map_err(|e| anyhow::anyhow!("png: {e}"))?;
                }
            }
        }
    }
    Ok(())
}

/// Tick positions: a 1-2-5 step giving about five ticks over [lo, hi].
fn ticks(lo: f64, hi: f64) -> Vec<f64> {
    let span = hi - lo;
    let raw = span / 5.0;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|m| m * mag)
        .find(|s| *s >= raw)
        .unwrap_or(10.0 * mag);
    let mut v = Vec::new();
    let mut t = (lo / step).ceil() * step;
    while t <= hi + 1e-9 * span {
        v.push(if t.abs() < 1e-12 * step { 0.0 } else { t });
        t += step;
    }
    v
}

/// Short tick label: plain decimals for 1e-3 ≤ |v| < 1e5, else mantissa `e` exponent.
fn label(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    if (1e-3..1e5).contains(&a) {
        let s = format!("{:.4}", v);
        let s = s.trim_end_matches('0').trim_end_matches('.');
        s.to_string()
    } else {
        let e = a.log10().floor() as i32;
        let m = v / 10f64.powi(e);
        let ms = format!("{:.2}", m);
        format!("{}e{}", ms.trim_end_matches('0').trim_end_matches('.'), e)
    }
}

/// Plots 1-D profiles as a PNG of `size` pixels: the coordinate (m) on the vertical axis, the
/// values on the horizontal axis, one polyline per curve in its RGB colour, a frame with ticks
/// and numeric tick labels (no text otherwise; see the module docs).
pub fn write_profile_png(path: &Path, coord: &[f64], curves: &[(&[f64], [u8; 3])], size: (u32, u32)) -> anyhow::Result<()> {
    if coord.len() < 2 {
        bail!("png profile: need at least two points, got {}", coord.len());
    }
    if curves.is_empty() || curves.iter().any(|(v, _)| v.len() != coord.len()) {
        bail!("png profile: every curve needs one value per coordinate ({})", coord.len());
    }
    let (w, h) = (size.0 as i32, size.1 as i32);
    if w < 200 || h < 150 {
        bail!("png profile: size {size:?} too small; allowed: at least 200 × 150 pixels");
    }
    let (y0, y1) = coord
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |a, &x| (a.0.min(x), a.1.max(x)));
    let (mut x0, mut x1) = curves
        .iter()
        .flat_map(|(v, _)| v.iter())
        .filter(|x| x.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |a, &x| (a.0.min(x), a.1.max(x)));
    if !x0.is_finite() {
        bail!("png profile: no finite values");
    }
    if x1 - x0 <= 1e-300 + 1e-12 * x1.abs() {
        x0 -= 0.5 * x0.abs().max(1.0);
        x1 += 0.5 * x1.abs().max(1.0);
    }
    let pad = 0.03 * (x1 - x0);
    let (x0, x1) = (x0 - pad, x1 + pad);
    let (left, right, top, bottom) = (80, w - 20, 20, h - 40);
    let px = |x: f64| left + ((x - x0) / (x1 - x0) * (right - left) as f64).round() as i32;
    let py = |y: f64| bottom - ((y - y0) / (y1 - y0) * (bottom - top) as f64).round() as i32;
    let root = BitMapBackend::new(path, size).into_drawing_area();
    let err = |e: DrawingAreaErrorKind<_>| anyhow::anyhow!("png {}: {e}", path.display());
    root.fill(&WHITE).map_err(err)?;
    root.draw(&Rectangle::new([(left, top), (right, bottom)], BLACK.stroke_width(1)))
        .map_err(err)?;
    let grey = RGBColor(220, 220, 220);
    for t in ticks(x0, x1) {
        let x = px(t);
        root.draw(&PathElement::new(vec![(x, top), (x, bottom)], grey.stroke_width(1)))
            .map_err(err)?;
        root.draw(&PathElement::new(vec![(x, bottom), (x, bottom + 5)], BLACK.stroke_width(1)))
            .map_err(err)?;
        let s = label(t);
        draw_text(&root, &s, x - text_width(&s) / 2, bottom + 9)?;
    }
    for t in ticks(y0, y1) {
        let y = py(t);
        root.draw(&PathElement::new(vec![(left, y), (right, y)], grey.stroke_width(1)))
            .map_err(err)?;
        root.draw(&PathElement::new(vec![(left - 5, y), (left, y)], BLACK.stroke_width(1)))
            .map_err(err)?;
        let s = label(t);
        draw_text(&root, &s, left - 9 - text_width(&s), y - 5)?;
    }
    for (v, c) in curves {
        let pts: Vec<(i32, i32)> = coord
            .iter()
            .zip(v.iter())
            .filter(|(_, x)| x.is_finite())
            .map(|(&y, &x)| (px(x), py(y)))
            .collect();
        root.draw(&PathElement::new(pts, RGBColor(c[0], c[1], c[2]).stroke_width(2)))
            .map_err(err)?;
    }
    root.present().map_err(err)?;
    Ok(())
}

/// Plots the profile of quantities (names of [`columns`]) along `axis` of 1-D fields as a PNG,
/// in the colours blue, red, green, black, orange (then repeating).
pub fn write_fields_profile_png(f: &Fields, axis: usize, names: &[String], path: &Path) -> anyhow::Result<()> {
    const COLOURS: [[u8; 3]; 5] = [[31, 119, 180], [214, 39, 40], [44, 160, 44], [0, 0, 0], [255, 127, 14]];
    let mut curves = Vec::new();
    let mut coord = Vec::new();
    for n in names {
        if column_value(f, n, 0).is_none() {
            bail!("png profile: unknown quantity `{n}`; allowed: {}", columns().join(", "));
        }
        let (z, v) = f.profile(axis, |f, c| column_value(f, n, c).unwrap_or(f64::NAN))?;
        coord = z;
        curves.push(v);
    }
    let refs: Vec<(&[f64], [u8; 3])> = curves.iter().enumerate().map(|(k, v)| (v.as_slice(), COLOURS[k % 5])).collect();
    write_profile_png(path, &coord, &refs, (640, 480))
}
