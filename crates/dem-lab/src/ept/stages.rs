//! Stages 2-5 of one run for one σc, continuing the settled fill's simulation ([`super`] lists
//! them; the fill is [`super::fill`](mod@super::fill)). Every stage loop has a finite step bound
//! derived from the validated keys and polls a [`Stop`] at least every [`POLL_STEPS`] steps.

use super::fill::Fill;
use super::material::EptMaterial;
use super::reading::{inertial_number, read, Point, ReadingConfig};
use super::tester::{geometry, platen_height, platen_stress, Recorder, Row};
use crate::rig::{halt_wall, hold_servo, move_wall, remove_wall, set_wall_motion};
use anyhow::{bail, Context};
use dem_core::{Simulation, Vec3};
use dem_geometry::Motion;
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

/// Results of one (σc, seed) run. The unconfined readings are those of [`super::reading`].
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
    /// Fill porosity η_f (−), measured on the settled state the run continues.
    pub fill_porosity: f64,
    /// Bulk density after fill (kg/m³).
    pub bulk_density: f64,
    /// Whether the fill met a settle criterion ([`super::fill`](mod@super::fill)).
    pub fill_settled: bool,
    /// E_kin / (N m̄ g d̄) at the end of the fill (−).
    pub fill_ke_ratio: f64,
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
    /// Unconfined strength σu (Pa): the first peak of a brittle curve, else the plateau onset,
    /// else the global maximum of the smoothed curve (`sigma_u_rule` says which;
    /// [`super::reading`]).
    pub sigma_u: f64,
    /// Unconfined strain at the σu reading (−).
    pub strain_at_peak: f64,
    /// Which reading σu is: `first_peak`, `plateau_onset` or `global_max`.
    pub sigma_u_rule: &'static str,
    /// First peak of the smoothed curve (Pa; NaN when it has none).
    pub sigma_u_first_peak: f64,
    /// Strain at the first peak (−; NaN when none).
    pub strain_first_peak: f64,
    /// Stress at the onset of the plateau (Pa; NaN when none was found).
    pub sigma_u_plateau: f64,
    /// Strain at the onset of the plateau (−; NaN when none).
    pub strain_plateau: f64,
    /// Global maximum of the smoothed curve (Pa; the old reading, for comparison).
    pub sigma_u_max: f64,
    /// Strain at the global maximum (−).
    pub strain_max: f64,
    /// σu is not a peak: the curve has no first peak, or only one later on its plateau (σu is
    /// the plateau onset or the global maximum).
    pub no_peak: bool,
    /// The global maximum sits at the strain cap `test.max_unconfined_strain`.
    pub max_at_strain_cap: bool,
    /// Coordination number at the σu reading (−).
    pub coordination_at_peak: f64,
    /// Porosity at the σu reading (−).
    pub porosity_at_peak: f64,
    /// Mean pull-off force magnitude of the contacts at the σu reading (N).
    pub pull_off_at_peak: f64,
    /// Inertial number of confined consolidation at σc (−; [`super::reading`]).
    pub inertial_consolidation: f64,
    /// Inertial number of unloading, at its start (σc) (−).
    pub inertial_unloading: f64,
    /// Inertial number of unconfined compression at the σu reading (−).
    pub inertial_unconfined: f64,
    /// Every inertial number is at most `test.max_inertial_number`.
    pub quasi_static: bool,
    /// Warnings of the run (also logged): an unsettled fill, an inertial number above the
    /// bound, a maximum at the strain cap, σu taken as the global maximum.
    pub warnings: Vec<String>,
    /// Simulated steps.
    pub steps: u64,
    /// Wall-clock seconds.
    pub wall_seconds: f64,
    /// Every recorded row.
    #[serde(skip)]
    pub rows: Vec<Row>,
}

/// The reading settings of a material.
pub(crate) fn reading_config(m: &EptMaterial) -> ReadingConfig {
    let t = &m.test;
    ReadingConfig {
        smooth_strain: t.smooth_strain,
        peak_drop: t.peak_drop,
        peak_drop_strain: t.peak_drop_strain,
        plateau_modulus_fraction: t.plateau_modulus_fraction,
        max_strain: t.max_unconfined_strain,
    }
}

/// Runs stages 2-5 for one σc, continuing a copy of the settled fill's simulation
/// ([`Fill::tester`]: contact history kept). Each stage is bounded: consolidation and
/// unloading by 90 % strain at the platen speed, the hold, die removal and relaxation by their
/// durations, unconfined compression by `test.max_unconfined_strain`.
pub fn run_from_fill(m: &EptMaterial, fill: &Fill, sigma_c: f64, snapshot_dir: Option<&Path>, stop: &Stop) -> anyhow::Result<RunResult> {
    stop.check()?;
    let t_start = Instant::now();
    let filled = fill.particles();
    let g = geometry(m, &filled.radius);
    let t = &m.test;
    let h0 = fill.height;
    let (mut sim, walls) = fill.rig(m)?;
    let dt = sim.dt;
    let mut rec = Recorder {
        rows: Vec::new(),
        g: &g,
        walls,
        every: t.record_every,
    };
    let snap = |sim: &Simulation, name: &str| -> anyhow::Result<()> {
        if let Some(d) = snapshot_dir {
            std::fs::create_dir_all(d).with_context(|| format!("{}: cannot create the snapshot folder", d.display()))?;
            // the checked writers: a non-finite value is refused, never written
            dem_io::vtu::write_particles_vtu(&d.join(format!("{name}_particles.vtu")), sim)?;
            dem_io::vtu::write_walls_vtu(&d.join(format!("{name}_walls.vtu")), sim)?;
        }
        Ok(())
    };
    snap(&sim, "1_fill")?;
    rec.record(&sim, "fill", h0)?;

    // 2. confined consolidation at constant speed, then a servo hold at σc
    let v_c = t.consolidation_strain_rate * h0;
    set_wall_motion(
        &mut sim,
        walls.platen,
        Motion::Velocity {
            velocity: [0.0, 0.0, -v_c],
        },
    )?;
    let max_steps = ((0.9 * h0 / v_c) / dt) as u64 + 1;
    let mut last: Option<Row> = None;
    let mut k = 0u64;
    loop {
        poll(stop, k)?;
        sim.step()?;
        k += 1;
        let s = platen_stress(&sim, &walls, g.area);
        if k.is_multiple_of(rec.every) {
            last = Some(rec.record(&sim, "consolidation", h0)?);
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
    let cur = rec.record(&sim, "consolidation", h0)?;
    let inertial_consolidation = inertial_number(v_c, cur.height, g.d_mean, m.particles.density, sigma_c);
    let slope = match &last {
        Some(l) if cur.height < l.height => ((cur.sigma_v - l.sigma_v) / (l.height - cur.height)).max(sigma_c / h0),
        _ => 10.0 * sigma_c / h0,
    };
    let servo = hold_servo(sigma_c, g.area, slope, dt, v_c);
    set_wall_motion(&mut sim, walls.platen, Motion::Servo(servo))?;
    let hold_steps = ((t.hold_time / dt) as u64).max(2 * rec.every);
    let mut held = Vec::new();
    for s in 0..hold_steps {
        poll(stop, s)?;
        sim.step()?;
        if s >= hold_steps / 2 {
            held.push(platen_stress(&sim, &walls, g.area));
        }
        if (s + 1) % rec.every == 0 {
            rec.record(&sim, "hold", h0)?;
        }
    }
    let sigma_c_reached = held.iter().sum::<f64>() / held.len().max(1) as f64;
    let end_c = rec.record(&sim, "hold", h0)?;
    snap(&sim, "2_consolidated")?;
    let k0 = if end_c.sigma_v > 0.0 {
        end_c.sigma_h / end_c.sigma_v
    } else {
        f64::NAN
    };

    // 3. unloading
    let inertial_unloading = inertial_number(v_c, end_c.height, g.d_mean, m.particles.density, sigma_c);
    set_wall_motion(&mut sim, walls.platen, Motion::Velocity { velocity: [0.0, 0.0, v_c] })?;
    let mut k = 0u64;
    loop {
        poll(stop, k)?;
        sim.step()?;
        k += 1;
        if k.is_multiple_of(rec.every) {
            rec.record(&sim, "unloading", h0)?;
        }
        if platen_stress(&sim, &walls, g.area) <= 0.0 {
            break;
        }
        if k > max_steps {
            bail!("ept: unloading did not release the platen");
        }
    }
    halt_wall(&mut sim, walls.platen)?;
    let end_u = rec.record(&sim, "unloading", h0)?;
    snap(&sim, "3_unloaded")?;
    let eps_max = end_c.strain;
    let eps_after = end_u.strain;

    // 4. die removal: the die slides down past the pedestal, then becomes inactive. Its rim
    // is first moved (with no particle near it) from the height of the loose fill down to one
    // diameter above the platen, so the slide covers only the sample height.
    let v_die = t.die_speed;
    let h_sample = platen_height(&sim, &walls)?;
    let drop = {
        let die = sim.wall(walls.die)?;
        let rim = die.current_centre().z + die.length;
        (rim - (h_sample + g.d_mean)).max(0.0)
    };
    move_wall(&mut sim, walls.die, Vec3::new(0.0, 0.0, -drop))?;
    let travel = h_sample + 2.5 * g.d_mean;
    set_wall_motion(
        &mut sim,
        walls.die,
        Motion::Velocity {
            velocity: [0.0, 0.0, -v_die],
        },
    )?;
    let die_steps = ((travel / v_die) / dt) as u64 + 1;
    for s in 0..die_steps {
        poll(stop, s)?;
        sim.step()?;
        if (s + 1) % rec.every == 0 {
            rec.record(&sim, "die_removal", h0)?;
        }
    }
    remove_wall(&mut sim, walls.die)?;
    let relax_steps = ((t.relax_time / dt) as u64).max(1);
    for s in 0..relax_steps {
        poll(stop, s)?;
        sim.step()?;
        if (s + 1) % rec.every == 0 {
            rec.record(&sim, "relax", h0)?;
        }
    }
    snap(&sim, "4_unconfined")?;

    // 5. unconfined compression: until the first peak is confirmed and passed by
    // `post_peak_strain`, or to the strain cap
    let h_u = platen_height(&sim, &walls)?;
    let v_u = t.unconfined_strain_rate * h_u;
    set_wall_motion(
        &mut sim,
        walls.platen,
        Motion::Velocity {
            velocity: [0.0, 0.0, -v_u],
        },
    )?;
    let cfg = reading_config(m);
    let first_uc = rec.rows.len();
    let (mut strain, mut stress, mut pull_off) = (Vec::new(), Vec::new(), Vec::new());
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
        let row = rec.record(&sim, "unconfined", h_u)?;
        let po = sim.contact_pull_off_forces(40);
        pull_off.push(if po.is_empty() {
            0.0
        } else {
            -po.iter().sum::<f64>() / po.len() as f64
        });
        strain.push(row.strain);
        stress.push(row.sigma_v);
        if row.strain > t.max_unconfined_strain {
            break;
        }
        if let Some(p) = read(&strain, &stress, &cfg).first_peak {
            if row.strain > p.strain + t.post_peak_strain {
                break;
            }
        }
    }
    snap(&sim, "5_failed")?;
    let reading = read(&strain, &stress, &cfg);
    let (su, rule) = reading.sigma_u(&cfg).context("ept: no unconfined record")?;
    let rule = rule.name();
    let at = &rec.rows[first_uc + su.index];
    let inertial_unconfined = inertial_number(v_u, at.height, g.d_mean, m.particles.density, su.stress);
    let gmax = reading.max.unwrap_or(su);
    let nan = |p: Option<Point>| p.map_or((f64::NAN, f64::NAN), |p| (p.stress, p.strain));
    let (fp, fp_e) = nan(reading.first_peak);
    let (pl, pl_e) = nan(reading.plateau);

    let mut warnings = Vec::new();
    if !fill.settled {
        warnings.push(format!(
            "the fill did not settle by test.max_settle_time = {} s (E_kin ratio {:.2e}, mean displacement {:.2e} r̄ per check)",
            t.max_settle_time, fill.ke_ratio, fill.displacement_ratio
        ));
    }
    let bound = t.max_inertial_number;
    for (stage, i, key, rate) in [
        (
            "confined consolidation",
            inertial_consolidation,
            "consolidation_strain_rate",
            t.consolidation_strain_rate,
        ),
        (
            "unloading",
            inertial_unloading,
            "consolidation_strain_rate",
            t.consolidation_strain_rate,
        ),
        (
            "unconfined compression",
            inertial_unconfined,
            "unconfined_strain_rate",
            t.unconfined_strain_rate,
        ),
    ] {
        if i.is_nan() || i > bound {
            warnings.push(format!(
                "{stage} is not quasi-static: inertial number {i:.3e} > test.max_inertial_number = {bound:e} \
                 (test.{key} ≤ {:.3e} 1/s would keep it below)",
                rate * bound / i
            ));
        }
    }
    if reading.max_at_strain_cap {
        warnings.push(format!(
            "the maximum of the smoothed unconfined stress ({:.1} Pa at ε = {:.4}) sits at the strain cap test.max_unconfined_strain = {}",
            gmax.stress, gmax.strain, t.max_unconfined_strain
        ));
    }
    if rule == "global_max" {
        warnings.push("the unconfined curve has neither a peak nor a plateau: σu is its global maximum".into());
    }
    for w in &warnings {
        tracing::warn!("ept σc = {sigma_c} Pa, seed {}: {w}", fill.seed);
    }
    let quasi_static = [inertial_consolidation, inertial_unloading, inertial_unconfined]
        .iter()
        .all(|i| *i <= bound);
    Ok(RunResult {
        sigma_c,
        seed: fill.seed,
        particles: filled.len(),
        fill_height: h0,
        fill_porosity: fill.porosity,
        bulk_density: fill.bulk_density,
        fill_settled: fill.settled,
        fill_ke_ratio: fill.ke_ratio,
        sigma_c_reached,
        strain_consolidated: eps_max,
        porosity_consolidated: end_c.porosity,
        k0,
        strain_unloaded: eps_after,
        recovered_fraction: (eps_max - eps_after) / eps_max,
        bulk_plasticity: eps_after / eps_max,
        sigma_u: su.stress,
        strain_at_peak: su.strain,
        sigma_u_rule: rule,
        sigma_u_first_peak: fp,
        strain_first_peak: fp_e,
        sigma_u_plateau: pl,
        strain_plateau: pl_e,
        sigma_u_max: gmax.stress,
        strain_max: gmax.strain,
        no_peak: rule != "first_peak",
        max_at_strain_cap: reading.max_at_strain_cap,
        coordination_at_peak: at.coordination,
        porosity_at_peak: at.porosity,
        pull_off_at_peak: pull_off[su.index],
        inertial_consolidation,
        inertial_unloading,
        inertial_unconfined,
        quasi_static,
        warnings,
        steps: sim.step_count,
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
