//! PNG pictures of a bonded concrete specimen test: slices through the particles
//! ([`particles_slice_png`]) and the bond network ([`bonds_slice_png`]) on the x–z plane, the
//! primary crack seen on x–z and y–z ([`crack_png`]), and the orientation of that crack
//! ([`crack_orientation`]) for a note to quote.
//!
//! The specimen is a cylinder on the z axis. Inputs are in SI units (m, s); the axes are in
//! millimetres with equal scales on both. Every picture is drawn with [`dem_analysis::plot`]
//! (the font embedded there, never a system font; sizes [`TITLE_PX`], [`AXIS_PX`], [`TICK_PX`],
//! [`LEGEND_PX`] of [`crate::plot`]) on a white background, legends outside the data area, and
//! written atomically with [`dem_io::write_atomic`]. The same input gives the same bytes.

use crate::plot::{AXIS_PX, LEGEND_PX, TICK_PX, TITLE_PX};
use anyhow::Context;
use dem_analysis::plot::{draw_legend_row, font, legend_row_height, plot_err, tick_label, Area, Canvas, Chart, LegendEntry, LineStyle};
use dem_core::Vec3;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::ops::Range;
use std::path::Path;

/// A sphere: centre (m) and radius (m).
#[derive(Clone, Copy, Debug)]
pub struct Sphere {
    /// Centre (m).
    pub pos: [f64; 3],
    /// Radius (m).
    pub radius: f64,
}

/// How a bond ended.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum BondState {
    /// Still bonded.
    Intact,
    /// Broken: `mode` 1 tensile, 2 compressive, 3 shear, -1 (or any other value) unknown; `time`
    /// of the break (s).
    Broken {
        /// Failure mode: 1 tensile, 2 compressive, 3 shear, -1 unknown.
        mode: i32,
        /// Time of the break (s).
        time: f64,
    },
}

/// A bond as a line between the two particle centres `a` and `b` (m).
#[derive(Clone, Copy, Debug)]
pub struct BondLine {
    /// Centre of the first particle (m).
    pub a: [f64; 3],
    /// Centre of the second particle (m).
    pub b: [f64; 3],
    /// Intact or broken.
    pub state: BondState,
}

/// The slab that a slice picture shows: |y − centre| ≤ half_width (m).
#[derive(Clone, Copy, Debug)]
pub struct Slab {
    /// y of the slab's mid-plane (m).
    pub centre: f64,
    /// Half of the slab's thickness (m).
    pub half_width: f64,
}

/// Orientation of the primary crack, from the broken bonds ([`crack_orientation`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CrackOrientation {
    /// broken bonds counted (those with finite end points).
    pub count: usize,
    /// Unit principal axis of the scatter of their midpoints (eigenvector of the largest
    /// eigenvalue of the 3×3 covariance), with a non-negative z component (-).
    pub axis: [f64; 3],
    /// Angle of `axis` to the z axis (degrees): 0 for a vertical (axial splitting) crack, 90 for
    /// a horizontal one.
    pub angle_to_z_deg: f64,
    /// Fraction of the counted bonds whose direction (b − a)/|b − a| is within 30° of the z axis
    /// (-); bonds of zero length count as not axial.
    pub axial_fraction: f64,
}

/// Width in pixels of the slice pictures; their height follows the specimen's aspect.
pub const SLICE_WIDTH: u32 = 900;
/// Largest height in pixels of a slice picture
pub const SLICE_MAX_HEIGHT: u32 = 1400;
/// Size (width, height) in pixels of the crack picture.
pub const CRACK_SIZE: (u32, u32) = (1400, 900);

const FILL: RGBColor = RGBColor(175, 175, 175); // fill of a particle's cross-section
const OUTLINE: RGBColor = RGBColor(80, 80, 80); // outline of a particle's cross-section
const INTACT: RGBColor = RGBColor(31, 90, 200); // intact bonds of the slice picture
const BROKEN: RGBColor = RGBColor(200, 200, 200); // broken bonds of the slice picture
const FAINT: RGBColor = RGBColor(228, 228, 228); // intact bonds under the crack
/// Crack colours by mode: tensile, compressive, shear, unknown.
const MODES: [(&str, RGBColor); 4] = [
    ("tensile", RGBColor(214, 39, 40)),
    ("compressive", RGBColor(44, 160, 44)),
    ("shear", RGBColor(255, 127, 14)),
    ("unknown", RGBColor(0, 0, 0)),
];

const TITLE_H: i32 = 46; // height of the title strip (px)
const M: i32 = 16; // margin left, right and below a chart (px)
const XL: i32 = 62; // height of a chart's x label area (px)
const YL: i32 = 80; // width of a chart's y label area (px)
const MIN_DATA_H: f64 = 240.0; // smallest height of a slice picture's data area (px)

/// A data area: its pixels and the ranges (mm) they show (read by the tests).
#[derive(Clone, Debug)]
#[cfg_attr(not(test), allow(dead_code))]
struct Frame {
    px: Range<i32>,
    py: Range<i32>,
    x: Range<f64>,
    z: Range<f64>,
}

/// The broken mode's index in [`MODES`].
fn mode_index(mode: i32) -> usize {
    (mode as usize).wrapping_sub(1).min(3) // 1, 2, 3 → 0, 1, 2; the rest (0, negative, > 3) → 3
}

/// Ranges (mm) of the coordinates `c` of the finite `points` (m), each widened by its `pad` (m),
/// then by 4 % of the largest extent (at least 0.05 mm); ±1 mm where there is no point.
fn extent<const N: usize>(points: impl Iterator<Item = ([f64; 3], f64)>, c: [usize; N]) -> [Range<f64>; N] {
    let mut lo = [f64::INFINITY; N];
    let mut hi = [f64::NEG_INFINITY; N];
    for (p, pad) in points.filter(|(p, r)| p.iter().all(|v| v.is_finite()) && r.is_finite()) {
        for (k, &i) in c.iter().enumerate() {
            lo[k] = lo[k].min((p[i] - pad) * 1e3);
            hi[k] = hi[k].max((p[i] + pad) * 1e3);
        }
    }
    if lo[0] > hi[0] {
        return [(); N].map(|_| -1.0..1.0); // no finite point
    }
    let margin = (0..N).map(|k| 0.04 * (hi[k] - lo[k])).fold(0.05, f64::max);
    std::array::from_fn(|k| lo[k] - margin..hi[k] + margin)
}

/// `r` widened about its centre to `len` (mm).
fn widen(r: &Range<f64>, len: f64) -> Range<f64> {
    let c = 0.5 * (r.start + r.end);
    c - 0.5 * len..c + 0.5 * len
}

/// A chart on `area` with `top` px above its data area, the mm ranges `x` × `z`, axis ticks
/// and titles `desc` and no grid.
fn axes<'a, 'b>(area: &'a Area<'b>, top: i32, x: Range<f64>, z: Range<f64>, desc: (&str, &str)) -> anyhow::Result<Chart<'a, 'b>> {
    let mut chart = ChartBuilder::on(area)
        .margin(M)
        .margin_top(top)
        .x_label_area_size(XL)
        .y_label_area_size(YL)
        .build_cartesian_2d(x, z)
        .map_err(plot_err)?;
    let fmt = |v: &f64| tick_label(*v);
    chart
        .configure_mesh()
        .disable_mesh()
        .x_labels(8)
        .y_labels(10)
        .x_label_formatter(&fmt)
        .y_label_formatter(&fmt)
        .label_style(font(TICK_PX))
        .axis_desc_style(font(AXIS_PX))
        .x_desc(desc.0)
        .y_desc(desc.1)
        .draw()
        .map_err(plot_err)?;
    Ok(chart)
}

/// The black border of `chart`'s data area and its [`Frame`].
fn frame(chart: &Chart<'_, '_>) -> anyhow::Result<Frame> {
    let area = chart.plotting_area();
    let (x, z) = (area.get_x_range(), area.get_y_range());
    area.draw(&Rectangle::new([(x.start, z.start), (x.end, z.end)], BLACK.stroke_width(1)))
        .map_err(plot_err)?;
    let (px, py) = area.get_pixel_range();
    Ok(Frame { px, py, x, z })
}

/// Draws `text` in [`font`]`(px)` on `root`, centred on `at`, its top at `at`.
fn text_top(root: &Area<'_>, text: &str, at: (i32, i32), px: u32) -> anyhow::Result<()> {
    let style = font(px).pos(Pos::new(HPos::Center, VPos::Top));
    root.draw(&Text::new(text.to_string(), at, style)).map_err(plot_err)
}

/// A slice picture: a [`SLICE_WIDTH`]-wide canvas whose data area shows `x` × `z` (mm) at equal
/// scales below the title and a legend row; `draw` fills the data area, then the legend.
fn slice_canvas(
    x: Range<f64>,
    z: Range<f64>,
    title: &str,
    legend: &[LegendEntry],
    draw: impl FnOnce(&Chart<'_, '_>, f64) -> anyhow::Result<()>,
) -> anyhow::Result<(Canvas, Frame)> {
    let top = TITLE_H + legend_row_height(LEGEND_PX) + 10;
    let box_w = (SLICE_WIDTH as i32 - 2 * M - YL) as f64;
    let max_h = (SLICE_MAX_HEIGHT as i32 - top - XL - M) as f64;
    let (xl, zl) = (x.end - x.start, z.end - z.start);
    let box_h = (box_w * zl / xl).clamp(MIN_DATA_H, max_h).round();
    let s = (box_w / xl).min(box_h / zl); // px per mm, both axes
    let height = (box_h as i32 + top + XL + M) as u32;
    let mut canvas = Canvas::new((SLICE_WIDTH, height))?;
    let fr = {
        let root = canvas.area();
        let chart = axes(&root, top, widen(&x, box_w / s), widen(&z, box_h / s), ("x (mm)", "z (mm)"))?;
        draw(&chart, s)?;
        let fr = frame(&chart)?;
        text_top(&root, title, (root.dim_in_pixel().0 as i32 / 2, 12), TITLE_PX)?;
        draw_legend_row(&root, (M + YL, TITLE_H), legend, LEGEND_PX)?;
        root.present().map_err(plot_err)?;
        fr
    };
    Ok((canvas, fr))
}

/// The spheres that the plane y = `slab.centre` cuts, as grey discs of their cross-section
/// radius at (x, z) on the x–z plane, on a [`SLICE_WIDTH`]-wide canvas.
fn particles_canvas(spheres: &[Sphere], slab: Slab, title: &str) -> anyhow::Result<(Canvas, Frame)> {
    let [x, z] = extent(spheres.iter().map(|s| (s.pos, s.radius)), [0, 2]);
    let cut: Vec<(f64, f64, f64)> = spheres
        .iter()
        .filter(|s| s.pos.iter().all(|v| v.is_finite()) && s.radius.is_finite())
        .filter_map(|s| {
            let h2 = s.radius * s.radius - (s.pos[1] - slab.centre).powi(2);
            (h2 > 0.0).then(|| (s.pos[0] * 1e3, s.pos[2] * 1e3, h2.sqrt() * 1e3))
        })
        .collect();
    let legend = [LegendEntry::swatch(
        format!("sections of the spheres cut by y = {:.2} mm ({})", slab.centre * 1e3, cut.len()),
        FILL,
    )];
    slice_canvas(x, z, title, &legend, |chart, s| {
        let area = chart.plotting_area();
        for &(cx, cz, r) in &cut {
            let n = ((r * s * 1.5).ceil() as usize).clamp(12, 72);
            let t = |k: usize| std::f64::consts::TAU * k as f64 / n as f64;
            let ring: Vec<(f64, f64)> = (0..=n).map(|k| (cx + r * t(k).cos(), cz + r * t(k).sin())).collect();
            area.draw(&Polygon::new(ring.clone(), FILL.filled())).map_err(plot_err)?;
            area.draw(&PathElement::new(ring, OUTLINE.stroke_width(1))).map_err(plot_err)?;
        }
        Ok(())
    })
}

/// Writes the slice picture of the particles (seed pictures (a) initial and (b) post-peak
/// positions): every sphere (centre and radius in m) that the plane y = `slab.centre` (m)
/// cuts, as a grey disc of its cross-section radius √(r² − (y − y_c)²) at (x, z), axes in mm at
/// equal scales, [`SLICE_WIDTH`] px wide, as a PNG at `path`.
pub fn particles_slice_png(path: &Path, spheres: &[Sphere], slab: Slab, title: &str) -> anyhow::Result<()> {
    save(path, &particles_canvas(spheres, slab, title)?.0)
}

/// Whether a bond has finite end points.
fn finite(b: &BondLine) -> bool {
    b.a.iter().chain(&b.b).all(|v| v.is_finite())
}

/// The bonds whose midpoint lies in `slab`, projected on x–z, on a [`SLICE_WIDTH`]-wide canvas.
fn bonds_canvas(bonds: &[BondLine], slab: Slab, title: &str) -> anyhow::Result<(Canvas, Frame)> {
    let [x, z] = extent(bonds.iter().flat_map(|b| [(b.a, 0.0), (b.b, 0.0)]), [0, 2]);
    let shown: Vec<&BondLine> = bonds
        .iter()
        .filter(|b| finite(b) && (0.5 * (b.a[1] + b.b[1]) - slab.centre).abs() <= slab.half_width)
        .collect();
    let (broken, intact): (Vec<&BondLine>, Vec<&BondLine>) = shown.iter().partition(|b| b.state != BondState::Intact);
    let (yc, hw) = (slab.centre * 1e3, slab.half_width * 1e3);
    let legend = [
        LegendEntry::line(format!("intact ({})", intact.len()), LineStyle::solid(INTACT, 3)),
        LegendEntry::line(format!("broken ({})", broken.len()), LineStyle::solid(BROKEN, 3)),
        LegendEntry::text(format!("bonds with midpoint |y − {yc:.2} mm| ≤ {hw:.2} mm")),
    ];
    slice_canvas(x, z, title, &legend, |chart, _| {
        let area = chart.plotting_area();
        for (set, colour) in [(&broken, BROKEN), (&intact, INTACT)] {
            for b in set.iter() {
                let pts = [(b.a[0] * 1e3, b.a[2] * 1e3), (b.b[0] * 1e3, b.b[2] * 1e3)];
                area.draw(&PathElement::new(pts, colour.stroke_width(2))).map_err(plot_err)?;
            }
        }
        Ok(())
    })
}

/// Writes the slice picture of the bond network (seed pictures (c) initial and (d) post-peak
/// network): every bond (end points in m) whose midpoint lies in `slab` (m), as a line on the
/// x–z plane, intact blue over broken light grey, with their counts in a legend above the data
/// area; axes in mm at equal scales, [`SLICE_WIDTH`] px wide, as a PNG at `path`.
pub fn bonds_slice_png(path: &Path, bonds: &[BondLine], slab: Slab, title: &str) -> anyhow::Result<()> {
    save(path, &bonds_canvas(bonds, slab, title)?.0)
}

/// The crack picture: the x–z (left) and y–z (right) panels at one scale.
fn crack_canvas(bonds: &[BondLine], title: &str) -> anyhow::Result<(Canvas, [Frame; 2])> {
    let [x, y, z] = extent(bonds.iter().flat_map(|b| [(b.a, 0.0), (b.b, 0.0)]), [0, 1, 2]);
    let bonds: Vec<&BondLine> = bonds.iter().filter(|b| finite(b)).collect();
    let mut counts = [0usize; 4];
    for b in &bonds {
        if let BondState::Broken { mode, .. } = b.state {
            counts[mode_index(mode)] += 1;
        }
    }
    let n_intact = bonds.len() - counts.iter().sum::<usize>();
    let mut legend: Vec<LegendEntry> = MODES
        .iter()
        .zip(counts)
        .map(|((name, c), n)| LegendEntry::line(format!("{name} ({n})"), LineStyle::solid(*c, 3)))
        .collect();
    legend.push(LegendEntry::line(format!("intact ({n_intact})"), LineStyle::solid(FAINT, 3)));
    let sub_y = TITLE_H + legend_row_height(LEGEND_PX) + 8;
    let top = sub_y + AXIS_PX as i32 + 12;
    let half = CRACK_SIZE.0 as i32 / 2;
    let box_w = (half - 2 * M - YL) as f64;
    let box_h = (CRACK_SIZE.1 as i32 - top - XL - M) as f64;
    let s = f64::min(box_w / (x.end - x.start).max(y.end - y.start), box_h / (z.end - z.start)); // px per mm
    let z = widen(&z, box_h / s);
    let mut canvas = Canvas::new(CRACK_SIZE)?;
    let frames = {
        let root = canvas.area();
        let (left, right) = root.split_horizontally(half);
        let panel = |area: &Area<'_>, h: &Range<f64>, i: usize, name: &str| -> anyhow::Result<Frame> {
            let xd = format!("{name} (mm)");
            let chart = axes(area, top, widen(h, box_w / s), z.clone(), (&xd, "z (mm)"))?;
            let pa = chart.plotting_area();
            let p = |v: &[f64; 3]| (v[i] * 1e3, v[2] * 1e3);
            let seg = |b: &BondLine, style: ShapeStyle| pa.draw(&PathElement::new([p(&b.a), p(&b.b)], style)).map_err(plot_err);
            for b in bonds.iter().filter(|b| b.state == BondState::Intact) {
                seg(b, FAINT.stroke_width(1))?;
            }
            for b in &bonds {
                if let BondState::Broken { mode, .. } = b.state {
                    let c = MODES[mode_index(mode)].1;
                    seg(b, c.stroke_width(2))?;
                    let (cx, cy) = chart.backend_coord(&(0.5 * (p(&b.a).0 + p(&b.b).0), 0.5 * (p(&b.a).1 + p(&b.b).1)));
                    let dot = Rectangle::new([(cx - 2, cy - 2), (cx + 3, cy + 3)], c.filled()); // 5 × 5 px at the midpoint
                    root.draw(&dot).map_err(plot_err)?;
                }
            }
            let fr = frame(&chart)?;
            let sub = format!("projection on {name}–z");
            text_top(&root, &sub, ((fr.px.start + fr.px.end) / 2, sub_y), AXIS_PX)?;
            Ok(fr)
        };
        let frames = [panel(&left, &x, 0, "x")?, panel(&right, &y, 1, "y")?];
        text_top(&root, title, (root.dim_in_pixel().0 as i32 / 2, 12), TITLE_PX)?;
        draw_legend_row(&root, (M + YL, TITLE_H), &legend, LEGEND_PX)?;
        root.present().map_err(plot_err)?;
        frames
    };
    Ok((canvas, frames))
}

/// Writes the picture of the primary crack ([`CRACK_SIZE`]): every broken bond of the whole
/// specimen (end points in m) as a short line with a dot at its midpoint, projected on x–z
/// (left) and y–z (right), coloured by mode (tensile red, compressive green, shear orange,
/// unknown black) over the intact bonds in faint grey, each mode's count in a legend above the
/// panels; axes in mm at one equal scale, as a PNG at `path`.
pub fn crack_png(path: &Path, bonds: &[BondLine], title: &str) -> anyhow::Result<()> {
    save(path, &crack_canvas(bonds, title)?.0)
}

/// Encodes `canvas` as PNG and writes it atomically at `path`.
fn save(path: &Path, canvas: &Canvas) -> anyhow::Result<()> {
    let bytes = canvas.png()?;
    dem_io::write_atomic(path, &bytes).with_context(|| format!("{}: cannot write the PNG", path.display()))
}

/// Orientation of the primary crack from the broken bonds (end points in m): the principal
/// axis of their midpoints' scatter and its angle to z (degrees), and the fraction of broken
/// bonds pointing within 30° of z. `None` with fewer than 3 broken bonds (with finite end
/// points).
pub fn crack_orientation(bonds: &[BondLine]) -> Option<CrackOrientation> {
    let broken: Vec<(Vec3, Vec3)> = bonds
        .iter()
        .filter(|b| b.state != BondState::Intact && finite(b))
        .map(|b| (Vec3::from(b.a), Vec3::from(b.b)))
        .collect();
    if broken.len() < 3 {
        return None;
    }
    let n = broken.len() as f64;
    let mids: Vec<Vec3> = broken.iter().map(|(a, b)| 0.5 * (a + b)).collect();
    let mean = mids.iter().fold(Vec3::zeros(), |s, m| s + m) / n;
    let cov = mids.iter().fold(Vec3::zeros() * Vec3::zeros().transpose(), |c, m| {
        c + (m - mean) * (m - mean).transpose()
    });
    let eig = (cov / n).symmetric_eigen();
    let mut axis: Vec3 = eig.eigenvectors.column(eig.eigenvalues.imax()).into_owned();
    axis /= axis.norm().max(f64::MIN_POSITIVE);
    // one sign for a deterministic report: z ≥ 0, else the first non-zero component positive
    let lead = [axis.z, axis.x, axis.y].into_iter().find(|v| *v != 0.0).unwrap_or(1.0);
    if lead < 0.0 {
        axis = -axis;
    }
    let cos30 = 30f64.to_radians().cos();
    let axial = broken
        .iter()
        .filter(|(a, b)| (b - a).try_normalize(0.0).is_some_and(|d| d.z.abs() >= cos30))
        .count();
    Some(CrackOrientation {
        count: broken.len(),
        axis: [axis.x, axis.y, axis.z],
        angle_to_z_deg: axis.z.abs().min(1.0).acos().to_degrees(),
        axial_fraction: axial as f64 / n,
    })
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use std::collections::BTreeSet;

    const MM: f64 = 1e-3;
    const SLAB: Slab = Slab {
        centre: 0.0,
        half_width: 0.5e-3,
    };
    const WHITE: [u8; 3] = [255; 3];

    /// A 20 mm × 40 mm cylinder of 1 mm spheres on a 2 mm cubic lattice (x odd, y even, z odd
    /// mm), with the bonds between lattice neighbours; `broken` gives a bond's mode, if broken.
    fn specimen(broken: impl Fn([i32; 3], [i32; 3]) -> Option<i32>) -> (Vec<Sphere>, Vec<BondLine>) {
        let f = |v: [i32; 3]| v.map(|c| c as f64 * MM);
        let rows = |r: std::ops::RangeInclusive<i32>| r.step_by(2);
        let sites: BTreeSet<[i32; 3]> = rows(1..=39)
            .flat_map(|z| rows(-8..=8).flat_map(move |y| rows(-9..=9).map(move |x| [x, y, z])))
            .filter(|[x, y, _]| x * x + y * y <= 81)
            .collect();
        let spheres = sites.iter().map(|&p| Sphere { pos: f(p), radius: MM }).collect();
        let mut bonds = Vec::new();
        for (&p, d) in sites.iter().flat_map(|p| [(p, 0), (p, 1), (p, 2)]) {
            let mut q = p;
            q[d] += 2;
            if sites.contains(&q) {
                let state = broken(p, q).map_or(BondState::Intact, |mode| BondState::Broken { mode, time: 1e-3 });
                bonds.push(BondLine { a: f(p), b: f(q), state });
            }
        }
        (spheres, bonds)
    }

    /// Axial crack: the bonds across x = 0, tensile.
    fn axial(p: [i32; 3], q: [i32; 3]) -> Option<i32> {
        (p[0] < 0 && q[0] > 0).then_some(1)
    }

    /// Writes twice with `write`, checks the bytes are identical and decode to the pixels of
    /// `canvas`; returns the decoded size.
    fn check_file(name: &str, canvas: &Canvas, write: impl Fn(&Path) -> anyhow::Result<()>) -> (u32, u32) {
        let path = std::env::temp_dir().join(format!("dem_lab_pictures_{}_{name}", std::process::id()));
        write(&path).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        write(&path).unwrap(); // a second render of the same input
        assert_eq!(bytes, std::fs::read(&path).unwrap(), "{name}: two renders differ");
        std::fs::remove_file(&path).unwrap(); // only this test's own file
        let mut r = png::Decoder::new(std::io::Cursor::new(&bytes)).read_info().unwrap();
        let mut buf = vec![0; r.output_buffer_size()];
        let info = r.next_frame(&mut buf).unwrap();
        assert_eq!(info.color_type, png::ColorType::Rgb);
        assert_eq!(&buf[..info.buffer_size()], canvas.rgb(), "{name}: file ≠ canvas");
        (info.width, info.height)
    }

    /// Pixels of `c` for which `pred` holds in the data area of `f` between x (or y) = `x` (mm),
    /// 3 px inside its border.
    fn band(c: &Canvas, f: &Frame, x: Range<f64>, pred: impl Fn([u8; 3]) -> bool) -> usize {
        let col = |x: f64| pixel(f, x, 0.0).0.clamp(f.px.start + 3, f.px.end - 3) as u32;
        c.count_pixels(col(x.start)..col(x.end), f.py.start as u32 + 3..f.py.end as u32 - 3, pred)
    }

    /// [`band`] over the whole data area.
    fn count(c: &Canvas, f: &Frame, pred: impl Fn([u8; 3]) -> bool) -> usize {
        band(c, f, f.x.clone(), pred)
    }

    /// The pixel of the point (x, z) (mm) of the data area `f`, approximately (±1 px).
    fn pixel(f: &Frame, x: f64, z: f64) -> (i32, i32) {
        let t = |v: f64, r: &Range<f64>, p: &Range<i32>| ((v - r.start) / (r.end - r.start) * (p.end - p.start) as f64) as i32;
        (f.px.start + t(x, &f.x, &f.px), f.py.end - t(z, &f.z, &f.py))
    }

    fn is(col: RGBColor) -> impl Fn([u8; 3]) -> bool {
        move |p| p == [col.0, col.1, col.2]
    }

    /// Non-white pixels of the title strip, and of the strip between it and the data area.
    fn text_ink(c: &Canvas, f: &Frame, pred: impl Fn([u8; 3]) -> bool) -> (usize, usize) {
        let w = c.size().0;
        (
            c.count_pixels(0..w, 0..TITLE_H as u32, |p| p != WHITE),
            c.count_pixels(0..w, TITLE_H as u32..f.py.start as u32, pred),
        )
    }

    /// px per mm along x and along z.
    fn scales(f: &Frame) -> (f64, f64) {
        let s = |p: &Range<i32>, r: &Range<f64>| (p.end - p.start) as f64 / (r.end - r.start);
        (s(&f.px, &f.x), s(&f.py, &f.z))
    }

    /// The scales along x and z agree within 1 %.
    fn equal_scales(f: &Frame) -> bool {
        (scales(f).0 / scales(f).1 - 1.0).abs() < 0.01
    }

    #[test]
    fn particles_slice() {
        let (spheres, _) = specimen(|_, _| None);
        let title = "(a) initial particle positions";
        let (c, f) = particles_canvas(&spheres, SLAB, title).unwrap();
        let (w, h) = c.size();
        assert!(w == SLICE_WIDTH && (MIN_DATA_H as u32..=SLICE_MAX_HEIGHT).contains(&h), "{w} × {h}");
        assert!(equal_scales(&f) && f.z.end - f.z.start >= 40.0 && f.x.end - f.x.start >= 20.0);
        // 10 × 20 discs of 1 mm: 628 mm² grey at s² px per mm²; the outlines darker
        let s = scales(&f).0;
        let grey = count(&c, &f, is(FILL));
        assert!(grey as f64 > 0.85 * 200.0 * std::f64::consts::PI * s * s, "grey {grey}");
        assert!(count(&c, &f, is(OUTLINE)) > 2_000);
        let (x0, z0) = pixel(&f, 1.0, 1.0); // centre of a sphere
        assert_eq!(c.pixel(x0 as u32, z0 as u32), Some([FILL.0, FILL.1, FILL.2]));
        // white beyond the specimen's radius (10 mm) on both sides, over the whole height
        assert!(pixel(&f, -10.3, 0.0).0 - f.px.start > 40 && f.px.end - pixel(&f, 10.3, 0.0).0 > 40);
        assert_eq!(band(&c, &f, f.x.start..-10.3, |p| p != WHITE), 0);
        assert_eq!(band(&c, &f, 10.3..f.x.end, |p| p != WHITE), 0);
        let (title_px, legend_px) = text_ink(&c, &f, |p| p.iter().all(|&v| v < 100));
        assert!(title_px > 300 && legend_px > 300, "title {title_px}, legend {legend_px}");
        assert!(
            c.dark_pixels(0..f.px.start as u32, f.py.start as u32..f.py.end as u32) > 300,
            "z axis"
        );
        let size = check_file("particles.png", &c, |p| particles_slice_png(p, &spheres, SLAB, title));
        assert_eq!(size, (w, h));
    }

    #[test]
    fn bonds_slice() {
        let (_, bonds) = specimen(axial);
        let title = "(d) post-peak bond network";
        let (c, f) = bonds_canvas(&bonds, SLAB, title).unwrap();
        assert!(c.size().0 == SLICE_WIDTH && equal_scales(&f));
        assert!(count(&c, &f, is(INTACT)) > 5_000, "blue");
        // the 20 broken bonds of the slab lie across x = 0: grey there only
        let grey = count(&c, &f, is(BROKEN));
        assert!(grey > 20 * 40, "grey {grey}");
        assert_eq!(band(&c, &f, -1.2..1.2, is(BROKEN)), grey);
        let (title_px, legend_grey) = text_ink(&c, &f, is(BROKEN));
        assert!(title_px > 300 && legend_grey > 30, "title {title_px}, legend {legend_grey}");
        let size = check_file("bonds.png", &c, |p| bonds_slice_png(p, &bonds, SLAB, title));
        assert_eq!(size, c.size());

        let (_, intact) = specimen(|_, _| None);
        let (c, f) = bonds_canvas(&intact, SLAB, "(c) initial bond network").unwrap();
        assert!(count(&c, &f, is(INTACT)) > 5_000);
        assert_eq!(count(&c, &f, |p| p != WHITE && p != [INTACT.0, INTACT.1, INTACT.2]), 0);
    }

    #[test]
    fn crack_picture() {
        let (_, bonds) = specimen(axial);
        let (c, [xz, yz]) = crack_canvas(&bonds, "primary crack").unwrap();
        assert!(c.size() == CRACK_SIZE && xz.px.end <= yz.px.start && equal_scales(&xz) && equal_scales(&yz));
        let red = is(MODES[0].1);
        let (n_xz, n_yz) = (count(&c, &xz, &red), count(&c, &yz, &red));
        // x–z: 2 mm lines across x = 0; y–z: the 180 bonds along x are points, 5 × 5 px dots
        assert!(n_xz > 1_000 && n_yz >= 180 * 20, "red {n_xz} {n_yz}");
        assert_eq!(band(&c, &xz, -1.3..1.3, &red), n_xz, "a vertical band at x = 0");
        for col in [MODES[1].1, MODES[2].1] {
            assert_eq!(count(&c, &xz, is(col)) + count(&c, &yz, is(col)), 0);
        }
        assert!(count(&c, &xz, is(FAINT)) > 5_000, "specimen outline");
        let (title_px, legend_red) = text_ink(&c, &xz, &red);
        assert!(title_px > 300 && legend_red > 30, "title {title_px}, legend {legend_red}");
        assert_eq!(check_file("crack.png", &c, |p| crack_png(p, &bonds, "primary crack")), CRACK_SIZE);
    }

    #[test]
    fn orientation() {
        let (_, bonds) = specimen(axial);
        let o = crack_orientation(&bonds).unwrap();
        assert_eq!(o.count, bonds.iter().filter(|b| b.state != BondState::Intact).count());
        assert!(o.count > 100 && o.angle_to_z_deg < 10.0 && o.axis[2] > 0.98, "{o:?}");
        assert!((o.axis.iter().map(|v| v * v).sum::<f64>() - 1.0).abs() < 1e-9);
        assert_eq!(o.axial_fraction, 0.0); // bonds across x = 0 point along x
        assert_eq!(crack_orientation(&bonds), Some(o));

        // horizontal crack: the bonds across z = 20 mm, shear
        let (_, bonds) = specimen(|p, q| (p[2] < 20 && q[2] > 20).then_some(3));
        let o = crack_orientation(&bonds).unwrap();
        assert!(o.angle_to_z_deg > 80.0 && o.axial_fraction == 1.0, "{o:?}");

        let (_, mut few) = specimen(|_, _| None);
        few[0].state = BondState::Broken { mode: -1, time: 0.0 };
        few[1].state = few[0].state;
        assert!(crack_orientation(&few).is_none() && crack_orientation(&[]).is_none());
    }
}
