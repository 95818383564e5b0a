//! PNG plots of the powder-tester results (plotters, bitmap backend).
//!
//! Axis labels need a TrueType font: the DejaVu Sans file of the system
//! (`/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf`, or `$DEM_FONT`) is registered at first use;
//! without one the plots are drawn with their curves, grid and legend colours but no text.

use crate::ept::{FlowPoint, RunResult};
use plotters::prelude::*;
use std::path::Path;
use std::sync::OnceLock;

/// Registers the system DejaVu Sans font for plot text once; false when none is found.
pub(crate) fn font_ok() -> bool {
    static OK: OnceLock<bool> = OnceLock::new();
    *OK.get_or_init(|| {
        let candidates = [
            std::env::var("DEM_FONT").unwrap_or_default(),
            "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf".to_string(),
            "/usr/share/fonts/TTF/DejaVuSans.ttf".to_string(),
        ];
        for c in candidates.iter().filter(|c| !c.is_empty()) {
            if let Ok(bytes) = std::fs::read(c) {
                let leaked: &'static [u8] = Box::leak(bytes.into_boxed_slice());
                if plotters::style::register_font("sans-serif", FontStyle::Normal, leaked).is_ok() {
                    return true;
                }
            }
        }
        false
    })
}

const COLORS: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
];

fn err<E: std::fmt::Debug>(e: E) -> anyhow::Error {
    anyhow::anyhow!("plot: {e:?}")
}

/// The flow function σu(σc) in kPa with the seed spread as error bars and the Jenike
/// ffc = 1, 2, 4, 10 lines.
pub fn flow_function_png(path: &Path, flow: &[FlowPoint], runs: &[RunResult]) -> anyhow::Result<()> {
    let text = font_ok();
    let root = BitMapBackend::new(path, (900, 650)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let xmax = flow.iter().map(|f| f.sigma_c).fold(0.0, f64::max) * 1.1e-3;
    let ymax = runs
        .iter()
        .map(|r| r.sigma_u)
        .chain(flow.iter().map(|f| f.sigma_u))
        .fold(0.0, f64::max)
        .max(1e-9)
        * 1.25e-3;
    let mut b = ChartBuilder::on(&root);
    b.margin(20);
    if text {
        b.caption("Flow function (unconfined strength vs consolidation stress)", ("sans-serif", 22))
            .x_label_area_size(50)
            .y_label_area_size(70);
    } else {
        b.x_label_area_size(10).y_label_area_size(10);
    }
    let mut chart = b.build_cartesian_2d(0.0..xmax, 0.0..ymax).map_err(err)?;
    let mut mesh = chart.configure_mesh();
    if text {
        mesh.x_desc("consolidation stress σc (kPa)").y_desc("unconfined strength σu (kPa)");
    } else {
        mesh.disable_x_axis().disable_y_axis();
    }
    mesh.draw().map_err(err)?;
    for ffc in [1.0, 2.0, 4.0, 10.0].iter() {
        let s = chart
            .draw_series(LineSeries::new(
                // clipped to the chart: plotters clamps points outside the range, which bends lines
                vec![(0.0, 0.0), (xmax.min(ymax * ffc), xmax.min(ymax * ffc) / ffc)],
                ShapeStyle::from(&RGBColor(180, 180, 180)).stroke_width(1),
            ))
            .map_err(err)?;
        if text {
            s.label(format!("ffc = {ffc}"))
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RGBColor(180, 180, 180).stroke_width(1)));
        }
    }
    for r in runs {
        chart
            .draw_series(std::iter::once(Circle::new(
                (r.sigma_c * 1e-3, r.sigma_u * 1e-3),
                3,
                COLORS[1].filled(),
            )))
            .map_err(err)?;
    }
    let pts: Vec<(f64, f64)> = flow.iter().map(|f| (f.sigma_c * 1e-3, f.sigma_u * 1e-3)).collect();
    let s = chart
        .draw_series(LineSeries::new(pts.clone(), COLORS[0].stroke_width(3)))
        .map_err(err)?;
    if text {
        s.label("mean σu over seeds")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], COLORS[0].stroke_width(3)));
    }
    chart
        .draw_series(pts.iter().map(|p| Circle::new(*p, 5, COLORS[0].filled())))
        .map_err(err)?;
    for f in flow {
        if f.n > 1 {
            let (x, y, e) = (f.sigma_c * 1e-3, f.sigma_u * 1e-3, f.sigma_u_std * 1e-3);
            chart
                .draw_series(std::iter::once(PathElement::new(
                    vec![(x, y - e), (x, y + e)],
                    COLORS[0].stroke_width(2),
                )))
                .map_err(err)?;
        }
    }
    if text {
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font(("sans-serif", 16))
            .draw()
            .map_err(err)?;
    }
    root.present().map_err(err)?;
    Ok(())
}

/// Unconfined stress-strain curves (σ in kPa against strain in %), one per run.
pub fn stress_strain_png(path: &Path, runs: &[RunResult]) -> anyhow::Result<()> {
    let text = font_ok();
    let root = BitMapBackend::new(path, (900, 650)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let curves: Vec<Vec<(f64, f64)>> = runs
        .iter()
        .map(|r| {
            r.rows
                .iter()
                .filter(|w| w.stage == "unconfined")
                .map(|w| (w.strain * 100.0, w.sigma_v * 1e-3))
                .collect()
        })
        .collect();
    let xmax = curves.iter().flatten().map(|p| p.0).fold(0.0, f64::max).max(1e-9);
    let ymax = curves.iter().flatten().map(|p| p.1).fold(0.0, f64::max).max(1e-9) * 1.15;
    let ymin = curves.iter().flatten().map(|p| p.1).fold(0.0, f64::min);
    let mut b = ChartBuilder::on(&root);
    b.margin(20);
    if text {
        b.caption("Unconfined compression after consolidation", ("sans-serif", 22))
            .x_label_area_size(50)
            .y_label_area_size(70);
    } else {
        b.x_label_area_size(10).y_label_area_size(10);
    }
    let mut chart = b.build_cartesian_2d(0.0..xmax, ymin..ymax).map_err(err)?;
    let mut mesh = chart.configure_mesh();
    if text {
        mesh.x_desc("axial strain (%)").y_desc("platen stress σ (kPa)");
    } else {
        mesh.disable_x_axis().disable_y_axis();
    }
    mesh.draw().map_err(err)?;
    for (k, (c, r)) in curves.into_iter().zip(runs).enumerate() {
        let col = COLORS[k % COLORS.len()];
        let s = chart.draw_series(LineSeries::new(c, col.stroke_width(2))).map_err(err)?;
        if text {
            s.label(format!("σc = {:.1} kPa, seed {}", r.sigma_c * 1e-3, r.seed))
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], col.stroke_width(2)));
        }
    }
    if text {
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font(("sans-serif", 14))
            .draw()
            .map_err(err)?;
    }
    root.present().map_err(err)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    /// The flow-function plot is written for a synthetic sweep (with the Jenike lines clipped to
    /// the chart, not clamped).
    #[test]
    fn flow_function_png_is_written() {
        let flow: Vec<FlowPoint> = [(5e3, 900.0), (15e3, 2000.0), (25e3, 3200.0)]
            .iter()
            .map(|&(c, u)| FlowPoint {
                sigma_c: c,
                sigma_u: u,
                ffc: c / u,
                sigma_u_std: 0.0,
                sigma_u_cv: 0.0,
                n: 1,
            })
            .collect();
        let path = std::env::temp_dir().join("dem_lab_flow_function_test.png");
        flow_function_png(&path, &flow, &[]).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        assert_eq!(&bytes[1..4], b"PNG");
    }
}
