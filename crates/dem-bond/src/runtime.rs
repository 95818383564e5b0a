//! The bond runtime: every bond of one model stored as arrays (ids, reference state, strengths,
//! broken flags), applied as a [`ForceHook`] after the contact forces.
//!
//! Determinism: per-bond forces are computed in parallel into an array aligned with the bonds,
//! then checked for failure and added to the particles serially in bond order (bonds are kept
//! sorted by their id pair), so results do not depend on the number of threads.
//!
//! The hook is shared: [`attach`] returns a [`Bonds`] handle (`Arc<Mutex<BondSet>>`) through
//! which a caller reads counts, break events and per-bond forces while the simulation owns the
//! hook. The lock is taken once per step.

use crate::strength::{SplitMix64, Strength};
use dem_core::bond::{BondEnd, BondForces, BondModel, BondReference, BondState};
use dem_core::hook::{ForceHook, HookContext};
use dem_core::neighbour::CellGrid;
use dem_core::store::Key;
use dem_core::{Domain, Particles, SimulationBuilder, Vec3};
use rayon::prelude::*;
use std::collections::{BTreeSet, HashMap};
use std::sync::{Arc, Mutex, MutexGuard};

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

/// How the three strengths of each bond are drawn.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Strengths {
    /// Tensile strength σ_t.
    pub tensile: Strength,
    /// Compressive strength σ_c.
    pub compressive: Strength,
    /// Shear strength τ.
    pub shear: Strength,
    /// Draw the three from one random number (fully correlated) instead of independently.
    pub correlated: bool,
    /// Seed of the per-bond generators.
    pub seed: u64,
}

impl Strengths {
    /// The strengths (σ_t, σ_c, τ) of the bond between ids `a` and `b` (Pa).
    pub fn draw(&self, a: u64, b: u64) -> [f64; 3] {
        let mut out = [0.0; 3];
        for (ch, (s, o)) in [self.tensile, self.compressive, self.shear].iter().zip(out.iter_mut()).enumerate() {
            let channel = if self.correlated { 0 } else { ch as u64 };
            *o = s.sample(&mut SplitMix64::for_bond(self.seed, a, b, channel));
        }
        out
    }
}

/// How a bond failed (§1.8).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum FailureMode {
    /// Extreme-fibre tension N/A + M r_b/I reached σ_t.
    Tensile = 0,
    /// Extreme-fibre compression −N/A + M r_b/I reached σ_c.
    Compressive = 1,
    /// Shear c_V V/A + T r_b/J reached τ.
    Shear = 2,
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
    /// Bond mid-point at failure (m).
    pub position: Vec3,
    /// Bond axis at failure (unit, from a to b).
    pub axis: Vec3,
}

/// Every bond of one model, as arrays aligned by bond index, sorted by id pair.
pub struct BondSet<M: BondModel> {
    /// The bond model.
    pub model: M,
    /// Creation rule.
    pub creation: Creation,
    /// Strength rule.
    pub strengths: Strengths,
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
    /// Strengths (σ_t, σ_c, τ) of each bond (Pa).
    pub strength: Vec<[f64; 3]>,
    /// Broken flag of each bond (permanent).
    pub broken: Vec<bool>,
    /// Forces of each bond in the last step (zero for broken bonds).
    pub forces: Vec<BondForces>,
    /// Every failure, in order.
    pub events: Vec<BreakEvent>,
}

/// Shared handle to a [`BondSet`] whose hook is in a simulation.
pub type Bonds<M> = Arc<Mutex<BondSet<M>>>;

/// Locks a [`Bonds`] handle (a poisoned lock is recovered: the state is plain data).
pub fn lock<M: BondModel>(b: &Bonds<M>) -> MutexGuard<'_, BondSet<M>> {
    b.lock().unwrap_or_else(|e| e.into_inner())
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

impl<M: BondModel> BondSet<M> {
    /// An empty set; bonds are created by [`create`](Self::create) (or by [`attach`]).
    pub fn new(model: M, creation: Creation, strengths: Strengths) -> Self {
        Self {
            model,
            creation,
            strengths,
            created: false,
            periodic_pending: false,
            id_a: Vec::new(),
            id_b: Vec::new(),
            index: Vec::new(),
            reference: Vec::new(),
            strength: Vec::new(),
            broken: Vec::new(),
            forces: Vec::new(),
            events: Vec::new(),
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

    /// Broken bonds by mode: [tensile, compressive, shear].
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
            rows.push((key, r, self.strengths.draw(key.0, key.1)));
            new_keys.push(key);
        }
        if !rows.is_empty() {
            // merge with the existing bonds, keeping id order
            let old: Vec<(Key, BondReference, [f64; 3], bool)> = (0..self.len())
                .map(|k| ((self.id_a[k], self.id_b[k]), self.reference[k], self.strength[k], self.broken[k]))
                .collect();
            let mut all: Vec<(Key, BondReference, [f64; 3], bool)> = old;
            all.extend(rows.into_iter().map(|(k, r, s)| (k, r, s, false)));
            all.sort_by_key(|x| x.0);
            self.id_a = all.iter().map(|x| x.0 .0).collect();
            self.id_b = all.iter().map(|x| x.0 .1).collect();
            self.reference = all.iter().map(|x| x.1).collect();
            self.strength = all.iter().map(|x| x.2).collect();
            self.broken = all.iter().map(|x| x.3).collect();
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

    /// One force pass: creates pending bonds, computes every intact bond's forces (in
    /// parallel), then checks failure and adds the forces in bond order.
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
            .zip(self.index.par_iter())
            .zip(self.reference.par_iter())
            .zip(self.broken.par_iter())
            .with_min_len(256)
            .for_each(|(((f, ix), r), broken)| {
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
                *f = model.forces(&s, r, &mut Default::default());
            });
        let p = &mut *ctx.particles;
        for k in 0..self.len() {
            if self.broken[k] {
                continue;
            }
            let f = self.forces[k];
            let st = &self.strength[k];
            let mut fail: Option<(f64, FailureMode, u8)> = None;
            for (mode, stress, strength) in [
                (FailureMode::Tensile, f.stress.tensile, st[0]),
                (FailureMode::Compressive, f.stress.compressive, st[1]),
                (FailureMode::Shear, f.stress.shear, st[2]),
            ] {
                for (e, s) in stress.iter().enumerate() {
                    let ratio = s / strength;
                    if ratio >= 1.0 && !matches!(fail, Some(x) if x.0 >= ratio) {
                        fail = Some((ratio, mode, e as u8));
                    }
                }
            }
            let [i, j] = self.index[k];
            let (i, j) = (i as usize, j as usize);
            if let Some((_, mode, end)) = fail {
                self.broken[k] = true;
                self.forces[k] = BondForces::default();
                let d = domain.min_image(p.pos[j] - p.pos[i], &len, &inv_len);
                self.events.push(BreakEvent {
                    time: ctx.time,
                    ids: (self.id_a[k], self.id_b[k]),
                    mode,
                    end,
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

    /// Dynamic state for checkpoints: creation flag, then per bond the ids, reference, strengths
    /// and broken flag.
    pub fn state(&self) -> Vec<f64> {
        let mut s = vec![self.created as u8 as f64, self.len() as f64];
        for k in 0..self.len() {
            let r = &self.reference[k];
            s.push(f64::from_bits(self.id_a[k]));
            s.push(f64::from_bits(self.id_b[k]));
            s.push(r.length);
            s.push(r.radius);
            s.extend(r.frame_a.coords.iter());
            s.extend(r.frame_b.coords.iter());
            s.extend(self.strength[k]);
            s.push(self.broken[k] as u8 as f64);
        }
        s
    }

    /// Restores what [`state`](Self::state) returned.
    pub fn set_state(&mut self, s: &[f64]) -> anyhow::Result<()> {
        const ROW: usize = 2 + 2 + 8 + 3 + 1;
        let n = s.get(1).copied().unwrap_or(-1.0);
        if s.len() < 2 || n < 0.0 || s.len() != 2 + ROW * n as usize {
            anyhow::bail!("bond checkpoint: {} values do not match the bond layout ({ROW} per bond)", s.len());
        }
        let n = n as usize;
        let q = |c: &[f64]| nalgebra::UnitQuaternion::new_normalize(nalgebra::Quaternion::new(c[3], c[0], c[1], c[2]));
        self.created = s[0] != 0.0;
        self.periodic_pending = false;
        self.id_a.clear();
        self.id_b.clear();
        self.reference.clear();
        self.strength.clear();
        self.broken.clear();
        for row in s[2..].chunks_exact(ROW) {
            self.id_a.push(row[0].to_bits());
            self.id_b.push(row[1].to_bits());
            self.reference.push(BondReference {
                length: row[2],
                radius: row[3],
                frame_a: q(&row[4..8]),
                frame_b: q(&row[8..12]),
            });
            self.strength.push([row[12], row[13], row[14]]);
            self.broken.push(row[15] != 0.0);
        }
        self.forces = vec![BondForces::default(); n];
        self.index.clear();
        Ok(())
    }
}

/// The [`ForceHook`] that applies a shared [`BondSet`].
pub struct BondHook<M: BondModel> {
    name: String,
    bonds: Bonds<M>,
}

impl<M: BondModel> BondHook<M> {
    /// The hook of the shared set `bonds`.
    pub fn new(bonds: Bonds<M>) -> Self {
        let name = format!("{} bonds", lock(&bonds).model.name());
        Self { name, bonds }
    }
}

impl<M: BondModel> ForceHook for BondHook<M> {
    fn name(&self) -> &str {
        &self.name
    }
    fn apply(&mut self, ctx: &mut HookContext<'_>) -> anyhow::Result<()> {
        lock(&self.bonds).apply(ctx)
    }
    fn max_time_step(&self, particles: &Particles) -> f64 {
        lock(&self.bonds).time_step_limit(particles)
    }
    fn state(&self) -> Vec<f64> {
        lock(&self.bonds).state()
    }
    fn set_state(&mut self, s: &[f64]) -> anyhow::Result<()> {
        lock(&self.bonds).set_state(s)
    }
}

/// Creates a bond set for `model` on the builder's particles: bonds due at build are created
/// now and their pairs excluded from the contact laws; the hook is added to the builder.
/// `materials` are material names (empty = all). Returns the shared handle.
pub fn attach<M: BondModel>(
    builder: &mut SimulationBuilder,
    model: M,
    time: f64,
    materials: &[String],
    criterion: Criterion,
    strengths: Strengths,
) -> anyhow::Result<Bonds<M>> {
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
        strengths,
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
    let bonds = Arc::new(Mutex::new(set));
    builder.hook(Box::new(BondHook::new(bonds.clone())));
    Ok(bonds)
}

/// The set of keys of the intact bonds (for checks against the simulation's excluded pairs).
pub fn intact_keys<M: BondModel>(set: &BondSet<M>) -> BTreeSet<Key> {
    (0..set.len())
        .filter(|&k| !set.broken[k])
        .map(|k| (set.id_a[k], set.id_b[k]))
        .collect()
}
