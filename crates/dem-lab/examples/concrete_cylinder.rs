//! The bonded-particle concrete cylinder of bond-model.md §5 at full size:
//!
//! 1. packs a 100 mm × 200 mm cylinder with radii uniform on [1.28, 3.02] mm by radius
//!    expansion to porosity 0.37 ± 0.01 (§5.1, §5.2; about 20 000 spheres);
//! 2. bonds neighbours (Timoshenko beams, §5.1 parameters) with the contact-radius multiplier
//!    that gives 9.58 bonds per particle (§1.11), strengths drawn per bond (§1.9);
//! 3. compresses it between two frictionless plane platens closing at 0.05 m/s past the peak
//!    (§5.4; small local damping α = 0.1): stress-strain CSV and PNG, UCS, E (10–40 % chord),
//!    Poisson's ratio (middle-third radial strain), broken bonds by mode, platen force balance;
//! 4. a Brazilian disc (D 100 mm × t 50 mm, §5.7) packed the same way: σ_t = 2P/(πDt), and
//!    UCS/σ_t beside the Eurocode 2 relation (§5.6, §5.7);
//! 5. prints every figure and the run times and writes `summary.json`;
//! 6. runs both tests as stage programs in `OUT/compression/` and `OUT/brazilian/` (each with
//!    its `program.toml`, `specimen.csv`, `series.csv`, `events.csv`, `summary.json` and a
//!    checkpoint: `dem resume OUT/compression` continues an interrupted test; running the
//!    example again reads a finished one back), with the particles and the bonds, intact and
//!    broken, as VTU (crack maps; cell data `intact`, `mode`, `break_time`, `axial_force`,
//!    `radius`) at the start and at the end: `particles.pvd`, `bonds.pvd` (`--no-vtu`: none).
//!
//! `cargo run --release -p dem-lab --example concrete_cylinder -- [--small | --scale S] [--out DIR]
//! [--speed V] [--normal-cov C] [--lambda L] [--platen-friction MU] [--seed S] [--no-vtu]`.
//! `--small` halves every length (50 mm × 100 mm cylinder, ~2 500 spheres; 50 mm × 25 mm disc)
//! with the same radii; `--scale S` scales every length by S (e.g. 0.7 for a run that fits a
//! few minutes on two cores); `--stop F` ends the loading once the stress is below F × peak
//! after the peak (default 0.5, §5.5). Output: `target/concrete_cylinder[_small|_scaleS]/`.

use dem_lab::concrete as pipeline;

use pipeline::{Brazilian, Compression, Params};
use plotters::prelude::*;
use std::io::Write;
use std::path::Path;
use std::time::Instant;

fn font_ok() -> bool {
    // the font embedded in dem-analysis: no system font is looked up
    dem_lab::plot::font_ok()
}

fn perr<E: std::fmt::Debug>(e: E) -> anyhow::Error {
    anyhow::anyhow!("plot: {e:?}")
}

/// A named, coloured polyline.
type Curve = (Vec<(f64, f64)>, RGBColor, &'static str);

/// Stress (MPa) against axial strain (‰): platen and gauge strain, the lateral strain, and the
/// Eurocode 2 curve for f_cm = UCS.
fn plot(path: &Path, c: &Compression, text: bool) -> anyhow::Result<()> {
    let root = BitMapBackend::new(path, (1000, 700)).into_drawing_area();
    root.fill(&WHITE).map_err(perr)?;
    let xmax = c.samples.iter().map(|s| s.platen_strain).fold(0.0, f64::max).max(1e-6) * 1e3 * 1.05;
    let xmin = -c.samples.iter().map(|s| s.lateral_strain).fold(0.0, f64::max).min(xmax) * 1e3 * 1.05;
    let ymax = c.ucs * 1.2e-6;
    let mut b = ChartBuilder::on(&root);
    b.margin(20);
    if text {
        b.caption(
            format!(
                "Bonded concrete cylinder: UCS {:.1} MPa, E {:.1} GPa, ν {:.2}",
                c.ucs / 1e6,
                c.e_gauge / 1e9,
                c.nu
            ),
            ("sans-serif", 22),
        )
        .x_label_area_size(50)
        .y_label_area_size(60);
    } else {
        b.x_label_area_size(10).y_label_area_size(10);
    }
    let mut chart = b.build_cartesian_2d(xmin..xmax, 0.0..ymax).map_err(perr)?;
    {
        let mut m = chart.configure_mesh();
        if text {
            m.x_desc("strain (‰): axial > 0, lateral < 0").y_desc("axial stress (MPa)");
        } else {
            m.disable_x_axis().disable_y_axis();
        }
        m.draw().map_err(perr)?;
    }
    let series: [Curve; 4] = [
        (
            c.samples.iter().map(|s| (s.platen_strain * 1e3, s.stress() / 1e6)).collect(),
            RGBColor(31, 119, 180),
            "platen strain",
        ),
        (
            c.samples.iter().map(|s| (s.gauge_strain * 1e3, s.stress() / 1e6)).collect(),
            RGBColor(44, 160, 44),
            "gauge strain (1/4-3/4 height)",
        ),
        (
            c.samples.iter().map(|s| (-s.lateral_strain * 1e3, s.stress() / 1e6)).collect(),
            RGBColor(214, 39, 40),
            "lateral strain (middle third)",
        ),
        (
            (0..=200)
                .map(|k| {
                    let e = k as f64 / 200.0 * xmax * 1e-3;
                    (e * 1e3, pipeline::eurocode_curve(c.ucs, e) / 1e6)
                })
                .filter(|p| p.1 >= 0.0)
                .collect(),
            RGBColor(120, 120, 120),
            "Eurocode 2 Eq. 3.14, f_cm = UCS",
        ),
    ];
    for (pts, col, name) in series {
        let s = chart.draw_series(LineSeries::new(pts, col.stroke_width(2))).map_err(perr)?;
        if text {
            s.label(name)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], col.stroke_width(2)));
        }
    }
    if text {
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font(("sans-serif", 16))
            .draw()
            .map_err(perr)?;
    }
    root.present().map_err(perr)?;
    Ok(())
}

fn write_csv(out: &Path, c: &Compression, b: &Brazilian) -> anyhow::Result<()> {
    let mut f = std::fs::File::create(out.join("compression.csv"))?;
    writeln!(
        f,
        "time_s,platen_strain,gauge_strain,lateral_strain,stress_top_pa,stress_bottom_pa,stress_pa,broken_tensile,broken_compressive,broken_shear"
    )?;
    for s in &c.samples {
        writeln!(
            f,
            "{:.6e},{:.6e},{:.6e},{:.6e},{:.6e},{:.6e},{:.6e},{},{},{}",
            s.time,
            s.platen_strain,
            s.gauge_strain,
            s.lateral_strain,
            s.stress_top,
            s.stress_bottom,
            s.stress(),
            s.broken[0],
            s.broken[1],
            s.broken[2]
        )?;
    }
    let mut f = std::fs::File::create(out.join("brazilian.csv"))?;
    writeln!(f, "platen_displacement_m,load_n,broken")?;
    for (u, p, nb) in &b.curve {
        writeln!(f, "{u:.6e},{p:.6e},{nb}")?;
    }
    Ok(())
}

fn main() -> anyhow::Result<()> {
    dem_bond::link();
    dem_geometry::link();
    let clock = Instant::now();
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mut small = false;
    let mut scale = 1.0f64;
    let mut pack_only = false;
    let mut vtu = true;
    let mut out: Option<String> = None;
    let mut params = Params::default();
    let mut k = 0;
    let val = |k: usize| -> anyhow::Result<&String> { args.get(k + 1).ok_or_else(|| anyhow::anyhow!("`{}` needs a value", args[k])) };
    while k < args.len() {
        match args[k].as_str() {
            "--small" => small = true,
            "--out" => {
                out = Some(val(k)?.clone());
                k += 1;
            }
            "--speed" => {
                params.speed = val(k)?.parse()?;
                k += 1;
            }
            "--normal-cov" => {
                params.normal_cov = Some(val(k)?.parse()?);
                k += 1;
            }
            "--lambda" => {
                params.lambda = val(k)?.parse()?;
                k += 1;
            }
            "--platen-friction" => {
                params.platen_friction = val(k)?.parse()?;
                k += 1;
            }
            "--pack-only" => pack_only = true,
            "--no-vtu" => vtu = false,
            "--scale" => {
                scale = val(k)?.parse()?;
                k += 1;
            }
            "--stop" => {
                params.stop_fraction = val(k)?.parse()?;
                k += 1;
            }
            "--pack-friction" => {
                params.pack_friction = val(k)?.parse()?;
                k += 1;
            }
            "--pack-damping" => {
                params.pack_damping = val(k)?.parse()?;
                k += 1;
            }
            "--pack-stress" => {
                params.pack_max_stress = val(k)?.parse()?;
                k += 1;
            }
            "--seed" => {
                params.seed = val(k)?.parse()?;
                k += 1;
            }
            a => anyhow::bail!(
                "unknown argument `{a}`; allowed: --small, --out DIR, --speed V, --normal-cov C, --lambda L, --platen-friction MU, --seed S, --no-vtu"
            ),
        }
        k += 1;
    }
    if small {
        scale = 0.5;
    }
    let out = std::path::PathBuf::from(out.unwrap_or_else(|| {
        if small {
            "target/concrete_cylinder_small".to_string()
        } else if scale != 1.0 {
            format!("target/concrete_cylinder_scale{scale}")
        } else {
            "target/concrete_cylinder".to_string()
        }
    }));
    std::fs::create_dir_all(&out)?;
    if vtu {
        params.vtu = true;
    }
    let mut log = |s: &str| println!("{s}");
    let strength_law = match params.normal_cov {
        Some(c) => format!("normal, CoV {c}"),
        None => format!("Weibull, modulus {} (CoV 0.91)", pipeline::WEIBULL_MODULUS),
    };
    println!(
        "parameters (§5.1): E_b = {:.0} GPa, ν_b = {}, λ = {}, σ_t = {:.0} MPa, τ = {:.0} MPa ({strength_law}), σ_c unbreakable; \
         particles G = 16 GPa, ν = 0.25, ρ = {} kg/m³, e = 0.5, μ = 1; platen μ = {}, speed {} m/s, local damping α = {}",
        params.bond_e / 1e9,
        params.bond_nu,
        params.lambda,
        params.tensile_mean / 1e6,
        params.shear_mean / 1e6,
        pipeline::RHO,
        params.platen_friction,
        params.speed,
        params.local_damping
    );

    // 1. cylinder packing
    let (radius, height) = (0.05 * scale, 0.2 * scale);
    let (p, rep) = pipeline::pack_cylinder(radius, height, &params, params.seed)?;
    println!(
        "packing: {} spheres in {:.0} × {:.0} mm, interior porosity {:.4} (global {:.4}), locked-in stress {:.3} MPa, \
         radii {:.3}-{:.3} mm, floaters {:.1} %, contacts/particle {:.2}, friction stages {:?}, {} steps, {:.1} s",
        rep.n,
        2e3 * radius,
        1e3 * height,
        rep.porosity,
        rep.global_porosity,
        rep.mean_stress / 1e6,
        rep.radius_range.0 * 1e3,
        rep.radius_range.1 * 1e3,
        100.0 * rep.rattler_fraction,
        rep.coordination,
        rep.friction_stages,
        rep.steps,
        rep.wall_time
    );
    if (rep.porosity - pipeline::POROSITY).abs() > 0.01 {
        println!("packing: WARNING interior porosity {:.4} is outside 0.37 ± 0.01", rep.porosity);
    }
    if pack_only {
        return Ok(());
    }
    // 2. bonding
    let t_mu = Instant::now();
    let (mu, z) = pipeline::choose_multiplier(&p, &params, pipeline::TARGET_Z)?;
    println!(
        "bonding: μ_c = {mu:.4} gives Z = {z:.3} bonds/particle (target {}), {:.1} s",
        pipeline::TARGET_Z,
        t_mu.elapsed().as_secs_f64()
    );
    // 3. compression
    let c = pipeline::compression(p, &params, mu, &out.join("compression"), &mut log)?;
    let (e_aff, nu_aff) = params.affine_estimate(c.z, 1.0 - rep.porosity);
    let peak = &c.samples[c.i_peak];
    println!(
        "compression: UCS = {:.2} MPa at platen strain {:.3} ‰ (gauge {:.3} ‰)",
        c.ucs / 1e6,
        peak.platen_strain * 1e3,
        peak.gauge_strain * 1e3
    );
    println!(
        "compression: E (10-40 % chord) = {:.2} GPa from the gauge, {:.2} GPa from the platens; ν = {:.3}; affine estimate (§5.6) E = {:.1} GPa, ν = {:.3}",
        c.e_gauge / 1e9,
        c.e_platen / 1e9,
        c.nu,
        e_aff / 1e9,
        nu_aff
    );
    println!(
        "compression: platen force balance |top − bottom|/mean from 10 % of peak to peak: max {:.2} %, mean {:.2} %",
        100.0 * c.balance_max,
        100.0 * c.balance_mean
    );
    let nbp: usize = c.broken_at_peak.iter().sum();
    let nbe: usize = c.broken_end.iter().sum();
    println!(
        "compression: broken bonds at peak {nbp} ({:.2} % of {}): tensile {}, compressive {}, shear {}; at end (σ = {:.0} % of peak) {nbe}: tensile {}, compressive {}, shear {}",
        100.0 * nbp as f64 / c.n_bonds as f64,
        c.n_bonds,
        c.broken_at_peak[0],
        c.broken_at_peak[1],
        c.broken_at_peak[2],
        100.0 * c.samples.last().map(|s| s.stress()).unwrap_or(0.0) / c.ucs,
        c.broken_end[0],
        c.broken_end[1],
        c.broken_end[2]
    );
    println!("compression: {} steps of {:.3e} s in {:.1} s", c.steps, c.dt, c.wall_time);

    // 4. Brazilian disc
    let (d, t) = (0.1 * scale, 0.05 * scale);
    let (pd, rep_d) = pipeline::pack_cylinder(d / 2.0, t, &params, params.seed + 1)?;
    println!(
        "packing (disc): {} spheres, interior porosity {:.4} (global {:.4}), {:.1} s",
        rep_d.n, rep_d.porosity, rep_d.global_porosity, rep_d.wall_time
    );
    let (mu_d, z_d) = pipeline::choose_multiplier(&pd, &params, pipeline::TARGET_Z)?;
    println!("bonding (disc): μ_c = {mu_d:.4} gives Z = {z_d:.3}");
    let b = pipeline::brazilian(pd, &params, mu_d, d, t, &out.join("brazilian"), &mut log)?;
    let (fctm, fctsp) = pipeline::eurocode_tensile(c.ucs);
    let ratio = c.ucs / b.sigma_t;
    println!(
        "brazilian: P_max = {:.2} kN, σ_t = 2P/(πDt) = {:.3} MPa; broken {:?} (tensile, compressive, shear), {:.0} % within D/6 of the loaded diameter; {} steps in {:.1} s",
        b.p_max / 1e3,
        b.sigma_t / 1e6,
        b.broken,
        100.0 * b.central_fraction,
        b.steps,
        b.wall_time
    );
    println!(
        "ratio: UCS/σ_t = {ratio:.2}; Eurocode 2 for f_cm = UCS = {:.1} MPa: f_ctm = {:.2} MPa, f_ct,sp = f_ctm/0.9 = {:.2} MPa, f_cm/f_ct,sp = {:.2} (concrete ≈ 10-13)",
        c.ucs / 1e6,
        fctm / 1e6,
        fctsp / 1e6,
        c.ucs / fctsp
    );

    // 5. files
    write_csv(&out, &c, &b)?;
    let text = font_ok();
    plot(&out.join("stress_strain.png"), &c, text)?;
    let total = clock.elapsed().as_secs_f64();
    let summary = serde_json::json!({
        "size": if small { "small" } else { "full" }, "scale": scale,
        "parameters": {
            "bond_youngs_modulus_pa": params.bond_e, "bond_poisson": params.bond_nu, "lambda": params.lambda,
            "tensile_strength_mean_pa": params.tensile_mean, "shear_strength_mean_pa": params.shear_mean,
            "strength_law": strength_law, "compressive_strength": "unbreakable",
            "particle_shear_modulus_pa": pipeline::E_PARTICLE / (2.0 * (1.0 + pipeline::NU_PARTICLE)),
            "particle_poisson": pipeline::NU_PARTICLE, "density": pipeline::RHO, "restitution": 0.5, "friction": 1.0,
            "platen_friction": params.platen_friction, "platen_speed_m_s": params.speed,
            "local_damping": params.local_damping, "dt_fraction_of_bond_limit": params.dt_fraction,
        },
        "packing": {
            "n": rep.n, "radius_m": radius, "height_m": height, "porosity_interior": rep.porosity,
            "porosity_global": rep.global_porosity, "locked_in_stress_pa": rep.mean_stress,
            "radius_range_m": [rep.radius_range.0, rep.radius_range.1], "rattler_fraction": rep.rattler_fraction,
            "steps": rep.steps, "wall_time_s": rep.wall_time,
        },
        "bonding": { "contact_radius_multiplier": mu, "bonds": c.n_bonds, "bonds_per_particle": c.z },
        "compression": {
            "ucs_pa": c.ucs, "strain_at_peak_platen": peak.platen_strain, "strain_at_peak_gauge": peak.gauge_strain,
            "e_chord_gauge_pa": c.e_gauge, "e_chord_platen_pa": c.e_platen, "poisson": c.nu,
            "affine_e_pa": e_aff, "affine_poisson": nu_aff,
            "platen_balance_max": c.balance_max, "platen_balance_mean": c.balance_mean,
            "broken_at_peak": { "tensile": c.broken_at_peak[0], "compressive": c.broken_at_peak[1], "shear": c.broken_at_peak[2] },
            "broken_end": { "tensile": c.broken_end[0], "compressive": c.broken_end[1], "shear": c.broken_end[2] },
            "final_stress_fraction": c.samples.last().map(|s| s.stress()).unwrap_or(0.0) / c.ucs,
            "dt_s": c.dt, "steps": c.steps, "wall_time_s": c.wall_time,
        },
        "brazilian": {
            "n": b.n, "diameter_m": b.d, "thickness_m": b.t, "porosity_interior": rep_d.porosity,
            "contact_radius_multiplier": mu_d, "bonds_per_particle": b.z,
            "p_max_n": b.p_max, "sigma_t_pa": b.sigma_t,
            "broken": { "tensile": b.broken[0], "compressive": b.broken[1], "shear": b.broken[2] },
            "central_fraction": b.central_fraction, "steps": b.steps, "wall_time_s": b.wall_time,
            "packing_wall_time_s": rep_d.wall_time,
        },
        "ratio": {
            "ucs_over_sigma_t": ratio, "eurocode_fctm_pa": fctm, "eurocode_fct_sp_pa": fctsp,
            "eurocode_fcm_over_fct_sp": c.ucs / fctsp,
        },
        "total_wall_time_s": total,
    });
    std::fs::write(out.join("summary.json"), serde_json::to_string_pretty(&summary)?)?;
    println!(
        "files: compression.csv, brazilian.csv, stress_strain.png{}, summary.json{} in {}; total run time {total:.1} s",
        if text { "" } else { " (no font: no text)" },
        if vtu { ", bonds_*.vtu + bonds.pvd (and in brazilian/)" } else { "" },
        out.display()
    );
    Ok(())
}
