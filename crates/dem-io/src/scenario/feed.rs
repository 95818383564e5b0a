//! Insertion and deletion between steps: what `[[insertion]]` and `[[deletion]]` do during a
//! run (see [`super::insertion`] for the keys and the decisions behind them).
//!
//! [`Scenario::insert_and_delete`] is called at every step boundary, step 0 included (the
//! runner calls it right after each step, before the stage conditions and the outputs).
//! Deletion comes first: every free particle (not `fixed`) whose centre lies in an active
//! deletion region is removed. Then each insertion source whose batch is due places its
//! particles (`RateSource::batch` of dem-geometry) clear of every particle, periodic images included, of the
//! particles placed by the sources before it in the same batch, and of every active wall (a
//! candidate centre is taken only at a distance ≥ r from each wall). New particles start with
//! the source's velocity and their weight as force (the force pass of a particle touching
//! nothing), so the first half-kick already feels gravity. Any change rebuilds the neighbour
//! lists at once.
//!
//! The state (next id, each source's [`RateState`], each deletion's count and mass) lives in
//! a force hook ([`FeedHook`], which adds no force) so that checkpoints carry it.

use super::insertion::shape::random_rotation;
use super::insertion::Plan;
use super::Scenario;
use dem_core::clump::ClumpTemplate;
use dem_core::hook::{ForceHook, HookContext};
use dem_core::stage::Readings;
use dem_core::{HookId, Particles, Simulation, SimulationBuilder, UnitQuaternion, Vec3};
use dem_geometry::insertion::{batch_seed, sphere_volume, Rate, RateState, Rng, SizeDistribution, Sphere};

/// What insertion and deletion have done so far.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FeedState {
    /// The id the next inserted particle gets (ids are never reused).
    pub next_id: u64,
    /// Each insertion source's state, in file order.
    pub sources: Vec<RateState>,
    /// Each deletion region's removed (count, mass in kg), in file order.
    pub deleted: Vec<(u64, f64)>,
}

/// The force hook holding [`FeedState`] for checkpoints; it adds no force.
#[derive(Debug)]
pub struct FeedHook {
    /// The state.
    pub state: FeedState,
}

impl ForceHook for FeedHook {
    fn name(&self) -> &str {
        "insertion"
    }
    fn as_any(&self) -> Option<&dyn std::any::Any> {
        Some(self)
    }
    fn as_any_mut(&mut self) -> Option<&mut dyn std::any::Any> {
        Some(self)
    }
    fn apply(&mut self, _ctx: &mut HookContext<'_>) -> anyhow::Result<()> {
        Ok(())
    }
    fn state(&self) -> Vec<f64> {
        let s = &self.state;
        let mut w = vec![
            (s.next_id & 0xffff_ffff) as f64,
            (s.next_id >> 32) as f64,
            s.sources.len() as f64,
            s.deleted.len() as f64,
        ];
        for src in &s.sources {
            src.to_words(&mut w);
        }
        for (n, m) in &s.deleted {
            w.extend_from_slice(&[*n as f64, *m]);
        }
        w
    }
    fn set_state(&mut self, w: &[f64]) -> anyhow::Result<()> {
        let bad = || anyhow::anyhow!("checkpoint: corrupt insertion state ({} words)", w.len());
        if w.len() < 4 || w[..4].iter().any(|x| !(*x >= 0.0 && x.fract() == 0.0 && *x < 4.3e9)) {
            return Err(bad());
        }
        let (ns, nd) = (w[2] as usize, w[3] as usize);
        if ns != self.state.sources.len() || nd != self.state.deleted.len() {
            anyhow::bail!(
                "checkpoint: {ns} insertion sources and {nd} deletion regions, the scenario has {} and {}",
                self.state.sources.len(),
                self.state.deleted.len()
            );
        }
        let next_id = (w[0] as u64) | ((w[1] as u64) << 32);
        let mut rest = &w[4..];
        let mut sources = Vec::with_capacity(ns);
        for _ in 0..ns {
            let (s, r) = RateState::from_words(rest)?;
            sources.push(s);
            rest = r;
        }
        if rest.len() != 2 * nd {
            return Err(bad());
        }
        let deleted = rest.chunks(2).map(|c| (c[0] as u64, c[1])).collect();
        self.state = FeedState { next_id, sources, deleted };
        Ok(())
    }
}

/// A scenario's insertion sources and deletion regions, with the hook that holds their state.
#[derive(Debug)]
pub struct Feed {
    /// What is inserted and deleted.
    pub plan: Plan,
    /// The state's hook in the simulation.
    pub hook: HookId<FeedHook>,
    /// Per insertion source of a one-size clump template, its clump (built once).
    clumps: Vec<Option<ClumpTemplate>>,
}

/// Salt of the orientation generator of a clump source (the batch seed of the placement is
/// `batch_seed(seed, step)`; the orientations use `batch_seed(seed ^ ROTATION_SALT, step)`).
const ROTATION_SALT: u64 = 0x636c_756d_7073_0001;

/// A clump due to be added after the batch's spheres.
struct NewClump {
    template: ClumpTemplate,
    material: u16,
    x: Vec3,
    q: UnitQuaternion<f64>,
    v: Vec3,
}

impl Feed {
    /// Adds the state hook to the simulation being built; `next_id` is the first id to give.
    pub(super) fn attach(plan: Plan, b: &mut SimulationBuilder, next_id: u64) -> Self {
        let state = FeedState {
            next_id,
            sources: vec![RateState::default(); plan.insertions.len()],
            deleted: vec![(0, 0.0); plan.deletions.len()],
        };
        let hook = b.add_hook(FeedHook { state });
        let clumps = plan
            .insertions
            .iter()
            .map(|s| {
                let t = &plan.templates[s.template];
                match (&t.clump, &t.distribution) {
                    (Some(c), SizeDistribution::Constant { radius }) => c.shape.template(*radius, t.density, c.mode).ok(),
                    _ => None,
                }
            })
            .collect();
        Self { plan, hook, clumps }
    }

    /// The state so far.
    pub fn state<'a>(&self, sim: &'a Simulation) -> anyhow::Result<&'a FeedState> {
        Ok(&sim.hook(self.hook)?.state)
    }

    /// Deletes and inserts what is due at the simulation's current step (see the module docs)
    /// and updates the readings.
    pub fn between_steps(&self, sim: &mut Simulation, readings: &mut Readings) -> anyhow::Result<()> {
        let mut st = std::mem::take(&mut sim.hook_mut(self.hook)?.state);
        let res = self.apply(sim, &mut st, readings);
        sim.hook_mut(self.hook)?.state = st;
        res
    }

    fn apply(&self, sim: &mut Simulation, st: &mut FeedState, readings: &mut Readings) -> anyhow::Result<()> {
        let (step, time, dt) = (sim.step_count, sim.time, sim.dt);
        for s in &self.plan.insertions {
            for k in ["inserted_mass", "inserted_count"] {
                readings.entry(format!("{}_{k}", s.name)).or_insert(0.0);
            }
        }
        for d in &self.plan.deletions {
            for k in ["deleted_mass", "deleted_count"] {
                readings.entry(format!("{}_{k}", d.name)).or_insert(0.0);
            }
        }
        self.delete(sim, st, readings)?;
        let mut added: Vec<Sphere> = Vec::new();
        let mut p = Particles::default();
        let mut clumps: Vec<NewClump> = Vec::new();
        for (i, s) in self.plan.insertions.iter().enumerate() {
            let src = &s.source;
            let state = &mut st.sources[i];
            if !src.is_batch_step(state, step, time, dt) {
                continue;
            }
            let (lo, hi) = src.region.bounds();
            let mut existing = images_near(sim, lo, hi);
            existing.extend(added.iter().filter(|x| overlaps_box(x, lo, hi)));
            let walls = &sim.walls;
            let accept = |x: &Vec3, r: f64| walls.iter().all(|w| !w.active() || w.query(x).distance >= r);
            let was_capped = state.capped;
            let batch = src.batch(state, step, time, dt, &existing, &accept)?;
            if let Some(kind) = &self.plan.templates[s.template].clump {
                let t = &self.plan.templates[s.template];
                let mut rng = Rng::new(batch_seed(src.seed ^ ROTATION_SALT, step));
                for sph in &batch.spheres {
                    let q = random_rotation([rng.uniform(), rng.uniform(), rng.uniform()]);
                    let template = match &self.clumps[i] {
                        Some(c) => c.clone(),
                        None => kind
                            .shape
                            .template(kind.size_of(sph.radius), t.density, kind.mode)
                            .map_err(|e| anyhow::anyhow!("insertion `{}`: clump of template `{}`: {e}", s.name, t.name))?,
                    };
                    clumps.push(NewClump {
                        template,
                        material: s.material,
                        x: sph.pos,
                        q,
                        v: s.velocity,
                    });
                    added.push(*sph);
                }
            }
            for sph in batch.spheres.iter().filter(|_| self.plan.templates[s.template].clump.is_none()) {
                let id = st.next_id;
                st.next_id = id
                    .checked_add(1)
                    .ok_or_else(|| anyhow::anyhow!("insertion `{}`: particle ids run past {}", s.name, u64::MAX))?;
                let m = s.source.density * sphere_volume(sph.radius);
                let k = p.len();
                p.push(
                    id,
                    sph.pos,
                    s.velocity,
                    Vec3::zeros(),
                    sph.radius,
                    m,
                    0.4 * m * sph.radius * sph.radius,
                    s.material,
                );
                p.force[k] = sim.gravity * m;
                added.push(*sph);
            }
            readings.insert(format!("{}_inserted_mass", s.name), state.placed_mass);
            readings.insert(format!("{}_inserted_count", s.name), state.placed_count as f64);
            if batch.capped && !was_capped {
                tracing::warn!(
                    "insertion `{}`: at t = {time:.6} s the region is full: {} particles wait for a free place ({} attempts each \
                     per batch); the requested rate cannot be met while they wait. Use a larger region, a faster `velocity` to \
                     clear it, or a lower rate",
                    s.name,
                    batch.deferred,
                    src.max_attempts
                );
            }
            if batch.closing {
                self.report_window(i, state, readings);
            }
        }
        if !p.is_empty() {
            sim.add_particles(p)?;
        }
        // the clumps' first half-kick has no force yet (their weight comes with the next force
        // pass); member ids follow every id in use, and the sphere ids continue after them
        for c in clumps {
            let id = sim.add_clump(&c.template, c.material, c.x, c.q, c.v, Vec3::zeros())?;
            if let Some(m) = sim.clump(id).and_then(|c| c.member_ids().iter().max().copied()) {
                st.next_id = st.next_id.max(m.saturating_add(1));
            }
        }
        Ok(())
    }

    /// Removes the free particles inside active deletion regions.
    fn delete(&self, sim: &mut Simulation, st: &mut FeedState, readings: &mut Readings) -> anyhow::Result<()> {
        let (time, dt) = (sim.time, sim.dt);
        let active: Vec<usize> = (0..self.plan.deletions.len())
            .filter(|&d| {
                let del = &self.plan.deletions[d];
                time >= del.start - 0.5 * dt && time < del.end - 0.5 * dt
            })
            .collect();
        if active.is_empty() {
            return Ok(());
        }
        let mut hit = vec![false; self.plan.deletions.len()];
        // a clump goes whole when its centre of mass is inside (counted once, its mass M)
        let mut clump_gone = vec![false; sim.clumps().len()];
        for (c, cl) in sim.clumps().iter().enumerate().filter(|(_, c)| c.is_alive()) {
            let mut x = cl.body().x;
            sim.domain.wrap(&mut x);
            if let Some(&d) = active.iter().find(|&&d| self.plan.deletions[d].region.contains(&x)) {
                clump_gone[c] = true;
                st.deleted[d].0 += 1;
                st.deleted[d].1 += cl.body().mass();
                hit[d] = true;
            }
        }
        let p = &sim.particles;
        let mut keep: Vec<u32> = Vec::with_capacity(p.len());
        for k in 0..p.len() {
            if let Some(c) = sim.clump_of(k) {
                if !clump_gone[c.index()] {
                    keep.push(k as u32);
                }
                continue;
            }
            // positions drift past a periodic face between rebuilds: test the wrapped one
            let mut x = p.pos[k];
            sim.domain.wrap(&mut x);
            let gone = if p.inv_mass[k] > 0.0 {
                active.iter().find(|&&d| self.plan.deletions[d].region.contains(&x))
            } else {
                None
            };
            match gone {
                Some(&d) => {
                    st.deleted[d].0 += 1;
                    st.deleted[d].1 += p.mass[k];
                    hit[d] = true;
                }
                None => keep.push(k as u32),
            }
        }
        if keep.len() == p.len() {
            return Ok(());
        }
        for (d, del) in self.plan.deletions.iter().enumerate().filter(|(d, _)| hit[*d]) {
            readings.insert(format!("{}_deleted_mass", del.name), st.deleted[d].1);
            readings.insert(format!("{}_deleted_count", del.name), st.deleted[d].0 as f64);
        }
        tracing::debug!("step {}: deleted {} particle(s)", sim.step_count, p.len() - keep.len());
        sim.particles.permute(&keep);
        sim.particles.n_local = sim.particles.len();
        sim.rebuild()
    }

    /// The readings and the message of source `i` when its window has closed.
    fn report_window(&self, i: usize, st: &RateState, readings: &mut Readings) {
        let s = &self.plan.insertions[i];
        let src = &s.source;
        let rate = st.window_mass / src.duration();
        readings.insert(format!("{}_mass_rate", s.name), rate);
        let (got, want, unit) = match src.rate {
            Rate::Mass(r) => (st.window_mass, r * src.duration(), "kg"),
            Rate::Number(r) => (st.placed_count as f64, (r * src.duration() + 1e-9).floor(), "particles"),
        };
        if got < 0.99 * want {
            tracing::warn!(
                "insertion `{}`: {got:e} of {want:e} {unit} inserted by t = {} s ({:.1} %): the region was too full for the \
                 requested rate; {} particles still wait and are retried",
                s.name,
                src.end,
                100.0 * got / want,
                st.pending.len()
            );
        } else {
            tracing::info!(
                "insertion `{}`: {:e} kg in {} particles over [{}, {}] s: {rate:.6e} kg/s",
                s.name,
                st.window_mass,
                st.placed_count,
                src.start,
                src.end
            );
        }
    }
}

/// Does sphere `s` reach into the box [lo, hi]?
fn overlaps_box(s: &Sphere, lo: Vec3, hi: Vec3) -> bool {
    (0..3).all(|a| s.pos[a] + s.radius > lo[a] && s.pos[a] - s.radius < hi[a])
}

/// The particles reaching into the box [lo, hi], with their periodic images.
fn images_near(sim: &Simulation, lo: Vec3, hi: Vec3) -> Vec<Sphere> {
    let d = &sim.domain;
    let len = d.lengths();
    let p = &sim.particles;
    let mut out = Vec::new();
    for k in 0..p.len() {
        let (x, r) = (p.pos[k], p.radius[k]);
        let mut shifts: [Vec<f64>; 3] = Default::default();
        for a in 0..3 {
            let cands: &[f64] = if d.periodic[a] { &[0.0, 1.0, -1.0] } else { &[0.0] };
            for &c in cands {
                let y = x[a] + c * len[a];
                if y + r > lo[a] && y - r < hi[a] {
                    shifts[a].push(c * len[a]);
                }
            }
        }
        for &sx in &shifts[0] {
            for &sy in &shifts[1] {
                for &sz in &shifts[2] {
                    out.push(Sphere {
                        pos: x + Vec3::new(sx, sy, sz),
                        radius: r,
                    });
                }
            }
        }
    }
    out
}

impl Scenario {
    /// Does the scenario have clumps, now or from an `[[insertion]]` of a clump template?
    /// (Its snapshots then carry the clump columns and a clump table.)
    pub fn has_clumps(&self) -> bool {
        !self.sim.clumps().is_empty()
            || self
                .feed
                .as_ref()
                .is_some_and(|f| f.plan.insertions.iter().any(|s| f.plan.templates[s.template].clump.is_some()))
    }

    /// Deletes and inserts what the scenario's `[[deletion]]` and `[[insertion]]` tables make
    /// due at the current step, recording readings (see [`Feed::between_steps`]); nothing
    /// without them. A driver that steps the simulation itself calls this after every step
    /// (and once before the first).
    pub fn insert_and_delete(&mut self, readings: &mut Readings) -> anyhow::Result<()> {
        match &self.feed {
            Some(f) => f.between_steps(&mut self.sim, readings),
            None => Ok(()),
        }
    }
}
