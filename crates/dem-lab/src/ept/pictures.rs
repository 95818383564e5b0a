//! The powder tester's pictures beyond the flow function and the stress–strain curves: the
//! stress profile with height after consolidation (`height_profile.png`), the failure mode at
//! the σu reading (`shear_band.png`), both from [`super::bed_fields`], and the compressibility curves
//! (`compressibility.png`): the vertical stress σv against the bulk density ρ_b during
//! consolidation (loading, solid lines) and unloading (dashed), one colour per σc, one curve per
//! run — the compressibility of the seed's Fig. (bulk density rising with the consolidation
//! stress, and the small elastic recovery on unloading).
//!
//! The bulk density is ρ_b = ρ_s (1 − n) = M / (A h) with the porosity n = 1 − V_s / (A h) of
//! the recorded rows (A the die's cross-section, h the platen height above the pedestal, M the
//! particles' mass; ρ_s = M / V_s is taken from the run's fill, `bulk_density / (1 −
//! fill_porosity)`); σv is the platen stress (kPa, compressive positive).

use super::bed_fields::{HeightProfile, StrainSlice};
use super::{FlowPoint, RunResult};
use crate::plot::{curve_axes, error_bar, SigmaColours, AXIS_PX, COLOURS, LEGEND_PX, TICK_PX, TITLE_PX};
use dem_analysis::plot::{draw_legend, font, legend_size, plot_err, tick_label, Canvas, Dash, LegendEntry, LineStyle};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::Path;

/// Default size (width, height) in pixels of the compressibility plot.
pub const COMPRESSIBILITY_SIZE: (u32, u32) = (1200, 700);

/// A curve: (x, y) points.
pub type Curve = Vec<(f64, f64)>;

/// The loading and unloading curves of one run: (ρ_b in kg/m³, σv in kPa) per recorded row of
/// the stages `consolidation` and `hold` (loading) and `unloading` (up to its first row without
/// stress).
pub fn compressibility_curves(r: &RunResult) -> (Curve, Curve) {
    let particle_density = r.bulk_density / (1.0 - r.fill_porosity);
    let pick = |stages: &[&str]| -> Curve {
        r.rows
            .iter()
            .filter(|w| stages.contains(&w.stage) && w.porosity.is_finite() && w.sigma_v.is_finite())
            .map(|w| (particle_density * (1.0 - w.porosity), w.sigma_v * 1e-3))
            .collect()
    };
    // unloading ends where the platen carries nothing: the rows after it (the platen lifted
    // clear of the sample) are not part of the curve
    let mut unload = Vec::new();
    for p in pick(&["unloading"]) {
        unload.push(p);
        if p.1 <= 0.0 {
            break;
        }
    }
    (pick(&["consolidation", "hold"]), unload)
}

/// The compressibility plot on a canvas of `size` pixels (see the module docs).
pub fn compressibility_canvas(runs: &[RunResult], size: (u32, u32)) -> anyhow::Result<Canvas> {
    let curves: Vec<_> = runs.iter().map(compressibility_curves).collect();
    let all = || curves.iter().flat_map(|(l, u)| l.iter().chain(u));
    let (xlo, xhi) = all().fold((f64::INFINITY, f64::NEG_INFINITY), |a, p| (a.0.min(p.0), a.1.max(p.0)));
    let ymax = all().map(|p| p.1).fold(0.0, f64::max).max(1e-9) * 1.08;
    let (xlo, xhi) = if xlo < xhi { (xlo, xhi) } else { (0.0, 1.0) };
    let pad = 0.03 * (xhi - xlo);
    let key = SigmaColours::new(runs.iter().map(|r| r.sigma_c));
    let colour = |sc: f64| key.colour(sc);
    let mut legend = key.legend(0);
    legend.push(LegendEntry::text(""));
    legend.push(LegendEntry::line("loading", LineStyle::solid(BLACK, 2)));
    legend.push(LegendEntry::line("unloading", LineStyle::solid(BLACK, 2).dashed(Dash::Dashed)));
    legend.push(LegendEntry::text("one curve per seed"));
    let (lw, _) = legend_size(&legend, LEGEND_PX);
    let mut canvas = Canvas::new(size)?;
    {
        let root = canvas.area();
        let chart = curve_axes(
            &root,
            (xlo - pad)..(xhi + pad),
            0.0..ymax,
            lw,
            "bulk density ρb / (kg/m³)",
            "vertical stress σv / kPa",
        )?;
        let (px, py) = chart.plotting_area().get_pixel_range();
        for ((load, unload), r) in curves.iter().zip(runs) {
            LineStyle::solid(colour(r.sigma_c), 2).draw(chart.plotting_area(), load)?;
            LineStyle::solid(colour(r.sigma_c), 2)
                .dashed(Dash::Dashed)
                .draw(chart.plotting_area(), unload)?;
        }
        chart
            .plotting_area()
            .draw(&Rectangle::new([(xlo - pad, 0.0), (xhi + pad, ymax)], BLACK.stroke_width(1)))
            .map_err(plot_err)?;
        root.draw(&Text::new(
            "Compressibility: consolidation and unloading in the die",
            ((px.start + px.end) / 2, 14),
            font(TITLE_PX).pos(Pos::new(HPos::Center, VPos::Top)),
        ))
        .map_err(plot_err)?;
        draw_legend(&root, (size.0 as i32 - 16 - lw, py.start), &legend, LEGEND_PX)?;
        root.present().map_err(plot_err)?;
    }
    Ok(canvas)
}

/// Writes the compressibility plot ([`compressibility_canvas`], [`COMPRESSIBILITY_SIZE`]) as a
/// PNG.
pub fn compressibility_png(path: &Path, runs: &[RunResult]) -> anyhow::Result<()> {
    compressibility_canvas(runs, COMPRESSIBILITY_SIZE)?.save(path)
}

/// Default size (width, height) in pixels of the height-profile plot.
pub const PROFILE_SIZE: (u32, u32) = (1200, 760);

/// The stress profiles after consolidation ([`super::bed_fields::height_profile`]): height
/// (mm) against stress (kPa), σzz solid and the lateral stress dashed, one colour per σc, with
/// each σc as a thin vertical line.
pub fn height_profile_canvas(profiles: &[HeightProfile], size: (u32, u32)) -> anyhow::Result<Canvas> {
    let smax = profiles
        .iter()
        .flat_map(|p| p.sigma_zz.iter().chain(&p.sigma_lateral).copied().chain([p.sigma_c]))
        .filter(|v| v.is_finite())
        .fold(0.0, f64::max)
        .max(1e-9)
        * 1.1e-3;
    let zmax = profiles.iter().flat_map(|p| p.z.iter().copied()).fold(0.0, f64::max).max(1e-9) * 1.05e3;
    let key = SigmaColours::new(profiles.iter().map(|p| p.sigma_c));
    let colour = |sc: f64| key.colour(sc);
    let mut legend = key.legend(0);
    legend.push(LegendEntry::text(""));
    legend.push(LegendEntry::line("vertical σzz", LineStyle::solid(BLACK, 2)));
    legend.push(LegendEntry::line(
        "lateral (σxx+σyy)/2",
        LineStyle::solid(BLACK, 2).dashed(Dash::Dashed),
    ));
    legend.push(LegendEntry::line("platen σc", LineStyle::solid(BLACK, 1).dashed(Dash::Dotted)));
    let (lw, _) = legend_size(&legend, LEGEND_PX);
    let mut canvas = Canvas::new(size)?;
    {
        let root = canvas.area();
        let chart = curve_axes(&root, 0.0..smax, 0.0..zmax, lw, "stress / kPa", "height above the pedestal / mm")?;
        let (px, py) = chart.plotting_area().get_pixel_range();
        for p in profiles {
            let c = colour(p.sigma_c);
            let pts = |v: &[f64]| -> Vec<(f64, f64)> {
                v.iter()
                    .zip(&p.z)
                    .filter(|(s, _)| s.is_finite())
                    .map(|(s, z)| (s * 1e-3, z * 1e3))
                    .collect()
            };
            LineStyle::solid(c, 2).draw(chart.plotting_area(), &pts(&p.sigma_zz))?;
            LineStyle::solid(c, 2)
                .dashed(Dash::Dashed)
                .draw(chart.plotting_area(), &pts(&p.sigma_lateral))?;
            LineStyle::solid(c, 1)
                .dashed(Dash::Dotted)
                .draw(chart.plotting_area(), &[(p.sigma_c * 1e-3, 0.0), (p.sigma_c * 1e-3, zmax)])?;
        }
        chart
            .plotting_area()
            .draw(&Rectangle::new([(0.0, 0.0), (smax, zmax)], BLACK.stroke_width(1)))
            .map_err(plot_err)?;
        root.draw(&Text::new(
            "Stress with height after consolidation (coarse-grained, first seed)",
            ((px.start + px.end) / 2, 14),
            font(TITLE_PX).pos(Pos::new(HPos::Center, VPos::Top)),
        ))
        .map_err(plot_err)?;
        draw_legend(&root, (size.0 as i32 - 16 - lw, py.start), &legend, LEGEND_PX)?;
        root.present().map_err(plot_err)?;
    }
    Ok(canvas)
}

/// Writes the height-profile plot ([`height_profile_canvas`], [`PROFILE_SIZE`]) as a PNG.
pub fn height_profile_png(path: &Path, profiles: &[HeightProfile]) -> anyhow::Result<()> {
    height_profile_canvas(profiles, PROFILE_SIZE)?.save(path)
}

/// Sequential colour map: white (0) – orange – dark red (1).
fn heat(s: f64) -> RGBColor {
    let s = s.clamp(0.0, 1.0);
    let stops = [(255.0, 255.0, 255.0), (253.0, 174.0, 97.0), (215.0, 48.0, 39.0), (103.0, 0.0, 13.0)];
    let x = s * (stops.len() - 1) as f64;
    let k = (x.floor() as usize).min(stops.len() - 2);
    let u = x - k as f64;
    let (a, b) = (stops[k], stops[k + 1]);
    let mix = |p: f64, q: f64| (p + (q - p) * u).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// Width of one panel of the shear-band picture (pixels).
pub const SHEAR_BAND_PANEL: u32 = 360;

/// The failure mode at the σu reading ([`super::bed_fields::shear_band`]): one panel per σc,
/// the largest shear strain γ on the vertical slice y = 0 (x and z in mm, equal scales), on a
/// common colour scale from 0 to the 98th percentile of γ over all panels (bar at the right);
/// grey outside the sample.
pub fn shear_band_canvas(slices: &[StrainSlice]) -> anyhow::Result<Canvas> {
    let mut all: Vec<f64> = slices
        .iter()
        .flat_map(|s| s.gamma.iter().copied())
        .filter(|g| g.is_finite())
        .collect();
    all.sort_by(f64::total_cmp);
    let gmax = all.get((all.len() as f64 * 0.98) as usize).copied().unwrap_or(1.0).max(1e-12);
    let bar_w = 150u32;
    let (top, caption, xlabels, ylabels) = (48u32, 30u32, 50u32, 60u32);
    let wpx = SHEAR_BAND_PANEL - ylabels - 16;
    // equal scales: the plot height follows the tallest sample's aspect
    let aspect = slices.iter().map(|s| s.nz as f64 / s.nx as f64).fold(0.0, f64::max).clamp(0.3, 3.0);
    let hpx = (wpx as f64 * aspect).round() as u32;
    let height = top + caption + hpx + xlabels + 16;
    let size = (SHEAR_BAND_PANEL * slices.len().max(1) as u32 + bar_w, height);
    let mut canvas = Canvas::new(size)?;
    {
        let root = canvas.area();
        root.draw(&Text::new(
            "Shear strain increment γ across the σu reading, vertical slice y = 0 (first seed)",
            (size.0 as i32 / 2, 12),
            font(TITLE_PX).pos(Pos::new(HPos::Center, VPos::Top)),
        ))
        .map_err(plot_err)?;
        for (k, s) in slices.iter().enumerate() {
            let x0 = (k as u32 * SHEAR_BAND_PANEL) as i32;
            let area = root.clone().shrink((x0, top as i32), (SHEAR_BAND_PANEL, height - top));
            let (xlo, zlo) = (s.origin.0 - 0.5 * s.spacing, s.origin.1 - 0.5 * s.spacing);
            let (xhi, zhi) = (xlo + s.nx as f64 * s.spacing, zlo + s.nz as f64 * s.spacing);
            // this panel's own aspect inside the common plot height
            let own_h = (wpx as f64 * (zhi - zlo) / (xhi - xlo)).min(hpx as f64);
            let fmt = |v: &f64| tick_label(*v);
            let mut chart = ChartBuilder::on(&area)
                .caption(
                    format!(
                        "σc = {:.0} kPa, ε {:.1} → {:.1} %",
                        s.sigma_c * 1e-3,
                        100.0 * s.strain.0,
                        100.0 * s.strain.1
                    ),
                    font(LEGEND_PX),
                )
                .margin_right(16)
                .margin_top((hpx as f64 - own_h).max(0.0) as u32)
                .margin_bottom(16)
                .x_label_area_size(xlabels)
                .y_label_area_size(ylabels)
                .build_cartesian_2d(xlo * 1e3..xhi * 1e3, zlo * 1e3..zhi * 1e3)
                .map_err(plot_err)?;
            chart
                .configure_mesh()
                .disable_mesh()
                .x_labels(5)
                .y_labels(6)
                .x_label_formatter(&fmt)
                .y_label_formatter(&fmt)
                .label_style(font(TICK_PX))
                .axis_desc_style(font(TICK_PX))
                .x_desc("x / mm")
                .y_desc("z / mm")
                .draw()
                .map_err(plot_err)?;
            for kz in 0..s.nz {
                for ix in 0..s.nx {
                    let g = s.gamma[kz * s.nx + ix];
                    let c = if g.is_finite() { heat(g / gmax) } else { RGBColor(225, 225, 225) };
                    let (xa, za) = (xlo + ix as f64 * s.spacing, zlo + kz as f64 * s.spacing);
                    chart
                        .draw_series(std::iter::once(Rectangle::new(
                            [(xa * 1e3, za * 1e3), ((xa + s.spacing) * 1e3, (za + s.spacing) * 1e3)],
                            c.filled(),
                        )))
                        .map_err(plot_err)?;
                }
            }
        }
        // colour bar
        let bx = (SHEAR_BAND_PANEL * slices.len().max(1) as u32) as i32 + 20;
        let (by0, by1) = ((top + caption) as i32 + 10, (top + caption + hpx) as i32);
        for y in by0..by1 {
            let s = (by1 - y) as f64 / (by1 - by0) as f64;
            root.draw(&Rectangle::new([(bx, y), (bx + 24, y + 1)], heat(s).filled()))
                .map_err(plot_err)?;
        }
        root.draw(&Rectangle::new([(bx, by0), (bx + 24, by1)], BLACK.stroke_width(1)))
            .map_err(plot_err)?;
        for (v, y) in [(gmax, by0), (0.5 * gmax, (by0 + by1) / 2), (0.0, by1)] {
            root.draw(&Text::new(
                tick_label(v),
                (bx + 30, y),
                font(TICK_PX).pos(Pos::new(HPos::Left, VPos::Center)),
            ))
            .map_err(plot_err)?;
        }
        root.draw(&Text::new(
            "γ",
            (bx + 12, by0 - 30),
            font(AXIS_PX).pos(Pos::new(HPos::Center, VPos::Top)),
        ))
        .map_err(plot_err)?;
        root.present().map_err(plot_err)?;
    }
    Ok(canvas)
}

/// Writes the shear-band picture ([`shear_band_canvas`]) as a PNG.
pub fn shear_band_png(path: &Path, slices: &[StrainSlice]) -> anyhow::Result<()> {
    shear_band_canvas(slices)?.save(path)
}

/// Default size (width, height) in pixels of a comparison of flow functions.
pub const COMPARISON_SIZE: (u32, u32) = (1200, 700);

/// Several flow functions on one plot (σu against σc, kPa): each a line with markers and,
/// where it has several seeds, ±1 s.d. bars, labelled in the legend (the rate check's full and
/// half speed, the plastic material against its elastic reference).
pub fn comparison_canvas(title: &str, sets: &[(String, &[FlowPoint])], size: (u32, u32)) -> anyhow::Result<Canvas> {
    let kpa = 1e-3;
    let pts = || sets.iter().flat_map(|(_, f)| f.iter()).filter(|f| f.sigma_u.is_finite());
    let xmax = pts().map(|f| f.sigma_c).fold(0.0, f64::max).max(1e-9) * 1.08 * kpa;
    let ymax = pts().map(|f| f.sigma_u + f.sigma_u_std).fold(0.0, f64::max).max(1e-9) * 1.12 * kpa;
    let legend: Vec<LegendEntry> = sets
        .iter()
        .enumerate()
        .map(|(k, (label, _))| LegendEntry::line(label.clone(), LineStyle::solid(COLOURS[k % COLOURS.len()], 3).with_marker(5)))
        .chain([LegendEntry::text("bars: ±1 s.d. over the seeds")])
        .collect();
    let (lw, _) = legend_size(&legend, LEGEND_PX);
    let mut canvas = Canvas::new(size)?;
    {
        let root = canvas.area();
        let chart = curve_axes(
            &root,
            0.0..xmax,
            0.0..ymax,
            lw,
            "consolidation stress σc / kPa",
            "unconfined strength σu / kPa",
        )?;
        let (px, py) = chart.plotting_area().get_pixel_range();
        for (k, (_, flow)) in sets.iter().enumerate() {
            let c = COLOURS[k % COLOURS.len()];
            for f in flow.iter().filter(|f| f.n > 1 && f.sigma_u.is_finite()) {
                error_bar(&root, &chart, (f.sigma_c * kpa, f.sigma_u * kpa, f.sigma_u_std * kpa), c)?;
            }
            let line: Curve = flow
                .iter()
                .filter(|f| f.sigma_u.is_finite())
                .map(|f| (f.sigma_c * kpa, f.sigma_u * kpa))
                .collect();
            LineStyle::solid(c, 3).with_marker(5).draw(chart.plotting_area(), &line)?;
        }
        chart
            .plotting_area()
            .draw(&Rectangle::new([(0.0, 0.0), (xmax, ymax)], BLACK.stroke_width(1)))
            .map_err(plot_err)?;
        root.draw(&Text::new(
            title.to_string(),
            ((px.start + px.end) / 2, 14),
            font(TITLE_PX).pos(Pos::new(HPos::Center, VPos::Top)),
        ))
        .map_err(plot_err)?;
        draw_legend(&root, (size.0 as i32 - 16 - lw, py.start), &legend, LEGEND_PX)?;
        root.present().map_err(plot_err)?;
    }
    Ok(canvas)
}

/// Writes a comparison of flow functions ([`comparison_canvas`], [`COMPARISON_SIZE`]) as a PNG.
pub fn comparison_png(path: &Path, title: &str, sets: &[(String, &[FlowPoint])]) -> anyhow::Result<()> {
    comparison_canvas(title, sets, COMPARISON_SIZE)?.save(path)
}
