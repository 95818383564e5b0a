//! The stages of one run: the fill (once per seed) and stages 2-5 for one σc
//! ([`super`] lists them). Every stage loop has a finite step bound derived from the validated
//! keys and polls a [`Stop`] at least every [`POLL_STEPS`] steps.

use super::material::EptMaterial;
use super::output::write_atomic;
use super::tester::{build, die_mut, geometry, platen_height, platen_mut, platen_stress, set_motion, surface_height, Recorder, Row};
use anyhow::{bail, Context};
use dem_core::{Particles, Simulation, Vec3};
use dem_geometry::insertion::{place_spheres, push_spheres, Rng};
use dem_geometry::{Motion, Region, ServoConfig};
use serde::Serialize;
use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::Instant;

/// Steps between two polls of the [`Stop`] inside a stage.
pub const POLL_STEPS: u64 = 100;

/// A request to stop: a signal number set by a handler (SIGINT, SIGTERM), or an abort because
/// another run of the sweep failed. Stage loops poll it every [`POLL_STEPS`] steps and return
/// [`Stopped`].
#[derive(Debug, Default)]
pub struct Stop<'a> {
    signal: Option<&'a AtomicUsize>,
    abort: AtomicBool,
}

impl<'a> Stop<'a> {
    /// Never stops by signal (it may still be aborted).
    pub fn never() -> Self {
        Self::default()
    }

    /// Stops once `signal` holds a non-zero value (the signal number).
    pub fn on(signal: &'a AtomicUsize) -> Self {
        Self {
            signal: Some(signal),
            abort: AtomicBool::new(false),
        }
    }

    /// Asks every poller to stop (no signal).
    pub fn abort(&self) {
        self.abort.store(true, Ordering::SeqCst);
    }

    /// The signal that asked to stop, if any (0 when none was received).
    pub fn signal(&self) -> usize {
        self.signal.map_or(0, |s| s.load(Ordering::SeqCst))
    }

    /// `Err(Stopped)` once a stop was asked for.
    pub fn check(&self) -> Result<(), Stopped> {
        let signal = self.signal();
        if signal != 0 || self.abort.load(Ordering::SeqCst) {
            return Err(Stopped { signal });
        }
        Ok(())
    }
}

/// A stage stopped on request: by `signal` (its number), or 0 when aborted.
#[derive(Debug, Clone, Copy)]
pub struct Stopped {
    /// The signal number, 0 for an abort.
    pub signal: usize,
}

impl std::fmt::Display for Stopped {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.signal == 0 {
            f.write_str("stopped (another run of the sweep failed)")
        } else {
            write!(f, "stopped by signal {}", self.signal)
        }
    }
}

impl std::error::Error for Stopped {}

/// Results of one (σc, seed) run.
#[derive(Clone, Debug, Serialize)]
pub struct RunResult {
    /// Target consolidation stress (Pa).
    pub sigma_c: f64,
    /// Seed.
    pub seed: u64,
    /// Particles.
    pub particles: usize,
    /// Fill height h₀ (m).
    pub fill_height: f64,
    /// Fill porosity η_f (−).
    pub fill_porosity: f64,
    /// Bulk density after fill (kg/m³).
    pub bulk_density: f64,
    /// Mean platen stress over the second half of the servo hold (Pa).
    pub sigma_c_reached: f64,
    /// Strain at the end of consolidation (−).
    pub strain_consolidated: f64,
    /// Porosity at the end of consolidation (−).
    pub porosity_consolidated: f64,
    /// Lateral pressure ratio K₀ = σ_h/σ_v at the end of consolidation (−).
    pub k0: f64,
    /// Strain after unloading (−).
    pub strain_unloaded: f64,
    /// Recovered fraction of the consolidation strain (ε_max − ε_after)/ε_max (−).
    pub recovered_fraction: f64,
    /// Bulk plasticity λ_b = ε_p / ε_max (−).
    pub bulk_plasticity: f64,
    /// Unconfined strength σu (Pa).
    pub sigma_u: f64,
    /// Unconfined strain at the peak (−).
    pub strain_at_peak: f64,
    /// Coordination number at the peak (−).
    pub coordination_at_peak: f64,
    /// Porosity at the peak (−).
    pub porosity_at_peak: f64,
    /// Mean pull-off force magnitude of the contacts at the peak (N).
    pub pull_off_at_peak: f64,
    /// Simulated steps.
    pub steps: u64,
    /// Wall-clock seconds.
    pub wall_seconds: f64,
    /// Every recorded row.
    #[serde(skip)]
    pub rows: Vec<Row>,
}

/// Inserts and settles the fill for `seed`; returns the settled particles (velocities zeroed),
/// the settling time (s) and steps. Settling ends when E_kin falls below the criterion or at
/// `test.max_settle_time` (at most max_settle_time/dt + 200 steps), whichever comes first.
pub fn fill(m: &EptMaterial, seed: u64, stop: &Stop) -> anyhow::Result<(Particles, f64, u64)> {
    stop.check()?;
    let mut rng = Rng::new(seed);
    let radii: Vec<f64> = (0..m.particles.count).map(|_| m.particles.distribution.sample(&mut rng)).collect();
    let g = geometry(m, &radii);
    let rmax = radii.iter().copied().fold(0.0, f64::max);
    let region = Region::Cylinder {
        centre: [0.0, 0.0, 0.0],
        axis: [0.0, 0.0, 1.0],
        radius: g.radius,
        height: g.fill_height,
    };
    let (placed, failed) = place_spheres(&region, &radii, &[], &mut rng, 20_000)?;
    if !failed.is_empty() {
        // bad input (the die cannot hold the fill): exit code 2 at the command line
        return Err(dem_core::BadInput(format!(
            "ept fill: {} of {} particles found no place; lower `test.fill_solid_fraction`",
            failed.len(),
            radii.len()
        ))
        .into());
    }
    let mut p = Particles::default();
    push_spheres(&mut p, &placed, 1, m.particles.density, 0, Vec3::zeros());
    let mut sim = build(m, &g, p, g.fill_height + 2.0 * rmax + 2.0 * g.d_mean)?;
    let ke_ref = m.particles.count as f64 * g.m_mean * m.test.gravity * g.d_mean;
    let t_fall = (2.0 * g.fill_height / m.test.gravity).sqrt();
    let max_steps = (m.test.max_settle_time / sim.dt).ceil() as u64 + 200;
    loop {
        stop.check()?;
        sim.run(200)?;
        let ke = sim.particles.kinetic_energy();
        if sim.time > t_fall && ke < m.test.settle_ke * ke_ref {
            break;
        }
        if sim.time > m.test.max_settle_time || sim.step_count >= max_steps {
            tracing::warn!("ept fill: not settled after {:.3} s (E_kin ratio {:.2e})", sim.time, ke / ke_ref);
            break;
        }
    }
    let mut p = sim.particles.clone();
    for v in p.vel.iter_mut().chain(p.omega.iter_mut()) {
        *v = Vec3::zeros();
    }
    Ok((p, sim.time, sim.step_count))
}

/// Runs stages 2-5 from a settled fill for one σc. Each stage is bounded: consolidation and
/// unloading by 90 % strain at the platen speed, the hold, die removal and relaxation by their
/// durations, unconfined compression by `test.max_unconfined_strain`.
pub fn run_from_fill(
    m: &EptMaterial,
    filled: &Particles,
    sigma_c: f64,
    seed: u64,
    fill_steps: u64,
    snapshot_dir: Option<&Path>,
    stop: &Stop,
) -> anyhow::Result<RunResult> {
    stop.check()?;
    let t_start = Instant::now();
    let g = geometry(m, &filled.radius);
    let t = &m.test;
    let h0 = surface_height(filled);
    let top = (0..filled.len()).map(|k| filled.pos[k].z + filled.radius[k]).fold(0.0, f64::max);
    let mut sim = build(m, &g, filled.clone(), top + 0.05 * g.d_mean)?;
    let dt = sim.dt;
    let mut rec = Recorder {
        rows: Vec::new(),
        g: &g,
        every: t.record_every,
    };
    let fill_porosity = 1.0 - g.v_solid / (g.area * h0);
    let mass: f64 = filled.mass.iter().sum();
    let snap = |sim: &Simulation, name: &str| -> anyhow::Result<()> {
        if let Some(d) = snapshot_dir {
            std::fs::create_dir_all(d).with_context(|| format!("{}: cannot create the snapshot folder", d.display()))?;
            write_atomic(&d.join(format!("{name}_particles.vtu")), &dem_io::vtu::particles_vtu(sim))?;
            write_atomic(&d.join(format!("{name}_walls.vtu")), &dem_io::vtu::walls_vtu(sim))?;
        }
        Ok(())
    };
    snap(&sim, "1_fill")?;
    rec.record(&mut sim, "fill", h0)?;

    // 2. confined consolidation at constant speed, then a servo hold at σc
    let v_c = t.consolidation_strain_rate * h0;
    set_motion(
        &mut platen_mut(&mut sim)?.kin,
        Motion::Velocity {
            velocity: [0.0, 0.0, -v_c],
        },
    );
    let max_steps = ((0.9 * h0 / v_c) / dt) as u64 + 1;
    let mut last: Option<Row> = None;
    let mut k = 0u64;
    loop {
        poll(stop, k)?;
        sim.step()?;
        k += 1;
        let s = platen_stress(&sim, g.area);
        if k.is_multiple_of(rec.every) {
            last = Some(rec.record(&mut sim, "consolidation", h0)?);
        }
        if s >= sigma_c {
            break;
        }
        if k > max_steps {
            bail!("ept: consolidation did not reach σc = {sigma_c} Pa before 90 % strain (stress {s:.1} Pa)");
        }
    }
    // servo gain from the tangent stiffness of the loading curve: dσ/dz ≈ σ / (strain-dependent
    // height change); a closed-loop time constant of 300 steps.
    let cur = rec.record(&mut sim, "consolidation", h0)?;
    let slope = match &last {
        Some(l) if cur.height < l.height => ((cur.sigma_v - l.sigma_v) / (l.height - cur.height)).max(sigma_c / h0),
        _ => 10.0 * sigma_c / h0,
    };
    let tau = 300.0 * dt;
    let servo = ServoConfig {
        direction: [0.0, 0.0, -1.0],
        target_force: None,
        target_stress: Some(sigma_c),
        area: Some(g.area),
        gain: 1.0 / (tau * slope),
        integral_time: Some(3.0 * tau),
        max_velocity: Some(v_c),
        skin_fraction: 0.1,
        start: 0.0,
    };
    {
        let skin = sim.skin;
        let pl = platen_mut(&mut sim)?;
        set_motion(&mut pl.kin, Motion::Servo(servo));
        pl.kin.integral = 0.0;
        pl.kin.prepare(skin, dt);
    }
    let hold_steps = ((t.hold_time / dt) as u64).max(2 * rec.every);
    let mut held = Vec::new();
    for s in 0..hold_steps {
        poll(stop, s)?;
        sim.step()?;
        if s >= hold_steps / 2 {
            held.push(platen_stress(&sim, g.area));
        }
        if (s + 1) % rec.every == 0 {
            rec.record(&mut sim, "hold", h0)?;
        }
    }
    let sigma_c_reached = held.iter().sum::<f64>() / held.len().max(1) as f64;
    let end_c = rec.record(&mut sim, "hold", h0)?;
    snap(&sim, "2_consolidated")?;
    let k0 = if end_c.sigma_v > 0.0 {
        end_c.sigma_h / end_c.sigma_v
    } else {
        f64::NAN
    };

    // 3. unloading
    set_motion(&mut platen_mut(&mut sim)?.kin, Motion::Velocity { velocity: [0.0, 0.0, v_c] });
    let mut k = 0u64;
    loop {
        poll(stop, k)?;
        sim.step()?;
        k += 1;
        if k.is_multiple_of(rec.every) {
            rec.record(&mut sim, "unloading", h0)?;
        }
        if platen_stress(&sim, g.area) <= 0.0 {
            break;
        }
        if k > max_steps {
            bail!("ept: unloading did not release the platen");
        }
    }
    set_motion(&mut platen_mut(&mut sim)?.kin, Motion::Fixed);
    let end_u = rec.record(&mut sim, "unloading", h0)?;
    snap(&sim, "3_unloaded")?;
    let eps_max = end_c.strain;
    let eps_after = end_u.strain;

    // 4. die removal: the die slides down past the pedestal, then becomes inactive. Its rim
    // is first moved (with no particle near it) from the height of the loose fill down to one
    // diameter above the platen, so the slide covers only the sample height.
    let v_die = t.die_speed;
    let h_sample = platen_height(&mut sim)?;
    {
        let die = die_mut(&mut sim)?;
        let rim = die.current_centre().z + die.length;
        let drop = (rim - (h_sample + g.d_mean)).max(0.0);
        die.kin.offset.z -= drop;
    }
    sim.force_rebuild = true;
    let travel = h_sample + 2.5 * g.d_mean;
    set_motion(
        &mut die_mut(&mut sim)?.kin,
        Motion::Velocity {
            velocity: [0.0, 0.0, -v_die],
        },
    );
    let die_steps = ((travel / v_die) / dt) as u64 + 1;
    for s in 0..die_steps {
        poll(stop, s)?;
        sim.step()?;
        if (s + 1) % rec.every == 0 {
            rec.record(&mut sim, "die_removal", h0)?;
        }
    }
    {
        let die = die_mut(&mut sim)?;
        set_motion(&mut die.kin, Motion::Fixed);
        die.kin.active = false;
    }
    sim.force_rebuild = true;
    let relax_steps = ((t.relax_time / dt) as u64).max(1);
    for s in 0..relax_steps {
        poll(stop, s)?;
        sim.step()?;
        if (s + 1) % rec.every == 0 {
            rec.record(&mut sim, "relax", h0)?;
        }
    }
    snap(&sim, "4_unconfined")?;

    // 5. unconfined compression past the peak
    let h_u = platen_height(&mut sim)?;
    let v_u = t.unconfined_strain_rate * h_u;
    set_motion(
        &mut platen_mut(&mut sim)?.kin,
        Motion::Velocity {
            velocity: [0.0, 0.0, -v_u],
        },
    );
    let first_uc = rec.rows.len();
    let mut best = (f64::NEG_INFINITY, 0usize, 0.0f64); // smoothed σ, row index, pull-off
                                                        // strain = rate · t, so max_unconfined_strain is reached after max/(rate dt) steps; the
                                                        // stop is checked at recorded rows only, hence the extra `every`.
    let max_uc_steps = (t.max_unconfined_strain / t.unconfined_strain_rate / dt).ceil() as u64 + 2 * rec.every + 1;
    let mut k = 0u64;
    loop {
        poll(stop, k)?;
        sim.step()?;
        k += 1;
        if k > max_uc_steps {
            bail!(
                "ept: unconfined compression did not reach ε = {} in {max_uc_steps} steps",
                t.max_unconfined_strain
            );
        }
        if !k.is_multiple_of(rec.every) {
            continue;
        }
        let row = rec.record(&mut sim, "unconfined", h_u)?;
        let uc = &rec.rows[first_uc..];
        let w = t.smooth.min(uc.len());
        let smooth = uc[uc.len() - w..].iter().map(|r| r.sigma_v).sum::<f64>() / w as f64;
        if smooth > best.0 {
            let po = sim.contact_pull_off_forces(40);
            let mean_po = if po.is_empty() {
                0.0
            } else {
                -po.iter().sum::<f64>() / po.len() as f64
            };
            best = (smooth, rec.rows.len() - 1 - w / 2, mean_po);
        }
        let peak_strain = rec.rows[best.1].strain;
        if (row.strain > peak_strain + t.post_peak_strain && smooth < 0.9 * best.0) || row.strain > t.max_unconfined_strain {
            break;
        }
    }
    snap(&sim, "5_failed")?;
    let peak = rec.rows[best.1].clone();
    Ok(RunResult {
        sigma_c,
        seed,
        particles: filled.len(),
        fill_height: h0,
        fill_porosity,
        bulk_density: mass / (g.area * h0),
        sigma_c_reached,
        strain_consolidated: eps_max,
        porosity_consolidated: end_c.porosity,
        k0,
        strain_unloaded: eps_after,
        recovered_fraction: (eps_max - eps_after) / eps_max,
        bulk_plasticity: eps_after / eps_max,
        sigma_u: best.0,
        strain_at_peak: peak.strain,
        coordination_at_peak: peak.coordination,
        porosity_at_peak: peak.porosity,
        pull_off_at_peak: best.2,
        steps: sim.step_count + fill_steps,
        wall_seconds: t_start.elapsed().as_secs_f64(),
        rows: rec.rows,
    })
}

/// Polls `stop` every [`POLL_STEPS`] steps of a stage.
fn poll(stop: &Stop, k: u64) -> Result<(), Stopped> {
    if k.is_multiple_of(POLL_STEPS) {
        stop.check()?;
    }
    Ok(())
}
