//! CSV tables of fields and PNG plots of 1-D profiles.
//!
//! The PNG plots are drawn with [`crate::plot`]: text (tick values, axis titles, the legend with
//! the quantities and their units) in the font embedded in the library, so a plot carries its
//! labels, and the same pixels, on any machine; no system font is looked up.

use crate::fields::Fields;
use crate::plot::{draw_legend_row, font, plot_err, tick_label, Canvas, LegendEntry, LineStyle};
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

/// Pixel size of the tick values of a profile plot.
pub const TICK_PX: u32 = 16;
/// Pixel size of the axis titles of a profile plot.
pub const TITLE_PX: u32 = 18;
/// Pixel size of the legend text of a profile plot.
pub const LEGEND_PX: u32 = 16;

/// One curve of a profile plot ([`profile_canvas`]).
#[derive(Clone, Copy, Debug)]
pub struct ProfileCurve<'a> {
    /// Values, one per coordinate; non-finite values leave a gap.
    pub values: &'a [f64],
    /// RGB colour of the line.
    pub colour: [u8; 3],
    /// Legend entry (name and unit); empty for none. The legend is drawn above the chart, outside
    /// the data, when any curve has a name.
    pub name: &'a str,
}

/// Draws 1-D profiles on a [`Canvas`] of `size` pixels (at least 200 × 150): the coordinate on
/// the vertical axis (titled `coord_label`), the values on the horizontal axis (titled
/// `value_label`; an empty title is left out), one 2 px polyline per curve in its colour, a
/// frame, a light grid, tick values in the embedded font ([`TICK_PX`] px; titles [`TITLE_PX`] px),
/// and a legend row above the chart for the named curves ([`LEGEND_PX`] px).
pub fn profile_canvas(
    coord: &[f64],
    curves: &[ProfileCurve<'_>],
    value_label: &str,
    coord_label: &str,
    size: (u32, u32),
) -> anyhow::Result<Canvas> {
    if coord.len() < 2 {
        bail!("png profile: need at least two points, got {}", coord.len());
    }
    if curves.is_empty() || curves.iter().any(|c| c.values.len() != coord.len()) {
        bail!("png profile: every curve needs one value per coordinate ({})", coord.len());
    }
    if size.0 < 200 || size.1 < 150 {
        bail!("png profile: size {size:?} too small; allowed: at least 200 × 150 pixels");
    }
    let range = |it: &mut dyn Iterator<Item = f64>| {
        it.filter(|x| x.is_finite())
            .fold((f64::INFINITY, f64::NEG_INFINITY), |a, x| (a.0.min(x), a.1.max(x)))
    };
    let widen = |(lo, hi): (f64, f64)| {
        if hi - lo <= 1e-300 + 1e-12 * hi.abs() {
            (lo - 0.5 * lo.abs().max(1.0), hi + 0.5 * hi.abs().max(1.0))
        } else {
            (lo, hi)
        }
    };
    let (y0, y1) = range(&mut coord.iter().copied());
    let (x0, x1) = range(&mut curves.iter().flat_map(|c| c.values.iter().copied()));
    if !x0.is_finite() || !y0.is_finite() {
        bail!("png profile: no finite values");
    }
    let (y0, y1) = widen((y0, y1));
    let (x0, x1) = widen((x0, x1));
    let pad = 0.03 * (x1 - x0);
    let (x0, x1) = (x0 - pad, x1 + pad);

    let mut canvas = Canvas::new(size)?;
    {
        let root = canvas.area();
        let legend: Vec<LegendEntry> = curves
            .iter()
            .filter(|c| !c.name.is_empty())
            .map(|c| LegendEntry::line(c.name, LineStyle::solid(rgb(c.colour), 2)))
            .collect();
        let top = if legend.is_empty() {
            12
        } else {
            let (_, h) = draw_legend_row(&root, (12, 8), &legend, LEGEND_PX)?;
            h + 16
        };
        let mut chart = ChartBuilder::on(&root)
            .margin_top(top)
            .margin_left(12)
            .margin_right(20)
            .margin_bottom(8)
            .x_label_area_size(if value_label.is_empty() { 36 } else { 62 })
            .y_label_area_size(if coord_label.is_empty() { 76 } else { 100 })
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(plot_err)?;
        let fmt = |v: &f64| tick_label(*v);
        let mut mesh = chart.configure_mesh();
        mesh.x_labels(6)
            .y_labels(8)
            .x_label_formatter(&fmt)
            .y_label_formatter(&fmt)
            .label_style(font(TICK_PX))
            .axis_desc_style(font(TITLE_PX))
            .bold_line_style(RGBColor(215, 215, 215))
            .light_line_style(RGBColor(242, 242, 242));
        if !value_label.is_empty() {
            mesh.x_desc(value_label);
        }
        if !coord_label.is_empty() {
            mesh.y_desc(coord_label);
        }
        mesh.draw().map_err(plot_err)?;
        let area = chart.plotting_area();
        for c in curves {
            let style = LineStyle::solid(rgb(c.colour), 2);
            // split the polyline at non-finite values
            let mut run: Vec<(f64, f64)> = Vec::new();
            for (&y, &x) in coord.iter().zip(c.values) {
                if x.is_finite() && y.is_finite() {
                    run.push((x, y));
                } else if !run.is_empty() {
                    style.draw(area, &run)?;
                    run.clear();
                }
            }
            style.draw(area, &run)?;
        }
        area.draw(&Rectangle::new([(x0, y0), (x1, y1)], BLACK.stroke_width(1)))
            .map_err(plot_err)?;
        root.present().map_err(plot_err)?;
    }
    Ok(canvas)
}

fn rgb(c: [u8; 3]) -> RGBColor {
    RGBColor(c[0], c[1], c[2])
}

/// Writes 1-D profiles as a PNG of `size` pixels (at least 200 × 150): the coordinate (m) on the
/// vertical axis, the values on the horizontal axis, one polyline per curve in its RGB colour,
/// with tick values (see [`profile_canvas`], which also takes curve names and axis titles).
pub fn write_profile_png(path: &Path, coord: &[f64], curves: &[(&[f64], [u8; 3])], size: (u32, u32)) -> anyhow::Result<()> {
    let curves: Vec<ProfileCurve<'_>> = curves
        .iter()
        .map(|&(values, colour)| ProfileCurve { values, colour, name: "" })
        .collect();
    profile_canvas(coord, &curves, "", "coordinate (m)", size)?.save(path)
}

/// The unit of quantity `name` (one of [`columns`]).
pub fn column_unit(name: &str) -> &'static str {
    match name {
        "density" => "kg/m³",
        "volume_fraction" => "−",
        "vx" | "vy" | "vz" => "m/s",
        "tx" | "ty" | "tz" => "N/m³",
        _ => "Pa",
    }
}

/// Plots the profile of quantities (names of [`columns`]) along `axis` of 1-D fields as a
/// 640 × 480 PNG, in the colours blue, red, green, black, orange (then repeating), with a legend
/// of the names and units and the axis titled by its coordinate (m, frame coordinates).
pub fn write_fields_profile_png(f: &Fields, axis: usize, names: &[String], path: &Path) -> anyhow::Result<()> {
    const COLOURS: [[u8; 3]; 5] = [[31, 119, 180], [214, 39, 40], [44, 160, 44], [0, 0, 0], [255, 127, 14]];
    let mut values = Vec::new();
    let mut coord = Vec::new();
    for n in names {
        if column_value(f, n, 0).is_none() {
            bail!("png profile: unknown quantity `{n}`; allowed: {}", columns().join(", "));
        }
        let (z, v) = f.profile(axis, |f, c| column_value(f, n, c).unwrap_or(f64::NAN))?;
        coord = z;
        values.push(v);
    }
    let labels: Vec<String> = names.iter().map(|n| format!("{n} ({})", column_unit(n))).collect();
    let curves: Vec<ProfileCurve<'_>> = values
        .iter()
        .zip(&labels)
        .enumerate()
        .map(|(k, (v, l))| ProfileCurve {
            values: v,
            colour: COLOURS[k % 5],
            name: l,
        })
        .collect();
    let units: Vec<&str> = names.iter().map(|n| column_unit(n)).collect();
    let value_label = if units.windows(2).all(|w| w[0] == w[1]) {
        format!("value ({})", units.first().copied().unwrap_or("−"))
    } else {
        "value (units in the legend)".to_string()
    };
    let axis_name = ["x", "y", "z"].get(axis).copied().unwrap_or("coordinate");
    profile_canvas(&coord, &curves, &value_label, &format!("{axis_name} (m)"), (640, 480))?.save(path)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    /// Dark pixels (every channel below 100) of `c` in the rectangle [x0, x1) × [y0, y1).
    fn dark(c: &Canvas, (x0, x1): (u32, u32), (y0, y1): (u32, u32)) -> usize {
        c.dark_pixels(x0..x1, y0..y1)
    }

    /// The axis titles and the legend text of a profile plot are drawn with the embedded font:
    /// the same plot with blank titles and names (same layout) has no dark pixels where they go,
    /// the labelled one has many, and both carry tick values. No system font is involved (the
    /// only font plotters knows is the embedded one; see `plot::tests`).
    #[test]
    fn profile_plot_carries_its_text() {
        let z: Vec<f64> = (0..20).map(|k| 0.001 * k as f64).collect();
        let s: Vec<f64> = z.iter().map(|z| 1e3 * (0.02 - z)).collect();
        let v: Vec<f64> = z.iter().map(|z| 5e2 * (0.02 - z) * (0.02 - z) / 0.02).collect();
        let render = |names: [&str; 2], titles: (&str, &str)| {
            let curves = [
                ProfileCurve {
                    values: &s,
                    colour: [31, 119, 180],
                    name: names[0],
                },
                ProfileCurve {
                    values: &v,
                    colour: [214, 39, 40],
                    name: names[1],
                },
            ];
            profile_canvas(&z, &curves, titles.0, titles.1, (640, 480)).unwrap()
        };
        let labelled = render(["sc_zz (Pa)", "s_xx (Pa)"], ("value (Pa)", "z (m)"));
        let blank = render([" ", " "], (" ", " "));
        let (w, h) = (640, 480);
        // x-axis title strip at the bottom, y-axis title strip at the left, legend strip at the top
        let regions = [((150, 600), (h - 30, h)), ((0, 34), (60, h - 60)), ((50, w), (0, 30))];
        for (xs, ys) in regions {
            let (a, b) = (dark(&labelled, xs, ys), dark(&blank, xs, ys));
            assert!(a > 40 && b == 0, "region {xs:?} × {ys:?}: {a} dark pixels labelled, {b} blank");
        }
        // tick values left of the plot area in both
        assert!(dark(&blank, (34, 100), (30, h - 60)) > 100);
        assert_eq!(
            labelled.png().unwrap(),
            render(["sc_zz (Pa)", "s_xx (Pa)"], ("value (Pa)", "z (m)")).png().unwrap()
        );
    }

    /// Bad input is refused with the reason.
    #[test]
    fn profile_plot_errors() {
        let z = [0.0, 1.0];
        let v = [1.0, 2.0];
        let c = |values: &'static [f64]| ProfileCurve {
            values,
            colour: [0, 0, 0],
            name: "",
        };
        assert!(profile_canvas(&z[..1], &[c(&[1.0])], "", "", (640, 480)).is_err());
        assert!(profile_canvas(&z, &[c(&[1.0])], "", "", (640, 480)).is_err());
        assert!(profile_canvas(&z, &[c(&[f64::NAN, f64::NAN])], "", "", (640, 480)).is_err());
        let e = profile_canvas(&z, &[], "", "", (640, 480)).err().unwrap().to_string();
        assert!(e.contains("every curve"), "{e}");
        let _ = v;
        assert!(profile_canvas(&z, &[c(&[1.0, 2.0])], "", "", (100, 100)).is_err());
        assert!(profile_canvas(&z, &[c(&[1.0, f64::NAN])], "", "", (300, 200)).is_ok());
    }
}
