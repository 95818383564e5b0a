//! What `dem concrete` writes besides the tests' own folders: the loading curves as CSV, the
//! stress–strain plot with the Eurocode 2 curve, and the readings as JSON.

use super::{eurocode_curve, eurocode_tensile, Brazilian, Compression};
use crate::plot::{LEGEND_PX, STRESS_STRAIN_SIZE, TITLE_PX};
use anyhow::Context;
use dem_analysis::plot::{draw_legend, font, legend_size, plot_err, Canvas, Dash, LegendEntry, LineStyle};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::fmt::Write as _;
use std::path::Path;

/// `compression.csv`: one row per sample: `time_s`, `platen_strain`, `gauge_strain`,
/// `lateral_strain` (extension positive), `stress_top_pa`, `stress_bottom_pa`, `stress_pa`
/// (their mean), `broken_tensile`, `broken_compressive`, `broken_shear` (bonds broken so far).
pub fn compression_csv(c: &Compression) -> String {
    let mut s = String::from(
        "time_s,platen_strain,gauge_strain,lateral_strain,stress_top_pa,stress_bottom_pa,stress_pa,broken_tensile,broken_compressive,broken_shear\n",
    );
    for p in &c.samples {
        let _ = writeln!(
            s,
            "{:.9e},{:.6e},{:.6e},{:.6e},{:.6e},{:.6e},{:.6e},{},{},{}",
            p.time,
            p.platen_strain,
            p.gauge_strain,
            p.lateral_strain,
            p.stress_top,
            p.stress_bottom,
            p.stress(),
            p.broken[0],
            p.broken[1],
            p.broken[2]
        );
    }
    s
}

/// `brazilian.csv`: `platen_displacement_m`, `load_n`, `broken` (bonds broken so far).
pub fn brazilian_csv(b: &Brazilian) -> String {
    let mut s = String::from("platen_displacement_m,load_n,broken\n");
    for (u, p, nb) in &b.curve {
        let _ = writeln!(s, "{u:.6e},{p:.6e},{nb}");
    }
    s
}

/// Colours of the stress–strain plot: platen, gauge, lateral strain, Eurocode 2.
const COLOURS: [RGBColor; 4] = [
    RGBColor(31, 119, 180),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(90, 90, 90),
];

/// The stress–strain plot of the compression test: axial stress (MPa) against the platen and
/// gauge strain (‰, compression positive) and the lateral strain (‰, drawn negative), with the
/// Eurocode 2 curve (EN 1992-1-1 Eq. 3.14) for f_cm = UCS; legend outside the data area.
pub fn stress_strain_canvas(c: &Compression, size: (u32, u32)) -> anyhow::Result<Canvas> {
    let w = size.0 as i32;
    let xmax = c.samples.iter().map(|s| s.platen_strain).fold(0.0, f64::max).max(1e-6) * 1e3 * 1.05;
    let xmin = -c.samples.iter().map(|s| s.lateral_strain).fold(0.0, f64::max).min(xmax * 1e-3) * 1e3 * 1.05;
    let ymax = (c.ucs * 1.2e-6).max(1e-9);
    let curves: [Vec<(f64, f64)>; 4] = [
        c.samples.iter().map(|s| (s.platen_strain * 1e3, s.stress() / 1e6)).collect(),
        c.samples.iter().map(|s| (s.gauge_strain * 1e3, s.stress() / 1e6)).collect(),
        c.samples.iter().map(|s| (-s.lateral_strain * 1e3, s.stress() / 1e6)).collect(),
        (0..=200)
            .map(|k| {
                let e = k as f64 / 200.0 * xmax * 1e-3;
                (e * 1e3, eurocode_curve(c.ucs, e) / 1e6)
            })
            .filter(|p| p.1.is_finite() && p.1 >= 0.0)
            .collect(),
    ];
    let names = [
        "platen strain".to_string(),
        "gauge strain (1/4 to 3/4 height)".to_string(),
        "lateral strain (middle third)".to_string(),
        format!("Eurocode 2, f_cm = {:.1} MPa", c.ucs / 1e6),
    ];
    let styles = [
        LineStyle::solid(COLOURS[0], 2),
        LineStyle::solid(COLOURS[1], 2),
        LineStyle::solid(COLOURS[2], 2),
        LineStyle::solid(COLOURS[3], 2).dashed(Dash::Dashed),
    ];
    let mut legend: Vec<LegendEntry> = names.iter().zip(styles).map(|(n, st)| LegendEntry::line(n.clone(), st)).collect();
    legend.push(LegendEntry::text(""));
    legend.push(LegendEntry::text(format!("UCS {:.2} MPa", c.ucs / 1e6)));
    legend.push(LegendEntry::text(format!("E (10-40 %) {:.1} GPa", c.e_gauge / 1e9)));
    legend.push(LegendEntry::text(format!("ν {:.3}", c.nu)));
    let (lw, _) = legend_size(&legend, LEGEND_PX);
    let mut canvas = Canvas::new(size)?;
    {
        let root = canvas.area();
        let chart = crate::plot::curve_axes(
            &root,
            xmin.min(0.0)..xmax,
            0.0..ymax,
            lw,
            "strain / ‰ (axial > 0, lateral < 0)",
            "axial stress / MPa",
        )?;
        let (px, py) = chart.plotting_area().get_pixel_range();
        for (pts, st) in curves.iter().zip(styles) {
            st.draw(chart.plotting_area(), pts)?;
        }
        root.draw(&Text::new(
            "Bonded concrete cylinder, uniaxial compression",
            ((px.start + px.end) / 2, 14),
            font(TITLE_PX).pos(Pos::new(HPos::Center, VPos::Top)),
        ))
        .map_err(plot_err)?;
        draw_legend(&root, (w - 16 - lw, py.start), &legend, LEGEND_PX)?;
        root.present().map_err(plot_err)?;
    }
    Ok(canvas)
}

/// Writes [`stress_strain_canvas`] at [`STRESS_STRAIN_SIZE`] to `path` (atomically).
pub fn stress_strain_png(path: &Path, c: &Compression) -> anyhow::Result<()> {
    let png = stress_strain_canvas(c, STRESS_STRAIN_SIZE)?.png()?;
    dem_io::write_atomic(path, &png).with_context(|| format!("{}: cannot write", path.display()))
}

/// The compression readings as JSON (SI units; strains −).
pub fn compression_json(c: &Compression) -> serde_json::Value {
    let peak = c.samples.get(c.i_peak).copied().unwrap_or_default();
    let mode = |b: &[usize; 3]| serde_json::json!({ "tensile": b[0], "compressive": b[1], "shear": b[2] });
    serde_json::json!({
        "particles": c.n, "bonds": c.n_bonds, "bonds_per_particle": c.z, "contact_radius_multiplier": c.mu,
        "height_m": c.h0, "radius_m": c.r0,
        "ucs_pa": c.ucs, "strain_at_peak_platen": c.strain_at_peak, "strain_at_peak_gauge": peak.gauge_strain,
        "e_chord_gauge_pa": c.e_gauge, "e_chord_platen_pa": c.e_platen, "poisson": c.nu,
        "platen_imbalance_max": c.balance_max, "platen_imbalance_mean": c.balance_mean,
        "broken_at_peak": mode(&c.broken_at_peak), "broken_end": mode(&c.broken_end),
        "final_stress_fraction": c.samples.last().map(|s| s.stress()).unwrap_or(0.0) / c.ucs,
        "min_stress_fraction_after_peak": c.min_after_peak,
        "dt_s": c.dt, "steps": c.steps, "wall_time_s": c.wall_time,
    })
}

/// The Brazilian readings as JSON (SI units).
pub fn brazilian_json(b: &Brazilian) -> serde_json::Value {
    serde_json::json!({
        "particles": b.n, "bonds": b.n_bonds, "bonds_per_particle": b.z,
        "diameter_m": b.d, "thickness_m": b.t, "p_max_n": b.p_max, "sigma_t_pa": b.sigma_t,
        "broken": { "tensile": b.broken[0], "compressive": b.broken[1], "shear": b.broken[2] },
        "central_fraction": b.central_fraction, "steps": b.steps, "wall_time_s": b.wall_time,
    })
}

/// UCS/σt beside Eurocode 2 for f_cm = UCS: f_ctm, the splitting strength f_ct,sp = f_ctm/0.9
/// and f_cm/f_ct,sp (concrete: about 10–13).
pub fn ratio_json(ucs: f64, sigma_t: f64) -> serde_json::Value {
    let (fctm, fctsp) = eurocode_tensile(ucs);
    serde_json::json!({
        "ucs_over_sigma_t": ucs / sigma_t, "eurocode_fctm_pa": fctm, "eurocode_fct_sp_pa": fctsp,
        "eurocode_fcm_over_fct_sp": ucs / fctsp,
    })
}
