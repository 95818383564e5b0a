//! The report of a calibration study ([`write_report`]): `report.md` and its PNG plots, every
//! reading of the confirmation as calibrated / measured ([`readings_canvas`], any virtual test),
//! the flow function measured against calibrated ([`flow_function_canvas`], when there are σu
//! readings), the convergence of the objective ([`convergence_canvas`]), the pairwise scatter of
//! the parameters with the acceptable set ([`pairs_canvas`]) and the sensitivity of J to each
//! parameter ([`sensitivity_canvas`]).
//!
//! The plots follow [`crate::plot`]: text in the font embedded in dem-analysis, titles, axis
//! titles with units, legends beside the data, never over it. Values that are not finite (the
//! objective of a failed evaluation, the prediction error when every reading was fitted) are
//! never drawn and are written "—" in the report.

use super::outcome::{Evaluation, ReadingValue, StudyResult};
use crate::plot::{error_bar, AXIS_PX, LEGEND_PX, TICK_PX, TITLE_PX};
use anyhow::Context;
use dem_analysis::plot::{
    draw_legend, font, legend_row_height, legend_size, plot_err, text_size, tick_label, Area, Canvas, Chart, Dash, LegendEntry, LineStyle,
};
use plotters::element::{Drawable, PointCollection};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::fmt::Write as _;
use std::ops::Range;
use std::path::Path;

#[path = "readings_plot.rs"]
mod readings_plot;
pub use readings_plot::{readings_canvas, READINGS_SIZE};

/// Everything the report needs.
pub struct ReportInput<'a> {
    /// One line saying what was calibrated (the study's description).
    pub title: &'a str,
    /// The study result.
    pub result: &'a StudyResult,
    /// Every evaluation in index order (failed ones have `objective` NaN and `failure` Some).
    pub evaluations: &'a [Evaluation],
    /// Parameter vectors (same order as `result.parameters`) of the surrogate samples in the
    /// acceptable set.
    pub acceptable: &'a [Vec<f64>],
    /// Wall time of the study (s).
    pub wall_seconds: f64,
}

/// Size (width, height) in pixels of the flow-function plot.
pub const FLOW_FUNCTION_SIZE: (u32, u32) = (1200, 760);
/// Size (width, height) in pixels of the convergence plot.
pub const CONVERGENCE_SIZE: (u32, u32) = (1200, 700);
/// Width in pixels kept for the legend right of the panels of the pairs plot of two parameters.
const PAIRS_LEGEND_W: u32 = 360;

/// Size (width, height) in pixels of the pairs plot of `n` parameters: a panel of 380 × 380
/// pixels per pair (smaller beyond 11 parameters, at least 150) in an (n − 1) × (n − 1) grid,
/// a strip for one parameter.
pub fn pairs_size(n: usize) -> (u32, u32) {
    let k = n.max(2) as u32 - 1;
    let c = (4000 / k).clamp(150, 380);
    match n {
        0 | 1 => (1200, 320),
        2 => (16 + c + 40 + PAIRS_LEGEND_W, 56 + c + 12),
        _ => (16 + c * k + 16, 56 + c * k + 12),
    }
}

/// Size (width, height) in pixels of the sensitivity plot of `n` parameters.
pub fn sensitivity_size(n: usize) -> (u32, u32) {
    (1100, 170 + 60 * n.max(1) as u32)
}

const MEASURED: RGBColor = RGBColor(20, 20, 20);
const CALIBRATED: RGBColor = RGBColor(31, 119, 180);
const BEST: RGBColor = RGBColor(214, 39, 40);
const RUNNING: RGBColor = RGBColor(255, 127, 14);
const NOISE: RGBColor = RGBColor(44, 160, 44);
const GREY: RGBColor = RGBColor(110, 110, 110);
const EVAL: RGBColor = RGBColor(40, 40, 40);
const LIGHT: RGBColor = RGBColor(158, 202, 225);

/// Whether the report has a flow-function plot: the confirmation has a σu reading.
fn has_flow_function(result: &StudyResult) -> bool {
    result.confirmation.iter().any(|r| r.reading == "sigma_u")
}

/// Writes report.md, readings.png, flow_function.png (only when the confirmation has σu
/// readings, `has_flow_function`), convergence.png, pairs.png, sensitivity.png into `dir`
/// (created if missing), each atomically.
pub fn write_report(dir: &Path, r: &ReportInput<'_>) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("{}: cannot create the report folder", dir.display()))?;
    let n = r.result.parameters.len();
    let mut pngs = vec![("readings.png", readings_canvas(r.result, READINGS_SIZE)?)];
    if has_flow_function(r.result) {
        pngs.push(("flow_function.png", flow_function_canvas(r.result, FLOW_FUNCTION_SIZE)?));
    }
    pngs.push(("convergence.png", convergence_canvas(r.result, r.evaluations, CONVERGENCE_SIZE)?));
    pngs.push(("pairs.png", pairs_canvas(r.result, r.evaluations, r.acceptable, pairs_size(n))?));
    pngs.push(("sensitivity.png", sensitivity_canvas(r.result, sensitivity_size(n))?));
    for (name, canvas) in pngs {
        dem_io::write_atomic(&dir.join(name), &canvas.png()?)?;
    }
    dem_io::write_atomic(&dir.join("report.md"), report_markdown(r)?.as_bytes())?;
    Ok(())
}

/// Draws `e`, in pixels, on `a`.
fn put<'b, 'e, E>(a: &Area<'b>, e: &'e E) -> anyhow::Result<()>
where
    &'e E: PointCollection<'e, (i32, i32)>,
    E: Drawable<BitMapBackend<'b>>,
{
    a.draw(e).map_err(plot_err)
}

/// Draws `s` in the embedded font of `size` pixels and `colour`, vertically centred on `at`.
fn text(a: &Area<'_>, s: &str, at: (i32, i32), h: HPos, size: u32, colour: RGBColor) -> anyhow::Result<()> {
    put(a, &Text::new(s, at, font(size).color(&colour).pos(Pos::new(h, VPos::Center))))
}

/// A marker of the scatter plots, drawn in pixels: a filled circle of a colour and radius, a
/// hollow (white-filled) one, a filled square and a × of a half-side, the best point (a large
/// red circle with a black rim), a line sample 32 px long (for a legend row).
#[derive(Clone, Copy)]
enum Mark {
    Dot(RGBColor, u32),
    Ring(RGBColor, u32),
    Square(RGBColor, i32),
    Cross(RGBColor, i32),
    Best,
    Line(RGBColor, Dash),
}

impl Mark {
    fn draw(self, a: &Area<'_>, (x, y): (i32, i32)) -> anyhow::Result<()> {
        match self {
            Mark::Dot(c, r) => put(a, &Circle::new((x, y), r, c.filled())),
            Mark::Ring(c, r) => {
                put(a, &Circle::new((x, y), r, WHITE.filled()))?;
                put(a, &Circle::new((x, y), r, c.stroke_width(2)))
            }
            Mark::Square(c, r) => put(a, &Rectangle::new([(x - r, y - r), (x + r, y + r)], c.filled())),
            Mark::Cross(c, r) => {
                put(a, &PathElement::new([(x - r, y - r), (x + r, y + r)], c.stroke_width(2)))?;
                put(a, &PathElement::new([(x - r, y + r), (x + r, y - r)], c.stroke_width(2)))
            }
            Mark::Best => {
                put(a, &Circle::new((x, y), 8, BEST.filled()))?;
                put(a, &Circle::new((x, y), 8, BLACK.stroke_width(2)))
            }
            Mark::Line(c, dash) => LineStyle::solid(c, 2).dashed(dash).draw(a, &[(x - 16, y), (x + 16, y)]),
        }
    }
}

/// Size of a legend of marker rows ([`draw_marks_legend`]).
fn marks_legend_size(rows: &[(Option<Mark>, String)]) -> (i32, i32) {
    let tw = rows.iter().map(|r| text_size(&r.1, LEGEND_PX).0 as i32).max().unwrap_or(0);
    (2 * 8 + 36 + 8 + tw, 2 * 8 + legend_row_height(LEGEND_PX) * rows.len() as i32)
}

/// A legend box like [`draw_legend`] whose samples are [`Mark`]s (rows without one are text).
fn draw_marks_legend(a: &Area<'_>, (x0, y0): (i32, i32), rows: &[(Option<Mark>, String)]) -> anyhow::Result<()> {
    let (w, h) = marks_legend_size(rows);
    let row = legend_row_height(LEGEND_PX);
    put(a, &Rectangle::new([(x0, y0), (x0 + w, y0 + h)], WHITE.filled()))?;
    put(a, &Rectangle::new([(x0, y0), (x0 + w, y0 + h)], BLACK.stroke_width(1)))?;
    for (k, (mark, label)) in rows.iter().enumerate() {
        let yc = y0 + 8 + row * k as i32 + row / 2;
        if let Some(m) = mark {
            m.draw(a, (x0 + 8 + 18, yc))?;
        }
        let tx = if mark.is_some() { x0 + 8 + 36 + 8 } else { x0 + 8 };
        text(a, label, (tx, yc), HPos::Left, LEGEND_PX, BLACK)?;
    }
    Ok(())
}

/// A tick formatter.
type Fmt<'f> = &'f dyn Fn(&f64) -> String;

/// The axes of one chart: ranges, axis titles, tick formatters and counts (x, y), margins
/// (top, right, bottom, left) and the sizes of the x and y label strips, in pixels.
struct Frame<'f> {
    x: Range<f64>,
    y: Range<f64>,
    desc: (&'f str, &'f str),
    fmt: (Fmt<'f>, Fmt<'f>),
    ticks: (usize, usize),
    margin: [i32; 4],
    labels: (i32, i32),
}

/// Builds the chart of `f` on `area` and draws its grid, ticks and axis titles.
fn draw_frame<'a, 'b>(area: &'a Area<'b>, f: &Frame<'_>) -> anyhow::Result<Chart<'a, 'b>> {
    let mut chart = ChartBuilder::on(area)
        .margin_top(f.margin[0])
        .margin_right(f.margin[1])
        .margin_bottom(f.margin[2])
        .margin_left(f.margin[3])
        .x_label_area_size(f.labels.0)
        .y_label_area_size(f.labels.1)
        .build_cartesian_2d(f.x.clone(), f.y.clone())
        .map_err(plot_err)?;
    chart
        .configure_mesh()
        .x_labels(f.ticks.0)
        .y_labels(f.ticks.1)
        .x_label_formatter(f.fmt.0)
        .y_label_formatter(f.fmt.1)
        .label_style(font(TICK_PX))
        .axis_desc_style(font(AXIS_PX))
        .x_desc(f.desc.0)
        .y_desc(f.desc.1)
        .bold_line_style(RGBColor(215, 215, 215))
        .light_line_style(RGBColor(242, 242, 242))
        .draw()
        .map_err(plot_err)?;
    Ok(chart)
}

/// The black frame round the data area of `chart`, drawn on `root`.
fn close(root: &Area<'_>, chart: &Chart<'_, '_>) -> anyhow::Result<()> {
    let (x, y) = chart.plotting_area().get_pixel_range();
    let corners = [(x.start, y.start), (x.end - 1, y.end - 1)];
    put(root, &Rectangle::new(corners, BLACK.stroke_width(1)))
}

/// A title centred on `x` at the top of `root`, kept inside the image.
fn title(root: &Area<'_>, s: &str, x: i32) -> anyhow::Result<()> {
    let half = text_size(s, TITLE_PX).0 as i32 / 2 + 8;
    let x = x.clamp(half, (root.dim_in_pixel().0 as i32 - half).max(half));
    text(root, s, (x, 14 + TITLE_PX as i32 / 2), HPos::Center, TITLE_PX, BLACK)
}

/// Whether evaluation `e` failed (no objective).
fn failed(e: &Evaluation) -> bool {
    e.failure.is_some() || !e.objective.is_finite()
}

/// `v` on an axis: log10 `v` on a log axis (none for `v` ≤ 0), `v` on a linear one; none when
/// not finite.
fn on_axis(v: f64, log: bool) -> Option<f64> {
    let t = if log { v.log10() } else { v };
    (v.is_finite() && t.is_finite()).then_some(t)
}

/// `lo..hi` widened by `pad` of its span on each side, or by ± 0.5 (or 10 %) when it is a point.
fn padded(lo: f64, hi: f64, pad: f64) -> Range<f64> {
    let h = if hi > lo { pad * (hi - lo) } else { 0.1 * lo.abs() };
    let h = if h > 0.0 { h } else { 0.5 };
    lo - h..hi + h
}

/// `v` rounded to three significant digits, as a [`tick_label`].
fn sig3(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return tick_label(v);
    }
    let scale = 10f64.powi(v.abs().log10().floor() as i32 - 2);
    tick_label((v / scale).round() * scale)
}

/// Tick label of a log axis drawn in log10 values: the value itself.
fn pow_label(v: &f64) -> String {
    sig3(10f64.powf(*v))
}

/// The flow function of the confirmation run on a canvas of `size` pixels
/// ([`FLOW_FUNCTION_SIZE`]): σu against σc, both in kPa, the measurements (black squares, ± the
/// measurement's s.d.) and the calibrated means (blue, ± s.d. over the seeds, filled where the
/// reading was fitted, hollow where predicted), side by side at each σc.
pub fn flow_function_canvas(result: &StudyResult, size: (u32, u32)) -> anyhow::Result<Canvas> {
    let kpa = 1e-3;
    let pts: Vec<(f64, &ReadingValue)> = result
        .confirmation
        .iter()
        .filter(|r| r.reading == "sigma_u")
        .filter_map(|r| r.sigma_c.filter(|s| s.is_finite()).map(|s| (s * kpa, r)))
        .collect();
    let fin = |v: f64| if v.is_finite() { v.abs() } else { 0.0 };
    let ys: Vec<(f64, f64)> = pts
        .iter()
        .flat_map(|p| [(p.1.measured, p.1.measured_std), (p.1.mean, p.1.std)])
        .collect();
    let ys = ys.iter().filter(|v| v.0.is_finite());
    let ytop = ys.clone().map(|&(y, s)| y + fin(s)).fold(0.0, f64::max) * kpa;
    let ylow = ys.map(|&(y, s)| y - fin(s)).fold(0.0, f64::min) * kpa;
    let xmax = pts.iter().map(|p| p.0).fold(0.0, f64::max) * 1.12;
    let xmax = if xmax > 0.0 { xmax } else { 1.0 };
    let ymax = if ytop > 0.0 { 1.2 * ytop } else { 1.0 };
    let mut rows: Vec<(Option<Mark>, String)> = vec![
        (Some(Mark::Square(MEASURED, 5)), "measured".into()),
        (Some(Mark::Dot(CALIBRATED, 6)), "calibrated, fitted".into()),
        (Some(Mark::Ring(CALIBRATED, 6)), "calibrated, predicted".into()),
        (None, String::new()),
        (None, "bars: ± 1 s.d. (measurement;".into()),
        (None, "calibrated: over the seeds)".into()),
    ];
    if pts.is_empty() {
        rows.push((None, "no σu reading to show".into()));
    }
    let (lw, _) = marks_legend_size(&rows);
    let mut canvas = Canvas::new(size)?;
    {
        let root = canvas.area();
        let fmt = |v: &f64| tick_label(*v);
        let frame = Frame {
            x: 0.0..xmax,
            y: 1.1 * ylow..ymax,
            desc: ("consolidation stress σc / kPa", "unconfined strength σu / kPa"),
            fmt: (&fmt, &fmt),
            ticks: (8, 8),
            margin: [56, lw + 40, 14, 16],
            labels: (66, 84),
        };
        let chart = draw_frame(&root, &frame)?;
        let (px, py) = chart.plotting_area().get_pixel_range();
        // measured and calibrated 5 px either side of their σc, so their bars do not overlap
        let dx = 5.0 * xmax / (px.end - px.start).max(1) as f64;
        for &(x, r) in &pts {
            let cal = if r.fit { Mark::Dot } else { Mark::Ring };
            let sides = [
                (x - dx, r.measured, r.measured_std, MEASURED, Mark::Square(MEASURED, 5)),
                (x + dx, r.mean, r.std, CALIBRATED, cal(CALIBRATED, 6)),
            ];
            for (x, y, s, colour, mark) in sides.into_iter().filter(|s| s.1.is_finite()) {
                if s.is_finite() && s > 0.0 {
                    error_bar(&root, &chart, (x, y * kpa, s * kpa), colour)?;
                }
                mark.draw(&root, chart.backend_coord(&(x, y * kpa)))?;
            }
        }
        close(&root, &chart)?;
        title(&root, "Flow function: measured and calibrated", (px.start + px.end) / 2)?;
        draw_marks_legend(&root, (size.0 as i32 - 16 - lw, py.start), &rows)?;
        root.present().map_err(plot_err)?;
    }
    Ok(canvas)
}

/// The convergence of the study on a canvas of `size` pixels ([`CONVERGENCE_SIZE`]): the
/// objective J of every evaluation against its index (points, log axis; failed evaluations are
/// left out), the best so far (line), the noise level J = number of fitted readings (dashed)
/// and the end of the initial design (dotted, between its last evaluation and the first infill).
pub fn convergence_canvas(result: &StudyResult, evaluations: &[Evaluation], size: (u32, u32)) -> anyhow::Result<Canvas> {
    let pts: Vec<(f64, f64)> = evaluations
        .iter()
        .filter_map(|e| on_axis(e.objective, true).map(|j| (e.index as f64, j)))
        .collect();
    let hidden = evaluations.len() - pts.len();
    let noise = on_axis(result.fitted_readings as f64, true);
    let lo = pts.iter().map(|p| p.1).chain(noise).fold(f64::INFINITY, f64::min);
    let hi = pts.iter().map(|p| p.1).chain(noise).fold(f64::NEG_INFINITY, f64::max);
    let y = if lo.is_finite() { padded(lo, hi, 0.08) } else { -0.5..1.5 };
    let x = -0.5..evaluations.iter().map(|e| e.index).max().unwrap_or(0) as f64 + 0.5;
    let infill = evaluations.iter().any(|e| e.batch > 0);
    let end_initial = evaluations.iter().filter(|e| e.batch == 0 && infill).map(|e| e.index).max();
    // the best so far as steps: down at each evaluation that improves on it
    let (mut running, mut best) = (Vec::new(), f64::INFINITY);
    for &(i, j) in &pts {
        if j < best && best.is_finite() {
            running.push((i, best));
        }
        best = best.min(j);
        running.push((i, best));
    }

    let eval_style = LineStyle::markers(EVAL, 4);
    let best_style = LineStyle::solid(RUNNING, 3);
    let noise_style = LineStyle::solid(NOISE, 2).dashed(Dash::Dashed);
    let end_style = LineStyle::solid(GREY, 2).dashed(Dash::Dotted);
    let mut legend = vec![
        LegendEntry::line("evaluation", eval_style),
        LegendEntry::line("best so far", best_style),
        LegendEntry::line("noise level (J = number of fitted readings)", noise_style),
    ];
    if end_initial.is_some() {
        legend.push(LegendEntry::line("end of the initial design", end_style));
    }
    if hidden > 0 {
        legend.push(LegendEntry::text(""));
        legend.push(LegendEntry::text(format!("{hidden} failed (no J), not shown")));
    }
    let (lw, _) = legend_size(&legend, LEGEND_PX);
    let noise_label = format!("J = {}", result.fitted_readings);
    let label_w = text_size(&noise_label, LEGEND_PX).0 as i32 + 16;

    let mut canvas = Canvas::new(size)?;
    {
        let root = canvas.area();
        let xfmt = |v: &f64| if v.fract() == 0.0 { format!("{v}") } else { String::new() };
        let frame = Frame {
            x: x.clone(),
            y: y.clone(),
            desc: ("evaluation index", "objective J (−), log scale"),
            fmt: (&xfmt, &pow_label),
            ticks: (10, 8),
            margin: [56, lw + label_w + 32, 14, 16],
            labels: (66, 84),
        };
        let chart = draw_frame(&root, &frame)?;
        let (px, py) = chart.plotting_area().get_pixel_range();
        let area = chart.plotting_area();
        if let Some(n) = noise {
            noise_style.draw(area, &[(x.start, n), (x.end, n)])?;
            let (ex, ey) = chart.backend_coord(&(x.end, n));
            text(&root, &noise_label, (ex + 8, ey), HPos::Left, LEGEND_PX, NOISE)?;
        }
        if let Some(e) = end_initial.map(|e| e as f64 + 0.5) {
            end_style.draw(area, &[(e, y.start), (e, y.end)])?;
        }
        best_style.draw(area, &running)?;
        eval_style.draw(area, &pts)?;
        close(&root, &chart)?;
        title(&root, "Convergence: objective J of each evaluation", (px.start + px.end) / 2)?;
        draw_legend(&root, (size.0 as i32 - 16 - lw, py.start), &legend, LEGEND_PX)?;
        root.present().map_err(plot_err)?;
    }
    Ok(canvas)
}

/// The pairwise scatter of the parameters on a canvas of `size` pixels ([`pairs_size`]): for n
/// parameters the n(n − 1)/2 pairs i < j in a lower-triangular grid (column i: parameter i on x,
/// row j − 1: parameter j on y; one strip for n = 1), each over the parameters' bounds (log axes
/// for `scale == "log"`): the acceptable surrogate samples (light), every evaluation (dark,
/// failed ones as orange ×) and the best point (large red). The legend stands right of the
/// panels, or in the empty upper-right corner of the grid for n ≥ 3.
pub fn pairs_canvas(result: &StudyResult, evaluations: &[Evaluation], acceptable: &[Vec<f64>], size: (u32, u32)) -> anyhow::Result<Canvas> {
    let n = result.parameters.len();
    // per parameter: axis range (log10 of the bounds on a log axis), title, log
    let axes: Vec<(Range<f64>, String, bool)> = result
        .parameters
        .iter()
        .map(|p| {
            let log = p.scale == "log";
            let lo = on_axis(p.bounds[0], log).unwrap_or(0.0);
            let hi = on_axis(p.bounds[1], log).unwrap_or(lo + 1.0);
            let range = if hi > lo { lo..hi } else { padded(lo.min(hi), lo.max(hi), 0.0) };
            (range, if log { format!("{} (log scale)", p.key) } else { p.key.clone() }, log)
        })
        .collect();
    let thr = sig3(result.acceptable_threshold);
    let mut rows: Vec<(Option<Mark>, String)> = vec![
        (Some(Mark::Dot(LIGHT, 3)), format!("acceptable (surrogate, J ≤ {thr})")),
        (Some(Mark::Dot(EVAL, 4)), "evaluation".into()),
    ];
    if evaluations.iter().any(failed) {
        rows.push((Some(Mark::Cross(RUNNING, 5)), "failed evaluation".into()));
    }
    rows.push((Some(Mark::Best), format!("best (evaluation {})", result.best_index)));
    let (lw, _) = marks_legend_size(&rows);
    let best: Vec<f64> = result.parameters.iter().map(|p| p.best).collect();
    let no_fmt = |_: &f64| String::new();

    let mut canvas = Canvas::new(size)?;
    {
        let root = canvas.area();
        let (w, h) = (size.0 as i32, size.1 as i32);
        let k = n.max(2) as i32 - 1;
        let right = if n <= 2 { 40 + lw.max(PAIRS_LEGEND_W as i32 - 8) } else { 16 };
        let (cw, ch) = ((w - 16 - right) / k, (h - 56 - 12) / k);
        // (column, row, x parameter, y parameter); no y parameter in the one-parameter strip
        let pairs = |i: usize| (i + 1..n).map(move |j| (i as i32, j as i32 - 1, i, Some(j)));
        let panels: Vec<(i32, i32, usize, Option<usize>)> = match n {
            0 => Vec::new(),
            1 => vec![(0, 0, 0, None)],
            _ => (0..n).flat_map(pairs).collect(),
        };
        for (col, row, i, j) in panels {
            let cell = root.clone().shrink((16 + col * cw, 56 + row * ch), (cw, ch));
            let (ax, ay) = (&axes[i], j.map(|j| &axes[j]));
            let xf = |v: &f64| if ax.2 { pow_label(v) } else { tick_label(*v) };
            let yf = |v: &f64| if ay.is_some_and(|a| a.2) { pow_label(v) } else { tick_label(*v) };
            let frame = Frame {
                x: ax.0.clone(),
                y: ay.map_or(0.0..1.0, |a| a.0.clone()),
                desc: (&ax.1, ay.map_or("", |a| a.1.as_str())),
                fmt: (&xf, if ay.is_some() { &yf } else { &no_fmt }),
                ticks: (5, if ay.is_some() { 5 } else { 0 }),
                margin: [8, 24, 8, 8],
                labels: (60, if ay.is_some() { 86 } else { 10 }),
            };
            let chart = draw_frame(&cell, &frame)?;
            // a point of the panel in pixels, when both its coordinates can be drawn; `y0` in
            // the one-parameter strip
            let at = |v: &[f64], y0: f64| -> Option<(i32, i32)> {
                let x = on_axis(*v.get(i)?, ax.2)?;
                let y = match (j, ay) {
                    (Some(j), Some(a)) => on_axis(*v.get(j)?, a.2)?,
                    _ => y0,
                };
                Some(chart.backend_coord(&(x, y)))
            };
            for (x, y) in acceptable.iter().filter_map(|v| at(v, 0.7)) {
                match j {
                    Some(_) => Mark::Dot(LIGHT, 2).draw(&root, (x, y))?,
                    None => LineStyle::solid(LIGHT, 1).draw(&root, &[(x, y - 24), (x, y + 24)])?,
                }
            }
            for e in evaluations {
                let mark = if failed(e) { Mark::Cross(RUNNING, 4) } else { Mark::Dot(EVAL, 3) };
                if let Some(p) = at(&e.params, 0.3) {
                    mark.draw(&root, p)?;
                }
            }
            if let Some(p) = at(&best, 0.3) {
                Mark::Best.draw(&root, p)?;
            }
            close(&root, &chart)?;
        }
        title(&root, "Parameters: acceptable set, evaluations and best point", w / 2)?;
        let at = if n <= 2 { (w - 16 - lw, 56 + 8) } else { (16 + cw + 24, 56 + 8) };
        draw_marks_legend(&root, at, &rows)?;
        root.present().map_err(plot_err)?;
    }
    Ok(canvas)
}

/// The sensitivity of J to each parameter on a canvas of `size` pixels ([`sensitivity_size`]):
/// a horizontal bar per parameter of [`super::outcome::ParameterResult::sensitivity`], labelled
/// with its key and value, on a log axis when the values span more than two decades.
pub fn sensitivity_canvas(result: &StudyResult, size: (u32, u32)) -> anyhow::Result<Canvas> {
    let n = result.parameters.len();
    let vals: Vec<f64> = result.parameters.iter().map(|p| p.sensitivity).filter(|v| v.is_finite()).collect();
    let vmin = vals.iter().copied().fold(f64::INFINITY, f64::min);
    let vmax = vals.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let log = vmin > 0.0 && vmax / vmin > 100.0;
    let x = if log {
        vmin.log10() - 0.3..vmax.log10() + 0.45
    } else if vals.is_empty() {
        0.0..1.0
    } else {
        let (lo, hi) = (vmin.min(0.0), vmax.max(0.0));
        let span = if hi > lo { hi - lo } else { 1.0 };
        lo - if lo < 0.0 { 0.05 * span } else { 0.0 }..hi + 0.22 * span
    };
    let key_w = result.parameters.iter().map(|p| text_size(&p.key, LEGEND_PX).0 as i32).max();
    let mut canvas = Canvas::new(size)?;
    {
        let root = canvas.area();
        let xf = |v: &f64| if log { pow_label(v) } else { tick_label(*v) };
        let none = |_: &f64| String::new();
        let frame = Frame {
            x: x.clone(),
            y: 0.0..n.max(1) as f64,
            desc: (["sensitivity ΔJ (−)", "sensitivity ΔJ (−), log scale"][log as usize], ""),
            fmt: (&xf, &none),
            ticks: (8, 0),
            margin: [56, 40, 14, 16],
            labels: (66, key_w.unwrap_or(0) + 24),
        };
        let chart = draw_frame(&root, &frame)?;
        let (px, _) = chart.plotting_area().get_pixel_range();
        let base = if log { x.start } else { 0.0 };
        for (k, p) in result.parameters.iter().enumerate() {
            let yc = (n - 1 - k) as f64 + 0.5;
            let (lx, ly) = chart.backend_coord(&(x.start, yc));
            text(&root, &p.key, (lx - 10, ly), HPos::Right, LEGEND_PX, BLACK)?;
            let Some(v) = on_axis(p.sensitivity, log) else {
                text(&root, "— (not finite)", (lx + 8, ly), HPos::Left, LEGEND_PX, BLACK)?;
                continue;
            };
            let bar = [chart.backend_coord(&(base, yc - 0.3)), chart.backend_coord(&(v, yc + 0.3))];
            put(&root, &Rectangle::new(bar, CALIBRATED.filled()))?;
            put(&root, &Rectangle::new(bar, BLACK.stroke_width(1)))?;
            let (ex, ey) = chart.backend_coord(&(v.max(base), yc));
            text(&root, &sig3(p.sensitivity), (ex + 8, ey), HPos::Left, LEGEND_PX, BLACK)?;
        }
        close(&root, &chart)?;
        let head = "Sensitivity: change of J across each parameter's bounds";
        title(&root, head, (px.start + px.end) / 2)?;
        root.present().map_err(plot_err)?;
    }
    Ok(canvas)
}

/// `v` with four significant digits (plain decimals for 1e-3 ≤ |v| < 1e5, else `1.234e-7`);
/// "—" when not finite.
fn num(v: f64) -> String {
    let a = v.abs();
    if !v.is_finite() {
        "—".into()
    } else if a == 0.0 {
        "0".into()
    } else if (1e-3..1e5).contains(&a) {
        let d = (3 - a.log10().floor() as i32).max(0) as usize;
        format!("{v:.d$}")
    } else {
        format!("{v:.3e}")
    }
}

/// A fraction in % with two decimals; "—" when not finite.
fn pct(v: f64) -> String {
    if v.is_finite() {
        format!("{:.2} %", 100.0 * v)
    } else {
        "—".into()
    }
}

/// The plots section of report.md: the readings plot, each image with how to read it.
const READINGS_MD: &str = "## Plots

![Readings](readings.png)

Every reading of the confirmation, one per column, as calibrated / measured so that readings of different units share one axis: \
black squares at 1 are the measurements, blue circles the calibrated model run with fresh seeds (filled where the reading was \
fitted, hollow where it is predicted); bars are ± 1 s.d. divided by the measured value; a circle on the dashed line at 1 matches \
its measurement.
";

/// The flow-function plot in report.md (ept studies, [`has_flow_function`]).
const FLOW_FUNCTION_MD: &str = "
![Flow function](flow_function.png)

σu against σc in kPa: black squares are the measurements, blue circles the calibrated model run with fresh seeds (filled where \
the reading was fitted, hollow where it is predicted); bars are ± 1 s.d.
";

/// The other plots in report.md.
const PLOTS_MD: &str = "
![Convergence](convergence.png)

J of each evaluation on a log axis and the best so far: below the dashed noise level the fit is as close as the measurement \
noise allows; the dotted line ends the initial design.

![Parameter pairs](pairs.png)

Each panel is a pair of parameters over their bounds: light points are the acceptable set, dark points the evaluations, the red \
point the best; a long narrow band of acceptable points means the two parameters trade off.

![Sensitivity](sensitivity.png)

How much J changes across each parameter's bounds with the others at the best point: a short bar means the readings hardly \
constrain that parameter.
";

/// The note on the scaled parameter set in report.md.
const SCALING_MD: &str = "by the scaling rules stiffness ∝ s, adhesion ∝ s² (Thakur, Ooi & Ahmadian 2016). The rules hold for \
the bulk readings (flow function, bulk densities), not for the particle-scale ones.

| key | rule | calibrated | scaled |
|---|---|---|---|
";

/// The unit of a reading kind in report.md: Pa for the strengths and stresses (`sigma_u`, `ucs`,
/// `sigma_t`, `youngs_modulus`), kg/m³ for the densities, − for the rest (strains, plasticity,
/// `poisson_ratio`).
fn unit(reading: &str) -> &'static str {
    match reading {
        "sigma_u" | "ucs" | "sigma_t" | "youngs_modulus" => "Pa",
        "fill_bulk_density" | "bulk_density" => "kg/m³",
        _ => "−",
    }
}

/// The text of report.md.
fn report_markdown(r: &ReportInput<'_>) -> anyhow::Result<String> {
    let res = r.result;
    let mut md = String::new();
    writeln!(md, "# Calibration report\n\n{}\n", r.title.trim())?;
    let stop = match res.stop.as_str() {
        "within_noise" => "within the noise: the best J is at most the number of fitted readings",
        "budget" => "budget: every evaluation of the budget was spent",
        s => s,
    };
    let failed: Vec<&Evaluation> = r.evaluations.iter().filter(|e| failed(e)).collect();
    let (nf, np) = (failed.len(), res.parameters.len());
    let (best, thr, wall) = (num(res.best_objective), num(res.acceptable_threshold), num(r.wall_seconds));
    writeln!(md, "## Summary\n\n- virtual test: `{}`\n- stopped: {stop}", res.test)?;
    writeln!(md, "- evaluations: {} ({nf} failed)", res.evaluations)?;
    writeln!(md, "- fitted readings: {} (the noise level of J)", res.fitted_readings)?;
    writeln!(md, "- best J: {best} (evaluation {})", res.best_index)?;
    writeln!(md, "- acceptable threshold: J ≤ {thr} (best J + Δχ² of 95 % for {np} parameters)")?;
    writeln!(md, "- acceptable points: {}\n- wall time: {wall} s\n", res.acceptable_points)?;

    writeln!(md, "## Parameters\n")?;
    md.push_str("Values in the SI units of the material file (Pa, N, N/m^1.5, −). The range is that of the acceptable set; ");
    md.push_str("the sensitivity is the change of J across the bounds with the other parameters at the best point (−).\n\n");
    md.push_str("| key | bounds | scale | best | range low – high | sensitivity |\n|---|---|---|---|---|---|\n");
    for p in &res.parameters {
        let (b0, b1, g0, g1) = (num(p.bounds[0]), num(p.bounds[1]), num(p.range[0]), num(p.range[1]));
        let (best, sens) = (num(p.best), num(p.sensitivity));
        writeln!(md, "| `{}` | {b0} – {b1} | {} | {best} | {g0} – {g1} | {sens} |", p.key, p.scale)?;
    }

    let seeds: Vec<String> = res.confirmation_seeds.iter().map(|s| s.to_string()).collect();
    let seeds = if seeds.is_empty() { "none".into() } else { seeds.join(", ") };
    write!(md, "\n## Confirmation\n\nThe best point run again with fresh seeds ({seeds}). ")?;
    md.push_str("± is the measurement's s.d. and the s.d. over the seeds; the relative error is |calibrated − measured| / measured.\n\n");
    md.push_str("| reading | unit | measured | calibrated | relative error | use |\n|---|---|---|---|---|---|\n");
    for c in &res.confirmation {
        let rel = pct((c.mean - c.measured).abs() / c.measured.abs());
        let unit = unit(&c.reading);
        let (m, ms, y, ys) = (num(c.measured), num(c.measured_std), num(c.mean), num(c.std));
        let used = if c.fit { "fitted" } else { "predicted" };
        writeln!(md, "| `{}` | {unit} | {m} ± {ms} | {y} ± {ys} | {rel} | {used} |", c.label)?;
    }
    let fit = pct(res.fit_error);
    let pred = if res.prediction_error.is_finite() {
        pct(res.prediction_error)
    } else {
        "— (every reading was fitted)".into()
    };
    writeln!(md, "\n- fit error (mean relative error on the fitted readings): {fit}")?;
    writeln!(md, "- prediction error (the same on the predicted readings): {pred}\n")?;

    if let Some(s) = &res.scaling {
        let f = num(s.factor);
        writeln!(md, "## Scaled to another particle size\n")?;
        write!(md, "The parameter set carried to a mean radius s = {f} times the calibrated one ")?;
        md.push_str(SCALING_MD);
        for p in &s.parameters {
            writeln!(md, "| `{}` | {} | {} | {} |", p.key, p.rule, num(p.value), num(p.scaled))?;
        }
        md.push('\n');
    }

    md.push_str("## Failed evaluations\n\n");
    if failed.is_empty() {
        md.push_str("None: every evaluation finished.\n");
    }
    for e in &failed {
        let why = e.failure.as_deref().unwrap_or("no objective (J not finite)").replace('\n', " ");
        writeln!(md, "- evaluation {} (batch {}): {why}", e.index, e.batch)?;
    }
    md.push('\n');
    md.push_str(READINGS_MD);
    if has_flow_function(res) {
        md.push_str(FLOW_FUNCTION_MD);
    }
    md.push_str(PLOTS_MD);
    Ok(md)
}

#[cfg(test)]
#[path = "report_tests.rs"]
mod tests;
