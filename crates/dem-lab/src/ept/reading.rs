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
//! - **Plateau onset** ε_o: the tangent modulus E_t(ε_i) = ds/dε is the slope of s across the
//!   window, (s(ε_i + w/2) − s(ε_i − w/2))/w with the nearest records; E_max is the steepest
//!   E_t met so far (the initial loading modulus). The onset is the first complete record at
//!   least w/2 past the steepest one where E_t < `test.plateau_modulus_fraction` · E_max
//!   (default 5 %) and s is at least half its running maximum (so that a dip of the toe, where
//!   the platen first touches, is not an onset). It depends only on the curve up to ε_i + w/2,
//!   so the onset found while the test runs is the onset of the finished curve.
//! - **Plateau stress** σ_plateau: the mean of s over the complete records in [ε_o, ε_o +
//!   `test.plateau_strain`] (default 0.04): the level of a ductile curve that rises to a plateau
//!   and never drops. One smoothed point of a plateau of ~10³ particles fluctuates by 5–15 %
//!   (stress chains build and buckle); the mean over a strain band of several such fluctuations
//!   does not, and it is the reading that changes least when the test is run at half speed (on
//!   the shipped example, the standard deviation of the per-seed change fell from 13 % for the
//!   first-peak-or-onset-point rule to 7.3 %).
//! - **Softening**: the first peak is a brittle failure when it lies at most
//!   `test.peak_drop_strain` past the onset and the mean of s over [ε_peak, ε_peak +
//!   `test.plateau_strain`] is at most (1 − `test.softening_drop`) · σ_peak (default 15 %): the
//!   sample loses strength after it, not only a stress chain.
//! - **Global maximum** σ_max: the largest s (the old reading, kept for comparison). When it sits
//!   at the strain cap (within one window of the last record, the test having run to
//!   `test.max_unconfined_strain`) the curve was still rising or noisy at the end: the run is
//!   flagged `max_at_strain_cap` and a warning is given.
//!
//! **σu** (the flow-function value, [`Reading::sigma_u`]) is the strength at which the sample
//! stops carrying more load:
//!
//! - σ_peak when the first peak is followed by softening: a brittle failure, the peak a
//!   tester reads;
//! - else σ_plateau (rule `plateau`, the run flagged `no_peak`): a ductile curve that rises to
//!   a plateau, or whose first "peak" is a fluctuation of the plateau. The peak is still
//!   reported. (The running maximum of the plateau's fluctuations, the old reading, grows with
//!   the strain run, not with the strength: on the shipped example it picked 973 Pa at 10.8 %
//!   strain on a 721 Pa plateau.)
//! - when the curve ends before its plateau band: the first peak if it has one, else σ_max
//!   (`global_max`, a curve still stiffening at the end).
//!
//! Each reading comes with its strain (σ_plateau with ε_o). The reading is *decided*
//! ([`Reading::decided`]) once the curve extends past the plateau band and past the band after
//! a first peak within `peak_drop_strain` of the onset: a longer curve cannot change σu.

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
    /// Fraction of the steepest loading modulus below which the plateau starts (−).
    pub plateau_modulus_fraction: f64,
    /// Strain band after the onset over which the plateau stress is averaged (−).
    pub plateau_strain: f64,
    /// Fractional loss of the mean stress after a first peak that makes it a brittle failure (−).
    pub softening_drop: f64,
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
    /// Plateau onset (the smoothed stress at ε_o), if found.
    pub onset: Option<Point>,
    /// Plateau stress: the mean smoothed stress over the plateau band, with the onset's strain
    /// and record; `None` until the curve extends past the band.
    pub plateau: Option<Point>,
    /// The first peak lies at most `peak_drop_strain` past the onset and the curve softens
    /// after it (a brittle failure).
    pub softening: bool,
    /// Global maximum of the smoothed curve (None for an empty curve).
    pub max: Option<Point>,
    /// The global maximum sits at the strain cap.
    pub max_at_strain_cap: bool,
    /// A longer curve cannot change σu (see the module doc).
    pub decided: bool,
}

/// Which reading σu is (see the module doc).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Rule {
    /// The first peak of a curve that softens after it (a brittle failure).
    FirstPeak,
    /// The plateau stress from the onset (a ductile curve, or a peak that is a fluctuation of
    /// the plateau).
    Plateau,
    /// The global maximum (the curve ended before a plateau band and has no peak).
    GlobalMax,
}

impl Rule {
    /// The rule's name in the run result: `first_peak`, `plateau`, `global_max`.
    pub fn name(self) -> &'static str {
        match self {
            Rule::FirstPeak => "first_peak",
            Rule::Plateau => "plateau",
            Rule::GlobalMax => "global_max",
        }
    }
}

impl Reading {
    /// σu and its rule (see the module doc); `None` for an empty curve.
    pub fn sigma_u(&self) -> Option<(Point, Rule)> {
        match (self.first_peak, self.plateau) {
            (Some(p), _) if self.softening => Some((p, Rule::FirstPeak)),
            (_, Some(o)) => Some((o, Rule::Plateau)),
            (Some(p), None) => Some((p, Rule::FirstPeak)),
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
    // plateau onset: the tangent below a fraction of the steepest tangent so far, half a
    // window past it, with s at least half its running maximum
    let tangent = |i: usize| {
        let (a, b) = win[i];
        (s[b] - s[a]) / (strain[b] - strain[a]).max(f64::MIN_POSITIVE)
    };
    let (mut steepest, mut at_steepest, mut s_max) = (0.0f64, f64::INFINITY, f64::NEG_INFINITY);
    let mut onset = None;
    for &i in &complete {
        let t = tangent(i);
        s_max = s_max.max(s[i]);
        if t > steepest {
            steepest = t;
            at_steepest = strain[i];
        } else if t < c.plateau_modulus_fraction * steepest && strain[i] >= at_steepest + 0.5 * w && s[i] >= 0.5 * s_max && s[i] > 0.0 {
            onset = Some(pt(i));
            break;
        }
    }
    // the mean of s over [e, e + plateau_strain], once the curve extends past it
    let band_mean = |e: f64| -> Option<f64> {
        if last_complete < e + c.plateau_strain {
            return None;
        }
        let (sum, k) = complete
            .iter()
            .filter(|&&i| strain[i] >= e && strain[i] <= e + c.plateau_strain)
            .fold((0.0, 0usize), |(sum, k), &i| (sum + s[i], k + 1));
        (k > 0).then(|| sum / k as f64)
    };
    let plateau = onset.and_then(|o| {
        band_mean(o.strain).map(|m| Point {
            stress: m,
            strain: o.strain,
            index: o.index,
        })
    });
    // a first peak close to the onset softens when the band after it is well below it
    let near = |p: &Point| onset.is_some_and(|o| p.strain <= o.strain + c.peak_drop_strain);
    let after_peak = first_peak.filter(near).map(|p| (p, band_mean(p.strain)));
    let softening = matches!(after_peak, Some((p, Some(m))) if m <= (1.0 - c.softening_drop) * p.stress);
    // decided: the band is complete, every peak candidate up to peak_drop_strain past the
    // onset is settled, and a near peak has its band after it
    let decided = match onset {
        None => false,
        Some(o) => {
            plateau.is_some()
                && (first_peak.is_some() || last_complete >= o.strain + 2.0 * c.peak_drop_strain)
                && !matches!(after_peak, Some((_, None)))
        }
    };
    Reading {
        first_peak,
        onset,
        plateau,
        softening,
        max,
        max_at_strain_cap,
        decided,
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
            plateau_strain: 0.04,
            softening_drop: 0.15,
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
        // rises to 1000 Pa at 3 %, loses 30 % by 5 % (the band after the peak averages about
        // 790 Pa: softening), then climbs past 1300 Pa to the cap
        let f = |x: f64| {
            if x < 0.03 {
                1000.0 * x / 0.03
            } else if x < 0.05 {
                1000.0 - 300.0 * (x - 0.03) / 0.02
            } else {
                700.0 + 600.0 * (x - 0.05) / 0.07
            }
        };
        // the test runs just past the 15 % cap, as the unconfined stage does
        let (e, s) = curve(f, 0.1505);
        let r = read(&e, &s, &cfg());
        let p = r.first_peak.unwrap();
        assert!((p.strain - 0.03).abs() < 0.003 && (p.stress - 1000.0).abs() < 40.0, "{p:?}");
        assert!(r.softening && r.decided);
        assert_eq!(r.sigma_u(), Some((p, Rule::FirstPeak)));
        let m = r.max.unwrap();
        assert!(m.stress > 1250.0 && m.strain > 0.11, "{m:?}");
        assert!(r.max_at_strain_cap, "the late rise reaches the cap");
    }

    #[test]
    fn a_noisy_plateau_reads_its_mean_from_the_onset_and_flags_a_late_maximum() {
        // stiff rise to 700 Pa at 2 %, then a plateau with ±8 % noise and a slight late rise
        let f = |x: f64| {
            let base = if x < 0.02 { 700.0 * x / 0.02 } else { 700.0 + 400.0 * (x - 0.02) };
            base * (1.0 + 0.08 * noise(x))
        };
        let (e, s) = curve(f, 0.1505);
        let r = read(&e, &s, &cfg());
        assert!(r.first_peak.is_none(), "{:?}", r.first_peak);
        let o = r.onset.unwrap();
        assert!(o.strain > 0.015 && o.strain < 0.03, "{o:?}");
        let p = r.plateau.unwrap();
        // the band mean of 700 + 400 (ε − 0.02) over about [0.02, 0.06]: ≈ 708 Pa
        assert!((p.stress - 708.0).abs() < 15.0 && p.strain == o.strain, "{p:?}");
        assert_eq!(r.sigma_u(), Some((p, Rule::Plateau)));
        assert!(r.decided && !r.softening);
        assert!(r.max.unwrap().stress > 730.0 && r.max_at_strain_cap);
    }

    #[test]
    fn a_transient_drop_that_is_regained_is_not_a_brittle_failure() {
        // the first peak of 1000 Pa at 3 % drops 20 % by 5 % and is regained: the band after it
        // averages about 880 Pa, 12 % below the peak (< softening_drop)
        let f = |x: f64| {
            if x < 0.03 {
                1000.0 * x / 0.03
            } else if x < 0.05 {
                1000.0 - 200.0 * (x - 0.03) / 0.02
            } else {
                800.0 + 500.0 * (x - 0.05) / 0.07
            }
        };
        let (e, s) = curve(f, 0.1505);
        let r = read(&e, &s, &cfg());
        assert!(r.first_peak.is_some() && !r.softening);
        assert_eq!(r.sigma_u().unwrap().1, Rule::Plateau);
    }

    #[test]
    fn a_fluctuation_peak_on_a_plateau_reads_the_plateau_not_the_peak() {
        // rise to 1000 Pa at 3 %, a 10 % stress-chain bump at 4 % that drops back within 1 %,
        // then a flat plateau: a first peak, but no softening
        let f = |x: f64| {
            let base = if x < 0.03 { 1000.0 * x / 0.03 } else { 1000.0 };
            base + 100.0 * (-((x - 0.04) / 0.003).powi(2)).exp()
        };
        let (e, s) = curve(f, 0.12);
        let r = read(&e, &s, &cfg());
        let p = r.first_peak.unwrap();
        assert!((p.strain - 0.04).abs() < 0.003 && p.stress > 1050.0, "{p:?}");
        assert!(!r.softening);
        let (u, rule) = r.sigma_u().unwrap();
        assert_eq!(rule, Rule::Plateau);
        assert!((u.stress - 1000.0).abs() < 25.0, "{u:?}");
    }

    #[test]
    fn a_dip_in_the_toe_is_not_an_onset() {
        // the platen touches at 0.5 %: a small bump and dip, then the real rise to 800 Pa at 3 %
        let f = |x: f64| {
            if x < 0.005 {
                0.0
            } else if x < 0.008 {
                20.0 * (x - 0.005) / 0.003
            } else if x < 0.011 {
                20.0 - 15.0 * (x - 0.008) / 0.003
            } else if x < 0.03 {
                5.0 + 795.0 * (x - 0.011) / 0.019
            } else {
                800.0
            }
        };
        let (e, s) = curve(f, 0.1);
        let r = read(&e, &s, &cfg());
        let o = r.onset.unwrap();
        assert!(o.strain > 0.027 && o.strain < 0.035, "{o:?}");
        assert!((r.plateau.unwrap().stress - 800.0).abs() < 10.0);
    }

    #[test]
    fn a_decided_reading_of_a_prefix_is_the_reading_of_the_whole_curve() {
        let f = |x: f64| {
            let base = if x < 0.02 { 700.0 * x / 0.02 } else { 700.0 + 400.0 * (x - 0.02) };
            base * (1.0 + 0.08 * noise(x))
        };
        let (e, s) = curve(f, 0.1505);
        let whole = read(&e, &s, &cfg()).sigma_u().unwrap();
        let mut first_decided = None;
        for n in (200..e.len()).step_by(25) {
            let r = read(&e[..n], &s[..n], &cfg());
            if r.decided {
                assert_eq!(r.sigma_u().unwrap(), whole, "decided at ε = {}", e[n - 1]);
                first_decided.get_or_insert(e[n - 1]);
            }
        }
        // decided once the band past the onset (≈ 2 %) is complete: by about 6.5 %
        let at = first_decided.unwrap();
        assert!(at > 0.05 && at < 0.075, "{at}");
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
