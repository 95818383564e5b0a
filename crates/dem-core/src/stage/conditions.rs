//! The built-in stage conditions: wall stress, force, travel and strain thresholds, a peak
//! passed, and a particle count.

use super::{meets, one_threshold, threshold_text, StageClock, StageCondition, WallProbe};
use crate::law::ParamDoc;
use crate::{Simulation, Vec3};
use anyhow::bail;
use serde::{Deserialize, Serialize};

const WALL: ParamDoc = ParamDoc::required("wall", "-", "\"platen\"", "name of the wall (`[[wall]] name = ...`)");
const NORMAL: ParamDoc = ParamDoc::optional(
    "normal",
    "-",
    "the wall's normal",
    "unit normal towards the particles (needed for walls without a single normal)",
)
.with_example("[0, 0, -1]");
const AREA: ParamDoc = ParamDoc::optional(
    "area",
    "m²",
    "the wall's area",
    "area over which the stress is measured, > 0 (needed for unbounded walls)",
)
.with_example("1e-4");
/// `area` of the conditions that read no stress: accepted (the probe is shared), not used.
const UNUSED_AREA: ParamDoc = ParamDoc::optional(
    "area",
    "m²",
    "the wall's area",
    "accepted for symmetry with `wall_stress`, not used by this condition",
)
.with_example("1e-4");

fn probe(wall: &str, normal: Option<[f64; 3]>, area: Option<f64>) -> WallProbe {
    WallProbe {
        wall: wall.to_string(),
        normal,
        area,
    }
}

const fn ge(unit: &'static str) -> ParamDoc {
    ParamDoc::alternative("ge", unit, "1", "holds when the value is at least this (give `ge` or `le`)")
}
const fn le(unit: &'static str) -> ParamDoc {
    ParamDoc::alternative("le", unit, "", "holds when the value is at most this (give `ge` or `le`)")
}

/// `wall_stress = { wall, ge | le, normal?, area? }`: the wall's compressive stress `−F·n/A`
/// (Pa) reaches a threshold.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct WallStressCondition {
    /// Name of the wall (`[[wall]] name = ...`).
    pub wall: String,
    /// Unit normal towards the particles; default the wall's own normal.
    #[serde(default)]
    pub normal: Option<[f64; 3]>,
    /// Area for stresses (m², > 0); default the wall's own area.
    #[serde(default)]
    pub area: Option<f64>,
    /// Holds when σ ≥ this (Pa).
    #[serde(default)]
    pub ge: Option<f64>,
    /// Holds when σ ≤ this (Pa).
    #[serde(default)]
    pub le: Option<f64>,
}

struct Threshold {
    probe: WallProbe,
    ge: Option<f64>,
    le: Option<f64>,
    stress: bool,
}

impl StageCondition for Threshold {
    fn describe(&self) -> String {
        let (what, unit) = if self.stress { ("stress", "Pa") } else { ("force", "N") };
        format!("wall `{}` {what} {}", self.probe.wall, threshold_text(self.ge, self.le, unit))
    }
    fn check(&mut self, sim: &Simulation, _c: &StageClock) -> anyhow::Result<Option<String>> {
        let v = if self.stress {
            self.probe.stress(sim)?
        } else {
            self.probe.force(sim)?
        };
        Ok(meets(v, self.ge, self.le).then(|| format!("{} (now {v:.6e})", self.describe())))
    }
}

crate::plugin! {
    /// Descriptor of `wall_stress`.
    pub const WALL_STRESS = "wall_stress";
    summary = "Ends the stage when the wall's compressive stress −F·n/A (Pa) reaches a threshold.";
    params = &[
        WALL,
        ge("Pa"),
        le("Pa"),
        NORMAL,
        AREA,
    ];
    impl StageConditionConfig for WallStressCondition {
        fn build(&self, sim: &Simulation) -> anyhow::Result<Box<dyn StageCondition>> {
            one_threshold(self.ge, self.le, "Pa")?;
            probe(&self.wall, self.normal, self.area).check(sim, true)?;
            Ok(Box::new(Threshold {
                probe: probe(&self.wall, self.normal, self.area),
                ge: self.ge,
                le: self.le,
                stress: true,
            }))
        }
    }
}

/// `wall_force = { wall, ge | le, normal? }`: the wall's compressive force `−F·n` (N)
/// reaches a threshold.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct WallForceCondition {
    /// Name of the wall (`[[wall]] name = ...`).
    pub wall: String,
    /// Unit normal towards the particles; default the wall's own normal.
    #[serde(default)]
    pub normal: Option<[f64; 3]>,
    /// Area for stresses (m², > 0); default the wall's own area.
    #[serde(default)]
    pub area: Option<f64>,
    /// Holds when P ≥ this (N).
    #[serde(default)]
    pub ge: Option<f64>,
    /// Holds when P ≤ this (N).
    #[serde(default)]
    pub le: Option<f64>,
}

crate::plugin! {
    /// Descriptor of `wall_force`.
    pub const WALL_FORCE = "wall_force";
    summary = "Ends the stage when the wall's compressive force −F·n (N) reaches a threshold.";
    params = &[
        WALL,
        ge("N"),
        le("N"),
        NORMAL,
        UNUSED_AREA,
    ];
    impl StageConditionConfig for WallForceCondition {
        fn build(&self, sim: &Simulation) -> anyhow::Result<Box<dyn StageCondition>> {
            one_threshold(self.ge, self.le, "N")?;
            probe(&self.wall, self.normal, self.area).check(sim, false)?;
            Ok(Box::new(Threshold {
                probe: probe(&self.wall, self.normal, self.area),
                ge: self.ge,
                le: self.le,
                stress: false,
            }))
        }
    }
}

/// `wall_travel = { wall, ge | le, normal? }`: the wall's advance along its normal since the
/// stage started (m, positive into the particles) reaches a threshold.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct WallTravel {
    /// Name of the wall (`[[wall]] name = ...`).
    pub wall: String,
    /// Unit normal towards the particles; default the wall's own normal.
    #[serde(default)]
    pub normal: Option<[f64; 3]>,
    /// Area for stresses (m², > 0); default the wall's own area.
    #[serde(default)]
    pub area: Option<f64>,
    /// Holds when the travel is at least this (m).
    #[serde(default)]
    pub ge: Option<f64>,
    /// Holds when the travel is at most this (m).
    #[serde(default)]
    pub le: Option<f64>,
}

/// `wall_strain = { wall, ge | le, length | from, normal? }`: the wall's advance since the
/// stage started divided by a length (-): `length` (m), or the gap along the normal between
/// this wall and the wall `from` when the stage started (a specimen between two platens).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct WallStrain {
    /// Name of the wall (`[[wall]] name = ...`).
    pub wall: String,
    /// Unit normal towards the particles; default the wall's own normal.
    #[serde(default)]
    pub normal: Option<[f64; 3]>,
    /// Area for stresses (m², > 0); default the wall's own area.
    #[serde(default)]
    pub area: Option<f64>,
    /// Holds when the strain is at least this (-).
    #[serde(default)]
    pub ge: Option<f64>,
    /// Holds when the strain is at most this (-).
    #[serde(default)]
    pub le: Option<f64>,
    /// Reference length (m), > 0.
    #[serde(default)]
    pub length: Option<f64>,
    /// Name of the opposite wall: the reference length is the gap to it at the stage start.
    #[serde(default)]
    pub from: Option<String>,
}

struct Travel {
    probe: WallProbe,
    ge: Option<f64>,
    le: Option<f64>,
    /// Divide by this length (m) (strain), or by the gap to this wall at the start.
    length: Option<f64>,
    from: Option<String>,
    start: Vec3,
    gauge: f64,
}

impl StageCondition for Travel {
    fn describe(&self) -> String {
        if self.length.is_some() || self.from.is_some() {
            format!("wall `{}` strain {}", self.probe.wall, threshold_text(self.ge, self.le, ""))
        } else {
            format!("wall `{}` travel {}", self.probe.wall, threshold_text(self.ge, self.le, "m"))
        }
    }
    fn start(&mut self, sim: &Simulation) -> anyhow::Result<()> {
        self.start = self.probe.position(sim)?;
        self.gauge = match (&self.length, &self.from) {
            (Some(l), _) => *l,
            (None, Some(other)) => {
                let j = sim.wall_named(other)?;
                let n = self.probe.normal(sim)?;
                let gap = (sim.walls[j].reference_point() - self.start).dot(&n);
                if gap.is_nan() || gap <= 0.0 {
                    bail!(
                        "key `from`: wall `{other}` is {gap:.4e} m from wall `{}` along its normal; allowed: a wall in front of it (gap > 0)",
                        self.probe.wall
                    );
                }
                gap
            }
            (None, None) => 1.0,
        };
        Ok(())
    }
    fn check(&mut self, sim: &Simulation, _c: &StageClock) -> anyhow::Result<Option<String>> {
        let v = self.probe.travel_from(sim, &self.start)? / self.gauge;
        Ok(meets(v, self.ge, self.le).then(|| format!("{} (now {v:.6e})", self.describe())))
    }
    fn state(&self) -> Vec<f64> {
        vec![self.start.x, self.start.y, self.start.z, self.gauge]
    }
    fn set_state(&mut self, s: &[f64]) -> anyhow::Result<()> {
        if s.len() != 4 {
            bail!("{}: the checkpoint holds {} state values, expected 4", self.describe(), s.len());
        }
        self.start = Vec3::new(s[0], s[1], s[2]);
        self.gauge = s[3];
        Ok(())
    }
}

crate::plugin! {
    /// Descriptor of `wall_travel`.
    pub const WALL_TRAVEL = "wall_travel";
    summary = "Ends the stage when the wall has advanced along its normal (into the particles) by a distance since the stage started (m).";
    params = &[
        WALL,
        ge("m"),
        le("m"),
        NORMAL,
        UNUSED_AREA,
    ];
    impl StageConditionConfig for WallTravel {
        fn build(&self, sim: &Simulation) -> anyhow::Result<Box<dyn StageCondition>> {
            one_threshold(self.ge, self.le, "m")?;
            probe(&self.wall, self.normal, self.area).check(sim, false)?;
            Ok(Box::new(Travel {
                probe: probe(&self.wall, self.normal, self.area),
                ge: self.ge,
                le: self.le,
                length: None,
                from: None,
                start: Vec3::zeros(),
                gauge: 1.0,
            }))
        }
    }
}

crate::plugin! {
    /// Descriptor of `wall_strain`.
    pub const WALL_STRAIN = "wall_strain";
    summary = "Ends the stage when the wall's advance since the stage started, divided by `length` or by the gap to the wall `from` at the start, reaches a threshold (-).";
    params = &[
        WALL,
        ge("-"),
        le("-"),
        ParamDoc::alternative("length", "m", "0.01", "reference length, > 0 (or `from`)"),
        ParamDoc::alternative("from", "-", "", "name of the opposite wall: the reference length is the gap to it at the stage start (or `length`)"),
        NORMAL,
        UNUSED_AREA,
    ];
    impl StageConditionConfig for WallStrain {
        fn build(&self, sim: &Simulation) -> anyhow::Result<Box<dyn StageCondition>> {
            one_threshold(self.ge, self.le, "-")?;
            probe(&self.wall, self.normal, self.area).check(sim, false)?;
            match (&self.length, &self.from) {
                (Some(l), None) if *l > 0.0 && l.is_finite() => {}
                (Some(l), None) => bail!("key `length` = {l} m; allowed: a finite value > 0"),
                (None, Some(w)) => {
                    sim.wall_named(w).map_err(|e| anyhow::anyhow!("key `from`: {e:#}"))?;
                }
                (Some(_), Some(_)) => bail!("keys `length` and `from` are both given; allowed: one of them"),
                (None, None) => bail!("no reference length: give `length = ...` (m) or `from = \"other wall\"`"),
            }
            Ok(Box::new(Travel {
                probe: probe(&self.wall, self.normal, self.area),
                ge: self.ge,
                le: self.le,
                length: self.length,
                from: self.from.clone(),
                start: Vec3::zeros(),
                gauge: 1.0,
            }))
        }
    }
}

fn default_min_stress() -> f64 {
    0.0
}

/// `peak_passed = { wall, fraction, min_stress?, normal?, area? }`: the wall's compressive
/// stress has fallen below `fraction` of its running maximum in this stage, after that
/// maximum exceeded `min_stress` (a post-peak stop: `fraction = 0.7` stops at 70 % of the
/// peak on the softening branch).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PeakPassed {
    /// Name of the wall (`[[wall]] name = ...`).
    pub wall: String,
    /// Unit normal towards the particles; default the wall's own normal.
    #[serde(default)]
    pub normal: Option<[f64; 3]>,
    /// Area for stresses (m², > 0); default the wall's own area.
    #[serde(default)]
    pub area: Option<f64>,
    /// Fraction of the running maximum, in (0, 1).
    pub fraction: f64,
    /// The peak counts only once the maximum exceeds this (Pa), ≥ 0; default 0.
    #[serde(default = "default_min_stress")]
    pub min_stress: f64,
}

struct Peak {
    probe: WallProbe,
    cfg: PeakPassed,
    max: f64,
}

impl StageCondition for Peak {
    fn describe(&self) -> String {
        format!(
            "wall `{}` stress below {} × its peak (peak > {} Pa)",
            self.cfg.wall, self.cfg.fraction, self.cfg.min_stress
        )
    }
    fn start(&mut self, _sim: &Simulation) -> anyhow::Result<()> {
        self.max = f64::NEG_INFINITY;
        Ok(())
    }
    fn check(&mut self, sim: &Simulation, _c: &StageClock) -> anyhow::Result<Option<String>> {
        let s = self.probe.stress(sim)?;
        self.max = self.max.max(s);
        let passed = self.max > self.cfg.min_stress && s < self.cfg.fraction * self.max;
        Ok(passed.then(|| format!("{} (now {s:.6e} Pa, peak {:.6e} Pa)", self.describe(), self.max)))
    }
    fn state(&self) -> Vec<f64> {
        vec![self.max]
    }
    fn set_state(&mut self, s: &[f64]) -> anyhow::Result<()> {
        match s {
            [m] => {
                self.max = *m;
                Ok(())
            }
            _ => bail!("{}: the checkpoint holds {} state values, expected 1", self.describe(), s.len()),
        }
    }
}

crate::plugin! {
    /// Descriptor of `peak_passed`.
    pub const PEAK_PASSED = "peak_passed";
    summary = "Ends the stage once the wall's compressive stress has fallen below `fraction` of its running maximum in the stage (post-peak stop), after the maximum exceeded `min_stress`.";
    params = &[
        WALL,
        ParamDoc::required("fraction", "-", "0.7", "fraction of the peak, 0 < f < 1"),
        ParamDoc::optional("min_stress", "Pa", "0", "the peak counts only above this stress, ≥ 0"),
        NORMAL,
        AREA,
    ];
    impl StageConditionConfig for PeakPassed {
        fn build(&self, sim: &Simulation) -> anyhow::Result<Box<dyn StageCondition>> {
            if !(self.fraction > 0.0 && self.fraction < 1.0) {
                bail!("key `fraction` = {}; allowed: 0 < fraction < 1", self.fraction);
            }
            if !(self.min_stress >= 0.0 && self.min_stress.is_finite()) {
                bail!("key `min_stress` = {} Pa; allowed: a finite value ≥ 0", self.min_stress);
            }
            probe(&self.wall, self.normal, self.area).check(sim, true)?;
            Ok(Box::new(Peak {
                probe: probe(&self.wall, self.normal, self.area),
                cfg: self.clone(),
                max: f64::NEG_INFINITY,
            }))
        }
    }
}

/// `particle_count = { ge | le }`: the number of particles reaches a threshold (insertion,
/// outflow).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ParticleCount {
    /// Holds when there are at least this many particles.
    #[serde(default)]
    pub ge: Option<f64>,
    /// Holds when there are at most this many particles.
    #[serde(default)]
    pub le: Option<f64>,
}

impl StageCondition for ParticleCount {
    fn describe(&self) -> String {
        format!("particle count {}", threshold_text(self.ge, self.le, ""))
    }
    fn check(&mut self, sim: &Simulation, _c: &StageClock) -> anyhow::Result<Option<String>> {
        let n = sim.particles.len() as f64;
        Ok(meets(n, self.ge, self.le).then(|| format!("{} (now {n})", self.describe())))
    }
}

crate::plugin! {
    /// Descriptor of `particle_count`.
    pub const PARTICLE_COUNT = "particle_count";
    summary = "Ends the stage when the number of particles reaches a threshold.";
    params = &[
        ge("-"),
        le("-"),
    ];
    impl StageConditionConfig for ParticleCount {
        fn build(&self, _sim: &Simulation) -> anyhow::Result<Box<dyn StageCondition>> {
            one_threshold(self.ge, self.le, "particles")?;
            Ok(Box::new(self.clone()))
        }
    }
}
