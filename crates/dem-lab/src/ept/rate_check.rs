//! The rate check of a sweep: the same sweep with every stage speed halved (consolidation and
//! unconfined strain rates, die speed; times and everything else kept), compared point by point.
//! A reading a user calibrates against must not depend on the loading rate: the check reports,
//! per σc, the mean σu over the seeds at both speeds, the relative change, and the largest
//! inertial number of each sweep (`dem ept --rate-check`, into `OUT/half_speed/`).
//!
//! Files: `rate_check.png` (both flow functions), `rate_check.csv` (`sigma_c_pa, sigma_u_pa, sigma_u_half_pa, change, change_se (empty with one seed), sigma_u_std_pa,
//! sigma_u_half_std_pa, seeds, max_inertial, max_inertial_half`; change = σu_half/σu − 1) and
//! `rate_check.json` (the same points, the bound `max_change` = 5 % of ept.md §5 and whether every
//! point and every inertial number stayed within their bounds).

use super::material::{default_rate, EptMaterial};
use super::sweep::Sweep;
use serde::Serialize;
use std::fmt::Write as _;
use std::path::Path;

/// Folder of the half-speed sweep inside the output folder.
pub const HALF_SPEED_DIR: &str = "half_speed";
/// The largest relative change of the mean σu between the two speeds that counts as rate
/// independent (−).
pub const MAX_CHANGE: f64 = 0.05;

/// `m` with every stage speed multiplied by `factor` (> 0): consolidation and unconfined strain
/// rates (or the consolidation's target inertial number, which scales its rate) and the die
/// speed.
pub fn at_speed(m: &mut EptMaterial, factor: f64) {
    let t = &mut m.test;
    match t.consolidation_inertial_number.as_mut() {
        Some(i) => *i *= factor,
        None => t.consolidation_strain_rate = Some(t.consolidation_strain_rate.unwrap_or_else(default_rate) * factor),
    }
    t.unconfined_strain_rate *= factor;
    t.die_speed *= factor;
}

/// One σc of the rate check.
#[derive(Clone, Debug, Serialize)]
pub struct RatePoint {
    /// Consolidation stress (Pa).
    pub sigma_c: f64,
    /// Mean σu over the seeds at the material's speeds (Pa).
    pub sigma_u: f64,
    /// Mean σu over the seeds at half the speeds (Pa).
    pub sigma_u_half: f64,
    /// σu_half / σu − 1 (−).
    pub change: f64,
    /// Standard error of the change from the seeds: the sample s.d. over the seeds of the
    /// per-seed change σu_half(seed)/σu(seed) − 1, over √seeds (−); none with one seed. A
    /// change within about two of these is seed noise, not a rate effect.
    pub change_se: Option<f64>,
    /// Sample standard deviation of σu over the seeds at full speed (Pa).
    pub sigma_u_std: f64,
    /// The same at half speed (Pa).
    pub sigma_u_half_std: f64,
    /// Seeds at this σc.
    pub seeds: usize,
    /// Largest inertial number of the runs at this σc (consolidation, unloading, unconfined; −).
    pub max_inertial: f64,
    /// The same at half speed (−).
    pub max_inertial_half: f64,
}

/// The rate check of a sweep.
#[derive(Clone, Debug, Serialize)]
pub struct RateCheck {
    /// One point per σc found in both sweeps.
    pub points: Vec<RatePoint>,
    /// The bound on |change| (−).
    pub max_change: f64,
    /// The bound on the inertial number (−), `test.max_inertial_number`.
    pub max_inertial_number: f64,
    /// Every |change| ≤ `max_change`.
    pub rate_independent: bool,
    /// Every inertial number of both sweeps ≤ the bound.
    pub quasi_static: bool,
}

fn max_inertial(s: &Sweep, sigma_c: f64) -> f64 {
    s.runs
        .iter()
        .filter(|r| r.sigma_c == sigma_c)
        .map(|r| r.inertial_consolidation.max(r.inertial_unloading).max(r.inertial_unconfined))
        .fold(0.0, f64::max)
}

/// The standard error of the mean per-seed change at `sigma_c` (see [`RatePoint::change_se`]).
fn paired_se(full: &Sweep, half: &Sweep, sigma_c: f64) -> Option<f64> {
    let d: Vec<f64> = full
        .runs
        .iter()
        .filter(|r| r.sigma_c == sigma_c)
        .filter_map(|r| {
            let h = half.runs.iter().find(|x| x.sigma_c == sigma_c && x.seed == r.seed)?;
            Some(h.sigma_u / r.sigma_u - 1.0)
        })
        .collect();
    if d.len() < 2 {
        return None;
    }
    let se = super::sweep::mean_std(&d).1 / (d.len() as f64).sqrt();
    se.is_finite().then_some(se)
}

/// Compares the sweep at full speed with the one at half speed.
pub fn compare(full: &Sweep, half: &Sweep, max_inertial_number: f64) -> RateCheck {
    let points: Vec<RatePoint> = full
        .flow_function
        .iter()
        .filter_map(|f| {
            let h = half.flow_function.iter().find(|h| h.sigma_c == f.sigma_c)?;
            Some(RatePoint {
                sigma_c: f.sigma_c,
                sigma_u: f.sigma_u,
                sigma_u_half: h.sigma_u,
                change: h.sigma_u / f.sigma_u - 1.0,
                change_se: paired_se(full, half, f.sigma_c),
                sigma_u_std: f.sigma_u_std,
                sigma_u_half_std: h.sigma_u_std,
                seeds: f.n.min(h.n),
                max_inertial: max_inertial(full, f.sigma_c),
                max_inertial_half: max_inertial(half, f.sigma_c),
            })
        })
        .collect();
    RateCheck {
        rate_independent: points.iter().all(|p| p.change.abs() <= MAX_CHANGE),
        quasi_static: points
            .iter()
            .all(|p| p.max_inertial <= max_inertial_number && p.max_inertial_half <= max_inertial_number),
        points,
        max_change: MAX_CHANGE,
        max_inertial_number,
    }
}

/// Writes `rate_check.csv`, `rate_check.json` and `rate_check.png` (both flow functions with
/// their seed spread) into `out`.
pub fn write(rc: &RateCheck, full: &Sweep, half: &Sweep, out: &Path) -> anyhow::Result<()> {
    let mut csv = String::from(
        "sigma_c_pa,sigma_u_pa,sigma_u_half_pa,change,change_se,sigma_u_std_pa,sigma_u_half_std_pa,seeds,max_inertial,max_inertial_half\n",
    );
    for p in &rc.points {
        writeln!(
            csv,
            "{},{},{},{},{},{},{},{},{},{}",
            p.sigma_c,
            p.sigma_u,
            p.sigma_u_half,
            p.change,
            p.change_se.map_or(String::new(), |v| v.to_string()),
            p.sigma_u_std,
            p.sigma_u_half_std,
            p.seeds,
            p.max_inertial,
            p.max_inertial_half
        )?;
    }
    dem_io::write_atomic(&out.join("rate_check.csv"), csv.as_bytes())?;
    let json = serde_json::to_string_pretty(rc)?;
    dem_io::write_atomic(&out.join("rate_check.json"), format!("{json}\n").as_bytes())?;
    let sets = [
        ("the material's speeds".to_string(), full.flow_function.as_slice()),
        ("every stage speed halved".to_string(), half.flow_function.as_slice()),
    ];
    super::output::png_atomic(&out.join("rate_check.png"), |p| {
        super::pictures::comparison_png(p, "Rate check: the flow function at full and half speed", &sets)
    })?;
    Ok(())
}
