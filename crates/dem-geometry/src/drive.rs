//! Stage actions that drive a wall relative to what was measured on the bed: `strain_rate`
//! (a speed that is a strain rate times a measured length) and `approach_wall` (bring a wall
//! to a small gap above the bed). With these a lab protocol is written in the quantities a
//! laboratory states — strain rates, not platen speeds — and stays right when the particles
//! change.
//!
//! Lengths come from the run's readings (`record` actions and monitors, [`dem_core::stage`]) or
//! from the gap to another wall, so a replay on resume recomputes the same speed (the replay
//! sees the checkpointed readings).

use crate::control::{kinematics_mut, set_motion};
use crate::motion::Motion;
use anyhow::{bail, Context};
use dem_core::law::ParamDoc;
use dem_core::stage::{measure::extent_along, ActionContext, StageAction, StageDescriptor, WallProbe};
use dem_core::{Simulation, Vec3};
use serde::{Deserialize, Serialize};

/// `strain_rate = { wall, rate, length | gap_to, normal? }`: from now on the wall moves along
/// its normal `n` (towards the particles) at the speed `rate · L`: an engineering strain rate
/// `rate` (1/s; > 0 compresses, < 0 withdraws) of the length `L` (m), which is the reading
/// named `length` (e.g. a bed height recorded with `quantity = "bed_height"`) or the gap along
/// `n` between this wall's and the wall `gap_to`'s reference points as the action runs (a
/// sample's height between platen and pedestal; recorded as the reading
/// `<wall>_strain_rate_length`, m, which a resumed run's replay reuses). A velocity motion law; a new law moves
/// nothing, so the neighbour lists are kept.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct StrainRate {
    /// Name of the wall.
    pub wall: String,
    /// Engineering strain rate (1/s), finite, non-zero; > 0 advances into the particles.
    pub rate: f64,
    /// Name of the reading that holds the reference length (m).
    #[serde(default)]
    pub length: Option<String>,
    /// Name of the opposite wall: the reference length is the gap to it.
    #[serde(default)]
    pub gap_to: Option<String>,
    /// Unit normal towards the particles; default the wall's own.
    #[serde(default)]
    pub normal: Option<[f64; 3]>,
}

impl StrainRate {
    fn probe(&self) -> WallProbe {
        WallProbe {
            wall: self.wall.clone(),
            normal: self.normal,
            area: None,
        }
    }

    fn length(&self, sim: &Simulation, readings: Option<&dem_core::stage::Readings>) -> anyhow::Result<f64> {
        let p = self.probe();
        let n = p.normal(sim)?;
        let l = match (&self.length, &self.gap_to) {
            (Some(r), None) => match readings {
                None => return Ok(f64::NAN),
                Some(rd) => *rd.get(r.as_str()).with_context(|| {
                    let known: Vec<String> = rd.keys().map(|k| format!("`{k}`")).collect();
                    format!(
                        "key `length`: no reading `{r}` has been recorded yet (recorded: {}); record it in an earlier stage",
                        if known.is_empty() { "none".to_string() } else { known.join(", ") }
                    )
                })?,
            },
            (None, Some(w)) => {
                let other = WallProbe::new(w);
                (p.position(sim)? - other.position(sim).context("key `gap_to`")?).dot(&(-n))
            }
            (Some(_), Some(_)) => bail!("keys `length` and `gap_to` are both given; allowed: one of them"),
            (None, None) => bail!("key `length` (a reading) or `gap_to` (a wall) is missing"),
        };
        if !(l > 0.0 && l.is_finite()) {
            bail!("the reference length is {l} m; allowed: a finite length > 0");
        }
        Ok(l)
    }
}

/// A value measured on the simulation by an action, kept in the readings under `key`: measured
/// and recorded when the action runs, read back from the (checkpointed) readings when the
/// runner replays it on resume.
pub fn measured(
    sim: &Simulation,
    ctx: &mut ActionContext<'_>,
    key: &str,
    measure: impl FnOnce(&Simulation) -> anyhow::Result<f64>,
) -> anyhow::Result<f64> {
    if ctx.replay {
        if let Some(v) = ctx.readings.get(key) {
            return Ok(*v);
        }
    }
    let v = measure(sim)?;
    if !ctx.replay {
        ctx.readings.insert(key.to_string(), v);
    }
    Ok(v)
}

fn wall_of(sim: &Simulation, name: &str) -> anyhow::Result<usize> {
    let i = sim.wall_named(name).context("key `wall`")?;
    if crate::control::kinematics(sim.walls[i].as_ref()).is_none() {
        bail!(
            "key `wall`: wall `{name}` is a `{}`, which this action cannot move (allowed: plane, disc, rectangle, cylinder, mesh)",
            sim.walls[i].type_name()
        );
    }
    Ok(i)
}

#[typetag::serde(name = "strain_rate")]
impl StageAction for StrainRate {
    fn check(&self, sim: &Simulation) -> anyhow::Result<()> {
        wall_of(sim, &self.wall)?;
        if !(self.rate.is_finite() && self.rate != 0.0) {
            bail!("key `rate` = {} 1/s; allowed: a finite, non-zero strain rate", self.rate);
        }
        self.length(sim, None).map(|_| ())
    }
    fn apply(&self, sim: &mut Simulation, ctx: &mut ActionContext<'_>) -> anyhow::Result<()> {
        let i = wall_of(sim, &self.wall)?;
        let l = if self.gap_to.is_some() {
            // a gap measured on the simulation: recorded, so that the replay on resume (on a
            // simulation rebuilt from the scenario) uses the length the run used
            measured(sim, ctx, &format!("{}_strain_rate_length", self.wall), |sim| self.length(sim, None))?
        } else {
            self.length(sim, Some(ctx.readings))?
        };
        let n = self.probe().normal(sim)?;
        let v = n * (self.rate * l);
        let mut w = sim.wall_dyn_mut(i)?.keep_neighbours();
        let k = kinematics_mut(&mut *w).context("wall kinematics")?;
        set_motion(k, Motion::Velocity { velocity: [v.x, v.y, v.z] }).with_context(|| format!("wall `{}`", self.wall))
    }
}

/// `approach_wall = { wall, gap, normal? }`: teleports the wall along its normal `n` so that
/// its reference point lies `gap` (m) short of the particles: at max over particles of
/// (−n·x + r) + gap along −n (a platen lowered, at rest, to just above the bed's highest
/// particle). Its motion law is kept; the neighbour lists are rebuilt. For flat walls.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ApproachWall {
    /// Name of the wall.
    pub wall: String,
    /// Gap left between the wall and the nearest particle surface (m), ≥ 0.
    pub gap: f64,
    /// Unit normal towards the particles; default the wall's own.
    #[serde(default)]
    pub normal: Option<[f64; 3]>,
}

#[typetag::serde(name = "approach_wall")]
impl StageAction for ApproachWall {
    fn check(&self, sim: &Simulation) -> anyhow::Result<()> {
        wall_of(sim, &self.wall)?;
        if !(self.gap >= 0.0 && self.gap.is_finite()) {
            bail!("key `gap` = {} m; allowed: a finite value ≥ 0", self.gap);
        }
        WallProbe {
            wall: self.wall.clone(),
            normal: self.normal,
            area: None,
        }
        .normal(sim)
        .map(|_| ())
    }
    fn apply(&self, sim: &mut Simulation, _ctx: &mut ActionContext<'_>) -> anyhow::Result<()> {
        let i = wall_of(sim, &self.wall)?;
        let probe = WallProbe {
            wall: self.wall.clone(),
            normal: self.normal,
            area: None,
        };
        let n = probe.normal(sim)?;
        let u: Vec3 = -n;
        let reach = extent_along(&sim.particles, &u);
        if !reach.is_finite() {
            bail!("wall `{}`: there are no particles to approach", self.wall);
        }
        let now = probe.position(sim)?.dot(&u);
        let by = u * (reach + self.gap - now);
        let mut w = sim.wall_dyn_mut(i)?;
        let k = kinematics_mut(&mut *w).context("wall kinematics")?;
        k.offset += by;
        Ok(())
    }
}

dem_core::__private::inventory::submit! {
    StageDescriptor {
        kind: "stage action",
        name: "strain_rate",
        summary: "From now on the wall moves along its normal at rate · L: an engineering strain rate of a length L that is a recorded reading (`length`) or the gap to another wall (`gap_to`); rate > 0 compresses.",
        params: &[
            ParamDoc::required("wall", "-", "\"platen\"", "name of the wall"),
            ParamDoc::required("rate", "1/s", "1.0", "engineering strain rate, finite, non-zero; > 0 advances into the particles"),
            ParamDoc::required("length", "-", "", "name of the reading holding the reference length (m) (or `gap_to`)"),
            ParamDoc::required("gap_to", "-", "\"platen\"", "name of the opposite wall: L is the gap to it when the action runs (or `length`)"),
            ParamDoc::optional("normal", "-", "the wall's normal", "unit normal towards the particles"),
        ],
    }
}
dem_core::__private::inventory::submit! {
    StageDescriptor {
        kind: "stage action",
        name: "approach_wall",
        summary: "Teleports the wall along its normal to `gap` short of the nearest particle surface (a platen lowered, at rest, onto the bed); motion law kept, neighbour lists rebuilt.",
        params: &[
            ParamDoc::required("wall", "-", "\"platen\"", "name of the wall"),
            ParamDoc::required("gap", "m", "1e-5", "gap left to the nearest particle surface, ≥ 0"),
            ParamDoc::optional("normal", "-", "the wall's normal", "unit normal towards the particles"),
        ],
    }
}
