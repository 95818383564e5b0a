//! The checks of a material file that need its radii and its time step, made before any work
//! starts: the radii of every seed are sampled (as the fill will sample them, without
//! allocating them), and a trial tester is built around one particle of the smallest radius,
//! which has the same stability limit as the full fill. Refused, naming the key:
//!
//! - a time step above the stability limit, or none derivable (`test.dt`); a skin above two
//!   mean diameters (`test.skin`); a law the tester cannot build (`law`, `platen_law`,
//!   `die_law`);
//! - a die narrower than two of the largest particle diameters (`test.die_diameter`);
//! - a stage whose step bound is above [`MAX_STAGE_STEPS`] (`test.max_settle_time`,
//!   `test.hold_time`, `test.relax_time`, the strain rates, `test.die_speed`,
//!   `test.max_unconfined_strain`): a run that would take days is refused up front;
//! - a platen, die or free fall moving more than [`MAX_STEP_TRAVEL`] of the smallest particle
//!   diameter per step (the strain rates, `test.die_speed`, `test.gravity`).

use super::locate::{at_key, KeyError};
use super::material::EptMaterial;
use super::tester::{build_with, geometry_of, Clumps};
use dem_core::{Particles, Vec3};
use dem_geometry::insertion::{push_spheres, Rng, Sphere};
use std::f64::consts::PI;

/// Largest step bound of one stage of a run.
pub const MAX_STAGE_STEPS: f64 = 1e9;

/// Largest travel of a wall (or a falling particle) in one step, as a fraction of the smallest
/// particle diameter.
pub const MAX_STEP_TRAVEL: f64 = 0.05;

/// What the plan found: the time step (s; the smallest over the seeds when derived), the
/// smallest and largest radius (m), the mean diameter (m) and the loose fill height (m, the
/// largest over the seeds).
#[derive(Debug, Clone, Copy)]
pub struct Plan {
    /// Time step (s).
    pub dt: f64,
    /// Smallest particle radius of any seed (m).
    pub r_min: f64,
    /// Largest particle radius of any seed (m).
    pub r_max: f64,
    /// Mean particle diameter (m).
    pub d_mean: f64,
    /// Height of the loose fill before settling (m), the largest over the seeds.
    pub fill_height: f64,
}

/// Plans the test of a checked material (see the module doc).
pub(crate) fn plan(m: &EptMaterial) -> Result<Plan, KeyError> {
    let t = &m.test;
    let n = m.particles.count;
    if let Some(c) = Clumps::of(m)? {
        return plan_clumps(m, &c);
    }
    let (mut r_min, mut r_max, mut sum_d, mut h_fill) = (f64::INFINITY, 0.0f64, 0.0, 0.0f64);
    let mut tallest = (0.0, 0.0);
    for &seed in &t.seeds {
        let mut rng = Rng::new(seed);
        let (mut sum_r, mut v) = (0.0, 0.0);
        for _ in 0..n {
            let r = m.particles.distribution.sample(&mut rng);
            r_min = r_min.min(r);
            r_max = r_max.max(r);
            sum_r += r;
            v += 4.0 / 3.0 * PI * r * r * r;
        }
        let g = geometry_of(m, n, sum_r, v);
        sum_d += g.d_mean;
        if g.fill_height >= h_fill {
            h_fill = g.fill_height;
            tallest = (sum_r, v);
        }
    }
    let d_mean = sum_d / t.seeds.len() as f64;
    if !(r_min > 0.0 && r_max.is_finite()) {
        return Err(KeyError::new(
            at_key(&["particles", "distribution"]),
            format!("particles.distribution gives radii from {r_min:e} to {r_max:e} m; allowed: finite radii > 0"),
        ));
    }
    if t.die_diameter < 4.0 * r_max {
        return Err(KeyError::new(
            at_key(&["test", "die_diameter"]),
            format!(
                "`test.die_diameter` = {} m; allowed: ≥ {:.4e} m, two of the largest particle diameters",
                t.die_diameter,
                4.0 * r_max
            ),
        ));
    }
    if let Some(s) = t.skin {
        if s > 2.0 * d_mean {
            return Err(KeyError::new(
                at_key(&["test", "skin"]),
                format!(
                    "`test.skin` = {s} m; allowed: 0 ≤ skin ≤ {:.4e} m (two mean particle diameters)",
                    2.0 * d_mean
                ),
            ));
        }
    }
    let dt = trial_dt(m, n, tallest, r_min, r_max)?;
    let plan = Plan {
        dt,
        r_min,
        r_max,
        d_mean,
        fill_height: h_fill,
    };
    check_stages(m, plan)
}

/// The plan of a clump material: the radii are the distribution's bounds (the clumps are
/// drawn by the scenario's insertion at run time), `r_min` the smallest member, `r_max` the
/// largest bounding radius (max reach), the fill height from the bounding spheres
/// ([`Clumps::geometry`]), and the time step that of a trial tester around one clump of the
/// smallest size: `Simulation::stability_limit` with the member radius and the contact
/// lower-bound mass m_lb (clumps.md §6).
fn plan_clumps(m: &EptMaterial, c: &Clumps) -> Result<Plan, KeyError> {
    let t = &m.test;
    let d = &m.particles.distribution;
    let (s_min, s_max) = (d.min_radius(), d.max_radius());
    let r_min = s_min * c.kind.min_radius;
    let r_max = s_max * c.kind.reach;
    if !(r_min > 0.0 && r_max.is_finite()) {
        return Err(KeyError::new(
            at_key(&["particles", "distribution"]),
            format!("particles.distribution gives member radii from {s_min:e} to {s_max:e} m; allowed: finite radii > 0"),
        ));
    }
    let g = c.geometry(m, m.particles.count);
    if t.die_diameter < 4.0 * r_max {
        return Err(KeyError::new(
            at_key(&["test", "die_diameter"]),
            format!(
                "`test.die_diameter` = {} m; allowed: ≥ {:.4e} m, two of the largest particle diameters (a clump's \
                 bounding diameter, twice its max reach)",
                t.die_diameter,
                4.0 * r_max
            ),
        ));
    }
    if let Some(s) = t.skin {
        if s > 2.0 * g.d_mean {
            return Err(KeyError::new(
                at_key(&["test", "skin"]),
                format!(
                    "`test.skin` = {s} m; allowed: 0 ≤ skin ≤ {:.4e} m (two mean member diameters)",
                    2.0 * g.d_mean
                ),
            ));
        }
    }
    let small = c
        .template(m, s_min)
        .map_err(|e| KeyError::new(at_key(&["particles", "shape"]), format!("particles.shape: {e:#}")))?;
    let centre = Vec3::new(0.0, 0.0, 0.5 * g.fill_height.max(2.0 * r_max));
    let sim = build_with(
        m,
        &g,
        Particles::default(),
        g.fill_height + 2.0 * r_max + 2.0 * g.d_mean,
        Some((&small, centre)),
    )
    .map_err(|e| build_error(m, &e))?;
    let plan = Plan {
        dt: sim.dt,
        r_min,
        r_max,
        d_mean: g.d_mean,
        fill_height: g.fill_height,
    };
    check_stages(m, plan)
}

/// The step bounds of the stages and the travel per step of the walls and of a free fall.
fn check_stages(m: &EptMaterial, plan: Plan) -> Result<Plan, KeyError> {
    let t = &m.test;
    let Plan {
        dt,
        r_min,
        d_mean,
        fill_height: h_fill,
        ..
    } = plan;
    let d_min = 2.0 * r_min;
    // the consolidation's slowest and fastest platen (strain rates per σc), and the key that sets them
    let rho = m.particles.density;
    let rates = t.consolidation_stresses.iter().map(|&sc| t.consolidation_rate(sc, rho, d_mean));
    let c_slow = rates.clone().fold(f64::INFINITY, f64::min);
    let c_fast = rates.fold(0.0, f64::max);
    let (c_key, c_unit, c_value) = match t.consolidation_inertial_number {
        Some(i) => ("consolidation_inertial_number", "", i),
        None => ("consolidation_strain_rate", "1/s", c_slow),
    };
    // step bounds of the stages (as in stages.rs)
    let bounds = [
        ("max_settle_time", t.max_settle_time / dt, "s", t.max_settle_time),
        (c_key, 0.9 / (c_slow * dt), c_unit, c_value),
        ("hold_time", t.hold_time / dt, "s", t.hold_time),
        ("die_speed", (h_fill + 2.5 * d_mean) / (t.die_speed * dt), "m/s", t.die_speed),
        ("relax_time", t.relax_time / dt, "s", t.relax_time),
        (
            "unconfined_strain_rate",
            t.max_unconfined_strain / (t.unconfined_strain_rate * dt),
            "1/s",
            t.unconfined_strain_rate,
        ),
    ];
    for (key, steps, unit, v) in bounds {
        let sp = if unit.is_empty() { "" } else { " " };
        if steps.is_nan() || steps > MAX_STAGE_STEPS {
            return Err(KeyError::new(
                at_key(&["test", key]),
                format!(
                    "`test.{key}` = {v}{sp}{unit} makes its stage up to {steps:.3e} steps of dt = {dt:.4e} s; \
                     allowed: at most {MAX_STAGE_STEPS:.0e} steps per stage"
                ),
            ));
        }
    }
    // travel per step: platen (strain rate × loose height), die, free fall
    let travel = MAX_STEP_TRAVEL * d_min;
    let speeds = [
        (c_key, c_fast * h_fill, c_value, c_unit),
        (
            "unconfined_strain_rate",
            t.unconfined_strain_rate * h_fill,
            t.unconfined_strain_rate,
            "1/s",
        ),
        ("die_speed", t.die_speed, t.die_speed, "m/s"),
    ];
    for (key, speed, v, unit) in speeds {
        let sp = if unit.is_empty() { "" } else { " " };
        if speed * dt > travel {
            return Err(KeyError::new(
                at_key(&["test", key]),
                format!(
                    "`test.{key}` = {v}{sp}{unit} moves the wall {:.3e} m per step of {dt:.4e} s; allowed: ≤ {:.4e}{sp}{unit} \
                     (at most {} % of the smallest particle diameter per step)",
                    speed * dt,
                    v * travel / (speed * dt),
                    100.0 * MAX_STEP_TRAVEL
                ),
            ));
        }
    }
    let fall = (2.0 * t.gravity * h_fill).sqrt();
    if fall * dt > travel {
        return Err(KeyError::new(
            at_key(&["test", "gravity"]),
            format!(
                "`test.gravity` = {} m/s² drops the fill at {fall:.3e} m/s, {:.3e} m per step of {dt:.4e} s; \
                 allowed: ≤ {:.4e} m/s² (at most {} % of the smallest particle diameter per step)",
                t.gravity,
                fall * dt,
                (travel / dt).powi(2) / (2.0 * h_fill),
                100.0 * MAX_STEP_TRAVEL
            ),
        ));
    }
    Ok(plan)
}

/// Builds the tester around one particle of radius `r_min` (the stability limit depends on the
/// smallest radius and mass only) and returns its time step; build errors name their key.
fn trial_dt(m: &EptMaterial, n: usize, (sum_r, v_solid): (f64, f64), r_min: f64, r_max: f64) -> Result<f64, KeyError> {
    let g = geometry_of(m, n, sum_r, v_solid);
    let mut p = Particles::default();
    let centre = Vec3::new(0.0, 0.0, 0.5 * g.fill_height.max(2.0 * r_max));
    push_spheres(
        &mut p,
        &[Sphere {
            pos: centre,
            radius: r_min,
        }],
        1,
        m.particles.density,
        0,
        Vec3::zeros(),
    );
    let sim = build_with(m, &g, p, g.fill_height + 2.0 * r_max + 2.0 * g.d_mean, None).map_err(|e| build_error(m, &e))?;
    Ok(sim.dt)
}

fn build_error(m: &EptMaterial, e: &anyhow::Error) -> KeyError {
    let msg = format!("{e:#}");
    let key: &[&str] = if msg.contains("dt") {
        &["test", "dt"]
    } else if msg.contains("skin") {
        &["test", "skin"]
    } else if msg.contains("`powder`-`platen`") && m.platen_law.is_some() {
        &["platen_law"]
    } else if msg.contains("`powder`-`die`") && m.die_law.is_some() {
        &["die_law"]
    } else if msg.contains("interaction") {
        &["law"]
    } else if msg.contains("material") {
        &["walls"]
    } else {
        &[]
    };
    let what = if key.is_empty() {
        String::new()
    } else {
        format!("`{}`: ", key.join("."))
    };
    let hint = if key == ["test", "dt"] && m.test.dt.is_some() {
        "; lower `test.dt`, or leave it out for 0.2 of the stability limit"
    } else {
        ""
    };
    KeyError::new(at_key(key), format!("{what}ept: the tester cannot be built: {msg}{hint}"))
}
