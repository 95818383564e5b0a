//! The bonded-concrete virtual test as `dem concrete MATERIAL.toml --out DIR` runs it: for each
//! test of the material file (compression, Brazilian) the specimen is packed (deterministic for
//! the seed), bonded for the target bonds per particle and loaded as a stage program in its own
//! folder (`DIR/compression/`, `DIR/brazilian/`: checkpoints, SIGTERM, continuation bit for bit);
//! then the readings are written: `summary.json`, `compression.csv`, `brazilian.csv`,
//! `stress_strain.png` and the pictures (`pictures/`).
//!
//! A continued run packs the specimens again (the packing is not checkpointed; it is
//! deterministic, so the program, and hence the run, is the same) and then resumes the test
//! from its checkpoint, or reads a finished test back.
//!
//! Built-in quasi-static checks (bond-model.md §5.4, §5.5), reported with a warning when out of
//! bounds: the platen force imbalance |top − bottom|/mean between 10 % of the peak and the peak
//! (mean above [`MAX_IMBALANCE`] warns), and the time to the peak over the P-wave transit time
//! of the specimen, c = √(E/ρ_bulk) with the measured chord modulus (below
//! [`MIN_TRANSITS`] warns: the peak may depend on the platen speed).

use super::material::{ConcreteMaterial, TestKind};
use super::pictures::{self, BondLine, BondState, Slab, Sphere};
use super::{program, report, Brazilian, Compression, Params, Test, TestOutcome};
use anyhow::Context;
use dem_core::Particles;
use dem_io::run::Progress;
use std::collections::HashMap;
use std::path::Path;
use std::sync::atomic::AtomicUsize;

/// Largest mean platen imbalance before the peak that counts as quasi-static (§5.5: 1 %).
pub const MAX_IMBALANCE: f64 = 0.01;
/// Fewest P-wave transits of the specimen before the peak that count as quasi-static (§5.4:
/// "≫ 1").
pub const MIN_TRANSITS: f64 = 100.0;

/// How a suite ended.
#[derive(Debug)]
pub enum SuiteOutcome {
    /// Every test finished; the summary (also written to `summary.json`).
    Done(serde_json::Value),
    /// A signal stopped a test after its checkpoint was written; running the suite again on
    /// the same folder continues it.
    Stopped {
        /// The signal number.
        signal: usize,
        /// The test that was stopped.
        test: TestKind,
    },
}

/// What the caller sees while the suite runs.
pub trait SuiteProgress {
    /// A line of text (packing, bonding and test readings).
    fn log(&mut self, line: &str);
    /// A step report of the running test.
    fn steps(&mut self, test: TestKind, p: &Progress<'_>);
}

/// The specimen of a test: packing and bonding readings.
fn specimen_json(p: &Particles, rep: &dem_geometry::PackingReport, prog: &program::Program, mu: f64) -> serde_json::Value {
    let n = p.len().max(1) as f64;
    let mean_r = p.radius.iter().sum::<f64>() / n;
    // spheres the bonding rule did not reach (ids 0..n in the program)
    let mut bonded = vec![false; prog.n];
    for &[a, b] in &prog.bonds {
        for id in [a, b] {
            if let Some(x) = bonded.get_mut(id as usize) {
                *x = true;
            }
        }
    }
    let unbonded = bonded.iter().filter(|b| !**b).count();
    serde_json::json!({
        "particles": p.len(),
        "radius_min_m": rep.radius_range.0, "radius_max_m": rep.radius_range.1, "radius_mean_m": mean_r,
        "porosity_interior": rep.porosity, "porosity_global": rep.global_porosity,
        "locked_in_stress_pa": rep.mean_stress, "rattler_fraction_before_bonding": rep.rattler_fraction,
        "contacts_per_particle": rep.coordination, "packing_steps": rep.steps, "packing_wall_time_s": rep.wall_time,
        "contact_radius_multiplier": mu, "bonds": prog.n_bonds, "bonds_per_particle": prog.z,
        "particles_without_bonds": unbonded, "fraction_without_bonds": unbonded as f64 / n,
        "tensile_strength_drawn_mean_pa": prog.tensile_drawn.0, "tensile_strength_drawn_cov": prog.tensile_drawn.1,
        "shear_strength_drawn_mean_pa": prog.shear_drawn.0, "shear_strength_drawn_cov": prog.shear_drawn.1,
        "dt_s": prog.dt,
    })
}

/// Packs and bonds the specimen of `test`: (particles, packing report, multiplier, program).
fn specimen(
    m: &ConcreteMaterial,
    params: &Params,
    test: TestKind,
    ui: &mut dyn SuiteProgress,
) -> anyhow::Result<(Particles, dem_geometry::PackingReport, f64, program::Program, Test)> {
    let s = &m.specimen;
    let (radius, height, seed, t) = match test {
        TestKind::Compression => (0.5 * s.diameter, s.height, s.seed, Test::Compression),
        TestKind::Brazilian => (
            0.5 * s.disc_diameter,
            s.disc_thickness,
            s.seed.wrapping_add(1),
            Test::Brazilian {
                d: s.disc_diameter,
                t: s.disc_thickness,
            },
        ),
    };
    ui.log(&format!(
        "{}: packing a {:.0} × {:.0} mm cylinder to porosity {} (about {:.0} spheres)",
        name(test),
        2e3 * radius,
        1e3 * height,
        params.porosity,
        m.estimated_particles(test)
    ));
    let (p, rep) = super::pack_cylinder(radius, height, params, seed)?;
    ui.log(&format!(
        "{}: {} spheres, porosity {:.4} interior, {:.4} whole, radii {:.3}-{:.3} mm, rattlers {:.1} %, locked-in stress {:.3} MPa ({:.1} s)",
        name(test),
        rep.n,
        rep.porosity,
        rep.global_porosity,
        rep.radius_range.0 * 1e3,
        rep.radius_range.1 * 1e3,
        100.0 * rep.rattler_fraction,
        rep.mean_stress / 1e6,
        rep.wall_time
    ));
    let (mu, z) = super::choose_multiplier(&p, params, params.bonds_per_particle)?;
    let prog = program::program(&p, params, mu, t)?;
    ui.log(&format!(
        "{}: μ_c = {mu:.4} gives {z:.3} bonds per particle ({} bonds); drawn strengths: tensile mean {:.2} MPa (CoV {:.3}), shear mean {:.2} MPa (CoV {:.3})",
        name(test),
        prog.n_bonds,
        prog.tensile_drawn.0 / 1e6,
        prog.tensile_drawn.1,
        prog.shear_drawn.0 / 1e6,
        prog.shear_drawn.1
    ));
    Ok((p, rep, mu, prog, t))
}

/// The folder name of a test.
pub fn name(test: TestKind) -> &'static str {
    match test {
        TestKind::Compression => "compression",
        TestKind::Brazilian => "brazilian",
    }
}

/// Runs (or continues, or reads back) every test of `m` in `out` (see the module docs).
pub fn run(m: &ConcreteMaterial, out: &Path, stop: &AtomicUsize, ui: &mut dyn SuiteProgress) -> anyhow::Result<SuiteOutcome> {
    let params = m.params();
    let mut summary = serde_json::json!({ "description": m.description, "material": serde_json::to_value(m)? });
    let mut warnings: Vec<String> = Vec::new();
    let mut comp: Option<Compression> = None;
    let mut braz: Option<Brazilian> = None;
    for &test in &m.specimen.tests {
        let (p, rep, mu, prog, t) = specimen(m, &params, test, ui)?;
        let (reached, basis) = match params.porosity_basis {
            dem_geometry::PorosityBasis::Interior => (rep.porosity, "interior"),
            dem_geometry::PorosityBasis::Whole => (rep.global_porosity, "whole-specimen"),
        };
        if (reached - params.porosity).abs() > 0.01 {
            warnings.push(format!(
                "{}: {basis} porosity {reached:.4} is outside the target {} ± 0.01",
                name(test),
                params.porosity
            ));
        }
        summary[name(test)] = serde_json::json!({ "specimen": specimen_json(&p, &rep, &prog, mu) });
        let dir = out.join(name(test));
        let mut cb = |pr: &Progress<'_>| ui.steps(test, pr);
        match t {
            Test::Compression => match super::run_compression(&p, &params, mu, &dir, stop, &mut cb)? {
                TestOutcome::Stopped { signal } => return Ok(SuiteOutcome::Stopped { signal, test }),
                TestOutcome::Done(c) => {
                    let mut j = report::compression_json(&c);
                    let rho_bulk = params.density * (1.0 - rep.porosity);
                    let transits = c.strain_at_peak * (c.e_gauge.max(0.0) / rho_bulk).sqrt() / params.speed;
                    j["wave_transits_to_peak"] = serde_json::json!(transits);
                    if c.balance_mean > MAX_IMBALANCE {
                        warnings.push(format!(
                            "compression: mean platen imbalance {:.2} % before the peak is above {:.0} %: not quasi-static (lower `loading.speed`)",
                            100.0 * c.balance_mean,
                            100.0 * MAX_IMBALANCE
                        ));
                    }
                    if transits < MIN_TRANSITS {
                        warnings.push(format!(
                            "compression: the peak came after {transits:.1} P-wave transits of the specimen, fewer than {MIN_TRANSITS:.0}: the UCS may depend on the speed (lower `loading.speed`)"
                        ));
                    }
                    ui.log(&format!(
                        "compression: UCS {:.2} MPa at {:.3} ‰, E (10-40 % chord) {:.2} GPa gauge / {:.2} GPa platens, ν {:.3}, imbalance max {:.2} % mean {:.2} %, {transits:.0} wave transits to the peak, broken at peak {:?}, at end {:?} ({:.1} s)",
                        c.ucs / 1e6,
                        c.strain_at_peak * 1e3,
                        c.e_gauge / 1e9,
                        c.e_platen / 1e9,
                        c.nu,
                        100.0 * c.balance_max,
                        100.0 * c.balance_mean,
                        c.broken_at_peak,
                        c.broken_end,
                        c.wall_time
                    ));
                    dem_io::write_atomic(&out.join("compression.csv"), report::compression_csv(&c).as_bytes())?;
                    if m.output.pictures {
                        report::stress_strain_png(&out.join("stress_strain.png"), &c)?;
                        let t_peak = c.samples.get(c.i_peak).map(|s| s.time);
                        let crack = draw_pictures(
                            &prog,
                            &dir,
                            &out.join("pictures"),
                            "compression",
                            params.distribution.max_radius(),
                            t_peak,
                        )?;
                        j["crack"] = crack;
                    }
                    summary["compression"]["readings"] = j;
                    comp = Some(c);
                }
            },
            Test::Brazilian { .. } => match super::run_brazilian(
                &p,
                &params,
                mu,
                (m.specimen.disc_diameter, m.specimen.disc_thickness),
                &dir,
                stop,
                &mut cb,
            )? {
                TestOutcome::Stopped { signal } => return Ok(SuiteOutcome::Stopped { signal, test }),
                TestOutcome::Done(b) => {
                    ui.log(&format!(
                        "brazilian: P_max {:.2} kN, σt = 2P/(πDt) = {:.3} MPa, broken {:?}, {:.0} % within D/6 of the loaded diameter ({:.1} s)",
                        b.p_max / 1e3,
                        b.sigma_t / 1e6,
                        b.broken,
                        100.0 * b.central_fraction,
                        b.wall_time
                    ));
                    dem_io::write_atomic(&out.join("brazilian.csv"), report::brazilian_csv(&b).as_bytes())?;
                    let mut j = report::brazilian_json(&b);
                    if m.output.pictures {
                        j["crack"] = draw_pictures(
                            &prog,
                            &dir,
                            &out.join("pictures"),
                            "brazilian",
                            params.distribution.max_radius(),
                            None,
                        )?;
                    }
                    summary["brazilian"]["readings"] = j;
                    braz = Some(b);
                }
            },
        }
    }
    if let (Some(c), Some(b)) = (&comp, &braz) {
        let r = report::ratio_json(c.ucs, b.sigma_t);
        ui.log(&format!(
            "UCS/σt = {:.2}; Eurocode 2 at f_cm = UCS: f_ct,sp = {:.2} MPa, f_cm/f_ct,sp = {:.2} (concrete: about 10-13)",
            c.ucs / b.sigma_t,
            r["eurocode_fct_sp_pa"].as_f64().unwrap_or(f64::NAN) / 1e6,
            r["eurocode_fcm_over_fct_sp"].as_f64().unwrap_or(f64::NAN)
        ));
        summary["ratio"] = r;
    }
    for w in &warnings {
        ui.log(&format!("warning: {w}"));
    }
    summary["warnings"] = serde_json::json!(warnings);
    dem_io::write_atomic(&out.join("summary.json"), serde_json::to_string_pretty(&summary)?.as_bytes())?;
    Ok(SuiteOutcome::Done(summary))
}

/// The spheres of the program's particle file (`id,x,y,z,r`), by id.
fn initial_spheres(prog: &program::Program) -> anyhow::Result<HashMap<u64, Sphere>> {
    let mut out = HashMap::new();
    for l in prog.particles_csv.lines().filter(|l| !l.starts_with('#') && !l.starts_with("id")) {
        let f: Vec<f64> = l
            .split(',')
            .map(|v| v.trim().parse::<f64>())
            .collect::<Result<_, _>>()
            .with_context(|| format!("specimen row `{l}`"))?;
        if f.len() >= 5 {
            out.insert(
                f[0] as u64,
                Sphere {
                    pos: [f[1], f[2], f[3]],
                    radius: f[4],
                },
            );
        }
    }
    Ok(out)
}

/// Breaks from `events.csv`: ids (smaller first) → (mode 1 tensile, 2 compressive, 3 shear,
/// −1 other; time s).
fn breaks(dir: &Path) -> anyhow::Result<HashMap<[u64; 2], (i32, f64)>> {
    Ok(crate::program_run::read_events(dir)?
        .into_iter()
        .map(|e| {
            let mode = match e.kind.as_str() {
                "tensile" => 1,
                "compressive" => 2,
                "shear" => 3,
                _ => -1,
            };
            let [a, b] = e.ids;
            ([a.min(b), a.max(b)], (mode, e.time))
        })
        .collect())
}

/// The seed's pictures of a finished test in `dir`, written to `pics` with the prefix `what`:
/// particles and bonds in a slab through the centre before (`_initial`) and after the loading
/// (`_final`, post-peak), and the crack: every broken bond (`_crack`) and, given the time of
/// the peak (s), the bonds that broke after it (`_crack_post_peak`: the primary crack; the
/// bonds broken before the peak are left out). Returns the orientations as JSON.
fn draw_pictures(
    prog: &program::Program,
    dir: &Path,
    pics: &Path,
    what: &str,
    r_max: f64,
    t_peak: Option<f64>,
) -> anyhow::Result<serde_json::Value> {
    std::fs::create_dir_all(pics).with_context(|| format!("{}: cannot create the folder", pics.display()))?;
    let start = initial_spheres(prog)?;
    let ck = dem_io::checkpoint::read(&dir.join(dem_io::run::CHECKPOINT))?;
    let end: HashMap<u64, Sphere> = (0..ck.particles.len())
        .map(|k| {
            let x = ck.particles.pos[k];
            (
                ck.particles.id[k],
                Sphere {
                    pos: [x.x, x.y, x.z],
                    radius: ck.particles.radius[k],
                },
            )
        })
        .collect();
    let broken = breaks(dir)?;
    let mut ids: Vec<&u64> = start.keys().collect();
    ids.sort_unstable();
    let (lo, hi) = ids.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |a, id| {
        (a.0.min(start[id].pos[1]), a.1.max(start[id].pos[1]))
    });
    let slab = Slab {
        centre: 0.5 * (lo + hi),
        half_width: r_max,
    };
    let line = |m: &HashMap<u64, Sphere>, with_state: bool| -> Vec<BondLine> {
        prog.bonds
            .iter()
            .filter_map(|&[a, b]| {
                let (sa, sb) = (m.get(&a)?, m.get(&b)?);
                let state = match broken.get(&[a.min(b), a.max(b)]) {
                    Some(&(mode, time)) if with_state => BondState::Broken { mode, time },
                    _ => BondState::Intact,
                };
                Some(BondLine {
                    a: sa.pos,
                    b: sb.pos,
                    state,
                })
            })
            .collect()
    };
    let sorted = |m: &HashMap<u64, Sphere>| -> Vec<Sphere> { ids.iter().filter_map(|id| m.get(id).copied()).collect() };
    let png = |n: &str| pics.join(format!("{what}_{n}.png"));
    pictures::particles_slice_png(
        &png("particles_initial"),
        &sorted(&start),
        slab,
        &format!("{what}: particles before loading (slice through the centre)"),
    )?;
    pictures::particles_slice_png(
        &png("particles_final"),
        &sorted(&end),
        slab,
        &format!("{what}: particles after the peak"),
    )?;
    let before = line(&start, false);
    let after = line(&end, true);
    pictures::bonds_slice_png(&png("bonds_initial"), &before, slab, &format!("{what}: bonds before loading"))?;
    pictures::bonds_slice_png(
        &png("bonds_final"),
        &after,
        slab,
        &format!("{what}: bonds after the peak (broken grey)"),
    )?;
    pictures::crack_png(&png("crack"), &after, &format!("{what}: broken bonds by mode"))?;
    let orientation = |b: &[BondLine]| match pictures::crack_orientation(b) {
        Some(o) => serde_json::json!({
            "broken_bonds": o.count, "principal_axis": o.axis, "angle_to_axis_deg": o.angle_to_z_deg,
            "fraction_of_broken_bonds_within_30_deg_of_axis": o.axial_fraction,
        }),
        None => serde_json::Value::Null,
    };
    let mut j = orientation(&after);
    if let Some(tp) = t_peak {
        let post: Vec<BondLine> = after
            .iter()
            .filter(|b| !matches!(b.state, BondState::Broken { time, .. } if time <= tp))
            .copied()
            .collect();
        pictures::crack_png(
            &png("crack_post_peak"),
            &post,
            &format!("{what}: bonds broken after the peak, by mode (breaks before the peak left out)"),
        )?;
        if let Some(o) = j.as_object_mut() {
            o.insert("after_peak".into(), orientation(&post));
            let zs: Vec<f64> = post
                .iter()
                .filter(|b| matches!(b.state, BondState::Broken { .. }))
                .map(|b| 0.5 * (b.a[2] + b.b[2]))
                .collect();
            if !zs.is_empty() {
                o.insert(
                    "after_peak_mean_height_m".into(),
                    serde_json::json!(zs.iter().sum::<f64>() / zs.len() as f64),
                );
            }
        }
    }
    Ok(j)
}
