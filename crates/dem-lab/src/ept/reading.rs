//! Reading the unconfined strength σu off the unconfined stress–strain curve (ept.md §5.4), and
//! the quasi-static check of a stage (its inertial number).
//!
//! ## The smoothed curve
//!
//! The platen stress σ_v = F/A of every unconfined record is averaged over a **strain window**
//! of width w = `test.smooth_strain` (−, default 0.005) centred on the record: s(ε_i) is the
//! mean of σ_v over the records with |ε_j − ε_i| ≤ w/2. The smoothing is thus independent of
//! the output rate (`test.record_every`) and of the platen speed. A record is *complete* when
//! its window lies inside the recorded curve (ε_i − w/2 ≥ ε_first and ε_i + w/2 ≤ ε_last);
//! only complete records take part in the readings, so a reading taken while the test runs
//! is the reading of the finished curve.
//!
//! ## The readings
//!
//! - **First peak** σ_peak: the first running maximum M of s that stays the maximum of s for
//!   `test.peak_drop_strain` of strain after it and within that strain is followed by a drop
//!   of s to (1 − `test.peak_drop`) · M or below (defaults: 5 % within 2 % strain). A dip after
//!   which the curve rises above M again within that strain is not a peak.
//! - **Plateau onset** σ_plateau: the initial loading modulus E₀ is the secant modulus of s from
//!   the first complete record to the first complete record where s reaches half of its
//!   maximum; the onset is the first complete record after that where the tangent modulus
//!   E_t = ds/dε (the slope of s across the window, (s(ε_i + w/2) − s(ε_i − w/2))/w, with
//!   the nearest records) falls below `test.plateau_modulus_fraction` · E₀ (default 5 %). It is
//!   the yield point of a ductile curve, which rises to a plateau and never drops.
//! - **Global maximum** σ_max: the largest s (the old reading, kept for comparison). When it sits
//!   at the strain cap (within one window of the last record, the test having run to
//!   `test.max_unconfined_strain`) the curve was still rising or noisy at the end: the run is
//!   flagged `max_at_strain_cap` and a warning is given.
//!
//! **σu** (the flow-function value, [`Reading::sigma_u`]) is the strength at which the sample
//! stops carrying more load:
//!
//! - σ_peak when the curve has a first peak at most `test.peak_drop_strain` after the plateau
//!   onset (or no onset was found): a brittle failure, the peak a tester reads;
//! - else σ_plateau, and the run is flagged `no_peak`: a ductile curve that rises to a plateau.
//!   A first peak later on the plateau is reported, but not used: in a sample of ~10³
//!   particles the plateau fluctuates by 5–15 %, and the running maximum of those
//!   fluctuations (the old reading) grows with the strain run, not with the strength (on the
//!   shipped example it picked 973 Pa at 10.8 % strain on a 721 Pa plateau);
//! - σ_max when neither exists (a curve still stiffening at the end; `global_max`).
//!
//! Each reading comes with its strain.
//!
//! ## Inertial number
//!
//! I = γ̇ d̄ √(ρ_p / p) of a platen-driven stage, with γ̇ = v/h the platen's true strain rate
//! (1/s: platen speed v (m/s) over the current sample height h (m)), d̄ the mean particle
//! diameter (m), ρ_p the particle density (kg/m³) and p the stress at which the stage's reading
//! is taken (Pa): σc for confined consolidation (at the end of loading) and for unloading (at
//! its start), σu for unconfined compression (at the σu reading). The stress of a record is not
//! used as p: it is zero at the start of unconfined compression and at the end of unloading,
//! where I diverges and no reading is taken. A stage is quasi-static when I ≤
//! `test.max_inertial_number` (default 10⁻³, the EPT practice of ept.md §5.1); above it the run
//! gets a warning.

use serde::Serialize;

/// Settings of the unconfined reading (from the `test` table of the material file).
#[derive(Clone, Copy, Debug)]
pub struct ReadingConfig {
    /// Width of the smoothing window (axial strain, −).
    pub smooth_strain: f64,
    /// Fractional drop that makes a running maximum a peak (−).
    pub peak_drop: f64,
    /// Largest strain between the peak and the drop (−).
    pub peak_drop_strain: f64,
    /// Fraction of the initial loading modulus below which the plateau starts (−).
    pub plateau_modulus_fraction: f64,
    /// The strain cap of the unconfined stage (−).
    pub max_strain: f64,
}

/// One reading of the unconfined curve: the smoothed stress (Pa), the strain (−) and the index
/// of its record in the unconfined records.
#[derive(Clone, Copy, Debug, Serialize, PartialEq)]
pub struct Point {
    /// Smoothed stress (Pa).
    pub stress: f64,
    /// Axial strain (−).
    pub strain: f64,
    /// Index of the record among the unconfined records.
    #[serde(skip)]
    pub index: usize,
}

/// The readings of one unconfined curve (see the module doc).
#[derive(Clone, Debug, Default)]
pub struct Reading {
    /// First peak, if the curve has one.
    pub first_peak: Option<Point>,
    /// Plateau onset, if found.
    pub plateau: Option<Point>,
    /// Global maximum of the smoothed curve (None for an empty curve).
    pub max: Option<Point>,
    /// The global maximum sits at the strain cap.
    pub max_at_strain_cap: bool,
}

/// Which reading σu is (see the module doc).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Rule {
    /// The first peak (a peak at most `peak_drop_strain` after the plateau onset, or with no
    /// plateau onset found).
    FirstPeak,
    /// The plateau onset (no peak, or only a later one: a fluctuation of the plateau).
    PlateauOnset,
    /// The global maximum (neither a peak nor a plateau).
    GlobalMax,
}

impl Rule {
    /// The rule's name in the run result: `first_peak`, `plateau_onset`, `global_max`.
    pub fn name(self) -> &'static str {
        match self {
            Rule::FirstPeak => "first_peak",
            Rule::PlateauOnset => "plateau_onset",
            Rule::GlobalMax => "global_max",
        }
    }
}

impl Reading {
    /// σu and its rule (see the module doc); `None` for an empty curve.
    pub fn sigma_u(&self, c: &ReadingConfig) -> Option<(Point, Rule)> {
        match (self.first_peak, self.plateau) {
            (Some(p), Some(o)) if p.strain <= o.strain + c.peak_drop_strain => Some((p, Rule::FirstPeak)),
            (Some(p), None) => Some((p, Rule::FirstPeak)),
            (_, Some(o)) => Some((o, Rule::PlateauOnset)),
            (None, None) => self.max.map(|m| (m, Rule::GlobalMax)),
        }
    }
}

/// The centred strain-window average of `stress` over `strain` (both per record), and for each
/// record the first and last index of its window.
pub fn smooth(strain: &[f64], stress: &[f64], width: f64) -> (Vec<f64>, Vec<(usize, usize)>) {
    let n = strain.len().min(stress.len());
    let (mut a, mut b, mut sum) = (0usize, 0usize, 0.0f64);
    let mut out = Vec::with_capacity(n);
    let mut win = Vec::with_capacity(n);
    for i in 0..n {
        while b < n && strain[b] <= strain[i] + 0.5 * width {
            sum += stress[b];
            b += 1;
        }
        while a < i && strain[a] < strain[i] - 0.5 * width {
            sum -= stress[a];
            a += 1;
        }
        // re-sum from scratch now and then: the running sum must not drift
        if i % 256 == 0 {
            sum = stress[a..b].iter().sum();
        }
        out.push(sum / (b - a) as f64);
        win.push((a, b - 1));
    }
    (out, win)
}

/// Reads the unconfined curve (`strain`, `stress` per record, in order; strain rising).
pub fn read(strain: &[f64], stress: &[f64], c: &ReadingConfig) -> Reading {
    let n = strain.len().min(stress.len());
    if n == 0 {
        return Reading::default();
    }
    let w = c.smooth_strain;
    let (s, win) = smooth(strain, stress, w);
    let (e0, e1) = (strain[0], strain[n - 1]);
    let complete: Vec<usize> = (0..n).filter(|&i| strain[i] - 0.5 * w >= e0 && strain[i] + 0.5 * w <= e1).collect();
    let pt = |i: usize| Point {
        stress: s[i],
        strain: strain[i],
        index: i,
    };
    // global maximum (over every record, so that a curve shorter than a window has one)
    let imax = (0..n).fold(0, |b, i| if s[i] > s[b] { i } else { b });
    let max = Some(pt(imax));
    let max_at_strain_cap = e1 >= c.max_strain && strain[imax] >= e1 - w;
    // first peak: a running maximum that stays the maximum for `peak_drop_strain` and is
    // followed by a drop within it
    let last_complete = complete.last().map_or(f64::NEG_INFINITY, |&i| strain[i]);
    let mut first_peak = None;
    let mut best: Option<usize> = None;
    let mut rejected = false;
    for (cj, &j) in complete.iter().enumerate() {
        match best {
            Some(b) if s[j] <= s[b] => {
                if rejected || strain[j] - strain[b] > c.peak_drop_strain || s[j] > (1.0 - c.peak_drop) * s[b] || s[b] <= 0.0 {
                    continue;
                }
                if last_complete < strain[b] + c.peak_drop_strain {
                    break; // not decided yet: the curve must go on for `peak_drop_strain`
                }
                let stays = complete[cj..]
                    .iter()
                    .take_while(|&&k| strain[k] <= strain[b] + c.peak_drop_strain)
                    .all(|&k| s[k] <= s[b]);
                if stays {
                    first_peak = Some(pt(b));
                    break;
                }
                rejected = true; // a dip: the curve rises above it again
            }
            _ => {
                best = Some(j);
                rejected = false;
            }
        }
    }
    // plateau onset
    let mut plateau = None;
    if let (Some(&i0), Some(cmax)) = (
        complete.first(),
        complete.iter().copied().reduce(|b, i| if s[i] > s[b] { i } else { b }),
    ) {
        let half = s[i0] + 0.5 * (s[cmax] - s[i0]);
        if let Some(&ih) = complete.iter().find(|&&i| s[i] >= half) {
            let de = strain[ih] - strain[i0];
            if de > 0.0 && s[ih] > s[i0] {
                let modulus0 = (s[ih] - s[i0]) / de;
                for &i in complete.iter().filter(|&&i| i > ih) {
                    let (a, b) = win[i];
                    let tangent = (s[b] - s[a]) / (strain[b] - strain[a]).max(f64::MIN_POSITIVE);
                    if tangent < c.plateau_modulus_fraction * modulus0 {
                        plateau = Some(pt(i));
                        break;
                    }
                }
            }
        }
    }
    Reading {
        first_peak,
        plateau,
        max,
        max_at_strain_cap,
    }
}

/// The inertial number I = γ̇ d̄ √(ρ_p/p) (−) of a platen at `speed` (m/s) on a sample of
/// height `height` (m), mean diameter `d_mean` (m), particle density `density` (kg/m³), at the
/// stress `p` (Pa); infinite for p ≤ 0.
pub fn inertial_number(speed: f64, height: f64, d_mean: f64, density: f64, p: f64) -> f64 {
    if p <= 0.0 || height <= 0.0 {
        return f64::INFINITY;
    }
    speed.abs() / height * d_mean * (density / p).sqrt()
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    fn cfg() -> ReadingConfig {
        ReadingConfig {
            smooth_strain: 0.005,
            peak_drop: 0.05,
            peak_drop_strain: 0.02,
            plateau_modulus_fraction: 0.05,
            max_strain: 0.15,
        }
    }

    fn curve(f: impl Fn(f64) -> f64, end: f64) -> (Vec<f64>, Vec<f64>) {
        let e: Vec<f64> = (0..=(end / 1e-4) as usize).map(|i| i as f64 * 1e-4).collect();
        let s = e.iter().map(|&x| f(x)).collect();
        (e, s)
    }

    /// A tiny deterministic noise in [−1, 1].
    fn noise(x: f64) -> f64 {
        ((x * 1.0e5).sin() * 43758.5453).fract()
    }

    #[test]
    fn a_brittle_curve_reads_its_first_peak_not_a_later_higher_one() {
        // rises to 1000 Pa at 3 %, drops 20 %, then climbs past 1300 Pa to the cap
        let f = |x: f64| {
            if x < 0.03 {
                1000.0 * x / 0.03
            } else if x < 0.05 {
                1000.0 - 200.0 * (x - 0.03) / 0.02
            } else {
                800.0 + 500.0 * (x - 0.05) / 0.07
            }
        };
        // the test runs just past the 15 % cap, as the unconfined stage does
        let (e, s) = curve(f, 0.1505);
        let r = read(&e, &s, &cfg());
        let p = r.first_peak.unwrap();
        assert!((p.strain - 0.03).abs() < 0.003 && (p.stress - 1000.0).abs() < 20.0, "{p:?}");
        assert_eq!(r.sigma_u(&cfg()), Some((p, Rule::FirstPeak)));
        let m = r.max.unwrap();
        assert!(m.stress > 1250.0 && m.strain > 0.11, "{m:?}");
        assert!(r.max_at_strain_cap, "the late rise reaches the cap");
    }

    #[test]
    fn a_noisy_plateau_reads_its_onset_and_flags_a_late_maximum() {
        // stiff rise to 700 Pa at 2 %, then a plateau with ±8 % noise and a slight late rise
        let f = |x: f64| {
            let base = if x < 0.02 { 700.0 * x / 0.02 } else { 700.0 + 400.0 * (x - 0.02) };
            base * (1.0 + 0.08 * noise(x))
        };
        let (e, s) = curve(f, 0.1505);
        let r = read(&e, &s, &cfg());
        assert!(r.first_peak.is_none(), "{:?}", r.first_peak);
        let p = r.plateau.unwrap();
        assert!(p.strain > 0.015 && p.strain < 0.03, "{p:?}");
        assert!((p.stress - 700.0).abs() < 50.0, "{p:?}");
        assert_eq!(r.sigma_u(&cfg()), Some((p, Rule::PlateauOnset)));
        assert!(r.max.unwrap().stress > 730.0 && r.max_at_strain_cap);
    }

    #[test]
    fn the_smoothing_is_a_strain_window_independent_of_the_record_rate() {
        let f = |x: f64| 1000.0 * (1.0 - (-x / 0.01).exp()) + 100.0 * (x * 3000.0).sin();
        let coarse = curve(f, 0.1);
        let e: Vec<f64> = (0..=(0.1 / 2.5e-5) as usize).map(|i| i as f64 * 2.5e-5).collect();
        let s: Vec<f64> = e.iter().map(|&x| f(x)).collect();
        let (a, _) = smooth(&coarse.0, &coarse.1, 0.004);
        let (b, _) = smooth(&e, &s, 0.004);
        for (i, x) in coarse.0.iter().enumerate().skip(50).step_by(97) {
            let j = (x / 2.5e-5).round() as usize;
            assert!((a[i] - b[j]).abs() < 10.0, "at ε = {x}: {} against {}", a[i], b[j]);
        }
    }

    #[test]
    fn inertial_number_of_the_example() {
        // 1 s⁻¹, d = 1 mm, ρ = 2500 kg/m³, p = 721 Pa: I ≈ 1.86e-3
        let i = inertial_number(1e-2, 1e-2, 1e-3, 2500.0, 721.0);
        assert!((i - 1.862e-3).abs() < 1e-5, "{i}");
        assert!(inertial_number(1.0, 1.0, 1.0, 1.0, 0.0).is_infinite());
    }
}
