//! The readings plot of the calibration report ([`readings_canvas`]): every reading of the
//! confirmation run, of any virtual test, as the ratio calibrated / measured, so that readings
//! of different units (Pa, kg/m³, −) share one axis.
//!
//! A child of [`super`] (report.rs), whose frame, markers, legend and text helpers it uses.

use super::{close, draw_frame, draw_marks_legend, marks_legend_size, padded, put, text, title, Frame, Mark};
use super::{ReadingValue, StudyResult};
use super::{CALIBRATED, GREY, MEASURED};
use crate::plot::{error_bar, AXIS_PX, LEGEND_PX, TICK_PX};
use dem_analysis::plot::{font, legend_row_height, plot_err, text_size, tick_label, Canvas, Dash, LineStyle};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// Size (width, height) in pixels of the readings plot.
pub const READINGS_SIZE: (u32, u32) = (1200, 760);

/// Colour of the light lines between the categories.
const SEPARATOR: RGBColor = RGBColor(225, 225, 225);

/// One reading on the plot: its label, whether fitted, the measurement's bar (1 ± s.d./|measured|)
/// and the calibrated ratio with its bar (mean/measured ± s.d./|measured|); a ratio or bar that is
/// not finite is `None` (not drawn).
struct Ratio<'r> {
    label: &'r str,
    fit: bool,
    measured: Option<(f64, Option<f64>)>,
    calibrated: Option<(f64, Option<f64>)>,
}

impl<'r> Ratio<'r> {
    fn of(r: &'r ReadingValue) -> Self {
        let m = r.measured;
        let ok = m.is_finite() && m != 0.0;
        let bar = |s: f64| {
            let b = s / m.abs();
            (ok && b.is_finite() && b > 0.0).then_some(b)
        };
        let ratio = r.mean / m;
        Ratio {
            label: &r.label,
            fit: r.fit,
            measured: ok.then_some((1.0, bar(r.measured_std))),
            calibrated: (ok && ratio.is_finite()).then_some((ratio, bar(r.std))),
        }
    }

    /// The lowest and highest value drawn (bars included).
    fn extent(&self) -> impl Iterator<Item = f64> {
        let ends = |p: Option<(f64, Option<f64>)>| p.map(|(y, b)| [y - b.unwrap_or(0.0), y + b.unwrap_or(0.0)]);
        ends(self.measured).into_iter().chain(ends(self.calibrated)).flatten()
    }
}

/// The readings of the confirmation run on a canvas of `size` pixels ([`READINGS_SIZE`]): one
/// category per reading on the x axis (its label; written upright when the labels do not fit
/// side by side), on the y axis the calibrated mean over the fresh seeds divided by the measured
/// value (−; blue, ± s.d. over the seeds / |measured|, filled where the reading was fitted,
/// hollow where predicted) beside the measurement at 1 (black square, ± its s.d. / |measured|),
/// and a dashed line at 1. A reading whose ratio is not finite (measured 0 or not finite) has
/// its category and a "—" at the foot of the data area.
pub fn readings_canvas(result: &StudyResult, size: (u32, u32)) -> anyhow::Result<Canvas> {
    let ratios: Vec<Ratio> = result.confirmation.iter().map(Ratio::of).collect();
    let n = ratios.len().max(1);
    let lo = ratios.iter().flat_map(Ratio::extent).fold(1.0, f64::min);
    let hi = ratios.iter().flat_map(Ratio::extent).fold(1.0, f64::max);
    let y = padded(lo, hi, 0.1);
    let mut rows: Vec<(Option<Mark>, String)> = vec![
        (Some(Mark::Square(MEASURED, 5)), "measured (= 1)".into()),
        (Some(Mark::Dot(CALIBRATED, 6)), "calibrated, fitted".into()),
        (Some(Mark::Ring(CALIBRATED, 6)), "calibrated, predicted".into()),
        (Some(Mark::Line(GREY, Dash::Dashed)), "calibrated = measured".into()),
        (None, String::new()),
        (None, "bars: ± 1 s.d. / |measured|".into()),
        (None, "(measurement; calibrated:".into()),
        (None, "over the seeds)".into()),
    ];
    if ratios.iter().any(|r| r.measured.is_none()) {
        rows.push((None, "— at the foot: no finite ratio".into()));
    }
    if ratios.is_empty() {
        rows.push((None, "no reading to show".into()));
    }
    let (lw, _) = marks_legend_size(&rows);

    // the category labels: side by side when each fits its category, else upright
    let (margin, y_labels) = ([56, lw + 40, 14, 16], 84);
    let plot_w = size.0 as i32 - margin[1] - margin[3] - y_labels;
    let pitch = plot_w as f64 / n as f64;
    let widest = ratios.iter().map(|r| text_size(r.label, TICK_PX).0 as i32).max().unwrap_or(0);
    let upright = widest as f64 + 12.0 > pitch;
    let line = legend_row_height(TICK_PX);
    let label_h = if upright { widest } else { line };
    // on upright labels, every `step`-th so that they do not overlap
    let step = if upright {
        (line as f64 / pitch).ceil().max(1.0) as usize
    } else {
        1
    };

    let mut canvas = Canvas::new(size)?;
    {
        let root = canvas.area();
        let none = |_: &f64| String::new();
        let fmt = |v: &f64| tick_label(*v);
        let frame = Frame {
            x: 0.0..n as f64,
            y: y.clone(),
            desc: ("reading", "calibrated / measured (−)"),
            fmt: (&none, &fmt),
            ticks: (0, 8),
            margin,
            labels: (10 + label_h + 14 + AXIS_PX as i32 + 8, y_labels),
        };
        let chart = draw_frame(&root, &frame)?;
        let (px, py) = chart.plotting_area().get_pixel_range();
        for k in 1..n {
            let (x0, x1) = (chart.backend_coord(&(k as f64, y.start)), chart.backend_coord(&(k as f64, y.end)));
            LineStyle::solid(SEPARATOR, 1).draw(&root, &[x0, x1])?;
        }
        LineStyle::solid(GREY, 2)
            .dashed(Dash::Dashed)
            .draw(chart.plotting_area(), &[(0.0, 1.0), (n as f64, 1.0)])?;
        // measured and calibrated side by side about the category's centre, so their bars do
        // not overlap
        let dx = (pitch / 5.0).min(7.0) / pitch;
        for (k, r) in ratios.iter().enumerate() {
            let xc = k as f64 + 0.5;
            let cal = if r.fit {
                Mark::Dot(CALIBRATED, 6)
            } else {
                Mark::Ring(CALIBRATED, 6)
            };
            let sides = [
                (xc - dx, r.measured, MEASURED, Mark::Square(MEASURED, 5)),
                (xc + dx, r.calibrated, CALIBRATED, cal),
            ];
            for (x, p, colour, mark) in sides {
                let Some((v, bar)) = p else { continue };
                if let Some(b) = bar {
                    error_bar(&root, &chart, (x, v, b), colour)?;
                }
                mark.draw(&root, chart.backend_coord(&(x, v)))?;
            }
            if r.measured.is_none() {
                let (fx, _) = chart.backend_coord(&(xc, y.start));
                text(&root, "—", (fx, py.end - 16), HPos::Center, LEGEND_PX, BLACK)?;
            }
            if k % step == 0 {
                let (lx, _) = chart.backend_coord(&(xc, y.start));
                let (at, h, style) = if upright {
                    let s = font(TICK_PX).transform(FontTransform::Rotate270);
                    ((lx, py.end + 10), HPos::Right, s)
                } else {
                    ((lx, py.end + 10 + line / 2), HPos::Center, font(TICK_PX))
                };
                put(&root, &Text::new(r.label, at, style.pos(Pos::new(h, VPos::Center))))?;
            }
        }
        close(&root, &chart)?;
        title(&root, "Readings: measured and calibrated", (px.start + px.end) / 2)?;
        draw_marks_legend(&root, (size.0 as i32 - 16 - lw, py.start), &rows)?;
        root.present().map_err(plot_err)?;
    }
    Ok(canvas)
}
