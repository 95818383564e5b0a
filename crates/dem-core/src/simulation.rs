//! The simulation: state, the fixed step pipeline, and its builder.

mod access;
mod builder;
mod clumps;
mod diagnose;
mod lost;
mod snapshot;
pub use builder::SimulationBuilder;
pub use clumps::{Clump, ClumpId};
pub use snapshot::{LawSnapshot, NeighbourSnapshot};

use crate::law::{ContactModel, Kin, PairInput, PairOut, PosRad, WallOut};
use crate::material::Material;
use crate::neighbour::CellGrid;
use crate::particles::{Particles, NO_CLUMP};
use crate::store::{ContactStore, Key};
use crate::timers::{Phase, Timers};
use crate::wall::{Wall, WallLoad, WallPoint};
use crate::{Domain, Vec3};
use anyhow::bail;
use nalgebra::UnitQuaternion;
use rayon::prelude::*;
use std::time::Instant;

/// One contact law bound to a material pair, with its pair and wall contact lists.
pub struct LawSlot {
    /// The runtime model.
    pub model: Box<dyn ContactModel>,
    /// Material indices it serves (a, b), a ≤ b.
    pub materials: (u16, u16),
    /// Range of this law's pairs in the global pair list (see [`pair_range`](Self::pair_range)).
    pair_range: std::ops::Range<usize>,
    /// History of this law's pairs (keys and values).
    pub pairs: ContactStore,
    /// Particle-wall contacts of this law: (wall index, particle index).
    pub wall_contacts: Vec<(u32, u32)>,
    /// History of this law's wall contacts.
    pub walls: ContactStore,
    wall_points: Vec<WallPoint>,
    wall_particles: Vec<u32>,
    wall_out: Vec<WallOut>,
    /// Per particle: index of its first pair in this law's range (see [`crate::scatter`]).
    first: Vec<u32>,
}

/// A complete DEM simulation. Build it with [`SimulationBuilder`].
pub struct Simulation {
    /// Particle state.
    pub particles: Particles,
    /// The box.
    pub domain: Domain,
    /// Material table (particles and walls).
    pub materials: Vec<Material>,
    /// Contact laws, one per interacting material pair.
    pub laws: Vec<LawSlot>,
    /// `law_of[a * n_mat + b]`: index into `laws` for materials a and b.
    law_of: Vec<Option<u16>>,
    /// Walls.
    pub walls: Vec<Box<dyn Wall>>,
    /// Name of each wall ("" when unnamed), aligned with `walls`.
    wall_names: Vec<String>,
    /// Total force and torque on each wall in the last force pass.
    pub wall_loads: Vec<WallLoad>,
    /// Gravitational acceleration (m/s²).
    pub gravity: Vec3,
    /// Time step (s).
    pub dt: f64,
    /// Simulated time (s).
    pub time: f64,
    /// Steps taken.
    pub step_count: u64,
    /// Neighbour skin (m).
    pub skin: f64,
    /// Integrate orientation quaternions (needed by bonds and output of orientation).
    pub track_orientation: bool,
    /// Re-sort particles by cell at each rebuild for memory locality.
    pub sort_particles: bool,
    /// Per-phase timers.
    pub timers: Timers,
    /// Rebuild at the next step regardless of displacements.
    pub force_rebuild: bool,
    /// Rebuild every step (testing the history carry-over).
    pub rebuild_every_step: bool,
    /// Force hooks (bond models, body forces), applied after the contact forces.
    pub hooks: Vec<Box<dyn crate::hook::ForceHook>>,
    /// Pairs (stable ids, smaller first) excluded from the contact laws, e.g. bonded pairs.
    pub excluded: std::collections::BTreeSet<Key>,
    /// Keep every pair's force and torques of the force pass ([`pair_list`](Self::pair_list)),
    /// for analysis (stress, contact networks). Off by default: it costs 72 bytes per
    /// neighbour pair and a write per pair per step.
    pub record_pair_forces: bool,
    // neighbour state
    x_build: Vec<Vec3>,
    wall_moved: f64,
    pairs: Vec<[u32; 2]>,
    /// Recorded pair outputs (when `record_pair_forces`), valid when `pair_out_valid`.
    pair_out: Vec<PairOut>,
    pair_out_valid: bool,
    max_range: f64,
    r_max: f64,
    pos_rad: Vec<PosRad>,
    kin: Vec<Kin>,
    acc: Vec<crate::scatter::Acc>,
    scratch: crate::scatter::ScatterScratch,
    /// What to do with particles outside a non-periodic box (see [`LostPolicy`]).
    lost_policy: LostPolicy,
    /// Particles outside the box at the last report (to report only increases).
    lost_reported: usize,
    /// Largest displacement in one step, as a fraction of the particle's radius, before the
    /// blow-up guard stops the run.
    max_step_fraction: f64,
    /// The largest overlap at build (ids, overlap / smaller radius), for blow-up reports.
    initial_overlap: Option<(u64, u64, f64)>,
    /// Rigid clumps (see the `clumps` module), indexed by [`ClumpId`].
    clumps: Vec<Clump>,
    /// Clump → members map: clump c's members (particle indices, template order) are
    /// `clump_members[clump_start[c]..clump_start[c + 1]]`; rebuilt after every re-sort.
    clump_start: Vec<u32>,
    clump_members: Vec<u32>,
    /// World-frame lever arms `R b_k` (m) of the members, slot for slot with `clump_members`,
    /// written when a step places the members and reused by the reduction and the second
    /// kick of that step (the orientation does not change between them); valid only while
    /// `clump_arms_valid`.
    clump_arms: Vec<Vec3>,
    clump_arms_valid: bool,
}

/// What a simulation does with particles found outside a non-periodic axis of its box at a
/// neighbour rebuild (LIGGGHTS calls them "lost atoms").
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LostPolicy {
    /// Keep them and log a warning (count and first ids) whenever their number grows.
    #[default]
    Warn,
    /// Delete them (their contacts end; their ids are not reused) and log how many.
    Remove,
    /// Stop the run with a [`LostParticles`] error.
    Stop,
}

/// Particles left the box on a non-periodic axis and the policy is [`LostPolicy::Stop`].
#[derive(Clone, Debug)]
pub struct LostParticles {
    /// Number of particles outside.
    pub count: usize,
    /// The first few ids (in id order).
    pub ids: Vec<u64>,
    /// Step of the rebuild that found them.
    pub step: u64,
    /// Simulated time (s).
    pub time: f64,
}

impl std::fmt::Display for LostParticles {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} particle(s) left the domain at step {} (t = {:.6e} s), first ids {:?};              enlarge [domain], add walls, or set lost_particles = \"remove\" or \"warn\"",
            self.count, self.step, self.time, self.ids
        )
    }
}

impl std::error::Error for LostParticles {}

impl LawSlot {
    /// Range of this law's pairs in the global pair list ([`Simulation::pairs`]).
    pub fn pair_range(&self) -> std::ops::Range<usize> {
        self.pair_range.clone()
    }
}

impl Simulation {
    /// Number of materials.
    pub fn n_materials(&self) -> usize {
        self.materials.len()
    }

    /// Index of the law between materials `a` and `b`.
    pub fn law_between(&self, a: u16, b: u16) -> Option<usize> {
        self.law_of[a as usize * self.materials.len() + b as usize].map(|x| x as usize)
    }

    /// Advances `n` steps.
    pub fn run(&mut self, n: u64) -> anyhow::Result<()> {
        for _ in 0..n {
            self.step()?;
        }
        Ok(())
    }

    /// One velocity-Verlet step, as a fixed pipeline of timed stages:
    ///
    /// 1. half-kick v and ω with last step's forces, drift x, rotate orientations; clumps:
    ///    half-kick and drift each body, then place its members (they are skipped as spheres);
    /// 2. walls advance (controllers read last step's wall loads);
    /// 3. neighbour rebuild when 2·max|Δx| > skin or max|Δx| + wall motion > skin;
    /// 4. gather: packed copies of positions and velocities, accumulators reset to gravity;
    /// 5. pair forces, one monomorphic pass per law, added to both particles in pair-list order
    ///    (no atomics, same bits for any thread count; see the `scatter` module);
    /// 6. particle-wall forces, added in a fixed order;
    /// 7. second half-kick (clumps: after the reduction of their members' forces).
    pub fn step(&mut self) -> anyhow::Result<()> {
        let dt = self.dt;
        if self.particles.clump.len() != self.particles.len() {
            self.ensure_clump_arrays()?;
        }
        // 1. half-kick + drift
        let t0 = Instant::now();
        let (max_d2, bad) = {
            let p = &mut self.particles;
            let xb = &self.x_build;
            let track = self.track_orientation;
            let frac2 = self.max_step_fraction * self.max_step_fraction;
            p.pos
                .par_iter_mut()
                .zip(p.vel.par_iter_mut())
                .zip(p.omega.par_iter_mut())
                .zip(p.orientation.par_iter_mut())
                .zip(p.force.par_iter())
                .zip(p.torque.par_iter())
                .zip(p.inv_mass.par_iter())
                .zip(p.inv_inertia.par_iter())
                .zip(xb.par_iter())
                .zip(p.radius.par_iter())
                .zip(p.clump.par_iter())
                .with_min_len(1024)
                .map(|((((((((((x, v), w), q), f), t), im), ii), x0), r), c)| {
                    if *c != NO_CLUMP {
                        return (0.0, false); // a clump member: placed from its body below
                    }
                    *v += f * (0.5 * dt * im);
                    *w += t * (0.5 * dt * ii);
                    let dx = *v * dt;
                    *x += dx;
                    if track {
                        let dq = UnitQuaternion::from_scaled_axis(*w * dt);
                        *q = dq * *q;
                    }
                    // blow-up guard: written so that NaN fails the test
                    let ok = dx.norm_squared() <= frac2 * r * r && x.x.is_finite() && x.y.is_finite() && x.z.is_finite();
                    ((*x - x0).norm_squared(), !ok)
                })
                .reduce(|| (0.0, false), |a, b| (a.0.max(b.0), a.1 | b.1))
        };
        let (max_d2, bad) = if self.clumps.is_empty() {
            (max_d2, bad)
        } else {
            let (d2, b) = self.drift_clumps();
            (max_d2.max(d2), bad | b)
        };
        self.timers.add(Phase::Integrate, t0);
        if bad {
            return Err(self.diagnose_blow_up().into());
        }

        // 2. walls
        let t0 = Instant::now();
        let mut wall_step = 0.0f64;
        for (w, load) in self.walls.iter_mut().zip(&self.wall_loads) {
            wall_step = wall_step.max(w.advance(self.time, dt, load));
        }
        self.wall_moved += wall_step;
        self.timers.add(Phase::WallMotion, t0);

        // 3. neighbour list
        let max_d = max_d2.sqrt();
        if self.force_rebuild || self.rebuild_every_step || 2.0 * max_d > self.skin || max_d + self.wall_moved > self.skin {
            let t0 = Instant::now();
            self.rebuild()?;
            self.timers.add(Phase::Neighbour, t0);
        }

        self.compute_forces()?;

        // 7. second half-kick
        let t0 = Instant::now();
        let bad = {
            let p = &mut self.particles;
            p.vel
                .par_iter_mut()
                .zip(p.omega.par_iter_mut())
                .zip(p.force.par_iter())
                .zip(p.torque.par_iter())
                .zip(p.inv_mass.par_iter())
                .zip(p.inv_inertia.par_iter())
                .with_min_len(1024)
                .map(|(((((v, w), f), t), im), ii)| {
                    *v += f * (0.5 * dt * im);
                    *w += t * (0.5 * dt * ii);
                    // a non-finite force or torque shows here (also on fixed particles: 0 · ∞ is NaN)
                    !(v.x.is_finite() && v.y.is_finite() && v.z.is_finite() && w.x.is_finite() && w.y.is_finite() && w.z.is_finite())
                })
                .reduce(|| false, |a, b| a | b)
        };
        let bad = if self.clumps.is_empty() { bad } else { self.kick_clumps() | bad };
        self.timers.add(Phase::Integrate, t0);
        if bad {
            return Err(self.diagnose_blow_up().into());
        }
        self.time += dt;
        self.step_count += 1;
        Ok(())
    }

    /// Forces and torques on every particle and wall for the current positions and velocities
    /// (stages 4-6 of [`step`](Self::step)); updates contact history once.
    pub fn compute_forces(&mut self) -> anyhow::Result<()> {
        let dt = self.dt;
        // 4. gather: pack positions and velocities for the pair loop, reset the accumulators
        //    to the body forces
        let t0 = Instant::now();
        {
            let g = self.gravity;
            let p = &self.particles;
            let n = p.len();
            self.pos_rad.resize(n, PosRad::default());
            self.kin.resize(n, Kin::default());
            self.acc.resize(n, crate::scatter::Acc::default());
            self.pos_rad
                .par_iter_mut()
                .zip(self.kin.par_iter_mut())
                .zip(self.acc.par_iter_mut())
                .enumerate()
                .with_min_len(2048)
                .for_each(|(k, ((a, b), s))| {
                    let (x, v, w, m) = (&p.pos[k], &p.vel[k], &p.omega[k], p.mass[k]);
                    a.0 = [x.x, x.y, x.z, p.radius[k]];
                    b.0 = [v.x, v.y, v.z, w.x, w.y, w.z, m, 0.0];
                    s.f = if m.is_finite() { g * m } else { Vec3::zeros() };
                    s.t = Vec3::zeros();
                    s.z = 0;
                });
        }
        if !self.clumps.is_empty() {
            self.clear_member_gravity();
        }
        self.timers.add(Phase::Gather, t0);

        // 5. pair forces, scattered onto the particles in pair-list order
        let t0 = Instant::now();
        {
            let record = self.record_pair_forces;
            if record {
                self.pair_out.clear();
                self.pair_out.resize(self.pairs.len(), PairOut::default());
            } else {
                self.pair_out = Vec::new();
            }
            let len = self.domain.lengths();
            let mut sink = crate::scatter::ForceSink::new(&mut self.acc, &mut self.scratch);
            let input = PairInput {
                pos_rad: &self.pos_rad,
                kin: &self.kin,
                len,
                half_len: len * 0.5,
                periodic: self.domain.periodic,
                dt,
            };
            for slot in &mut self.laws {
                let r = slot.pair_range.clone();
                let rec = if record { Some(&mut self.pair_out[r.clone()]) } else { None };
                slot.model
                    .pair_pass(&input, &self.pairs[r], &slot.first, &mut slot.pairs.hist, &mut sink, rec);
            }
            self.pair_out_valid = record;
            let p = &mut self.particles;
            p.force
                .par_iter_mut()
                .zip(p.torque.par_iter_mut())
                .zip(p.coordination.par_iter_mut())
                .zip(self.acc.par_iter())
                .with_min_len(4096)
                .for_each(|(((f, t), z), s)| {
                    *f = s.f;
                    *t = s.t;
                    *z = s.z;
                });
        }
        self.timers.add(Phase::Pair, t0);

        // 6. walls
        let t0 = Instant::now();
        for l in self.wall_loads.iter_mut() {
            *l = WallLoad::default();
        }
        if !self.walls.is_empty() {
            for slot in &mut self.laws {
                if slot.wall_contacts.is_empty() {
                    continue;
                }
                let walls = &self.walls;
                let p = &self.particles;
                slot.wall_points
                    .par_iter_mut()
                    .zip(slot.wall_contacts.par_iter())
                    .with_min_len(256)
                    .for_each(|(wp, &(w, k))| {
                        let wall = &walls[w as usize];
                        *wp = if wall.active() {
                            wall.query(&p.pos[k as usize])
                        } else {
                            WallPoint {
                                distance: f64::INFINITY,
                                ..Default::default()
                            }
                        };
                    });
                slot.model.wall_pass(
                    p,
                    dt,
                    &slot.wall_particles,
                    &slot.wall_points,
                    &mut slot.walls.hist,
                    &mut slot.wall_out,
                );
                for (o, &(w, k)) in slot.wall_out.iter().zip(&slot.wall_contacts) {
                    if o.f == Vec3::zeros() && o.t == Vec3::zeros() {
                        continue;
                    }
                    let k = k as usize;
                    self.particles.force[k] += o.f;
                    self.particles.torque[k] += o.t;
                    let load = &mut self.wall_loads[w as usize];
                    load.force -= o.f;
                    let rp = self.walls[w as usize].reference_point();
                    load.torque -= (o.point - rp).cross(&o.f);
                }
            }
        }
        self.timers.add(Phase::Wall, t0);

        // hooks (bonds, body forces)
        if !self.hooks.is_empty() {
            let t0 = Instant::now();
            let mut rebuild = false;
            let mut ctx = crate::hook::HookContext {
                particles: &mut self.particles,
                domain: &self.domain,
                dt,
                time: self.time + dt,
                excluded: &mut self.excluded,
                request_rebuild: &mut rebuild,
            };
            for h in self.hooks.iter_mut() {
                h.apply(&mut ctx)?;
            }
            if rebuild {
                self.force_rebuild = true;
            }
            self.timers.add(Phase::Bond, t0);
        }
        if !self.clumps.is_empty() {
            self.reduce_clumps();
        }
        Ok(())
    }

    /// Rebuilds the neighbour lists now: wraps periodic coordinates, re-sorts particles by cell,
    /// finds pairs and wall contacts within the skin, carries history by stable keys, and
    /// rebuilds each law's first-pair index for the scatter.
    pub fn rebuild(&mut self) -> anyhow::Result<()> {
        self.timers.rebuilds += 1;
        self.force_rebuild = false;
        self.ensure_clump_arrays()?;
        for x in self.particles.pos.iter_mut() {
            self.domain.wrap(x);
        }
        self.wrap_clumps();
        self.handle_lost()?;
        self.index_clumps(true)?;
        let n = self.particles.len();
        // radii may have changed since the last build (growth, insertion, removal)
        self.r_max = self.particles.radius.iter().copied().fold(0.0, f64::max);
        let cutoff = 2.0 * self.r_max + self.max_range + self.skin;
        let grid = CellGrid::new(&self.domain, cutoff)?;
        if self.sort_particles && n > 0 {
            let perm = grid.sort_permutation(&self.particles.pos);
            if perm.iter().enumerate().any(|(k, &p)| k as u32 != p) {
                self.particles.permute(&perm);
                self.index_clumps(false)?;
            }
        }
        let p = &self.particles;
        // refused with a MemoryLimit error when the list would not fit (e.g. particles piled up)
        let all = grid.try_pairs(&self.domain, &p.pos, &p.radius, &p.id, self.max_range + self.skin)?;
        // group by law with a stable counting sort, so each law's pairs stay in search order
        let nl = self.laws.len();
        let nm = self.materials.len();
        const NO_LAW: u16 = u16::MAX;
        let law_idx: Vec<u16> = all
            .par_iter()
            .with_min_len(4096)
            .map(|pr| {
                let (i, j) = (pr[0] as usize, pr[1] as usize);
                // members of one clump never interact (clumps.md §5)
                if p.clump[i] != NO_CLUMP && p.clump[i] == p.clump[j] {
                    return NO_LAW;
                }
                if !self.excluded.is_empty() && self.excluded.contains(&(p.id[i], p.id[j])) {
                    return NO_LAW;
                }
                self.law_of[p.material[i] as usize * nm + p.material[j] as usize].unwrap_or(NO_LAW)
            })
            .collect();
        if nl == 1 && law_idx.iter().all(|&l| l == 0) {
            self.pairs = all;
        } else {
            let mut start = vec![0usize; nl + 1];
            for &l in &law_idx {
                if l != NO_LAW {
                    start[l as usize + 1] += 1;
                }
            }
            for l in 0..nl {
                start[l + 1] += start[l];
            }
            let mut fill = start.clone();
            self.pairs.clear();
            self.pairs.resize(start[nl], [0, 0]);
            for (pr, &l) in all.iter().zip(&law_idx) {
                if l != NO_LAW {
                    self.pairs[fill[l as usize]] = *pr;
                    fill[l as usize] += 1;
                }
            }
        }
        drop(law_idx);
        let mut s0 = 0;
        for l in 0..nl {
            let e = s0
                + self.pairs[s0..]
                    .iter()
                    .take_while(|pr| {
                        let (i, j) = (pr[0] as usize, pr[1] as usize);
                        self.law_of[p.material[i] as usize * nm + p.material[j] as usize] == Some(l as u16)
                    })
                    .count();
            let keys: Vec<Key> = self.pairs[s0..e]
                .iter()
                .map(|pr| (p.id[pr[0] as usize], p.id[pr[1] as usize]))
                .collect();
            self.laws[l].pair_range = s0..e;
            self.laws[l].pairs.rekey(keys);
            s0 = e;
        }
        // wall contacts
        for slot in self.laws.iter_mut() {
            slot.wall_contacts.clear();
        }
        for (w, wall) in self.walls.iter().enumerate() {
            if !wall.active() {
                continue;
            }
            let wm = wall.material() as usize;
            let reach = self.max_range + self.skin;
            let found: Vec<u32> = (0..n as u32)
                .into_par_iter()
                .with_min_len(1024)
                .filter(|&k| {
                    let q = wall.query(&p.pos[k as usize]);
                    q.distance < p.radius[k as usize] + reach
                })
                .collect();
            for k in found {
                if let Some(l) = self.law_of[p.material[k as usize] as usize * nm + wm] {
                    self.laws[l as usize].wall_contacts.push((w as u32, k));
                }
            }
        }
        for slot in self.laws.iter_mut() {
            let keys: Vec<Key> = slot.wall_contacts.iter().map(|&(w, k)| (w as u64, p.id[k as usize])).collect();
            slot.walls.rekey(keys);
        }
        self.finish_lists();
        self.x_build.clone_from(&self.particles.pos);
        self.wall_moved = 0.0;
        Ok(())
    }

    /// Forces and torques for the current state, like [`compute_forces`](Self::compute_forces),
    /// but leaving every contact history as it was: the set-up force pass of a build, a
    /// restart or a change made between steps (LAMMPS's `setup`, which does not advance
    /// history either). The tangential springs thus see one increment per step of time.
    pub fn refresh_forces(&mut self) -> anyhow::Result<()> {
        let saved: Vec<(Vec<f64>, Vec<f64>)> = self.laws.iter().map(|s| (s.pairs.hist.clone(), s.walls.hist.clone())).collect();
        let r = self.compute_forces();
        for (slot, (a, b)) in self.laws.iter_mut().zip(saved) {
            slot.pairs.hist = a;
            slot.walls.hist = b;
        }
        r
    }

    /// Rebuilds the derived neighbour structures (first-pair index per law, wall buffers) from the lists.
    fn finish_lists(&mut self) {
        let n = self.particles.len();
        self.pair_out = Vec::new();
        self.pair_out_valid = false;
        for slot in self.laws.iter_mut() {
            slot.first = crate::scatter::first_pairs(&self.pairs[slot.pair_range.clone()], n);
        }
        for slot in self.laws.iter_mut() {
            let m = slot.wall_contacts.len();
            slot.wall_particles = slot.wall_contacts.iter().map(|&(_, k)| k).collect();
            slot.wall_points.clear();
            slot.wall_points.resize(m, WallPoint::default());
            slot.wall_out.clear();
            slot.wall_out.resize(m, WallOut::default());
        }
    }

    /// Appends particles to a running simulation (pouring, insertion between steps) and rebuilds
    /// the neighbour lists at once. Ids must be new and unique; radius, mass and material are
    /// checked as in the builder. The time step is not re-checked: new particles smaller or
    /// lighter than the existing ones may need a smaller `dt` (see
    /// [`stability_limit`](Self::stability_limit)). Walls are told the skin and step again.
    pub fn add_particles(&mut self, p: Particles) -> anyhow::Result<()> {
        if p.is_empty() {
            return Ok(());
        }
        self.ensure_clump_arrays()?;
        let nm = self.materials.len();
        let mut seen: std::collections::HashSet<u64> = self.particles.id.iter().copied().collect();
        // ids once given to clump members are never reused
        seen.extend(self.clumps.iter().flat_map(|c| c.member_ids().iter().copied()));
        for k in 0..p.len() {
            let r = p.radius[k];
            if !(r > 0.0 && r.is_finite()) {
                bail!(
                    "add_particles: particle id {}: radius = {r} m; allowed: a finite value > 0",
                    p.id[k]
                );
            }
            if p.mass[k].is_nan() || p.mass[k] <= 0.0 {
                bail!("add_particles: particle id {}: mass = {} kg; allowed: > 0", p.id[k], p.mass[k]);
            }
            if p.material[k] as usize >= nm {
                bail!(
                    "add_particles: particle id {}: material index {} out of range (0..{nm})",
                    p.id[k],
                    p.material[k]
                );
            }
            if !p.pos[k].iter().all(|c| c.is_finite()) {
                bail!("add_particles: particle id {}: position is not finite", p.id[k]);
            }
            if !seen.insert(p.id[k]) {
                bail!("add_particles: particle id {} is already in use; ids must be unique", p.id[k]);
            }
        }
        self.r_max = p.radius.iter().copied().fold(self.r_max, f64::max);
        let q = &mut self.particles;
        q.pos.extend_from_slice(&p.pos);
        q.vel.extend_from_slice(&p.vel);
        q.omega.extend_from_slice(&p.omega);
        q.force.extend_from_slice(&p.force);
        q.torque.extend_from_slice(&p.torque);
        q.orientation.extend_from_slice(&p.orientation);
        q.radius.extend_from_slice(&p.radius);
        q.mass.extend_from_slice(&p.mass);
        q.inv_mass.extend_from_slice(&p.inv_mass);
        q.inv_inertia.extend_from_slice(&p.inv_inertia);
        q.material.extend_from_slice(&p.material);
        q.id.extend_from_slice(&p.id);
        q.coordination.extend_from_slice(&p.coordination);
        q.n_local = q.pos.len();
        // added particles are free spheres
        q.clump.resize(q.n_local, NO_CLUMP);
        q.member.resize(q.n_local, 0);
        for w in self.walls.iter_mut() {
            w.prepare(self.skin, self.dt);
        }
        self.rebuild()
    }

    /// Number of pairs in the neighbour list (touching or within the skin).
    pub fn n_pairs(&self) -> usize {
        self.pairs.len()
    }

    /// Number of particle-particle contacts with a non-zero force in the last force pass.
    pub fn n_contacts(&self) -> usize {
        self.particles.coordination.iter().map(|&z| z as usize).sum::<usize>() / 2
    }

    /// Mean particle-particle contacts per particle in the last force pass.
    pub fn coordination(&self) -> f64 {
        if self.particles.is_empty() {
            return 0.0;
        }
        2.0 * self.n_contacts() as f64 / self.particles.len() as f64
    }

    /// The neighbour-list pairs (particle indices) and their forces in the last force pass
    /// (force on the first particle; see [`PairOut`]), or `None` when the last force pass did
    /// not record them: set [`record_pair_forces`](Self::record_pair_forces) and step (or
    /// call [`compute_forces`](Self::compute_forces)) first.
    pub fn pair_list(&self) -> Option<(&[[u32; 2]], &[PairOut])> {
        if self.pair_out_valid && self.pair_out.len() == self.pairs.len() {
            Some((&self.pairs, &self.pair_out))
        } else {
            None
        }
    }

    /// The neighbour-list pairs (particle indices, oriented by stable id).
    pub fn pairs(&self) -> &[[u32; 2]] {
        &self.pairs
    }

    /// Particle-wall contacts with a non-zero force in the last force pass, law by law in list
    /// order: (wall index, particle index, force on the particle (N), contact point (m)). The
    /// wall receives the opposite force at the contact point.
    pub fn wall_contact_forces(&self) -> Vec<(u32, u32, Vec3, Vec3)> {
        let mut v = Vec::new();
        for slot in &self.laws {
            for (o, &(w, k)) in slot.wall_out.iter().zip(&slot.wall_contacts) {
                if o.f != Vec3::zeros() {
                    v.push((w, k, o.f, o.point));
                }
            }
        }
        v
    }

    /// Pull-off force (N, ≤ 0) of every particle-particle contact with positive overlap, from
    /// its current state: [`ContactModel::probe_pull_off`] with `steps` decrements.
    pub fn contact_pull_off_forces(&self, steps: usize) -> Vec<f64> {
        let len = self.domain.lengths();
        let p = &self.particles;
        let mut out = Vec::new();
        for slot in &self.laws {
            let s = slot.pairs.stride;
            for (k, pr) in self.pairs[slot.pair_range.clone()].iter().enumerate() {
                let (i, j) = (pr[0] as usize, pr[1] as usize);
                if let Some(c) = crate::law::pair_contact(p, &len, self.domain.periodic, i, j, 0.0, self.dt) {
                    if c.delta > 0.0 {
                        out.push(slot.model.probe_pull_off(&c, &slot.pairs.hist[k * s..(k + 1) * s], steps));
                    }
                }
            }
        }
        out
    }

    /// Gravitational potential energy Σ −m g·x (J), relative to the origin; a clump counts
    /// once, with its mass at its centre of mass.
    pub fn potential_energy(&self) -> f64 {
        let p = &self.particles;
        let e: f64 = (0..p.len())
            .filter(|&k| !p.is_member(k))
            .map(|k| -p.mass[k] * self.gravity.dot(&p.pos[k]))
            .sum();
        if self.clumps.is_empty() {
            return e;
        }
        let c: f64 = self
            .clumps
            .iter()
            .filter(|c| c.is_alive())
            .map(|c| -c.body().mass() * self.gravity.dot(&c.body().x))
            .sum();
        e + c
    }
}
