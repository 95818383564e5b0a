//! The bond runtime: every bond of one model stored as arrays (ids, reference state, strengths,
//! broken flags, per-bond history), applied as a [`ForceHook`] after the contact forces.
//!
//! Determinism: per-bond forces (and history updates) are computed in parallel into arrays
//! aligned with the bonds, then checked for failure by the [`FailureRule`] and added to the
//! particles serially in bond order (bonds are kept sorted by their id pair), so results do not
//! depend on the number of threads.
//!
//! The simulation owns the hook: [`attach`] adds a [`BondHook`] through
//! [`SimulationBuilder::add_hook`] and returns its typed [`HookId`], through which a caller reads
//! counts, break events and per-bond forces between steps (`sim.hook(id)?.bonds()`) or changes
//! the set (`sim.hook_mut(id)?.bonds_mut()`). Every break is also reported once as a
//! [`HookEvent`] by [`ForceHook::drain_events`].

mod state;

use dem_core::bond::{BondEnd, BondForces, BondModel, BondReference, BondState, FailureRule};
use dem_core::hook::{ForceHook, HookContext, HookEvent};
use dem_core::neighbour::CellGrid;
use dem_core::store::Key;
use dem_core::{Domain, HookId, Particles, SimulationBuilder, Vec3};
use rayon::prelude::*;
use std::collections::{BTreeSet, HashMap};

pub use crate::strength::Strengths;
pub use dem_core::bond::FailureMode;

/// Which pairs are bonded at creation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Criterion {
    /// `|x_b − x_a| ≤ μ_c (r_a + r_b)` (contact-radius multiplier μ_c ≥ 1).
    ContactRadius(f64),
    /// `|x_b − x_a| − r_a − r_b ≤ g` (absolute gap tolerance g ≥ 0, m).
    Gap(f64),
}

impl Criterion {
    /// True when a pair of radii `ra`, `rb` at distance `dist` (m) is bonded.
    pub fn accepts(&self, dist: f64, ra: f64, rb: f64) -> bool {
        match *self {
            Criterion::ContactRadius(mu) => dist <= mu * (ra + rb),
            Criterion::Gap(g) => dist - ra - rb <= g,
        }
    }

    /// Search distance beyond touching needed to find every accepted pair (m).
    pub fn reach(&self, r_max: f64) -> f64 {
        match *self {
            Criterion::ContactRadius(mu) => (mu - 1.0).max(0.0) * 2.0 * r_max,
            Criterion::Gap(g) => g.max(0.0),
        }
    }
}

/// When and between which particles bonds are created.
#[derive(Clone, Debug, PartialEq)]
pub struct Creation {
    /// Creation time (s); ≤ 0 creates the bonds when the simulation is built.
    pub time: f64,
    /// Material indices whose particles are bonded (both ends); empty = all.
    pub materials: Vec<u16>,
    /// Pair criterion.
    pub criterion: Criterion,
}

/// Record of one broken bond.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BreakEvent {
    /// Simulated time of failure (s).
    pub time: f64,
    /// Ids of the two particles (smaller first).
    pub ids: (u64, u64),
    /// Failure mode.
    pub mode: FailureMode,
    /// End where the criterion was met first: 0 = a (smaller id), 1 = b.
    pub end: u8,
    /// The stress that reached the strength (Pa, positive; see [`Failure`](dem_core::bond::Failure)).
    pub stress: f64,
    /// Bond mid-point at failure (m).
    pub position: Vec3,
    /// Bond axis at failure (unit, from a to b).
    pub axis: Vec3,
}

impl BreakEvent {
    /// This break as a [`HookEvent`] of the hook named `hook`: kind = the mode's name, ids
    /// smaller first, position = the bond mid-point (m), value = [`stress`](Self::stress) (Pa).
    pub fn hook_event(&self, hook: &str) -> HookEvent {
        HookEvent {
            time: self.time,
            hook: hook.to_string(),
            kind: self.mode.name().to_string(),
            ids: [self.ids.0, self.ids.1],
            position: self.position.into(),
            value: self.stress,
        }
    }
}

/// Every bond of one model, as arrays aligned by bond index, sorted by id pair; `R` decides
/// when a bond breaks (default: the strength criterion of [`Strengths`]).
pub struct BondSet<M: BondModel, R: FailureRule<M> = Strengths> {
    /// The bond model.
    pub model: M,
    /// Creation rule.
    pub creation: Creation,
    /// Failure rule: draws the strengths of new bonds and checks intact bonds after every
    /// force pass.
    pub rule: R,
    /// Whether the bonds have been created.
    pub created: bool,
    /// Periodic-image pairs still to be looked for with the real domain (bonds created at build
    /// from the particles alone).
    periodic_pending: bool,
    /// Id of particle a of each bond (the smaller).
    pub id_a: Vec<u64>,
    /// Id of particle b of each bond.
    pub id_b: Vec<u64>,
    /// Current particle indices of each bond's ends (refreshed after re-sorts).
    index: Vec<[u32; 2]>,
    /// Reference state of each bond.
    pub reference: Vec<BondReference>,
    /// Strengths of each bond as drawn by the rule (Pa; the default rule: σ_t, σ_c, τ).
    pub strength: Vec<[f64; 3]>,
    /// Broken flag of each bond (permanent).
    pub broken: Vec<bool>,
    /// History of each bond ([`BondModel::History`]): `Default` at creation, updated by every
    /// force pass while the bond is intact, kept (frozen) once it breaks.
    pub history: Vec<M::History>,
    /// Forces of each bond in the last step (zero for broken bonds).
    pub forces: Vec<BondForces>,
    /// Every failure since the bonds were created (or restored from a checkpoint), in order.
    pub events: Vec<BreakEvent>,
    /// Number of `events` already reported by [`drain_events`](Self::drain_events).
    reported: usize,
}

/// A non-periodic box around every particle, for pair searches before the domain is known.
fn bounding_domain(p: &Particles, reach: f64) -> Domain {
    let mut lo = Vec3::repeat(f64::INFINITY);
    let mut hi = Vec3::repeat(f64::NEG_INFINITY);
    for x in &p.pos {
        lo = lo.inf(x);
        hi = hi.sup(x);
    }
    let pad = reach + 1e-9;
    Domain::new(lo - Vec3::repeat(pad), hi + Vec3::repeat(pad), [false; 3])
}

impl<M: BondModel, R: FailureRule<M>> BondSet<M, R> {
    /// An empty set; bonds are created by [`create`](Self::create) (or by [`attach`]).
    pub fn new(model: M, creation: Creation, rule: R) -> Self {
        Self {
            model,
            creation,
            rule,
            created: false,
            periodic_pending: false,
            id_a: Vec::new(),
            id_b: Vec::new(),
            index: Vec::new(),
            reference: Vec::new(),
            strength: Vec::new(),
            broken: Vec::new(),
            history: Vec::new(),
            forces: Vec::new(),
            events: Vec::new(),
            reported: 0,
        }
    }

    /// Number of bonds (intact and broken).
    pub fn len(&self) -> usize {
        self.id_a.len()
    }

    /// True when there are no bonds.
    pub fn is_empty(&self) -> bool {
        self.id_a.is_empty()
    }

    /// Number of broken bonds.
    pub fn n_broken(&self) -> usize {
        self.broken.iter().filter(|b| **b).count()
    }

    /// Number of intact bonds.
    pub fn n_intact(&self) -> usize {
        self.len() - self.n_broken()
    }

    /// Broken bonds by mode, from the recorded [`events`](Self::events): [tensile,
    /// compressive, shear].
    pub fn broken_by_mode(&self) -> [usize; 3] {
        let mut c = [0; 3];
        for e in &self.events {
            c[e.mode as usize] += 1;
        }
        c
    }

    /// Bond coordination number Z = 2·(intact bonds)/`n_particles`.
    pub fn coordination(&self, n_particles: usize) -> f64 {
        if n_particles == 0 {
            0.0
        } else {
            2.0 * self.n_intact() as f64 / n_particles as f64
        }
    }

    /// Index of the bond between ids `a` and `b` (either order).
    pub fn find(&self, a: u64, b: u64) -> Option<usize> {
        let key = (a.min(b), a.max(b));
        let (mut lo, mut hi) = (0usize, self.len());
        while lo < hi {
            let mid = (lo + hi) / 2;
            match (self.id_a[mid], self.id_b[mid]).cmp(&key) {
                std::cmp::Ordering::Less => lo = mid + 1,
                std::cmp::Ordering::Greater => hi = mid,
                std::cmp::Ordering::Equal => return Some(mid),
            }
        }
        None
    }

    /// The pairs (particle indices, smaller id first) that the creation rule bonds now.
    pub fn candidate_pairs(&self, p: &Particles, domain: &Domain) -> anyhow::Result<Vec<[u32; 2]>> {
        let r_max = p.radius.iter().cloned().fold(0.0, f64::max);
        if p.is_empty() || r_max <= 0.0 {
            return Ok(Vec::new());
        }
        let reach = self.creation.criterion.reach(r_max);
        let extra = reach * (1.0 + 1e-12) + 1e-15;
        // cells at least as wide as the widest pair sought, `extra` included
        let grid = CellGrid::new(domain, 2.0 * r_max + extra)?;
        let len = domain.lengths();
        let inv_len = Vec3::new(1.0 / len.x, 1.0 / len.y, 1.0 / len.z);
        let mats = &self.creation.materials;
        let mut pairs: Vec<[u32; 2]> = grid
            .try_pairs(domain, &p.pos, &p.radius, &p.id, extra)?
            .into_iter()
            .filter(|pr| {
                let (i, j) = (pr[0] as usize, pr[1] as usize);
                if !(mats.is_empty() || (mats.contains(&p.material[i]) && mats.contains(&p.material[j]))) {
                    return false;
                }
                let d = domain.min_image(p.pos[j] - p.pos[i], &len, &inv_len);
                self.creation.criterion.accepts(d.norm(), p.radius[i], p.radius[j])
            })
            .collect();
        pairs.sort_unstable_by_key(|pr| (p.id[pr[0] as usize], p.id[pr[1] as usize]));
        Ok(pairs)
    }

    /// Creates a bond for every candidate pair that has never been bonded; returns the new keys
    /// (to be excluded from the contact laws). Bonds are kept sorted by id pair.
    pub fn create(&mut self, p: &Particles, domain: &Domain) -> anyhow::Result<Vec<Key>> {
        let pairs = self.candidate_pairs(p, domain)?;
        let len = domain.lengths();
        let inv_len = Vec3::new(1.0 / len.x, 1.0 / len.y, 1.0 / len.z);
        let mut new_keys = Vec::new();
        let mut rows: Vec<(Key, BondReference, [f64; 3])> = Vec::new();
        for pr in pairs {
            let (i, j) = (pr[0] as usize, pr[1] as usize);
            let key = (p.id[i], p.id[j]);
            if self.find(key.0, key.1).is_some() {
                continue;
            }
            let d = domain.min_image(p.pos[j] - p.pos[i], &len, &inv_len);
            if d.norm() <= 0.0 || !d.norm().is_finite() {
                anyhow::bail!("bond between particles {} and {}: the centres coincide", key.0, key.1);
            }
            let r = self
                .model
                .reference(d, p.radius[i], p.radius[j], &p.orientation[i], &p.orientation[j]);
            rows.push((key, r, self.rule.draw(key.0, key.1)));
            new_keys.push(key);
        }
        if !rows.is_empty() {
            // merge with the existing bonds, keeping id order; new bonds start with a default
            // history, existing ones keep theirs
            let mut all: Vec<Row<M::History>> = (0..self.len())
                .map(|k| Row {
                    key: (self.id_a[k], self.id_b[k]),
                    reference: self.reference[k],
                    strength: self.strength[k],
                    broken: self.broken[k],
                    history: self.history[k],
                })
                .collect();
            all.extend(rows.into_iter().map(|(key, reference, strength)| Row {
                key,
                reference,
                strength,
                broken: false,
                history: M::History::default(),
            }));
            all.sort_by_key(|x| x.key);
            self.id_a = all.iter().map(|x| x.key.0).collect();
            self.id_b = all.iter().map(|x| x.key.1).collect();
            self.reference = all.iter().map(|x| x.reference).collect();
            self.strength = all.iter().map(|x| x.strength).collect();
            self.broken = all.iter().map(|x| x.broken).collect();
            self.history = all.iter().map(|x| x.history).collect();
            self.forces = vec![BondForces::default(); self.len()];
            self.index.clear();
        }
        self.created = true;
        Ok(new_keys)
    }

    /// Refreshes the particle index of every bond end (after the core re-sorted particles).
    fn resolve(&mut self, p: &Particles) -> anyhow::Result<()> {
        let ok = self.index.len() == self.len()
            && self
                .index
                .iter()
                .zip(self.id_a.iter().zip(&self.id_b))
                .all(|(ix, (a, b))| p.id.get(ix[0] as usize) == Some(a) && p.id.get(ix[1] as usize) == Some(b));
        if ok {
            return Ok(());
        }
        let map: HashMap<u64, u32> = p.id.iter().enumerate().map(|(k, &id)| (id, k as u32)).collect();
        self.index.clear();
        for (a, b) in self.id_a.iter().zip(&self.id_b) {
            match (map.get(a), map.get(b)) {
                (Some(&i), Some(&j)) => self.index.push([i, j]),
                _ => anyhow::bail!("bond between particles {a} and {b}: a particle no longer exists"),
            }
        }
        Ok(())
    }

    /// Largest stable step (s) of the bonds for particles `p`: 2/ω_max from the per-particle
    /// bounds of §1.7, times √(1+ξ²) − ξ for a damping ratio ξ. Bonds still to be created are
    /// estimated from the current positions. ∞ without bonds.
    pub fn time_step_limit(&self, p: &Particles) -> f64 {
        let map: HashMap<u64, usize> = p.id.iter().enumerate().map(|(k, &id)| (id, k)).collect();
        let mut trans = vec![0.0; p.len()];
        let mut rot = vec![0.0; p.len()];
        let mut add = |i: usize, j: usize, r: &BondReference| {
            let s = self.model.stiffness(r);
            for k in [i, j] {
                trans[k] += s.translational;
                rot[k] += s.rotational;
            }
        };
        if self.created {
            for k in 0..self.len() {
                if self.broken[k] {
                    continue;
                }
                if let (Some(&i), Some(&j)) = (map.get(&self.id_a[k]), map.get(&self.id_b[k])) {
                    add(i, j, &self.reference[k]);
                }
            }
        } else {
            let dom = bounding_domain(p, self.creation.criterion.reach(p.radius.iter().cloned().fold(0.0, f64::max)));
            for pr in self.candidate_pairs(p, &dom).unwrap_or_default() {
                let (i, j) = (pr[0] as usize, pr[1] as usize);
                let d = p.pos[j] - p.pos[i];
                let r = self
                    .model
                    .reference(d, p.radius[i], p.radius[j], &p.orientation[i], &p.orientation[j]);
                add(i, j, &r);
            }
        }
        let mut w2 = 0.0f64;
        for k in 0..p.len() {
            w2 = w2.max(2.0 * p.inv_mass[k] * trans[k]).max(2.0 * p.inv_inertia[k] * rot[k]);
        }
        if w2 <= 0.0 {
            return f64::INFINITY;
        }
        let xi = self.model.damping_ratio();
        2.0 / w2.sqrt() * ((1.0 + xi * xi).sqrt() - xi)
    }

    /// One force pass: creates pending bonds, computes every intact bond's forces and updates
    /// its history (in parallel), then asks the failure rule about every intact bond and adds
    /// the forces of those that hold, in bond order. A broken bond is recorded in
    /// [`events`](Self::events), its pair goes back to the contact laws.
    pub fn apply(&mut self, ctx: &mut HookContext<'_>) -> anyhow::Result<()> {
        if !self.created && ctx.time >= self.creation.time {
            let keys = self.create(ctx.particles, ctx.domain)?;
            let limit = self.time_step_limit(ctx.particles);
            if ctx.dt > limit {
                anyhow::bail!(
                    "bonds ({}) created at t = {:.4e} s: dt = {:.4e} s is above their stability limit {limit:.4e} s; \
                     allowed: dt ≤ {limit:.4e} s",
                    self.model.name(),
                    ctx.time,
                    ctx.dt
                );
            }
            ctx.excluded.extend(keys);
            *ctx.request_rebuild = true;
        } else if self.periodic_pending {
            self.periodic_pending = false;
            if ctx.domain.periodic.iter().any(|p| *p) {
                let keys = self.create(ctx.particles, ctx.domain)?;
                if !keys.is_empty() {
                    ctx.excluded.extend(keys);
                    *ctx.request_rebuild = true;
                }
            }
        }
        if self.is_empty() {
            return Ok(());
        }
        if self.history.len() != self.len() {
            anyhow::bail!(
                "bonds ({}): {} history values for {} bonds; the history array must stay aligned with the bonds",
                self.model.name(),
                self.history.len(),
                self.len()
            );
        }
        self.resolve(ctx.particles)?;
        let p = &*ctx.particles;
        let domain = ctx.domain;
        let len = domain.lengths();
        let inv_len = Vec3::new(1.0 / len.x, 1.0 / len.y, 1.0 / len.z);
        let dt = ctx.dt;
        let model = &self.model;
        let end = |k: usize| BondEnd {
            vel: p.vel[k],
            omega: p.omega[k],
            orientation: p.orientation[k],
            radius: p.radius[k],
            inv_mass: p.inv_mass[k],
            inv_inertia: p.inv_inertia[k],
        };
        self.forces
            .par_iter_mut()
            .zip(self.history.par_iter_mut())
            .zip(self.index.par_iter())
            .zip(self.reference.par_iter())
            .zip(self.broken.par_iter())
            .with_min_len(256)
            .for_each(|((((f, h), ix), r), broken)| {
                if *broken {
                    *f = BondForces::default();
                    return;
                }
                let (i, j) = (ix[0] as usize, ix[1] as usize);
                let s = BondState {
                    d: domain.min_image(p.pos[j] - p.pos[i], &len, &inv_len),
                    a: end(i),
                    b: end(j),
                    dt,
                };
                *f = model.forces(&s, r, h);
            });
        let p = &mut *ctx.particles;
        for k in 0..self.len() {
            if self.broken[k] {
                continue;
            }
            let f = self.forces[k];
            let [i, j] = self.index[k];
            let (i, j) = (i as usize, j as usize);
            if let Some(fail) = self.rule.check(&f, &self.strength[k], &self.history[k]) {
                self.broken[k] = true;
                self.forces[k] = BondForces::default();
                let d = domain.min_image(p.pos[j] - p.pos[i], &len, &inv_len);
                self.events.push(BreakEvent {
                    time: ctx.time,
                    ids: (self.id_a[k], self.id_b[k]),
                    mode: fail.mode,
                    end: fail.end,
                    stress: fail.stress,
                    position: p.pos[i] + d * 0.5,
                    axis: d.normalize(),
                });
                ctx.excluded.remove(&(self.id_a[k], self.id_b[k]));
                *ctx.request_rebuild = true;
                continue;
            }
            p.force[i] += f.force_a;
            p.torque[i] += f.torque_a;
            p.force[j] += f.force_b;
            p.torque[j] += f.torque_b;
        }
        Ok(())
    }

    /// Moves the break events not reported yet to `out` as [`HookEvent`]s of the hook named
    /// `hook` (see [`BreakEvent::hook_event`]), in the order they happened (step, then bond
    /// order); each break is reported once. [`events`](Self::events) keeps every break.
    pub fn drain_events(&mut self, hook: &str, out: &mut Vec<HookEvent>) {
        let from = self.reported.min(self.events.len());
        out.extend(self.events[from..].iter().map(|e| e.hook_event(hook)));
        self.reported = self.events.len();
    }
}

/// One bond while the set is re-sorted.
struct Row<H> {
    key: Key,
    reference: BondReference,
    strength: [f64; 3],
    broken: bool,
    history: H,
}

/// The [`ForceHook`] that owns and applies a [`BondSet`]; named `"<model> bonds"` (e.g.
/// `timoshenko bonds`). Reach it in a simulation through the [`HookId`] that [`attach`]
/// returned: `sim.hook(id)?.bonds()`.
pub struct BondHook<M: BondModel, R: FailureRule<M> = Strengths> {
    name: String,
    set: BondSet<M, R>,
}

impl<M: BondModel, R: FailureRule<M>> BondHook<M, R> {
    /// The hook of the set `set`.
    pub fn new(set: BondSet<M, R>) -> Self {
        let name = format!("{} bonds", set.model.name());
        Self { name, set }
    }

    /// The bonds.
    pub fn bonds(&self) -> &BondSet<M, R> {
        &self.set
    }

    /// The bonds, mutable (e.g. to break bonds by hand). A change of which bonds are intact
    /// must be mirrored in the simulation's excluded pairs by the caller.
    pub fn bonds_mut(&mut self) -> &mut BondSet<M, R> {
        &mut self.set
    }

    /// The bonds, taking the hook apart.
    pub fn into_bonds(self) -> BondSet<M, R> {
        self.set
    }
}

impl<M: BondModel, R: FailureRule<M>> ForceHook for BondHook<M, R> {
    fn name(&self) -> &str {
        &self.name
    }
    fn as_any(&self) -> Option<&dyn std::any::Any> {
        Some(self)
    }
    fn as_any_mut(&mut self) -> Option<&mut dyn std::any::Any> {
        Some(self)
    }
    fn apply(&mut self, ctx: &mut HookContext<'_>) -> anyhow::Result<()> {
        self.set.apply(ctx)
    }
    fn max_time_step(&self, particles: &Particles) -> f64 {
        self.set.time_step_limit(particles)
    }
    fn state(&self) -> Vec<f64> {
        self.set.state()
    }
    fn set_state(&mut self, s: &[f64]) -> anyhow::Result<()> {
        self.set.set_state(s)
    }
    fn drain_events(&mut self, out: &mut Vec<HookEvent>) {
        self.set.drain_events(&self.name, out)
    }
    fn has_snapshot(&self) -> bool {
        true
    }
    /// The bonds, intact and broken, as VTU lines ([`crate::vtu::bonds_vtu`], binary).
    fn snapshot_vtu(&self, particles: &Particles, domain: &Domain, time: f64) -> anyhow::Result<Vec<u8>> {
        crate::vtu::bonds_vtu(&self.set, particles, domain, time, crate::vtu::VtuEncoding::Binary)
    }
}

/// Creates a bond set for `model` with failure rule `rule` on the builder's particles and
/// returns its hook **without** adding it: bonds due at build (`time` ≤ 0, s) are created now
/// and their pairs excluded from the contact laws. `materials` are material names (empty =
/// all). For a caller that reads the set before the simulation is built (e.g. its
/// [`time_step_limit`](BondSet::time_step_limit) for the builder's `dt`); add the hook with
/// [`SimulationBuilder::add_hook`] afterwards, or use [`attach`].
pub fn bond_hook<M: BondModel, R: FailureRule<M>>(
    builder: &mut SimulationBuilder,
    model: M,
    time: f64,
    materials: &[String],
    criterion: Criterion,
    rule: R,
) -> anyhow::Result<BondHook<M, R>> {
    let mut mats = Vec::new();
    for m in materials {
        match builder.material_index(m) {
            Some(k) => mats.push(k),
            None => anyhow::bail!("bond `materials`: unknown material `{m}`; define it before attaching the bonds"),
        }
    }
    let mut set = BondSet::new(
        model,
        Creation {
            time,
            materials: mats,
            criterion,
        },
        rule,
    );
    if time <= 0.0 {
        let p = builder.particles_mut();
        let r_max = p.radius.iter().cloned().fold(0.0, f64::max);
        let dom = bounding_domain(p, criterion.reach(r_max));
        let keys = set.create(p, &dom)?;
        set.periodic_pending = true;
        for (a, b) in keys {
            builder.exclude_pair(a, b);
        }
    }
    Ok(BondHook::new(set))
}

/// As [`bond_hook`], and adds the hook to the builder; returns its typed handle, through which
/// the simulation gives the bonds back (`sim.hook(id)?.bonds()`).
pub fn attach<M: BondModel, R: FailureRule<M>>(
    builder: &mut SimulationBuilder,
    model: M,
    time: f64,
    materials: &[String],
    criterion: Criterion,
    rule: R,
) -> anyhow::Result<HookId<BondHook<M, R>>> {
    let hook = bond_hook(builder, model, time, materials, criterion, rule)?;
    Ok(builder.add_hook(hook))
}

/// The set of keys of the intact bonds (for checks against the simulation's excluded pairs).
pub fn intact_keys<M: BondModel, R: FailureRule<M>>(set: &BondSet<M, R>) -> BTreeSet<Key> {
    (0..set.len())
        .filter(|&k| !set.broken[k])
        .map(|k| (set.id_a[k], set.id_b[k]))
        .collect()
}
