//! `smoothed_peak_passed`: the stage condition that ends the unconfined compression of a
//! powder-tester program once σu of the smoothed stress–strain curve ([`super::reading`]) is
//! decided (a longer curve cannot change it) and has been passed by `post_peak_strain` — the
//! same reading the flow function takes, so the test stops where a tester would stop it. A plugin of this crate,
//! registered like any condition (a downstream crate adds its own the same way).

use super::reading::{read, ReadingConfig};
use anyhow::bail;
use dem_core::law::ParamDoc;
use dem_core::stage::{StageClock, StageCondition, StageConditionConfig, StageDescriptor, WallProbe};
use dem_core::Simulation;
use serde::{Deserialize, Serialize};

/// `smoothed_peak_passed = { wall, base, every, smooth_strain, peak_drop, peak_drop_strain,
/// plateau_modulus_fraction, plateau_strain, softening_drop, post_peak_strain }`: the wall (a
/// platen) and the opposite wall `base` (a pedestal) bound a sample of height h (the gap
/// between their reference points along the wall's normal); at every step that is a multiple
/// of `every` the strain (h₀ − h)/h₀ (h₀ the gap when the stage starts) and the wall's
/// compressive stress are sampled, and the stage ends once the reading of the smoothed curve
/// (ept.md §5.4, [`super::reading`]) is decided and the strain is `post_peak_strain` past σu's
/// strain (the first peak of a softening curve, the plateau onset of a ductile one). Strains
/// are engineering strains (−), stresses in Pa.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SmoothedPeakPassed {
    /// The loading wall (a platen).
    pub wall: String,
    /// The opposite wall (a pedestal): the sample height is the gap to it.
    pub base: String,
    /// Sample every this many steps (at steps that are multiples of it), ≥ 1.
    pub every: u64,
    /// Width of the smoothing window (strain), > 0.
    pub smooth_strain: f64,
    /// Relative drop that confirms a peak, in (0, 1).
    pub peak_drop: f64,
    /// Strain within which the drop must occur, > 0.
    pub peak_drop_strain: f64,
    /// Tangent-modulus fraction of the plateau onset, in (0, 1).
    pub plateau_modulus_fraction: f64,
    /// Strain band of the plateau stress after the onset, in (0, 0.1]; default 0.04.
    #[serde(default = "default_plateau_strain")]
    pub plateau_strain: f64,
    /// Loss after a first peak that makes it a brittle failure, in (0, 1); default 0.15.
    #[serde(default = "default_softening_drop")]
    pub softening_drop: f64,
    /// Strain past the first peak at which the stage ends, ≥ 0.
    pub post_peak_strain: f64,
}

fn default_plateau_strain() -> f64 {
    0.04
}
fn default_softening_drop() -> f64 {
    0.15
}

impl SmoothedPeakPassed {
    /// The reading settings (the strain cap plays no part in the stop).
    pub fn reading_config(&self) -> ReadingConfig {
        ReadingConfig {
            smooth_strain: self.smooth_strain,
            peak_drop: self.peak_drop,
            peak_drop_strain: self.peak_drop_strain,
            plateau_modulus_fraction: self.plateau_modulus_fraction,
            plateau_strain: self.plateau_strain,
            softening_drop: self.softening_drop,
            max_strain: f64::INFINITY,
        }
    }
}

struct Peak {
    cfg: SmoothedPeakPassed,
    probe: WallProbe,
    base: WallProbe,
    h0: f64,
    strain: Vec<f64>,
    stress: Vec<f64>,
}

impl Peak {
    fn gap(&self, sim: &Simulation) -> anyhow::Result<f64> {
        let n = self.probe.normal(sim)?;
        Ok((self.probe.position(sim)? - self.base.position(sim)?).dot(&(-n)))
    }
}

impl StageCondition for Peak {
    fn describe(&self) -> String {
        format!(
            "wall `{}`: σu of the smoothed stress–strain curve decided and passed by a strain of {}",
            self.cfg.wall, self.cfg.post_peak_strain
        )
    }
    fn start(&mut self, sim: &Simulation) -> anyhow::Result<()> {
        self.h0 = self.gap(sim)?;
        if !(self.h0 > 0.0 && self.h0.is_finite()) {
            bail!(
                "wall `{}` is {} m from `{}`; allowed: a positive gap",
                self.cfg.wall,
                self.h0,
                self.cfg.base
            );
        }
        self.strain.clear();
        self.stress.clear();
        Ok(())
    }
    fn check(&mut self, sim: &Simulation, _clock: &StageClock) -> anyhow::Result<Option<String>> {
        if !sim.step_count.is_multiple_of(self.cfg.every) {
            return Ok(None);
        }
        let e = (self.h0 - self.gap(sim)?) / self.h0;
        self.strain.push(e);
        self.stress.push(self.probe.stress(sim)?);
        let r = read(&self.strain, &self.stress, &self.cfg.reading_config());
        if let (true, Some((p, rule))) = (r.decided, r.sigma_u()) {
            if e > p.strain + self.cfg.post_peak_strain {
                return Ok(Some(format!(
                    "{} (σu {:.6e} Pa, {}, at strain {:.5}, now {e:.5})",
                    self.describe(),
                    p.stress,
                    rule.name(),
                    p.strain
                )));
            }
        }
        Ok(None)
    }
    fn state(&self) -> Vec<f64> {
        let mut s = vec![self.h0];
        s.extend(&self.strain);
        s.extend(&self.stress);
        s
    }
    fn set_state(&mut self, s: &[f64]) -> anyhow::Result<()> {
        if s.is_empty() || !(s.len() - 1).is_multiple_of(2) {
            bail!(
                "{}: the checkpoint holds {} state values, expected 1 + 2 per sample",
                self.describe(),
                s.len()
            );
        }
        let n = (s.len() - 1) / 2;
        self.h0 = s[0];
        self.strain = s[1..1 + n].to_vec();
        self.stress = s[1 + n..].to_vec();
        Ok(())
    }
}

#[typetag::serde(name = "smoothed_peak_passed")]
impl StageConditionConfig for SmoothedPeakPassed {
    fn build(&self, sim: &Simulation) -> anyhow::Result<Box<dyn StageCondition>> {
        let c = self;
        if c.every == 0 {
            bail!("key `every` = 0; allowed: at least 1 step");
        }
        for (key, v, lo_open, hi) in [
            ("smooth_strain", c.smooth_strain, true, f64::INFINITY),
            ("peak_drop", c.peak_drop, true, 1.0),
            ("peak_drop_strain", c.peak_drop_strain, true, f64::INFINITY),
            ("plateau_modulus_fraction", c.plateau_modulus_fraction, true, 1.0),
            ("softening_drop", c.softening_drop, true, 1.0),
            ("post_peak_strain", c.post_peak_strain, false, f64::INFINITY),
        ] {
            let ok = v.is_finite() && if lo_open { v > 0.0 } else { v >= 0.0 } && v < hi;
            if !ok {
                let lo = if lo_open { "> 0" } else { "≥ 0" };
                let up = if hi.is_finite() { format!(" and < {hi}") } else { String::new() };
                bail!("key `{key}` = {v}; allowed: a finite value {lo}{up}");
            }
        }
        if !(c.plateau_strain > 0.0 && c.plateau_strain <= 0.1) {
            bail!("key `plateau_strain` = {}; allowed: a finite value > 0 and ≤ 0.1", c.plateau_strain);
        }
        let probe = WallProbe::new(&c.wall);
        probe.check(sim, true)?;
        let base = WallProbe::new(&c.base);
        base.index(sim)
            .map_err(|e| anyhow::anyhow!("{}", format!("{e:#}").replace("key `wall`", "key `base`")))?;
        Ok(Box::new(Peak {
            cfg: c.clone(),
            probe,
            base,
            h0: f64::NAN,
            strain: Vec::new(),
            stress: Vec::new(),
        }))
    }
}

dem_core::__private::inventory::submit! {
    StageDescriptor {
        kind: "stage condition",
        name: "smoothed_peak_passed",
        summary: "Ends an unconfined compression once σu of the smoothed stress–strain curve (the powder tester's reading, ept.md §5.4: the first peak of a softening curve, else the plateau stress) is decided and passed by `post_peak_strain`; strain from the gap between the wall and `base`.",
        params: &[
            ParamDoc::required("wall", "-", "\"platen\"", "the loading wall (a platen)"),
            ParamDoc::required("base", "-", "\"pedestal\"", "the opposite wall: the sample height is the gap to it"),
            ParamDoc::required("every", "-", "50", "sample at steps that are multiples of this, ≥ 1"),
            ParamDoc::required("smooth_strain", "-", "0.005", "smoothing window (strain), > 0"),
            ParamDoc::required("peak_drop", "-", "0.05", "relative drop that confirms a peak, in (0, 1)"),
            ParamDoc::required("peak_drop_strain", "-", "0.02", "strain within which the drop must occur, > 0"),
            ParamDoc::required("plateau_modulus_fraction", "-", "0.05", "tangent-modulus fraction of the plateau onset, in (0, 1)"),
            ParamDoc::optional("plateau_strain", "-", "0.04", "strain band of the plateau stress after the onset, in (0, 0.1]"),
            ParamDoc::optional("softening_drop", "-", "0.15", "loss of the mean stress after a first peak that makes it σu, in (0, 1)"),
            ParamDoc::required("post_peak_strain", "-", "0.03", "strain past σu's reading at which the stage ends, ≥ 0"),
        ],
    }
}
