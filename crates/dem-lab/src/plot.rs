//! PNG plots of the powder-tester results: the flow function ([`flow_function_png`]) and the
//! unconfined stress–strain curves ([`stress_strain_png`]).
//!
//! Every plot of dem-lab is drawn with [`dem_analysis::plot`]: its text (title, axis titles
//! with units, tick values, the legend and the labels of the Jenike lines) is set in the DejaVu
//! Sans embedded in dem-analysis, so a plot carries its text, and the same pixels, on any
//! machine. No font is looked up on the system. The blade plots ([`crate::blade`]), drawn with
//! plotters' own file backend, get the same embedded font through [`font_ok`].
//!
//! Sizes at the default image size: title [`TITLE_PX`], axis titles [`AXIS_PX`], tick values
//! [`TICK_PX`], legend and line labels [`LEGEND_PX`] pixels. Legends stand in a panel right of
//! the data area, never over the data.

use crate::ept::{FlowPoint, RunResult};
use dem_analysis::plot::{
    draw_legend, font, legend_size, plot_err, text_size, tick_label, Area, Canvas, Chart, Dash, LegendEntry, LineStyle,
};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::ops::Range;
use std::path::Path;

/// Registers the font embedded in dem-analysis ([`dem_analysis::plot::register_font`]) as
/// plotters' `sans-serif` family, for plots drawn with plotters' own backends; true once it is
/// registered (it always is: the font is part of the library).
pub fn font_ok() -> bool {
    dem_analysis::plot::register_font().is_ok()
}

/// Default size (width, height) in pixels of the flow-function plot.
pub const FLOW_FUNCTION_SIZE: (u32, u32) = (1200, 760);
/// Default size (width, height) in pixels of the stress–strain plot.
pub const STRESS_STRAIN_SIZE: (u32, u32) = (1200, 700);
/// Pixel size of a plot title.
pub const TITLE_PX: u32 = 22;
/// Pixel size of the axis titles.
pub const AXIS_PX: u32 = 18;
/// Pixel size of the tick values.
pub const TICK_PX: u32 = 16;
/// Pixel size of the legend text and of the labels of the Jenike lines.
pub const LEGEND_PX: u32 = 16;

/// The Jenike lines ffc = σc/σu of the flow-function plot and their dash patterns.
pub const JENIKE_LINES: [(f64, Dash); 4] = [(1.0, Dash::Solid), (2.0, Dash::Long), (4.0, Dash::Dashed), (10.0, Dash::Dotted)];

/// Colour of the Jenike lines and their labels.
pub const JENIKE_COLOUR: RGBColor = RGBColor(60, 60, 60);

/// A flowability class of Jenike's classification: ffc in [`Region::ffc_lo`],
/// [`Region::ffc_hi`]), shaded in the flow-function plot in [`Region::tint`].
#[derive(Clone, Copy, Debug)]
pub struct Region {
    /// Lower bound of ffc (0 for none).
    pub ffc_lo: f64,
    /// Upper bound of ffc (infinite for none).
    pub ffc_hi: f64,
    /// Its name in the legend.
    pub name: &'static str,
    /// The light colour its area is shaded in.
    pub tint: RGBColor,
}

/// Jenike's flowability classes, from not flowing to free-flowing.
pub const REGIONS: [Region; 5] = [
    Region {
        ffc_lo: 0.0,
        ffc_hi: 1.0,
        name: "ffc < 1: not flowing",
        tint: RGBColor(247, 214, 214),
    },
    Region {
        ffc_lo: 1.0,
        ffc_hi: 2.0,
        name: "ffc 1–2: very cohesive",
        tint: RGBColor(251, 228, 204),
    },
    Region {
        ffc_lo: 2.0,
        ffc_hi: 4.0,
        name: "ffc 2–4: cohesive",
        tint: RGBColor(250, 243, 201),
    },
    Region {
        ffc_lo: 4.0,
        ffc_hi: 10.0,
        name: "ffc 4–10: easy-flowing",
        tint: RGBColor(221, 240, 211),
    },
    Region {
        ffc_lo: 10.0,
        ffc_hi: f64::INFINITY,
        name: "ffc > 10: free-flowing",
        tint: RGBColor(212, 230, 245),
    },
];

/// The colours of the plots drawn one colour per σc (or per data set), in order.
pub(crate) const COLOURS: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
];

/// The colour key of a plot drawn one colour per consolidation stress: the distinct σc (Pa),
/// ascending, each with its colour from [`COLOURS`].
pub(crate) struct SigmaColours(Vec<f64>);

impl SigmaColours {
    /// The key of the stresses `sigma_c` (Pa).
    pub(crate) fn new(sigma_c: impl Iterator<Item = f64>) -> Self {
        let mut levels: Vec<f64> = sigma_c.collect();
        levels.sort_by(f64::total_cmp);
        levels.dedup();
        Self(levels)
    }

    /// The colour of `sigma_c` (Pa).
    pub(crate) fn colour(&self, sigma_c: f64) -> RGBColor {
        COLOURS[self.0.iter().position(|&l| l == sigma_c).unwrap_or(0) % COLOURS.len()]
    }

    /// The legend entries: a heading and one line per σc, in kPa with `decimals` decimals.
    pub(crate) fn legend(&self, decimals: usize) -> Vec<LegendEntry> {
        let mut v = vec![LegendEntry::text("consolidation stress σc:")];
        for &l in &self.0 {
            v.push(LegendEntry::line(
                format!("σc = {:.*} kPa", decimals, l * 1e-3),
                LineStyle::solid(self.colour(l), 2),
            ));
        }
        v
    }
}

/// A ±`e` bar about (`x`, `y`) in `chart`'s data coordinates, drawn on `root` with end caps
/// 12 pixels wide (the seed spread of a flow-function point).
pub(crate) fn error_bar(root: &Area<'_>, chart: &Chart<'_, '_>, (x, y, e): (f64, f64, f64), colour: RGBColor) -> anyhow::Result<()> {
    let (a, b) = (chart.backend_coord(&(x, y - e)), chart.backend_coord(&(x, y + e)));
    let bar = LineStyle::solid(colour, 2);
    bar.draw(root, &[a, b])?;
    bar.draw(root, &[(a.0 - 6, a.1), (a.0 + 6, a.1)])?;
    bar.draw(root, &[(b.0 - 6, b.1), (b.0 + 6, b.1)])
}

/// Colour of the mean flow function (and its error bars).
pub const MEAN_COLOUR: RGBColor = COLOURS[0];
/// Colour of the single runs' points.
pub const RUN_COLOUR: RGBColor = COLOURS[1];

/// A pixel rectangle (columns, rows) of a plot, from the image's top-left corner.
pub type Rect = (Range<u32>, Range<u32>);

/// A pixel position (column, row) from the image's top-left corner.
pub type Pixel = (i32, i32);

/// Where a plot put its parts, in pixels: for tests and for callers that annotate.
#[derive(Clone, Debug, Default)]
pub struct Layout {
    /// The data area (inside the frame).
    pub plot: Rect,
    /// The legend box (outside the data area).
    pub legend: Rect,
    /// The box of each Jenike line's label (outside the frame, where the line leaves it), with
    /// its ffc; empty for plots without Jenike lines.
    pub line_labels: Vec<(f64, Rect)>,
    /// Each Jenike line's ffc and its two ends in pixels (the origin, where it leaves the frame).
    pub lines: Vec<(f64, Pixel, Pixel)>,
}

fn rect(x: Range<i32>, y: Range<i32>) -> Rect {
    (
        x.start.max(0) as u32..x.end.max(0) as u32,
        y.start.max(0) as u32..y.end.max(0) as u32,
    )
}

/// The convex polygon `poly` clipped to the half-plane `f ≥ 0` (`f` affine).
fn clip(poly: &[(f64, f64)], f: impl Fn((f64, f64)) -> f64) -> Vec<(f64, f64)> {
    let mut out = Vec::new();
    for k in 0..poly.len() {
        let (a, b) = (poly[k], poly[(k + 1) % poly.len()]);
        let (fa, fb) = (f(a), f(b));
        if fa >= 0.0 {
            out.push(a);
        }
        if (fa >= 0.0) != (fb >= 0.0) {
            let t = fa / (fa - fb);
            out.push((a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1)));
        }
    }
    out
}

/// The flow function on a [`Canvas`] of `size` pixels (default [`FLOW_FUNCTION_SIZE`]):
/// unconfined strength σu against consolidation stress σc, both in kPa; the mean over the
/// seeds as a line with points and, where there are several seeds, ±1 s.d. bars; every run as
/// a point; the Jenike lines ffc = 1, 2, 4, 10 in distinct dash patterns, each labelled where
/// it leaves the frame; the five flowability classes shaded and named in the legend, which
/// stands right of the data area. The σu axis reaches at least 0.2 × the σc axis, so every
/// class is visible.
pub fn flow_function_canvas(flow: &[FlowPoint], runs: &[RunResult], size: (u32, u32)) -> anyhow::Result<(Canvas, Layout)> {
    let (w, h) = (size.0 as i32, size.1 as i32);
    let kpa = 1e-3;
    let fmax = |it: &mut dyn Iterator<Item = f64>| it.filter(|v| v.is_finite()).fold(0.0, f64::max);
    let fmin = |it: &mut dyn Iterator<Item = f64>| it.filter(|v| v.is_finite()).fold(0.0, f64::min);
    let xmax = fmax(&mut flow.iter().map(|f| f.sigma_c).chain(runs.iter().map(|r| r.sigma_c))) * kpa * 1.1;
    let xmax = if xmax > 0.0 { xmax } else { 1.0 };
    let ytop = fmax(&mut flow.iter().map(|f| f.sigma_u + f.sigma_u_std).chain(runs.iter().map(|r| r.sigma_u))) * kpa;
    let ymax = (1.25 * ytop).max(0.2 * xmax);
    let ymin = 1.1 * fmin(&mut flow.iter().map(|f| f.sigma_u - f.sigma_u_std).chain(runs.iter().map(|r| r.sigma_u))) * kpa;

    let mut legend = vec![LegendEntry::line(
        "σu, mean over seeds",
        LineStyle::solid(MEAN_COLOUR, 3).with_marker(5),
    )];
    if flow.iter().any(|f| f.n > 1) {
        legend.push(LegendEntry::text("   bars: ± 1 s.d. over seeds"));
    }
    if !runs.is_empty() {
        legend.push(LegendEntry::line("σu, one run (seed)", LineStyle::markers(RUN_COLOUR, 4)));
    }
    legend.push(LegendEntry::text(""));
    legend.push(LegendEntry::text("Jenike lines, ffc = σc/σu:"));
    for (ffc, dash) in JENIKE_LINES {
        legend.push(LegendEntry::line(
            format!("ffc = {ffc}"),
            LineStyle::solid(JENIKE_COLOUR, 2).dashed(dash),
        ));
    }
    legend.push(LegendEntry::text(""));
    legend.push(LegendEntry::text("Flowability (Jenike):"));
    for r in REGIONS {
        legend.push(LegendEntry::swatch(r.name, r.tint));
    }
    let (lw, lh) = legend_size(&legend, LEGEND_PX);
    let label_w = text_size("ffc = 10", LEGEND_PX).0 as i32 + 16;
    let title_h = 48;
    let top_labels = LEGEND_PX as i32 + 14;

    let mut canvas = Canvas::new(size)?;
    let mut layout = Layout::default();
    {
        let root = canvas.area();
        let mut chart = ChartBuilder::on(&root)
            .margin_top(title_h + top_labels)
            .margin_left(16)
            .margin_bottom(14)
            .margin_right(label_w + lw + 16)
            .x_label_area_size(66)
            .y_label_area_size(84)
            .build_cartesian_2d(0.0..xmax, ymin..ymax)
            .map_err(plot_err)?;
        let (px, py) = chart.plotting_area().get_pixel_range();
        layout.plot = rect(px.clone(), py.clone());

        // flowability classes: ffc = σc/σu in [lo, hi] is the wedge x/hi ≤ y ≤ x/lo of the frame
        let frame = [(0.0, ymin), (xmax, ymin), (xmax, ymax), (0.0, ymax)];
        for r in REGIONS {
            let mut poly = clip(&frame, |(x, y)| y - x / r.ffc_hi);
            if r.ffc_lo > 0.0 {
                poly = clip(&poly, |(x, y)| x / r.ffc_lo - y);
            }
            if poly.len() >= 3 {
                chart.plotting_area().draw(&Polygon::new(poly, r.tint.filled())).map_err(plot_err)?;
            }
        }

        let fmt = |v: &f64| tick_label(*v);
        chart
            .configure_mesh()
            .x_labels(8)
            .y_labels(8)
            .x_label_formatter(&fmt)
            .y_label_formatter(&fmt)
            .label_style(font(TICK_PX))
            .axis_desc_style(font(AXIS_PX))
            .x_desc("consolidation stress σc / kPa")
            .y_desc("unconfined strength σu / kPa")
            .bold_line_style(RGBColor(190, 190, 190).mix(0.6))
            .max_light_lines(0)
            .draw()
            .map_err(plot_err)?;

        // Jenike lines from the origin to where they leave the frame, labelled there
        for (ffc, dash) in JENIKE_LINES {
            let right = xmax / ffc <= ymax;
            let end = if right { (xmax, xmax / ffc) } else { (ymax * ffc, ymax) };
            LineStyle::solid(JENIKE_COLOUR, 2)
                .dashed(dash)
                .draw(chart.plotting_area(), &[(0.0, 0.0), end])?;
            let (ex, ey) = chart.backend_coord(&end);
            layout.lines.push((ffc, chart.backend_coord(&(0.0, 0.0)), (ex, ey)));
            let text = format!("ffc = {ffc}");
            let (tw, th) = text_size(&text, LEGEND_PX);
            let (tw, th) = (tw as i32, th as i32);
            let (at, pos, bx, by) = if right {
                let x = ex + 8;
                (
                    (x, ey),
                    Pos::new(HPos::Left, VPos::Center),
                    x..x + tw,
                    ey - th / 2 - 2..ey + th / 2 + 2,
                )
            } else {
                let y = ey - 8;
                (
                    (ex, y),
                    Pos::new(HPos::Center, VPos::Bottom),
                    ex - tw / 2..ex + tw / 2 + 1,
                    y - th - 2..y,
                )
            };
            root.draw(&Text::new(text, at, font(LEGEND_PX).color(&JENIKE_COLOUR).pos(pos)))
                .map_err(plot_err)?;
            layout.line_labels.push((ffc, rect(bx, by)));
        }

        // single runs, the seed spread, the mean
        for r in runs {
            LineStyle::markers(RUN_COLOUR, 4).draw(chart.plotting_area(), &[(r.sigma_c * kpa, r.sigma_u * kpa)])?;
        }
        for f in flow.iter().filter(|f| f.n > 1) {
            error_bar(&root, &chart, (f.sigma_c * kpa, f.sigma_u * kpa, f.sigma_u_std * kpa), MEAN_COLOUR)?;
        }
        let pts: Vec<(f64, f64)> = flow.iter().map(|f| (f.sigma_c * kpa, f.sigma_u * kpa)).collect();
        LineStyle::solid(MEAN_COLOUR, 3).with_marker(5).draw(chart.plotting_area(), &pts)?;
        chart
            .plotting_area()
            .draw(&Rectangle::new([(0.0, ymin), (xmax, ymax)], BLACK.stroke_width(1)))
            .map_err(plot_err)?;

        // title over the data area, legend right of the line labels
        let title = "Flow function: unconfined strength against consolidation stress";
        root.draw(&Text::new(
            title,
            ((px.start + px.end) / 2, 14),
            font(TITLE_PX).pos(Pos::new(HPos::Center, VPos::Top)),
        ))
        .map_err(plot_err)?;
        let at = (w - 16 - lw, py.start);
        draw_legend(&root, at, &legend, LEGEND_PX)?;
        layout.legend = rect(at.0..at.0 + lw + 1, at.1..(at.1 + lh + 1).min(h));
        root.present().map_err(plot_err)?;
    }
    Ok((canvas, layout))
}

/// Writes the flow-function plot ([`flow_function_canvas`], [`FLOW_FUNCTION_SIZE`]) as a PNG.
pub fn flow_function_png(path: &Path, flow: &[FlowPoint], runs: &[RunResult]) -> anyhow::Result<()> {
    flow_function_canvas(flow, runs, FLOW_FUNCTION_SIZE)?.0.save(path)
}

/// The dash pattern of the `k`-th seed of a stress–strain plot.
fn seed_dash(k: usize) -> Dash {
    [Dash::Solid, Dash::Long, Dash::Dashed, Dash::Dotted][k % 4]
}

/// The unconfined stress–strain curves on a [`Canvas`] of `size` pixels (default
/// [`STRESS_STRAIN_SIZE`]): platen stress σ in kPa against axial strain in %, one curve per run,
/// coloured by the consolidation stress σc and dashed by the seed, with the legend (σc
/// colours, seed dash patterns) right of the data area.
pub fn stress_strain_canvas(runs: &[RunResult], size: (u32, u32)) -> anyhow::Result<(Canvas, Layout)> {
    let w = size.0 as i32;
    let curves: Vec<Vec<(f64, f64)>> = runs
        .iter()
        .map(|r| {
            r.rows
                .iter()
                .filter(|w| w.stage == "unconfined" && w.strain.is_finite() && w.sigma_v.is_finite())
                .map(|w| (w.strain * 100.0, w.sigma_v * 1e-3))
                .collect()
        })
        .collect();
    let xmax = curves.iter().flatten().map(|p| p.0).fold(0.0, f64::max).max(1e-9) * 1.02;
    let ymax = curves.iter().flatten().map(|p| p.1).fold(0.0, f64::max).max(1e-9) * 1.15;
    let ymin = curves.iter().flatten().map(|p| p.1).fold(0.0, f64::min) * 1.1;
    let key = SigmaColours::new(runs.iter().map(|r| r.sigma_c));
    let mut seeds: Vec<u64> = runs.iter().map(|r| r.seed).collect();
    seeds.sort_unstable();
    seeds.dedup();
    let colour = |sc: f64| key.colour(sc);
    let dash = |seed: u64| seed_dash(seeds.iter().position(|&s| s == seed).unwrap_or(0));

    let mut legend = key.legend(1);
    legend.push(LegendEntry::text(""));
    legend.push(LegendEntry::text("seed:"));
    for &s in &seeds {
        legend.push(LegendEntry::line(format!("seed {s}"), LineStyle::solid(BLACK, 2).dashed(dash(s))));
    }
    let (lw, lh) = legend_size(&legend, LEGEND_PX);

    let mut canvas = Canvas::new(size)?;
    let mut layout = Layout::default();
    {
        let root = canvas.area();
        let chart = curve_axes(&root, 0.0..xmax, ymin..ymax, lw, "axial strain / %", "platen stress σ / kPa")?;
        let (px, py) = chart.plotting_area().get_pixel_range();
        layout.plot = rect(px.clone(), py.clone());
        for (c, r) in curves.iter().zip(runs) {
            LineStyle::solid(colour(r.sigma_c), 2)
                .dashed(dash(r.seed))
                .draw(chart.plotting_area(), c)?;
        }
        chart
            .plotting_area()
            .draw(&Rectangle::new([(0.0, ymin), (xmax, ymax)], BLACK.stroke_width(1)))
            .map_err(plot_err)?;
        root.draw(&Text::new(
            "Unconfined compression after consolidation",
            ((px.start + px.end) / 2, 14),
            font(TITLE_PX).pos(Pos::new(HPos::Center, VPos::Top)),
        ))
        .map_err(plot_err)?;
        let at = (w - 16 - lw, py.start);
        draw_legend(&root, at, &legend, LEGEND_PX)?;
        layout.legend = rect(at.0..at.0 + lw + 1, at.1..at.1 + lh + 1);
        root.present().map_err(plot_err)?;
    }
    Ok((canvas, layout))
}

/// The axes of a curve plot on `root`: ranges `x` × `y`, room for a title above and a legend
/// `legend_w` pixels wide at the right, 8 ticks per axis with [`tick_label`] numbers, the axis
/// titles and a light grid (the stress–strain plots of the powder tester and the concrete test).
pub(crate) fn curve_axes<'a, 'b>(
    root: &'a Area<'b>,
    x: Range<f64>,
    y: Range<f64>,
    legend_w: i32,
    x_desc: &str,
    y_desc: &str,
) -> anyhow::Result<Chart<'a, 'b>> {
    let mut chart = ChartBuilder::on(root)
        .margin_top(56)
        .margin_left(16)
        .margin_bottom(14)
        .margin_right(legend_w + 40)
        .x_label_area_size(66)
        .y_label_area_size(84)
        .build_cartesian_2d(x, y)
        .map_err(plot_err)?;
    let fmt = |v: &f64| tick_label(*v);
    chart
        .configure_mesh()
        .x_labels(8)
        .y_labels(8)
        .x_label_formatter(&fmt)
        .y_label_formatter(&fmt)
        .label_style(font(TICK_PX))
        .axis_desc_style(font(AXIS_PX))
        .x_desc(x_desc)
        .y_desc(y_desc)
        .bold_line_style(RGBColor(215, 215, 215))
        .light_line_style(RGBColor(242, 242, 242))
        .draw()
        .map_err(plot_err)?;
    Ok(chart)
}

/// Writes the unconfined stress–strain plot ([`stress_strain_canvas`], [`STRESS_STRAIN_SIZE`])
/// as a PNG.
pub fn stress_strain_png(path: &Path, runs: &[RunResult]) -> anyhow::Result<()> {
    stress_strain_canvas(runs, STRESS_STRAIN_SIZE)?.0.save(path)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    fn flow(points: &[(f64, f64, f64, usize)]) -> Vec<FlowPoint> {
        points
            .iter()
            .map(|&(c, u, s, n)| FlowPoint {
                sigma_c: c,
                sigma_u: u,
                ffc: c / u,
                sigma_u_std: s,
                sigma_u_cv: s / u,
                n,
            })
            .collect()
    }

    fn sample_flow() -> Vec<FlowPoint> {
        flow(&[(5e3, 900.0, 80.0, 3), (15e3, 2000.0, 150.0, 3), (25e3, 3200.0, 200.0, 3)])
    }

    /// Text is drawn (dark pixels) in every place only text goes: the title, the axis titles,
    /// the tick values, the legend and the label of each Jenike line; the tick values and axis
    /// titles are in separate strips outside the frame.
    #[test]
    fn flow_function_plot_carries_its_text() {
        let (c, l) = flow_function_canvas(&sample_flow(), &[], FLOW_FUNCTION_SIZE).unwrap();
        let (w, h) = c.size();
        let (px, py) = l.plot.clone();
        let strips = [
            ("title", (px.clone(), 0..py.start - 30)),
            ("x tick values", (px.start..px.end + 20, py.end + 8..py.end + 34)),
            ("x axis title", (px.clone(), py.end + 40..h)),
            ("y tick values", (px.start - 58..px.start - 8, py.clone())),
            ("y axis title", (0..px.start - 64, py.clone())),
            ("legend", l.legend.clone()),
        ];
        for (name, (xs, ys)) in strips {
            let n = c.dark_pixels(xs.clone(), ys.clone());
            assert!(n > 80, "{name} ({xs:?} × {ys:?}): {n} dark pixels");
        }
        assert_eq!(l.line_labels.len(), 4);
        for (ffc, (xs, ys)) in &l.line_labels {
            let n = c.count_pixels(xs.clone(), ys.clone(), |p| p.iter().all(|&v| v < 160));
            assert!(n > 40, "label ffc = {ffc}: {n} pixels");
            // beside the frame, not in the data area
            assert!(xs.start >= px.end || ys.end <= py.start, "label ffc = {ffc} at {xs:?} × {ys:?}");
        }
        // the legend stands right of the data area and of the line labels
        let labels_right = l.line_labels.iter().map(|(_, r)| r.0.end).max().unwrap();
        assert!(l.legend.0.start > px.end.max(labels_right) && l.legend.0.end <= w);
        // nothing in the data colour outside the data area, but in the legend's samples
        let outside = (0..h)
            .flat_map(|y| (0..w).map(move |x| (x, y)))
            .filter(|&(x, y)| !(l.plot.0.contains(&x) && l.plot.1.contains(&y)))
            .filter(|&(x, y)| !(l.legend.0.contains(&x) && l.legend.1.contains(&y)))
            .filter(|&(x, y)| c.pixel(x, y) == Some([31, 119, 180]))
            .count();
        assert_eq!(outside, 0);
        // text sizes of the default plot
        const { assert!(TICK_PX >= 16 && AXIS_PX >= 16 && LEGEND_PX >= 16) };
    }

    /// The same plot renders to the same bytes twice.
    #[test]
    fn flow_function_plot_is_deterministic() {
        let f = sample_flow();
        let a = flow_function_canvas(&f, &[], FLOW_FUNCTION_SIZE).unwrap().0.png().unwrap();
        let b = flow_function_canvas(&f, &[], FLOW_FUNCTION_SIZE).unwrap().0.png().unwrap();
        assert_eq!(a, b);
        assert_eq!(&a[1..4], b"PNG");
    }

    /// The four Jenike lines have distinct dash patterns (counted as the dashes met walking
    /// along each: none for the solid line, then more and more for long dashes, dashes, dots),
    /// and every flowability class is shaded.
    #[test]
    fn jenike_lines_and_classes() {
        // free-flowing data (ffc = 20) keeps clear of the lines
        let f = flow(&[(5e3, 250.0, 0.0, 1), (25e3, 1250.0, 0.0, 1)]);
        let (c, l) = flow_function_canvas(&f, &[], FLOW_FUNCTION_SIZE).unwrap();
        assert_eq!(l.lines.len(), 4);
        let dashes: Vec<(usize, f64)> = l
            .lines
            .iter()
            .map(|&(ffc, (x0, y0), (x1, y1))| {
                let len = ((x1 - x0) as f64).hypot((y1 - y0) as f64);
                assert!(len > 300.0, "ffc = {ffc}: {len} px");
                // from 10 % to 95 % of the line, every half pixel
                let n = len as usize;
                let on: Vec<bool> = (0..n)
                    .map(|k| {
                        let t = 0.1 + 0.85 * k as f64 / n as f64;
                        let x = (x0 as f64 + t * (x1 - x0) as f64).round() as u32;
                        let y = (y0 as f64 + t * (y1 - y0) as f64).round() as u32;
                        c.pixel(x, y) == Some([60, 60, 60])
                    })
                    .collect();
                let starts = on.windows(2).filter(|w| !w[0] && w[1]).count();
                (starts, on.iter().filter(|&&b| b).count() as f64 / n as f64)
            })
            .collect();
        assert!(dashes[0].0 <= 2 && dashes[0].1 > 0.95, "solid line: {dashes:?}");
        assert!(dashes.windows(2).all(|d| d[1].0 > d[0].0 + 5), "dashes met: {dashes:?}");
        let (px, py) = (l.plot.0.clone(), l.plot.1.clone());
        for r in REGIONS {
            let n = c.count_pixels(px.clone(), py.clone(), |p| p == [r.tint.0, r.tint.1, r.tint.2]);
            assert!(n > 2000, "{}: {n} pixels", r.name);
        }
    }

    /// A run of σc `sc` and seed `seed` with every other field zero or empty.
    fn blank_run(sc: f64, seed: u64) -> RunResult {
        RunResult {
            sigma_c: sc,
            seed,
            particles: 0,
            fill_height: 0.0,
            fill_porosity: 0.0,
            bulk_density: 0.0,
            fill_settled: true,
            fill_ke_ratio: 0.0,
            sigma_c_reached: sc,
            strain_consolidated: 0.0,
            porosity_consolidated: 0.0,
            k0: 0.0,
            strain_unloaded: 0.0,
            recovered_fraction: 0.0,
            bulk_plasticity: 0.0,
            sigma_u: 0.15 * sc,
            strain_at_peak: 0.0,
            sigma_u_rule: "first_peak",
            sigma_u_first_peak: 0.0,
            strain_first_peak: 0.0,
            sigma_u_plateau: 0.0,
            strain_plateau: 0.0,
            sigma_u_max: 0.0,
            strain_max: 0.0,
            no_peak: false,
            max_at_strain_cap: false,
            coordination_at_peak: 0.0,
            porosity_at_peak: 0.0,
            pull_off_at_peak: 0.0,
            inertial_consolidation: 0.0,
            inertial_unloading: 0.0,
            inertial_unconfined: 0.0,
            quasi_static: true,
            warnings: Vec::new(),
            steps: 0,
            wall_seconds: 0.0,
            rows: Vec::new(),
        }
    }

    /// The stress–strain plot draws its text, one coloured curve per run, and renders the same
    /// bytes twice; the PNG files are written.
    #[test]
    fn stress_strain_plot() {
        use crate::ept::Row;
        let run = |sc: f64, seed: u64| {
            let mut r = blank_run(sc, seed);
            r.rows = (0..50)
                .map(|k| Row {
                    stage: "unconfined",
                    time: k as f64,
                    height: 0.0,
                    strain: 0.001 * k as f64,
                    sigma_v: sc * 0.1 * (k as f64 * 0.1).sin(),
                    sigma_h: 0.0,
                    porosity: 0.4,
                    coordination: 4.0,
                    kinetic_energy: 0.0,
                })
                .collect();
            r
        };
        let runs = vec![run(5e3, 1), run(5e3, 2), run(15e3, 1), run(15e3, 2)];
        let (c, l) = stress_strain_canvas(&runs, STRESS_STRAIN_SIZE).unwrap();
        let (px, py) = l.plot.clone();
        let h = c.size().1;
        assert!(c.dark_pixels(px.clone(), py.end + 40..h) > 80, "x axis title");
        assert!(c.dark_pixels(0..px.start - 64, py.clone()) > 80, "y axis title");
        assert!(c.dark_pixels(l.legend.0.clone(), l.legend.1.clone()) > 300, "legend");
        assert!(l.legend.0.start > px.end);
        for col in [COLOURS[0], COLOURS[1]] {
            let n = c.count_pixels(px.clone(), py.clone(), |p| p == [col.0, col.1, col.2]);
            assert!(n > 200, "{col:?}: {n}");
        }
        assert_eq!(
            c.png().unwrap(),
            stress_strain_canvas(&runs, STRESS_STRAIN_SIZE).unwrap().0.png().unwrap()
        );
        let dir = std::env::temp_dir().join(format!("dem_lab_plot_test_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        stress_strain_png(&dir.join("ss.png"), &runs).unwrap();
        flow_function_png(&dir.join("ff.png"), &sample_flow(), &runs).unwrap();
        for f in ["ss.png", "ff.png"] {
            let bytes = std::fs::read(dir.join(f)).unwrap();
            assert_eq!(&bytes[1..4], b"PNG");
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}
