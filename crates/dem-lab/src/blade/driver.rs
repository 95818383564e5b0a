//! The three stages of a blade run (see [`super`]): the fill, the consolidation under the top
//! platen, and the cut with its force record and coarse-grained fields.

use super::geometry::{build, BladeMesh, BladeWalls};
use super::output::write_outputs;
use super::{BladeResult, BladeTest, CgCheck, ForceRow};
use crate::ept::EptMaterial;
use crate::rig::{highest_top, hold_servo, move_wall, remove_wall, set_wall_motion, surface_height, top_stress};
use anyhow::bail;
use dem_analysis::{compute_fields, CgConfig, Fields, Kernel, Snapshot, TimeAverage};
use dem_core::{Particles, Simulation, Vec3};
use dem_geometry::insertion::{place_spheres, push_spheres, Rng};
use dem_geometry::{Motion, Region};
use std::f64::consts::PI;
use std::path::Path;
use std::time::Instant;

/// The settled bed and what the later stages need of the fill.
struct Bed {
    sim: Simulation,
    walls: BladeWalls,
    /// Mean particle diameter (m).
    d: f64,
    /// Solid volume (m³).
    v_solid: f64,
    /// Bed area, length × width (m²).
    area: f64,
    /// Settled fill height (m).
    h0: f64,
}

/// What the consolidation leaves: the held stress and the bed before the cut.
struct Consolidated {
    sigma_c_reached: f64,
    bed_height: f64,
    bed_solid_fraction: f64,
}

/// What the cut records.
struct Cut {
    tip_z: f64,
    rows: Vec<ForceRow>,
    checks: Vec<CgCheck>,
    work: f64,
    work_steady: f64,
    fields: Fields,
}

/// Σ t V_cell of `f` (N).
fn integrated_t(f: &Fields) -> Vec3 {
    let v = f.grid.cell_volume();
    f.interaction_force.iter().fold(Vec3::zeros(), |a, t| a + t * v)
}

/// Runs the fill, consolidation and cut; writes outputs into `out` if given (see
/// [`write_outputs`]). `progress` prints stage summaries to stderr.
pub fn run(m: &EptMaterial, t: &BladeTest, out: Option<&Path>, progress: bool) -> anyhow::Result<BladeResult> {
    let t0 = Instant::now();
    let blade = BladeMesh::read(t)?;
    let mut bed = fill(m, t, &blade)?;
    let t_fill = t0.elapsed().as_secs_f64();
    if progress {
        eprintln!(
            "blade: fill of {} spheres settled at h0 = {:.2} mm after {:.3} s simulated ({t_fill:.1} s)",
            t.count,
            bed.h0 * 1e3,
            bed.sim.time
        );
    }

    let t1 = Instant::now();
    let cons = consolidate(&mut bed, t)?;
    let t_cons = t1.elapsed().as_secs_f64();
    if progress {
        eprintln!(
            "blade: consolidated to σc = {:.0} Pa (held {:.0} Pa), unloaded; bed h = {:.2} mm, φ = {:.3} ({t_cons:.1} s)",
            t.sigma_c,
            cons.sigma_c_reached,
            cons.bed_height * 1e3,
            cons.bed_solid_fraction
        );
    }

    let t2 = Instant::now();
    let cut = cut(&mut bed, t, cons.bed_height)?;
    let steady: Vec<&ForceRow> = cut.rows.iter().filter(|r| r.x_front >= t.steady_from).collect();
    let ns = steady.len().max(1) as f64;
    let drag_mean = -steady.iter().map(|r| r.force_on_blade[0]).sum::<f64>() / ns;
    let drag_z_mean = -steady.iter().map(|r| r.force_on_blade[2]).sum::<f64>() / ns;
    let drag_std = (steady.iter().map(|r| (-r.force_on_blade[0] - drag_mean).powi(2)).sum::<f64>() / (ns - 1.0).max(1.0)).sqrt();
    let t_cut = t2.elapsed().as_secs_f64();
    let checks = cut.checks;
    let cg_mean_tx = checks.iter().map(|c| c.integrated_t[0]).sum::<f64>() / checks.len().max(1) as f64;
    let cg_max_rel_error = checks.iter().map(|c| c.rel_error).fold(0.0, f64::max);
    let travel = t.blade_stop - t.steady_from;
    let res = BladeResult {
        setup: t.clone(),
        particles: t.count,
        d_mean: bed.d,
        fill_height: bed.h0,
        sigma_c_reached: cons.sigma_c_reached,
        bed_height: cons.bed_height,
        bed_solid_fraction: cons.bed_solid_fraction,
        blade_thickness: blade.thickness(),
        blade_tip_z: cut.tip_z,
        drag_mean,
        drag_std,
        drag_z_mean,
        drag_stress: drag_mean / (t.width * t.blade_depth),
        work_total: cut.work,
        work_steady: cut.work_steady,
        specific_energy: cut.work_steady / (t.width * t.blade_depth * travel),
        snapshots: cut.fields.snapshots,
        cg_checks: checks,
        cg_max_rel_error,
        cg_mean_tx,
        steps: bed.sim.step_count,
        wall_seconds: [t_fill, t_cons, t_cut],
        rows: cut.rows,
        fields: Some(cut.fields),
    };
    if progress {
        eprintln!(
            "blade: cut to x = {:.1} mm: drag {:.4} ± {:.4} N ({:.0} Pa on the wetted area), work {:.3e} J, CG check max rel. error {:.2e} over {} snapshots ({t_cut:.1} s)",
            t.blade_stop * 1e3,
            res.drag_mean,
            res.drag_std,
            res.drag_stress,
            res.work_total,
            res.cg_max_rel_error,
            res.snapshots
        );
    }
    if let Some(o) = out {
        write_outputs(&res, o)?;
    }
    Ok(res)
}

/// Stage 1: random insertion into the box and settling under gravity.
fn fill(m: &EptMaterial, t: &BladeTest, blade: &BladeMesh) -> anyhow::Result<Bed> {
    let mut rng = Rng::new(t.seed);
    let radii: Vec<f64> = (0..t.count).map(|_| m.particles.distribution.sample(&mut rng)).collect();
    let n = radii.len() as f64;
    let d = 2.0 * radii.iter().sum::<f64>() / n;
    let rmax = radii.iter().copied().fold(0.0, f64::max);
    blade.check(t, d)?;
    if !(t.steady_from < t.blade_stop && t.blade_stop < t.length - 4.0 * d) {
        bail!("blade: need steady_from < blade_stop < length − 4 d̄");
    }
    let v_solid: f64 = radii.iter().map(|r| 4.0 / 3.0 * PI * r * r * r).sum();
    let area = t.length * t.width;
    let h_fill = v_solid / (t.fill_solid_fraction * area);
    let region = Region::Box {
        lo: [0.0, 0.0, 0.0],
        hi: [t.length, t.width, h_fill],
    };
    let (placed, failed) = place_spheres(&region, &radii, &[], &mut rng, 20_000)?;
    if !failed.is_empty() {
        bail!(
            "blade fill: {} of {} particles found no place; lower `fill_solid_fraction`",
            failed.len(),
            radii.len()
        );
    }
    let mut p = Particles::default();
    push_spheres(&mut p, &placed, 1, m.particles.density, 0, Vec3::zeros());
    let top = h_fill + 4.0 * d;
    let (mut sim, walls) = build(m, t, blade, d, p, h_fill + 2.0 * rmax + d, top)?;
    // the coarse-grained stress fields read every pair's force
    sim.record_pair_forces = true;
    let m_mean = v_solid * m.particles.density / n;
    let ke_ref = n * m_mean * m.test.gravity * d;
    let t_fall = (2.0 * h_fill / m.test.gravity).sqrt();
    loop {
        sim.run(200)?;
        let ke = sim.particles.kinetic_energy();
        if sim.time > t_fall && ke < t.settle_ke * ke_ref {
            break;
        }
        if sim.time > t.max_settle_time {
            tracing::warn!("blade fill: not settled after {:.3} s (E_kin ratio {:.2e})", sim.time, ke / ke_ref);
            break;
        }
    }
    let h0 = surface_height(&sim.particles);
    Ok(Bed {
        sim,
        walls,
        d,
        v_solid,
        area,
        h0,
    })
}

/// Stage 2: the platen descends at constant speed to σc, a servo holds σc, the platen rises
/// until it carries no load and is removed (with the right end wall if `free_end`), and the
/// bed relaxes.
fn consolidate(bed: &mut Bed, t: &BladeTest) -> anyhow::Result<Consolidated> {
    let (sim, walls, d, area, h0, v_solid) = (&mut bed.sim, bed.walls, bed.d, bed.area, bed.h0, bed.v_solid);
    let dt = sim.dt;
    let ptop = highest_top(&sim.particles);
    // the platen is clear of the bed: move it to just above the top
    let dz = ptop + 0.05 * d - sim.wall(walls.platen)?.current_centre().z;
    move_wall(sim, walls.platen, Vec3::new(0.0, 0.0, dz))?;
    let v_c = t.consolidation_strain_rate * h0;
    set_wall_motion(
        sim,
        walls.platen,
        Motion::Velocity {
            velocity: [0.0, 0.0, -v_c],
        },
    )?;
    let max_steps = ((0.9 * h0 / v_c) / dt) as u64 + 1;
    let mut k = 0u64;
    let mut prev: Option<(f64, f64)> = None; // (height, stress) one record_every before
    let mut last = (0.0, 0.0);
    loop {
        sim.step()?;
        k += 1;
        let s = top_stress(sim, walls.platen, area);
        if k.is_multiple_of(t.record_every) {
            prev = Some(last);
            last = (sim.wall(walls.platen)?.current_centre().z, s);
        }
        if s >= t.sigma_c {
            break;
        }
        if k > max_steps {
            bail!(
                "blade: consolidation did not reach σc = {} Pa before 90 % strain (stress {s:.1} Pa)",
                t.sigma_c
            );
        }
    }
    let h_now = sim.wall(walls.platen)?.current_centre().z;
    let slope = match prev {
        Some((h, s)) if h > h_now => ((t.sigma_c - s) / (h - h_now)).max(t.sigma_c / h0),
        _ => 10.0 * t.sigma_c / h0,
    };
    let servo = hold_servo(t.sigma_c, area, slope, dt, v_c);
    set_wall_motion(sim, walls.platen, Motion::Servo(servo))?;
    let hold_steps = ((t.hold_time / dt) as u64).max(2 * t.record_every);
    let mut held = Vec::new();
    for s in 0..hold_steps {
        sim.step()?;
        if s >= hold_steps / 2 {
            held.push(top_stress(sim, walls.platen, area));
        }
    }
    let sigma_c_reached = held.iter().sum::<f64>() / held.len().max(1) as f64;
    set_wall_motion(sim, walls.platen, Motion::Velocity { velocity: [0.0, 0.0, v_c] })?;
    let mut k = 0u64;
    loop {
        sim.step()?;
        k += 1;
        if top_stress(sim, walls.platen, area) <= 0.0 {
            break;
        }
        if k > max_steps {
            bail!("blade: unloading did not release the platen");
        }
    }
    remove_wall(sim, walls.platen)?;
    if t.free_end {
        remove_wall(sim, walls.right)?;
    }
    sim.run(((t.relax_time / dt) as u64).max(1))?;
    let bed_height = surface_height(&sim.particles);
    Ok(Consolidated {
        sigma_c_reached,
        bed_height,
        bed_solid_fraction: v_solid / (area * bed_height),
    })
}

/// Stage 3: the blade, lowered to `blade_depth` below the bed surface `bed_height` (m), moves
/// at `blade_speed` until its front reaches `blade_stop`; the force on it is recorded every
/// `record_every` steps and the fields are coarse-grained every `snapshot_spacing` of travel
/// in the steady window.
fn cut(bed: &mut Bed, t: &BladeTest, bed_height: f64) -> anyhow::Result<Cut> {
    let (sim, walls, d) = (&mut bed.sim, bed.walls, bed.d);
    let dt = sim.dt;
    let tip_z = bed_height - t.blade_depth;
    if tip_z < 2.0 * d {
        bail!(
            "blade: the blade tip would be {:.2e} m above the floor; allowed: ≥ 2 d̄ (reduce blade_depth)",
            tip_z
        );
    }
    let x_start = -0.1 * d;
    // clear of the bed (behind the left wall, lower edge at z = 0): lower into place
    move_wall(sim, walls.blade, Vec3::new(0.0, 0.0, tip_z))?;
    set_wall_motion(
        sim,
        walls.blade,
        Motion::Velocity {
            velocity: [t.blade_speed, 0.0, 0.0],
        },
    )?;
    let cfg_at = |xf: f64| -> CgConfig {
        let mut c = CgConfig::new(
            Kernel::Gaussian {
                width: t.cg_width,
                cutoff_factor: 3.0,
            },
            [1, 1, 1],
        );
        let nx = ((t.cg_behind + t.cg_ahead) / t.cg_cell).round().max(1.0) as usize;
        // room above the surface for the heap that builds up ahead of the blade
        let z_hi = bed_height + 8.0 * d;
        let nz = (z_hi / t.cg_cell).round().max(1.0) as usize;
        c.cells = [nx, 1, nz];
        c.average = [false, true, false];
        c.lo = Some([-t.cg_behind, 0.0, 0.0]);
        c.hi = Some([t.cg_ahead, t.width, nz as f64 * t.cg_cell]);
        c.frame_offset = [xf, 0.0, 0.0];
        c
    };
    let mut avg = TimeAverage::new(cfg_at(0.0));
    let mut checks = Vec::new();
    let mut rows = Vec::new();
    let mut work = 0.0;
    let mut work_at_steady: Option<f64> = None;
    let mut next_snap = t.steady_from;
    let t_cut0 = sim.time;
    loop {
        sim.step()?;
        let kin = &sim.wall(walls.blade)?.kin;
        let (v, xf) = (kin.velocity, x_start + kin.offset.x);
        let f = sim.wall_load(walls.blade).force;
        work += (-f).dot(&v) * dt;
        if xf >= t.steady_from && work_at_steady.is_none() {
            work_at_steady = Some(work);
        }
        if sim.step_count.is_multiple_of(t.record_every) {
            rows.push(ForceRow {
                time: sim.time - t_cut0,
                x_front: xf,
                force_on_blade: f.into(),
                work,
                right_wall_fx: sim.wall_load(walls.right).force.x,
            });
        }
        if xf >= next_snap {
            next_snap += t.snapshot_spacing;
            let snap = Snapshot::from_simulation(sim)?;
            let cfg = cfg_at(xf);
            let mut fl = compute_fields(&snap, &cfg)?;
            // the check: blade contacts only, the same grid
            let mut blade_only = snap.clone();
            blade_only.particles.clear();
            blade_only.pairs.clear();
            blade_only.walls.retain(|w| w.wall as usize == walls.blade.index());
            let tb = integrated_t(&compute_fields(&blade_only, &cfg)?);
            let drag = -f;
            let (lo, hi, c) = (cfg.lo.unwrap_or_default(), cfg.hi.unwrap_or_default(), 3.0 * t.cg_width);
            let contacts_outside = blade_only
                .walls
                .iter()
                .filter(|w| {
                    let (x, z) = (w.point.x - xf, w.point.z);
                    x - c < lo[0] || x + c > hi[0] || z - c < lo[2] || z + c > hi[2]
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
        if xf >= t.blade_stop {
            break;
        }
    }
    Ok(Cut {
        tip_z,
        rows,
        checks,
        work,
        work_steady: work - work_at_steady.unwrap_or(work),
        fields: avg.finish()?,
    })
}
