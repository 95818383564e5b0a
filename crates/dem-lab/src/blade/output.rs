//! The outputs of a blade run: the force time series, the time-averaged fields, the stress
//! maps and the drag plot, and the summary.

use super::BladeResult;
use crate::ept::write_atomic;
use anyhow::Context;
use dem_analysis::Fields;
use plotters::prelude::*;
use std::path::Path;

/// Writes `force.csv` (time series), `blade_fields.vti` (time-averaged fields, blade frame),
/// `blade_fields.csv`, `stress_map.png` (σxx and σxz maps), `force.png` and `summary.json` into
/// `out`.
pub fn write_outputs(r: &BladeResult, out: &Path) -> anyhow::Result<()> {
    std::fs::create_dir_all(out).with_context(|| format!("{}: cannot create the output folder", out.display()))?;
    let mut csv = String::from("time_s,x_front_m,fx_on_blade_n,fy_on_blade_n,fz_on_blade_n,work_j,fx_on_right_wall_n\n");
    for w in &r.rows {
        csv += &format!(
            "{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e}\n",
            w.time, w.x_front, w.force_on_blade[0], w.force_on_blade[1], w.force_on_blade[2], w.work, w.right_wall_fx
        );
    }
    write_atomic(&out.join("force.csv"), csv.as_bytes())?;
    if let Some(f) = &r.fields {
        dem_analysis::write_fields_vti(f, &out.join("blade_fields.vti"), dem_analysis::VtkFormat::Ascii)?;
        dem_analysis::write_fields_csv(f, &out.join("blade_fields.csv"))?;
        stress_map_png(&out.join("stress_map.png"), f, r)?;
    }
    force_png(&out.join("force.png"), r)?;
    write_atomic(&out.join("summary.json"), serde_json::to_string_pretty(r)?.as_bytes())?;
    Ok(())
}

fn perr<E: std::fmt::Debug>(e: E) -> anyhow::Error {
    anyhow::anyhow!("plot: {e:?}")
}

/// Diverging colour map: blue (−1) – white (0) – red (+1).
fn diverging(s: f64) -> RGBColor {
    let s = s.clamp(-1.0, 1.0);
    let mix = |a: f64, b: f64, u: f64| (a + (b - a) * u).round() as u8;
    if s >= 0.0 {
        RGBColor(mix(255.0, 180.0, s), mix(255.0, 20.0, s), mix(255.0, 30.0, s))
    } else {
        RGBColor(mix(255.0, 30.0, -s), mix(255.0, 60.0, -s), mix(255.0, 190.0, -s))
    }
}

/// σxx and σxz maps (kPa, compressive positive) in the blade frame (ξ, z) in mm, masked where
/// the volume fraction is below 0.1, with the blade outline and the bed surface before the cut.
pub fn stress_map_png(path: &Path, f: &Fields, r: &BladeResult) -> anyhow::Result<()> {
    let text = crate::plot::font_ok();
    let g = &f.grid;
    let root = BitMapBackend::new(path, (1100, 1000)).into_drawing_area();
    root.fill(&WHITE).map_err(perr)?;
    let panels = root.split_evenly((2, 1));
    let comps = [((0usize, 0usize), "σxx (kPa), compressive positive"), ((0, 2), "σxz (kPa)")];
    for (area, ((rr, cc), name)) in panels.iter().zip(comps) {
        let vals: Vec<f64> = (0..f.len())
            .map(|c| {
                if f.volume_fraction[c] > 0.1 {
                    f.stress(c)[(rr, cc)] * 1e-3
                } else {
                    f64::NAN
                }
            })
            .collect();
        let mut mags: Vec<f64> = vals.iter().filter(|v| v.is_finite()).map(|v| v.abs()).collect();
        mags.sort_by(|a, b| a.total_cmp(b));
        let vmax = mags.get((mags.len() as f64 * 0.98) as usize).copied().unwrap_or(1.0).max(1e-9);
        let (x0, x1) = (g.lo.x * 1e3, g.hi.x * 1e3);
        let (z0, z1) = (g.lo.z * 1e3, g.hi.z * 1e3);
        let (main, bar) = area.split_horizontally(960);
        let mut b = ChartBuilder::on(&main);
        b.margin(15);
        if text {
            b.caption(
                format!("{name}, blade frame, {} snapshots; colour range ±{vmax:.2} kPa", f.snapshots),
                ("sans-serif", 20),
            )
            .x_label_area_size(40)
            .y_label_area_size(55);
        } else {
            b.x_label_area_size(10).y_label_area_size(10);
        }
        let mut ch = b.build_cartesian_2d(x0..x1, z0..z1).map_err(perr)?;
        let mut mesh = ch.configure_mesh();
        mesh.disable_mesh();
        if text {
            mesh.x_desc("ξ = x − x_blade (mm)").y_desc("z (mm)").label_style(("sans-serif", 14));
        } else {
            mesh.disable_x_axis().disable_y_axis();
        }
        mesh.draw().map_err(perr)?;
        let h = g.spacing() * 1e3;
        ch.draw_series((0..f.len()).filter(|c| vals[*c].is_finite()).map(|c| {
            let [i, _, k] = g.ijk(c);
            let (xa, za) = (x0 + i as f64 * h.x, z0 + k as f64 * h.z);
            Rectangle::new([(xa, za), (xa + h.x, za + h.z)], diverging(vals[c] / vmax).filled())
        }))
        .map_err(perr)?;
        // blade outline and bed surface
        let (bt, tz) = (r.blade_thickness * 1e3, r.blade_tip_z * 1e3);
        ch.draw_series(std::iter::once(Rectangle::new([(-bt, tz), (0.0, z1)], BLACK.mix(0.6).filled())))
            .map_err(perr)?;
        let hb = r.bed_height * 1e3;
        ch.draw_series(std::iter::once(PathElement::new(vec![(x0, hb), (x1, hb)], BLACK.stroke_width(1))))
            .map_err(perr)?;
        // colour bar
        let mut cb = ChartBuilder::on(&bar);
        cb.margin_top(40).margin_bottom(55).margin_right(10);
        if text {
            cb.y_label_area_size(70);
        }
        let mut cbc = cb.build_cartesian_2d(0.0..1.0, -vmax..vmax).map_err(perr)?;
        let mut cm = cbc.configure_mesh();
        cm.disable_mesh().disable_x_axis();
        if text {
            cm.y_label_style(("sans-serif", 14));
        } else {
            cm.disable_y_axis();
        }
        cm.draw().map_err(perr)?;
        let nseg = 100;
        cbc.draw_series((0..nseg).map(|s| {
            let a = -vmax + 2.0 * vmax * s as f64 / nseg as f64;
            let bb = a + 2.0 * vmax / nseg as f64;
            Rectangle::new([(0.0, a), (1.0, bb)], diverging((a + bb) / (2.0 * vmax)).filled())
        }))
        .map_err(perr)?;
    }
    root.present().map_err(perr)?;
    Ok(())
}

/// Drag D_x = −F_x (N) against the blade position (mm), with the steady window marked.
pub fn force_png(path: &Path, r: &BladeResult) -> anyhow::Result<()> {
    let text = crate::plot::font_ok();
    let root = BitMapBackend::new(path, (900, 500)).into_drawing_area();
    root.fill(&WHITE).map_err(perr)?;
    let xs: Vec<(f64, f64)> = r.rows.iter().map(|w| (w.x_front * 1e3, -w.force_on_blade[0])).collect();
    let ymax = xs.iter().map(|p| p.1).fold(1e-9, f64::max) * 1.1;
    let ymin = xs.iter().map(|p| p.1).fold(0.0, f64::min);
    let x1 = r.setup.blade_stop * 1e3;
    let mut b = ChartBuilder::on(&root);
    b.margin(20);
    if text {
        b.caption("Blade drag D = −F_x on the blade", ("sans-serif", 22))
            .x_label_area_size(45)
            .y_label_area_size(65);
    } else {
        b.x_label_area_size(10).y_label_area_size(10);
    }
    let mut ch = b.build_cartesian_2d(-0.5..x1, ymin..ymax).map_err(perr)?;
    let mut mesh = ch.configure_mesh();
    if text {
        mesh.x_desc("blade front x (mm)").y_desc("drag (N)");
    } else {
        mesh.disable_x_axis().disable_y_axis();
    }
    mesh.draw().map_err(perr)?;
    let xs0 = r.setup.steady_from * 1e3;
    ch.draw_series(std::iter::once(Rectangle::new(
        [(xs0, ymin), (x1, ymax)],
        RGBColor(230, 230, 230).filled(),
    )))
    .map_err(perr)?;
    ch.draw_series(LineSeries::new(xs, RGBColor(31, 119, 180).stroke_width(1)))
        .map_err(perr)?;
    ch.draw_series(std::iter::once(PathElement::new(
        vec![(xs0, r.drag_mean), (x1, r.drag_mean)],
        RED.stroke_width(2),
    )))
    .map_err(perr)?;
    root.present().map_err(perr)?;
    Ok(())
}
