//! The concrete tests' results, read from what the scenario runner wrote into the test's folder
//! (`series.csv` rows every `sample_every` steps, `events.csv` bond breaks, `summary.json`):
//! the loading curve, UCS, the 10–40 % chord moduli, Poisson's ratio, the platen balance and the
//! broken bonds by mode (bond-model.md §5.5), and the Brazilian σt = 2P/(πDt) (§5.7).

use super::program::Program;
use crate::program_run::{read_columns, read_events, summary, Event};
use anyhow::{bail, Context};
use std::f64::consts::PI;
use std::path::Path;

/// One sample of the compression test.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Sample {
    /// Step.
    pub step: u64,
    /// Time (s).
    pub time: f64,
    /// Axial strain from the platen gap (-), compression positive.
    pub platen_strain: f64,
    /// Axial strain between the two interior gauge layers at 1/4 and 3/4 height (-).
    pub gauge_strain: f64,
    /// Lateral strain of the middle third (-), extension positive.
    pub lateral_strain: f64,
    /// Stress on the top platen (Pa).
    pub stress_top: f64,
    /// Stress on the bottom platen (Pa).
    pub stress_bottom: f64,
    /// Broken bonds: tensile, compressive, shear.
    pub broken: [usize; 3],
}

impl Sample {
    /// Mean of the two platen stresses (Pa).
    pub fn stress(&self) -> f64 {
        0.5 * (self.stress_top + self.stress_bottom)
    }
}

/// Results of the compression test.
#[derive(Clone, Debug, PartialEq)]
pub struct Compression {
    /// Number of particles.
    pub n: usize,
    /// Bonds at creation.
    pub n_bonds: usize,
    /// Bond coordination at creation.
    pub z: f64,
    /// Contact-radius multiplier used.
    pub mu: f64,
    /// Time step (s).
    pub dt: f64,
    /// Specimen height (initial platen gap, m).
    pub h0: f64,
    /// Specimen radius (m).
    pub r0: f64,
    /// The loading curve.
    pub samples: Vec<Sample>,
    /// Index of the peak sample.
    pub i_peak: usize,
    /// Peak stress (Pa).
    pub ucs: f64,
    /// Platen strain at the peak (-).
    pub strain_at_peak: f64,
    /// 10–40 % chord modulus from the gauge strain (Pa).
    pub e_gauge: f64,
    /// 10–40 % chord modulus from the platen strain (Pa).
    pub e_platen: f64,
    /// Poisson ratio from the chord (lateral over gauge strain).
    pub nu: f64,
    /// Largest |top − bottom|/mean platen force between 10 % of the peak and the peak.
    pub balance_max: f64,
    /// Mean of that ratio over the same samples.
    pub balance_mean: f64,
    /// Broken bonds by mode at the peak.
    pub broken_at_peak: [usize; 3],
    /// Broken bonds by mode at the end.
    pub broken_end: [usize; 3],
    /// Lowest stress after the peak relative to the peak.
    pub min_after_peak: f64,
    /// Steps of the loading.
    pub steps: u64,
    /// Wall-clock time of the loading, all sessions of the run together (s).
    pub wall_time: f64,
}

/// Results of the Brazilian test.
#[derive(Clone, Debug, PartialEq)]
pub struct Brazilian {
    /// Number of particles.
    pub n: usize,
    /// Bonds at creation.
    pub n_bonds: usize,
    /// Bond coordination at creation.
    pub z: f64,
    /// Disc diameter (m).
    pub d: f64,
    /// Disc thickness (m).
    pub t: f64,
    /// (platen displacement m, load N, broken bonds) samples.
    pub curve: Vec<(f64, f64, f64)>,
    /// Peak load (N).
    pub p_max: f64,
    /// Tensile splitting strength 2 P/(π D t) (Pa).
    pub sigma_t: f64,
    /// Broken bonds by mode at the end.
    pub broken: [usize; 3],
    /// Fraction of broken bonds within D/6 of the loaded diameter.
    pub central_fraction: f64,
    /// Steps.
    pub steps: u64,
    /// Wall time of the loading, all sessions together (s).
    pub wall_time: f64,
}

fn mode_index(kind: &str) -> Option<usize> {
    match kind {
        "tensile" => Some(0),
        "compressive" => Some(1),
        "shear" => Some(2),
        _ => None,
    }
}

/// Broken bonds by mode at `step` (events up to and including it).
fn broken_at(events: &[Event], step: u64) -> [usize; 3] {
    let mut c = [0; 3];
    for e in events {
        if e.step <= step {
            if let Some(m) = mode_index(&e.kind) {
                c[m] += 1;
            }
        }
    }
    c
}

fn run_facts(dir: &Path) -> anyhow::Result<(u64, f64)> {
    let s = summary(dir).with_context(|| format!("{}: no readable summary.json", dir.display()))?;
    let steps = s["steps"].as_u64().context("summary.json: no `steps`")?;
    let wall = s["wall_time_all_sessions"]
        .as_f64()
        .or_else(|| s["wall_time"].as_f64())
        .unwrap_or(f64::NAN);
    Ok((steps, wall))
}

/// Chord between the first pre-peak samples at 10 % and 40 % of the peak stress: (i10, i40).
fn chord(samples: &[Sample], i_peak: usize) -> (usize, usize) {
    let fc = samples[i_peak].stress();
    let pre = &samples[..=i_peak];
    let at = |f: f64| pre.iter().position(|s| s.stress() >= f * fc).unwrap_or(0);
    (at(0.1), at(0.4))
}

/// The compression results of the finished run of `prog` in `dir`.
pub fn read_compression(prog: &Program, mu: f64, dir: &Path) -> anyhow::Result<Compression> {
    prog.gauges.context("compression program without gauges")?;
    let rows = read_columns(
        dir,
        &[
            "step", "time", "wall0_z", "wall1_z", "wall0_fz", "wall1_fz", "gauge_lo", "gauge_hi", "lateral",
        ],
    )?;
    let events = read_events(dir)?;
    let first = rows.first().with_context(|| format!("{}: series.csv has no rows", dir.display()))?;
    let (h0, gz0, rad0) = (prog.gap0, first[7] - first[6], first[8]);
    let area = PI * prog.r0 * prog.r0;
    let samples: Vec<Sample> = rows
        .iter()
        .filter(|r| r[0] > 0.0)
        .map(|r| Sample {
            step: r[0] as u64,
            time: r[1],
            platen_strain: 1.0 - (r[3] - r[2]) / h0,
            gauge_strain: 1.0 - (r[7] - r[6]) / gz0,
            lateral_strain: (r[8] - rad0) / rad0,
            stress_top: r[5].abs() / area,
            stress_bottom: r[4].abs() / area,
            broken: broken_at(&events, r[0] as u64),
        })
        .collect();
    if samples.is_empty() {
        bail!("{}: the loading wrote no samples", dir.display());
    }
    let mut i_peak = 0;
    for (k, s) in samples.iter().enumerate() {
        if s.stress() > samples[i_peak].stress() {
            i_peak = k;
        }
    }
    let fc = samples[i_peak].stress();
    let (i1, i4) = chord(&samples, i_peak);
    let (a, b) = (samples[i1], samples[i4]);
    let e_gauge = (b.stress() - a.stress()) / (b.gauge_strain - a.gauge_strain);
    let e_platen = (b.stress() - a.stress()) / (b.platen_strain - a.platen_strain);
    let nu = (b.lateral_strain - a.lateral_strain) / (b.gauge_strain - a.gauge_strain);
    let bal: Vec<f64> = samples[i1..=i_peak]
        .iter()
        .map(|s| (s.stress_top - s.stress_bottom).abs() / s.stress().max(1e-30))
        .collect();
    let min_after_peak = samples[i_peak..].iter().map(|s| s.stress()).fold(f64::INFINITY, f64::min) / fc;
    let (steps, wall_time) = run_facts(dir)?;
    Ok(Compression {
        n: prog.n,
        n_bonds: prog.n_bonds,
        z: prog.z,
        mu,
        dt: prog.dt,
        h0,
        r0: prog.r0,
        i_peak,
        ucs: fc,
        strain_at_peak: samples[i_peak].platen_strain,
        e_gauge,
        e_platen,
        nu,
        balance_max: bal.iter().copied().fold(0.0, f64::max),
        balance_mean: bal.iter().sum::<f64>() / bal.len().max(1) as f64,
        broken_at_peak: samples[i_peak].broken,
        broken_end: broken_at(&events, u64::MAX),
        min_after_peak,
        steps,
        wall_time,
        samples,
    })
}

/// The Brazilian results of the finished run of `prog` (a disc of diameter `d`, thickness `t`,
/// centred on the z axis, loaded along x) in `dir`.
pub fn read_brazilian(prog: &Program, d: f64, t: f64, dir: &Path) -> anyhow::Result<Brazilian> {
    let rows = read_columns(dir, &["step", "wall0_x", "wall1_x", "wall0_fx", "wall1_fx"])?;
    let events = read_events(dir)?;
    let curve: Vec<(f64, f64, f64)> = rows
        .iter()
        .filter(|r| r[0] > 0.0)
        .map(|r| {
            let nb: usize = broken_at(&events, r[0] as u64).iter().sum();
            (prog.gap0 - (r[2] - r[1]), 0.5 * (r[3].abs() + r[4].abs()), nb as f64)
        })
        .collect();
    let p_max = curve.iter().map(|c| c.1).fold(0.0, f64::max);
    let broken = broken_at(&events, u64::MAX);
    let n_broken: usize = broken.iter().sum();
    // the loaded diameter is the x axis through the disc centre (y = 0)
    let central = events.iter().filter(|e| e.pos[1].abs() < d / 6.0).count();
    let (steps, wall_time) = run_facts(dir)?;
    Ok(Brazilian {
        n: prog.n,
        n_bonds: prog.n_bonds,
        z: prog.z,
        d,
        t,
        curve,
        p_max,
        sigma_t: 2.0 * p_max / (PI * d * t),
        broken,
        central_fraction: central as f64 / n_broken.max(1) as f64,
        steps,
        wall_time,
    })
}
