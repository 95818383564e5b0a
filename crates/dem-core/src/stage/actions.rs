//! The built-in stage actions of dem-core: remove or restore a wall, record a reading, change
//! the time step. Motion and servo actions live with the wall types (dem-geometry).

use super::{ActionContext, WallProbe};
use crate::law::ParamDoc;
use crate::Simulation;
use anyhow::{bail, Context};
use serde::{Deserialize, Serialize};

/// `remove_wall = "name"`: the wall stops taking part in contacts (a die lifted off a
/// sample); its contact history is dropped at the next neighbour rebuild, which is forced.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(transparent)]
pub struct RemoveWall(pub String);

/// `restore_wall = "name"`: a removed wall takes part in contacts again.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(transparent)]
pub struct RestoreWall(pub String);

fn set_active(sim: &mut Simulation, name: &str, active: bool) -> anyhow::Result<()> {
    let i = sim.wall_named(name)?;
    let mut w = sim.wall_dyn_mut(i)?;
    w.set_active(active).with_context(|| format!("wall `{name}`"))
}

crate::plugin! {
    /// Descriptor of `remove_wall`.
    pub const REMOVE_WALL = "remove_wall";
    summary = "`remove_wall = \"name\"`: the wall stops taking part in contacts (a die lifted off a sample).";
    params = &[
        ParamDoc::required("value", "-", "\"die\"", "name of the wall"),
    ];
    impl StageAction for RemoveWall {
        fn check(&self, sim: &Simulation) -> anyhow::Result<()> {
            sim.wall_named(&self.0).map(|_| ())
        }
        fn apply(&self, sim: &mut Simulation, _ctx: &mut ActionContext<'_>) -> anyhow::Result<()> {
            set_active(sim, &self.0, false)
        }
    }
}

crate::plugin! {
    /// Descriptor of `restore_wall`.
    pub const RESTORE_WALL = "restore_wall";
    summary = "`restore_wall = \"name\"`: a removed wall takes part in contacts again.";
    params = &[
        ParamDoc::required("value", "-", "\"die\"", "name of the wall"),
    ];
    impl StageAction for RestoreWall {
        fn check(&self, sim: &Simulation) -> anyhow::Result<()> {
            sim.wall_named(&self.0).map(|_| ())
        }
        fn apply(&self, sim: &mut Simulation, _ctx: &mut ActionContext<'_>) -> anyhow::Result<()> {
            set_active(sim, &self.0, true)
        }
    }
}

/// `record = { name, quantity, wall?, normal?, area?, id? }`: stores a reading under `name`
/// in the run's readings (summary.json). Quantities: `time` (s), `step`, `particles`,
/// `kinetic_energy` (J), `coordination` (particle-particle contacts per particle, −),
/// `bed_height` (mean top z + r of the highest 5 % of the particles, m; see
/// [`super::measure::bed_height`]), `mean_pull_off` (mean pull-off force magnitude of the
/// particle contacts, N); with `wall`: `wall_normal_force` (the compressive normal load summed
/// over the wall's contacts, N: a die's radial load; [`Simulation::wall_normal_force`]), `wall_force` (N, compressive), `wall_stress` (Pa),
/// `wall_x`, `wall_y`, `wall_z` (reference point, m), `wall_fx`, `wall_fy`, `wall_fz` (the
/// force of the particles on the wall, N, world axes); with `id` (a particle's stable id):
/// `particle_x`, `particle_y`, `particle_z` (centre, m), `particle_vx`, `particle_vy`,
/// `particle_vz` (m/s); with `ids = [first, last]` (the particles whose stable id is in that
/// inclusive range, e.g. a strain gauge's layer): `group_x`, `group_y`, `group_z` (mean centre,
/// m), `group_radial` (mean distance of their centres from the line through the group's
/// centroid along `axis`, default z, m: a lateral gauge — its relative change is the lateral
/// strain, extension positive), `group_count`.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RecordReading {
    /// Name of the reading (unique in the run; a later record replaces an earlier one).
    pub name: String,
    /// What to record (see the type's docs).
    pub quantity: String,
    /// The wall, for wall quantities.
    #[serde(default)]
    pub wall: Option<String>,
    /// Unit normal towards the particles; default the wall's own.
    #[serde(default)]
    pub normal: Option<[f64; 3]>,
    /// Area for `wall_stress` (m²); default the wall's own.
    #[serde(default)]
    pub area: Option<f64>,
    /// Stable id of the particle, for particle quantities.
    #[serde(default)]
    pub id: Option<u64>,
    /// Inclusive range of stable ids, for group quantities.
    #[serde(default)]
    pub ids: Option<[u64; 2]>,
    /// Axis of `group_radial` (normalised; default `[0, 0, 1]`).
    #[serde(default)]
    pub axis: Option<[f64; 3]>,
    /// Monitors only: the `_slope` reading is taken over the last `window` samples (a local
    /// tangent, e.g. a bed's stiffness at the end of its loading) instead of the whole stage.
    #[serde(default)]
    pub window: Option<u64>,
}

/// Quantities [`RecordReading`] knows.
pub const QUANTITIES: [&str; 27] = [
    "time",
    "step",
    "particles",
    "kinetic_energy",
    "coordination",
    "bed_height",
    "mean_pull_off",
    "wall_normal_force",
    "wall_force",
    "wall_stress",
    "wall_x",
    "wall_y",
    "wall_z",
    "wall_fx",
    "wall_fy",
    "wall_fz",
    "particle_x",
    "particle_y",
    "particle_z",
    "particle_vx",
    "particle_vy",
    "particle_vz",
    "group_x",
    "group_y",
    "group_z",
    "group_radial",
    "group_count",
];

impl RecordReading {
    /// The wall probe of a wall quantity (`None` for other quantities).
    pub(crate) fn probe(&self) -> anyhow::Result<Option<WallProbe>> {
        let wall_q = self.quantity.starts_with("wall_");
        match (&self.wall, wall_q) {
            (Some(w), true) => Ok(Some(WallProbe {
                wall: w.clone(),
                normal: self.normal,
                area: self.area,
            })),
            (None, true) => bail!("key `wall`: quantity `{}` needs the wall's name", self.quantity),
            (Some(_), false) => bail!("key `wall`: quantity `{}` is not a wall quantity; leave `wall` out", self.quantity),
            (None, false) => Ok(None),
        }
    }

    /// Index of the particle `id` for particle quantities.
    fn particle(&self, sim: &Simulation) -> anyhow::Result<Option<usize>> {
        let q = self.quantity.starts_with("particle_");
        match (self.id, q) {
            (Some(id), true) => match sim.particles.find(id) {
                Some(k) => Ok(Some(k)),
                None => bail!("key `id` = {id}: no particle has this id (ids are the stable ids of the particle sources)"),
            },
            (None, true) => bail!("key `id`: quantity `{}` needs the particle's id", self.quantity),
            (Some(_), false) => bail!("key `id`: quantity `{}` is not a particle quantity; leave `id` out", self.quantity),
            (None, false) => Ok(None),
        }
    }

    /// The quantity's current value (see the type's docs for the units).
    pub fn value(&self, sim: &Simulation) -> anyhow::Result<f64> {
        if self.axis.is_some() && self.quantity != "group_radial" {
            bail!("key `axis`: only quantity `group_radial` takes an axis; leave it out");
        }
        match (self.quantity.strip_prefix("group_"), self.ids) {
            (Some(rest), Some([a, b])) => return super::measure::group_value(sim, rest, a, b, self.axis),
            (Some(_), None) => bail!(
                "key `ids`: quantity `{}` needs `ids = [first, last]` (stable ids, inclusive)",
                self.quantity
            ),
            (None, Some(_)) => bail!("key `ids`: quantity `{}` is not a group quantity; leave `ids` out", self.quantity),
            (None, None) => {}
        }
        let k = self.particle(sim)?;
        let pk = || k.context("key `id` missing");
        if let Some(rest) = self.quantity.strip_prefix("particle_") {
            let p = &sim.particles;
            return Ok(match rest {
                "x" => p.pos[pk()?].x,
                "y" => p.pos[pk()?].y,
                "z" => p.pos[pk()?].z,
                "vx" => p.vel[pk()?].x,
                "vy" => p.vel[pk()?].y,
                "vz" => p.vel[pk()?].z,
                _ => bail!(
                    "key `quantity` = \"{}\"; allowed: {}",
                    self.quantity,
                    QUANTITIES.iter().map(|q| format!("\"{q}\"")).collect::<Vec<_>>().join(", ")
                ),
            });
        }
        let probe = self.probe()?;
        let p = || probe.as_ref().context("key `wall` missing");
        Ok(match self.quantity.as_str() {
            "time" => sim.time,
            "step" => sim.step_count as f64,
            "particles" => sim.particles.len() as f64,
            "kinetic_energy" => sim.kinetic_energy(),
            "coordination" => sim.coordination(),
            "bed_height" => super::measure::bed_height(&sim.particles),
            "mean_pull_off" => sim.mean_pull_off(),
            "wall_normal_force" => sim.wall_normal_force(p()?.index(sim)?),
            "wall_force" => p()?.force(sim)?,
            "wall_stress" => p()?.stress(sim)?,
            "wall_x" => p()?.position(sim)?.x,
            "wall_y" => p()?.position(sim)?.y,
            "wall_z" => p()?.position(sim)?.z,
            "wall_fx" | "wall_fy" | "wall_fz" => {
                let i = p()?.index(sim)?;
                let f = sim.wall_loads.get(i).map(|l| l.force).unwrap_or_default();
                f[(self.quantity.as_bytes()[6] - b'x') as usize]
            }
            q => bail!(
                "key `quantity` = \"{q}\"; allowed: {}",
                QUANTITIES.iter().map(|q| format!("\"{q}\"")).collect::<Vec<_>>().join(", ")
            ),
        })
    }
}

crate::plugin! {
    /// Descriptor of `record`.
    pub const RECORD = "record";
    summary = "Stores a reading in the run's readings (summary.json `readings`).";
    params = &[
        ParamDoc::required("name", "-", "\"sigma_peak\"", "name of the reading"),
        ParamDoc::required("quantity", "-", "\"time\"", "time, step, particles, kinetic_energy (J), coordination, bed_height (m), mean_pull_off (N), wall_normal_force (N), wall_force (N), wall_stress (Pa), wall_x, wall_y, wall_z (m), wall_fx, wall_fy, wall_fz (N), particle_x, particle_y, particle_z (m), particle_vx, particle_vy, particle_vz (m/s), group_x, group_y, group_z, group_radial (m), group_count"),
        ParamDoc::optional("wall", "-", "none", "the wall, for wall quantities (and only for them)").with_example("\"platen\""),
        ParamDoc::optional("normal", "-", "the wall's normal", "unit normal towards the particles").with_example("[0, 0, -1]"),
        ParamDoc::optional("area", "m²", "the wall's area", "area for wall_stress, > 0").with_example("1e-4"),
        ParamDoc::optional("id", "-", "none", "stable id of the particle, for particle quantities (and only for them)").with_example("1"),
        ParamDoc::optional("ids", "-", "none", "[first, last]: inclusive stable-id range, for group quantities (and only for them)").with_example("[0, 99]"),
        ParamDoc::optional("axis", "-", "[0, 0, 1]", "axis of group_radial").with_example("[0, 0, 1]"),
        ParamDoc::optional("window", "-", "none", "monitors only (refused here): the `_slope` reading over the last `window` samples, ≥ 1"),
    ];
    impl StageAction for RecordReading {
        fn check(&self, sim: &Simulation) -> anyhow::Result<()> {
            if self.name.trim().is_empty() {
                bail!("key `name`: empty; allowed: a non-empty name for the reading");
            }
            if self.window.is_some() {
                bail!("key `window`: only a stage monitor takes a slope window; leave it out of `record`");
            }
            if !QUANTITIES.contains(&self.quantity.as_str())
                || self.quantity.starts_with("particle_")
                || self.quantity.starts_with("group_")
                || self.ids.is_some()
                || self.axis.is_some()
            {
                self.value(sim)?;
            }
            if let Some(p) = self.probe()? {
                if self.quantity == "wall_normal_force" {
                    // summed along each contact's own normal: no wall normal needed
                    p.index(sim)?;
                } else {
                    p.check(sim, self.quantity == "wall_stress")?;
                }
            }
            Ok(())
        }
        fn apply(&self, sim: &mut Simulation, ctx: &mut ActionContext<'_>) -> anyhow::Result<()> {
            if ctx.replay {
                return Ok(());
            }
            let v = self.value(sim)?;
            ctx.readings.insert(self.name.clone(), v);
            Ok(())
        }
    }
}

/// `set_dt = { dt, force? }`: changes the time step (s), refused above the stability limit
/// unless `force = true`.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SetTimeStep {
    /// The new time step (s), > 0.
    pub dt: f64,
    /// Accept a step above the stability limit; default false.
    #[serde(default)]
    pub force: bool,
}

crate::plugin! {
    /// Descriptor of `set_dt`.
    pub const SET_DT = "set_dt";
    summary = "Changes the time step, refused above the stability limit unless `force = true`.";
    params = &[
        ParamDoc::required("dt", "s", "1e-6", "time step, > 0"),
        ParamDoc::optional("force", "-", "false", "accept a step above the stability limit"),
    ];
    impl StageAction for SetTimeStep {
        fn check(&self, sim: &Simulation) -> anyhow::Result<()> {
            if !(self.dt > 0.0 && self.dt.is_finite()) {
                bail!("key `dt` = {} s; allowed: a finite value > 0", self.dt);
            }
            let (limit, by) = sim.time_step_limit();
            if self.dt > limit && !self.force {
                bail!(
                    "key `dt` = {:.4e} s is above the stability limit {limit:.4e} s set by {by} (for the particles at the start); \
                     allowed: dt ≤ {limit:.4e} s, or `force = true` to run it anyway",
                    self.dt
                );
            }
            Ok(())
        }
        /// On replay (resume) the step is set without the stability check: the run checked it
        /// when the action first ran, and the checkpoint restores the step afterwards.
        fn apply(&self, sim: &mut Simulation, ctx: &mut ActionContext<'_>) -> anyhow::Result<()> {
            sim.set_dt(self.dt, self.force || ctx.replay).context("key `dt`")
        }
    }
}
