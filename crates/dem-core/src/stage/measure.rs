//! Measurements on the particle bed that lab programs need between stages: the bed's surface
//! height, the summed normal force on a wall, the mean pull-off force of the contacts, and the
//! `bed_settled` condition (the bed has stopped moving), and the group gauges (mean position
//! and lateral spread of an id range: a strain gauge's layer).

use super::{StageClock, StageCondition, StageConditionConfig, StageDescriptor};
use crate::law::ParamDoc;
use crate::{Particles, Simulation, Vec3};
use anyhow::bail;
use serde::{Deserialize, Serialize};

/// Fraction of the particles whose tops define the bed height ([`bed_height`]).
pub const BED_TOP_FRACTION: f64 = 0.05;

/// Bed height (m): the mean of the top heights z + r of the highest [`BED_TOP_FRACTION`] of
/// the particles (at least one particle), a surface height robust against a few particles
/// standing proud of a rough cohesive bed. 0 for no particles.
pub fn bed_height(p: &Particles) -> f64 {
    if p.is_empty() {
        return 0.0;
    }
    let mut tops: Vec<f64> = (0..p.len()).map(|k| p.pos[k].z + p.radius[k]).collect();
    tops.sort_by(|a, b| b.total_cmp(a));
    let n = ((tops.len() as f64 * BED_TOP_FRACTION) as usize).max(1);
    tops[..n].iter().sum::<f64>() / n as f64
}

/// Largest extent of the particles along the unit vector `u`: max over particles of x·u + r (m;
/// −∞ for no particles).
pub fn extent_along(p: &Particles, u: &Vec3) -> f64 {
    (0..p.len())
        .map(|k| p.pos[k].dot(u) + p.radius[k])
        .fold(f64::NEG_INFINITY, f64::max)
}

impl Simulation {
    /// Compressive normal force on wall `index` (N, ≥ 0 when the particles press on it): the
    /// sum over its contacts of the force of the particle on the wall along the wall's local
    /// normal at the contact (from the contact point towards the particle centre), from the
    /// last force pass. For a plane it equals −F·n; for a die (a cylinder) it is the radial
    /// load, whose sum as a vector would cancel.
    pub fn wall_normal_force(&self, index: usize) -> f64 {
        let mut f = 0.0;
        for (w, k, force, point) in self.wall_contact_forces() {
            if w as usize == index {
                let d = self.particles.pos[k as usize] - point;
                let n = d.norm();
                if n > 0.0 {
                    // `force` acts on the particle; the wall feels its opposite
                    f += force.dot(&d) / n;
                }
            }
        }
        f
    }

    /// Mean magnitude of the pull-off force of the particle-particle contacts in overlap (N;
    /// 0 without contacts): [`Simulation::contact_pull_off_forces`] with 40 decrements.
    pub fn mean_pull_off(&self) -> f64 {
        let po = self.contact_pull_off_forces(40);
        if po.is_empty() {
            0.0
        } else {
            -po.iter().sum::<f64>() / po.len() as f64
        }
    }
}

/// `bed_settled = { displacement, every?, after? }`: the bed has stopped moving: over the last
/// `every` steps the mean displacement of the particles (matched by their stable ids) is below
/// `displacement` (m). Tested every `every` steps of the stage once `after` seconds of it have
/// passed (the first test compares with the positions `every` steps before). The criterion
/// cohesive fills reach: an open adhesive packing keeps a small elastic ringing (its kinetic
/// energy stays well above a settled value) while its particles no longer move.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct BedSettled {
    /// Largest mean displacement over `every` steps (m), > 0.
    pub displacement: f64,
    /// Steps between two tests, ≥ 1; default 500.
    #[serde(default = "default_every")]
    pub every: u64,
    /// No test before this time into the stage (s), ≥ 0; default 0.
    #[serde(default)]
    pub after: f64,
}

fn default_every() -> u64 {
    500
}

struct Settle {
    cfg: BedSettled,
    /// (id, x, y, z) of every particle at the last test, sorted by id.
    before: Vec<(u64, Vec3)>,
    last: f64,
}

fn by_id(p: &Particles) -> Vec<(u64, Vec3)> {
    let mut v: Vec<(u64, Vec3)> = (0..p.len()).map(|k| (p.id[k], p.pos[k])).collect();
    v.sort_by_key(|e| e.0);
    v
}

/// A group quantity of the particles whose stable id lies in `[first, last]`: `rest` is the
/// quantity's name after `group_`: `x`, `y`, `z` (mean centre, m), `radial` (mean distance of
/// the centres from the line through their centroid along `axis`, default z, m) or `count`.
/// An empty group is an error naming the range (a gauge whose particles were all deleted).
pub fn group_value(sim: &Simulation, rest: &str, first: u64, last: u64, axis: Option<[f64; 3]>) -> anyhow::Result<f64> {
    if first > last {
        bail!("key `ids` = [{first}, {last}]; allowed: [first, last] with first ≤ last");
    }
    let p = &sim.particles;
    let members: Vec<usize> = (0..p.len()).filter(|&k| (first..=last).contains(&p.id[k])).collect();
    if rest == "count" {
        return Ok(members.len() as f64);
    }
    if !matches!(rest, "x" | "y" | "z" | "radial") {
        bail!("key `quantity` = \"group_{rest}\"; allowed: \"group_x\", \"group_y\", \"group_z\", \"group_radial\", \"group_count\"");
    }
    if members.is_empty() {
        bail!("key `ids` = [{first}, {last}]: no particle has an id in this range");
    }
    let n = members.len() as f64;
    let c = members.iter().map(|&k| p.pos[k]).sum::<Vec3>() / n;
    Ok(match rest {
        "x" => c.x,
        "y" => c.y,
        "z" => c.z,
        _ => {
            let a = Vec3::from(axis.unwrap_or([0.0, 0.0, 1.0]));
            let norm = a.norm();
            if !(norm.is_finite() && norm > 0.0) {
                bail!("key `axis` = {a:?}; allowed: a finite non-zero vector");
            }
            let a = a / norm;
            members
                .iter()
                .map(|&k| {
                    let d = p.pos[k] - c;
                    (d - a * d.dot(&a)).norm()
                })
                .sum::<f64>()
                / n
        }
    })
}

/// Mean displacement (m) of the particles of `p` from `before` (matched by id; particles
/// added or removed since are left out).
pub fn mean_displacement(before: &[(u64, Vec3)], p: &Particles) -> f64 {
    let now = by_id(p);
    let (mut sum, mut n) = (0.0, 0usize);
    let (mut i, mut j) = (0, 0);
    while i < before.len() && j < now.len() {
        match before[i].0.cmp(&now[j].0) {
            std::cmp::Ordering::Less => i += 1,
            std::cmp::Ordering::Greater => j += 1,
            std::cmp::Ordering::Equal => {
                sum += (now[j].1 - before[i].1).norm();
                n += 1;
                i += 1;
                j += 1;
            }
        }
    }
    sum / n.max(1) as f64
}

impl StageCondition for Settle {
    fn describe(&self) -> String {
        format!(
            "mean particle displacement over {} steps < {:e} m",
            self.cfg.every, self.cfg.displacement
        )
    }
    fn start(&mut self, sim: &Simulation) -> anyhow::Result<()> {
        self.before = by_id(&sim.particles);
        self.last = f64::NAN;
        Ok(())
    }
    fn check(&mut self, sim: &Simulation, clock: &StageClock) -> anyhow::Result<Option<String>> {
        if clock.steps == 0 || !clock.steps.is_multiple_of(self.cfg.every) {
            return Ok(None);
        }
        let d = mean_displacement(&self.before, &sim.particles);
        self.before = by_id(&sim.particles);
        self.last = d;
        let due = clock.time >= self.cfg.after - 0.5 * sim.dt;
        Ok((due && d < self.cfg.displacement).then(|| format!("{} (now {d:.4e} m)", self.describe())))
    }
    fn state(&self) -> Vec<f64> {
        let mut s = Vec::with_capacity(1 + 4 * self.before.len());
        s.push(self.last);
        for (id, x) in &self.before {
            // stable ids are below 2^53 (exact as f64)
            s.push(*id as f64);
            s.extend([x.x, x.y, x.z]);
        }
        s
    }
    fn set_state(&mut self, s: &[f64]) -> anyhow::Result<()> {
        if s.is_empty() || !(s.len() - 1).is_multiple_of(4) {
            bail!(
                "{}: the checkpoint holds {} state values, expected 1 + 4 per particle",
                self.describe(),
                s.len()
            );
        }
        self.last = s[0];
        self.before = s[1..].chunks_exact(4).map(|c| (c[0] as u64, Vec3::new(c[1], c[2], c[3]))).collect();
        Ok(())
    }
}

#[typetag::serde(name = "bed_settled")]
impl StageConditionConfig for BedSettled {
    fn build(&self, _sim: &Simulation) -> anyhow::Result<Box<dyn StageCondition>> {
        if !(self.displacement > 0.0 && self.displacement.is_finite()) {
            bail!("key `displacement` = {} m; allowed: a finite value > 0", self.displacement);
        }
        if self.every == 0 {
            bail!("key `every` = 0; allowed: at least 1 step");
        }
        if !(self.after >= 0.0 && self.after.is_finite()) {
            bail!("key `after` = {} s; allowed: a finite value ≥ 0", self.after);
        }
        Ok(Box::new(Settle {
            cfg: self.clone(),
            before: Vec::new(),
            last: f64::NAN,
        }))
    }
}

inventory::submit! {
    StageDescriptor {
        kind: "stage condition",
        name: "bed_settled",
        summary: "Ends the stage when the mean particle displacement over the last `every` steps is below `displacement` (the bed has stopped moving; the criterion cohesive fills reach).",
        params: &[
            ParamDoc::required("displacement", "m", "1e-7", "largest mean displacement over `every` steps, > 0"),
            ParamDoc::optional("every", "-", "500", "steps between two tests, ≥ 1"),
            ParamDoc::optional("after", "s", "0", "no test before this time into the stage, ≥ 0"),
        ],
    }
}
