//! A blade run: its stage program ([`super::program`]) run by the scenario runner of `dem-io`
//! in the run's folder, then read back: the readings, the force time series and the
//! blade-frame fields coarse-grained from the contact dumps of the steady window.
//!
//! The folder `OUT/run/` holds the program (`program.toml`, `blade_particles.csv`,
//! `blade.stl`) and the runner's output (`series.csv`, `summary.json`, the `cg_*` dumps, the
//! checkpoint); a run interrupted there is continued from its checkpoint by the next call with
//! the same settings, and a finished one is only read back (see
//! [`crate::program_run::run_in_folder`]).

use super::geometry::BladeMesh;
use super::output::write_outputs;
use super::program::{program, BladeProgram, PARTICLES_FILE, STL_FILE};
use super::{BladeResult, BladeTest, CgCheck, ForceRow, BLADE, RIGHT};
use crate::ept::EptMaterial;
use crate::program_run::{read_columns, run_in_folder, summary, PROGRAM_FILE};
use anyhow::{bail, Context};
use dem_analysis::{compute_fields, CgConfig, Fields, Kernel, Snapshot, TimeAverage};
use dem_core::Vec3;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicUsize;
use std::time::Instant;

/// Name of the program's folder inside the output folder.
pub const RUN_DIR: &str = "run";

/// Σ t V_cell of `f` (N).
fn integrated_t(f: &Fields) -> Vec3 {
    let v = f.grid.cell_volume();
    f.interaction_force.iter().fold(Vec3::zeros(), |a, t| a + t * v)
}

/// The folder a run without `out` uses, removed when it is done.
fn scratch_dir() -> PathBuf {
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.subsec_nanos())
        .unwrap_or(0);
    std::env::temp_dir().join(format!("dem_blade_{}_{nanos}", std::process::id()))
}

/// Runs the fill, consolidation and cut as the blade's stage program in `out/run/`; writes
/// the outputs into `out` if given (see [`write_outputs`]; without `out` the program runs in
/// a scratch folder that is removed afterwards). `progress` prints the stage summary to
/// stderr.
pub fn run(m: &EptMaterial, t: &BladeTest, out: Option<&Path>, progress: bool) -> anyhow::Result<BladeResult> {
    let stop = AtomicUsize::new(0);
    run_until(m, t, out, progress, &stop)?.context("blade: the run was interrupted")
}

/// As [`run`], polling `stop` after every step: a non-zero value (a signal number) makes the
/// run write its checkpoint and return `None`; the next call with the same settings and
/// folder continues it.
pub fn run_until(
    m: &EptMaterial,
    t: &BladeTest,
    out: Option<&Path>,
    progress: bool,
    stop: &AtomicUsize,
) -> anyhow::Result<Option<BladeResult>> {
    let t0 = Instant::now();
    let blade = BladeMesh::read(t)?;
    let prog = program(m, t, &blade)?;
    let (dir, scratch) = match out {
        Some(o) => (o.join(RUN_DIR), None),
        None => {
            let s = scratch_dir();
            (s.clone(), Some(s))
        }
    };
    std::fs::create_dir_all(&dir).with_context(|| format!("{}: cannot create the run folder", dir.display()))?;
    let stl = std::fs::read(&t.blade_stl).with_context(|| format!("{}: cannot read the blade", t.blade_stl.display()))?;
    if std::fs::read(dir.join(STL_FILE)).ok().as_deref() != Some(stl.as_slice()) {
        dem_io::write_atomic(&dir.join(STL_FILE), &stl)?;
    }
    let files = [
        (PROGRAM_FILE, prog.scenario.as_str()),
        (PARTICLES_FILE, prog.particles_csv.as_str()),
    ];
    let mut quiet = |_: &dem_io::run::Progress<'_>| {};
    if run_in_folder(&dir, &files, stop, &mut quiet)?.is_some() {
        return Ok(None);
    }
    let res = read_back(t, &blade, &prog, &dir, t0.elapsed().as_secs_f64());
    if let Some(s) = &scratch {
        std::fs::remove_dir_all(s).ok();
    }
    let res = res?;
    if progress {
        eprintln!(
            "blade: {} spheres, fill h0 = {:.2} mm; σc = {:.0} Pa (held {:.0} Pa); bed h = {:.2} mm, φ = {:.3}",
            res.particles,
            res.fill_height * 1e3,
            t.sigma_c,
            res.sigma_c_reached,
            res.bed_height * 1e3,
            res.bed_solid_fraction
        );
        eprintln!(
            "blade: cut to x = {:.1} mm: drag {:.4} ± {:.4} N ({:.0} Pa on the wetted area), work {:.3e} J, CG check max rel. error {:.2e} over {} snapshots ({:.1} s)",
            t.blade_stop * 1e3,
            res.drag_mean,
            res.drag_std,
            res.drag_stress,
            res.work_total,
            res.cg_max_rel_error,
            res.snapshots,
            res.wall_seconds
        );
    }
    if let Some(o) = out {
        write_outputs(&res, o)?;
    }
    Ok(Some(res))
}

/// Reads the finished run in `dir` back into a [`BladeResult`].
fn read_back(t: &BladeTest, blade: &BladeMesh, prog: &BladeProgram, dir: &Path, seconds: f64) -> anyhow::Result<BladeResult> {
    let s = summary(dir).with_context(|| format!("{}: no readable summary.json", dir.display()))?;
    let reading = |k: &str| {
        s["readings"][k]
            .as_f64()
            .with_context(|| format!("{}: summary.json has no reading `{k}`", dir.display()))
    };
    let stage_end = |name: &str| {
        s["stages"]
            .as_array()
            .and_then(|a| a.iter().find(|x| x["name"] == name))
            .and_then(|x| x["end_time"].as_f64())
            .with_context(|| format!("{}: summary.json has no stage `{name}`", dir.display()))
    };
    let t_cut0 = stage_end("relax")?;
    let t_end = stage_end("cut_steady")?;
    let bed_height = reading("bed_surface")?;
    let tip_z = bed_height - t.blade_depth;
    if tip_z < 2.0 * prog.d_mean {
        bail!(
            "blade: the blade tip was {tip_z:.2e} m above the floor; allowed: ≥ 2 d̄ = {:.2e} m (reduce blade_depth)",
            2.0 * prog.d_mean
        );
    }
    let v = t.blade_speed;
    let x_front = |time: f64| prog.x_start + v * (time - t_cut0);

    // the force time series of the cut (every `record_every` steps); the work column is the
    // trapezoidal integral of the blade's power over these rows (the totals come from every step)
    let fx = format!("wall{BLADE}_fx");
    let (fy, fz, rx) = (format!("wall{BLADE}_fy"), format!("wall{BLADE}_fz"), format!("wall{RIGHT}_fx"));
    let cols = read_columns(dir, &["time", &fx, &fy, &fz, &rx])?;
    let mut rows = Vec::new();
    let (mut work, mut last) = (0.0, (t_cut0, 0.0));
    for c in cols.iter().filter(|c| c[0] > t_cut0 && c[0] <= t_end) {
        let power = -c[1] * v;
        work += 0.5 * (power + last.1) * (c[0] - last.0);
        last = (c[0], power);
        rows.push(ForceRow {
            time: c[0] - t_cut0,
            x_front: x_front(c[0]),
            force_on_blade: [c[1], c[2], c[3]],
            work,
            right_wall_fx: c[4],
        });
    }

    let (checks, fields) = blade_frame_fields(t, dir, bed_height, prog.d_mean, &x_front)?;
    let drag_mean = -reading("blade_fx_mean")?;
    let work_steady = reading("steady_power_integral")?;
    let travel = t.blade_stop - t.steady_from;
    let area = t.length * t.width;
    Ok(BladeResult {
        setup: t.clone(),
        particles: t.count,
        d_mean: prog.d_mean,
        fill_height: reading("fill_height")?,
        sigma_c_reached: reading("hold_mean")?,
        bed_height,
        bed_solid_fraction: prog.solid_volume / (area * bed_height),
        blade_thickness: blade.thickness(),
        blade_tip_z: tip_z,
        drag_mean,
        drag_std: reading("blade_fx_std")?,
        drag_z_mean: -reading("blade_fz_mean")?,
        drag_stress: drag_mean / (t.width * t.blade_depth),
        work_total: reading("entry_power_integral")? + work_steady,
        work_steady,
        specific_energy: work_steady / (t.width * t.blade_depth * travel),
        snapshots: fields.snapshots,
        cg_max_rel_error: checks.iter().map(|c| c.rel_error).fold(0.0, f64::max),
        cg_mean_tx: checks.iter().map(|c| c.integrated_t[0]).sum::<f64>() / checks.len().max(1) as f64,
        cg_checks: checks,
        steps: s["steps"].as_u64().unwrap_or(0),
        state_hash: s["state_hash"].as_str().unwrap_or_default().to_string(),
        wall_seconds: seconds,
        rows,
        fields: Some(fields),
    })
}

/// The coarse-graining grid in the blade frame for the blade front at `xf` (m).
fn cg_config(t: &BladeTest, bed_height: f64, d: f64, xf: f64) -> CgConfig {
    let mut c = CgConfig::new(
        Kernel::Gaussian {
            width: t.cg_width,
            cutoff_factor: 3.0,
        },
        [1, 1, 1],
    );
    let nx = ((t.cg_behind + t.cg_ahead) / t.cg_cell).round().max(1.0) as usize;
    // room above the surface for the heap that builds up ahead of the blade
    let nz = ((bed_height + 8.0 * d) / t.cg_cell).round().max(1.0) as usize;
    c.cells = [nx, 1, nz];
    c.average = [false, true, false];
    c.lo = Some([-t.cg_behind, 0.0, 0.0]);
    c.hi = Some([t.cg_ahead, t.width, nz as f64 * t.cg_cell]);
    c.frame_offset = [xf, 0.0, 0.0];
    c
}

/// The fields of every contact dump in `dir` (those of the steady window), each in the blade
/// frame (ξ = x − x_front at the dump's time), averaged over y and over the dumps; with the
/// check of each dump: Σ t V of the blade's contacts against their summed force.
fn blade_frame_fields(
    t: &BladeTest,
    dir: &Path,
    bed_height: f64,
    d: f64,
    x_front: &dyn Fn(f64) -> f64,
) -> anyhow::Result<(Vec<CgCheck>, Fields)> {
    let steps = dem_io::run::cg_dump_steps(dir)?;
    let mut avg = TimeAverage::new(cg_config(t, bed_height, d, 0.0));
    let mut checks = Vec::new();
    for step in steps {
        let (p, c) = dem_io::run::cg_dump_names(step);
        let snap = Snapshot::read_csv(&dir.join(p), &dir.join(c))?;
        let xf = x_front(snap.time);
        let cfg = cg_config(t, bed_height, d, xf);
        let mut fl = compute_fields(&snap, &cfg)?;
        // the check: blade contacts only, the same grid
        let mut blade_only = snap.clone();
        blade_only.particles.clear();
        blade_only.pairs.clear();
        blade_only.walls.retain(|w| w.wall as usize == BLADE);
        let tb = integrated_t(&compute_fields(&blade_only, &cfg)?);
        // the force the blade exerts on the material: the sum over its contacts
        let drag = blade_only.walls.iter().fold(Vec3::zeros(), |a, w| a + w.force);
        let (lo, hi, cut) = (cfg.lo.unwrap_or_default(), cfg.hi.unwrap_or_default(), 3.0 * t.cg_width);
        let contacts_outside = blade_only
            .walls
            .iter()
            .filter(|w| {
                let (x, z) = (w.point.x - xf, w.point.z);
                x - cut < lo[0] || x + cut > hi[0] || z - cut < lo[2] || z + cut > hi[2]
            })
            .count();
        checks.push(CgCheck {
            x_front: xf,
            integrated_t: tb.into(),
            drag: drag.into(),
            rel_error: (tb - drag).norm() / drag.norm().max(1e-300),
            contacts_outside,
        });
        // frame coordinates: every snapshot's grid is the same in the blade frame
        fl.grid.offset = Vec3::zeros();
        avg.push_fields(&fl)?;
    }
    if checks.is_empty() {
        bail!("{}: the steady window left no contact dumps", dir.display());
    }
    Ok((checks, avg.finish()?))
}
