//! Rigid clumps inside the simulation (clumps.md §1.1, §3.2, §4, §5, §6, §9).
//!
//! A clump is one rigid body ([`RigidBody`]) whose member spheres sit in the ordinary particle
//! arrays, with the same layout as free spheres, so that the pair loop, the walls and the hooks
//! see them as spheres. Each particle's owner is [`Particles::clump`](crate::Particles::clump)
//! ([`NO_CLUMP`] for a free sphere) with its template member index in
//! [`Particles::member`](crate::Particles::member); both travel with every re-sort and removal.
//!
//! Per step, around the sphere path of [`Simulation::step`]:
//!
//! 1. members are skipped by the sphere half-kick and drift; each body is half-kicked with the
//!    last reduced force and torque, drifted ([`RigidBody::drift`]: translation plus the split
//!    free rotor) and its members are placed from it, `x_k = x + R b_k`,
//!    `v_k = v + ω × R b_k`, `ω_k = ω`, orientation `q` (§4.1), **before** the skin and
//!    blow-up checks read the displacements;
//! 2. the force pass runs on members as on spheres (gravity is left out for members);
//! 3. the reduction: `F = Σ_k F_k + M g`, `τ = Σ_k (R b_k) × F_k + τ_k` about the centre of
//!    mass, in template member order (§4.3), for any thread count the same bits;
//! 4. the second half-kick of each body, and the members' velocities are set again.
//!
//! The refresh and the reduction are separate O(members) passes outside the pair loop;
//! same-clump pairs are dropped when the neighbour list is built (§5, §9).
//!
//! Units: SI (m, m/s, rad/s, kg, kg m², N, N m).

use super::Simulation;
use crate::clump::{ClumpTemplate, RigidBody};
use crate::particles::{Particles, NO_CLUMP};
use crate::{UnitQuaternion, Vec3};
use anyhow::bail;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Index of a clump in [`Simulation::clumps`], stable for the life of the simulation (removed
/// clumps keep their slot, marked not alive).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct ClumpId(pub u32);

impl ClumpId {
    /// The index into [`Simulation::clumps`].
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

/// One clump of a simulation: its rigid-body state, its members and the force and torque of the
/// last force pass. Serialised whole in checkpoints (bit-exact through a lossless format).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Clump {
    body: RigidBody,
    /// Member offsets from the centre of mass, body (principal) frame (m), template order.
    offsets: Vec<Vec3>,
    /// Member radii (m), template order.
    radii: Vec<f64>,
    /// Stable particle ids of the members, template order.
    member_ids: Vec<u64>,
    /// Material index of every member.
    material: u16,
    /// m_lb = [1/M + max_k |b_k|²/I_1]⁻¹ (kg), clumps.md §6.
    lower_bound_mass: f64,
    /// Total force of the last force pass, gravity included (N, world frame).
    force: Vec3,
    /// Total torque about the centre of mass of the last force pass (N m, world frame).
    torque: Vec3,
    /// False once the clump was removed (its members left the domain or were deleted).
    alive: bool,
}

impl Clump {
    /// The rigid-body state: centre of mass `x` (m), velocity `v` (m/s), orientation `q`
    /// (body → world), body-frame angular momentum (kg m²/s), mass (kg), principal moments
    /// (kg m²).
    pub fn body(&self) -> &RigidBody {
        &self.body
    }

    /// Member offsets `b_k` from the centre of mass, body frame (m), in template order.
    pub fn offsets(&self) -> &[Vec3] {
        &self.offsets
    }

    /// Member radii (m), in template order.
    pub fn radii(&self) -> &[f64] {
        &self.radii
    }

    /// Stable particle ids of the members, in template order.
    pub fn member_ids(&self) -> &[u64] {
        &self.member_ids
    }

    /// Material index of the members.
    pub fn material(&self) -> u16 {
        self.material
    }

    /// Smallest member radius (m).
    pub fn min_radius(&self) -> f64 {
        self.radii.iter().copied().fold(f64::INFINITY, f64::min)
    }

    /// Lower bound m_lb (kg) on the effective mass at a member contact (clumps.md §6).
    pub fn lower_bound_mass(&self) -> f64 {
        self.lower_bound_mass
    }

    /// Total force of the last force pass on the body, gravity `M g` included (N, world).
    pub fn force(&self) -> Vec3 {
        self.force
    }

    /// Total torque about the centre of mass of the last force pass (N m, world).
    pub fn torque(&self) -> Vec3 {
        self.torque
    }

    /// False once the clump was removed (a member left the box under
    /// [`LostPolicy::Remove`](crate::LostPolicy::Remove), or members were deleted); its slot
    /// and ids stay, its members are gone.
    pub fn is_alive(&self) -> bool {
        self.alive
    }
}

/// Appends the members of a new clump to `particles` and its body to `clumps` (no rebuild).
/// `q` is the user rotation of the template's input frame: the body orientation is
/// `q * template.orientation0()`. Member ids continue after every id in use or ever given to
/// a clump member.
#[allow(clippy::too_many_arguments)]
pub(super) fn push_clump(
    particles: &mut Particles,
    clumps: &mut Vec<Clump>,
    n_materials: usize,
    template: &ClumpTemplate,
    material: u16,
    x: Vec3,
    q: UnitQuaternion<f64>,
    v: Vec3,
    omega_world: Vec3,
) -> anyhow::Result<ClumpId> {
    if material as usize >= n_materials {
        bail!("add_clump: material index {material} out of range (0..{n_materials})");
    }
    let finite = |w: &Vec3| w.iter().all(|c| c.is_finite());
    if !(finite(&x) && finite(&v) && finite(&omega_world) && q.coords.iter().all(|c| c.is_finite())) {
        bail!("add_clump: position, velocity, angular velocity and orientation must be finite");
    }
    let nm = template.members().len();
    if nm > u16::MAX as usize || clumps.len() >= (NO_CLUMP - 1) as usize {
        bail!("add_clump: too many members ({nm}) or clumps ({})", clumps.len());
    }
    ensure_arrays(particles, clumps)?;
    let next = particles
        .id
        .iter()
        .chain(clumps.iter().flat_map(|c| c.member_ids.iter()))
        .copied()
        .max()
        .map_or(0, |m| m + 1);
    let c = clumps.len() as u32;
    let body = RigidBody::new(
        template.mass(),
        template.principal_moments(),
        x,
        v,
        q * template.orientation0(),
        omega_world,
    );
    let w = body.omega_world();
    let mut ids = Vec::with_capacity(nm);
    for (m, mem) in template.members().iter().enumerate() {
        let id = next + m as u64;
        let arm = body.q * mem.offset;
        particles.push(
            id,
            body.x + arm,
            body.v + w.cross(&arm),
            w,
            mem.radius,
            body.mass(),
            f64::INFINITY,
            material,
        );
        let k = particles.len() - 1;
        particles.inv_mass[k] = 0.0;
        particles.inv_inertia[k] = 0.0;
        particles.orientation[k] = body.q;
        particles.clump[k] = c;
        particles.member[k] = m as u16;
        ids.push(id);
    }
    clumps.push(Clump {
        offsets: template.members().iter().map(|m| m.offset).collect(),
        radii: template.members().iter().map(|m| m.radius).collect(),
        member_ids: ids,
        material,
        lower_bound_mass: template.lower_bound_mass(),
        force: Vec3::zeros(),
        torque: Vec3::zeros(),
        alive: true,
        body,
    });
    Ok(ClumpId(c))
}

/// Gives data without owner arrays (written before clumps existed) free-sphere owners.
fn ensure_arrays(p: &mut Particles, clumps: &[Clump]) -> anyhow::Result<()> {
    let n = p.len();
    if p.clump.len() == n && p.member.len() == n {
        return Ok(());
    }
    if clumps.iter().any(|c| c.alive) {
        bail!(
            "particles: the clump owner arrays have {} and {} entries for {n} particles",
            p.clump.len(),
            p.member.len()
        );
    }
    p.clump = vec![NO_CLUMP; n];
    p.member = vec![0; n];
    Ok(())
}

impl Simulation {
    /// Adds a rigid clump of `template` between steps and rebuilds the neighbour lists: its
    /// members are appended to the particle arrays with new stable ids (after every id in
    /// use), material `material`, centre of mass `x` (m), orientation `q` applied to the
    /// template's input frame (the body orientation is `q * template.orientation0()`, so the
    /// identity reproduces the template's input centres about `x`), velocity `v` (m/s) and
    /// world angular velocity `omega_world` (rad/s).
    ///
    /// Its force and torque are those of the next force pass (as for
    /// [`add_particles`](Self::add_particles); call [`refresh_forces`](Self::refresh_forces)
    /// before the first step to have them at once). The time step is not re-checked: see
    /// [`stability_limit`](Self::stability_limit), which applies clumps.md §6 to members, or
    /// add clumps with [`SimulationBuilder::add_clump`](crate::SimulationBuilder::add_clump)
    /// so that the default step accounts for them.
    pub fn add_clump(
        &mut self,
        template: &ClumpTemplate,
        material: u16,
        x: Vec3,
        q: UnitQuaternion<f64>,
        v: Vec3,
        omega_world: Vec3,
    ) -> anyhow::Result<ClumpId> {
        let nm = self.materials.len();
        let id = push_clump(&mut self.particles, &mut self.clumps, nm, template, material, x, q, v, omega_world)?;
        for w in self.walls.iter_mut() {
            w.prepare(self.skin, self.dt);
        }
        self.rebuild()?;
        Ok(id)
    }

    /// Every clump, alive or removed, indexed by [`ClumpId`].
    pub fn clumps(&self) -> &[Clump] {
        &self.clumps
    }

    /// The clump `id`, if it exists.
    pub fn clump(&self, id: ClumpId) -> Option<&Clump> {
        self.clumps.get(id.index())
    }

    /// The clump that owns particle index `k`, or `None` for a free sphere.
    pub fn clump_of(&self, k: usize) -> Option<ClumpId> {
        self.particles.clump.get(k).filter(|&&c| c != NO_CLUMP).map(|&c| ClumpId(c))
    }

    /// Current particle indices of the members of clump `id`, in template order (empty for a
    /// removed clump). Valid until the next neighbour rebuild re-sorts the particles.
    pub fn clump_members(&self, id: ClumpId) -> &[u32] {
        let c = id.index();
        if c + 1 >= self.clump_start.len() {
            return &[];
        }
        &self.clump_members[self.clump_start[c] as usize..self.clump_start[c + 1] as usize]
    }

    /// Kinetic energy of everything that moves (J): free spheres (translation and rotation)
    /// plus each clump once, `½ M v² + ½ Σ L_b,i²/I_i`.
    pub fn kinetic_energy(&self) -> f64 {
        let e = self.particles.kinetic_energy();
        if self.clumps.is_empty() {
            return e;
        }
        e + self.clumps.iter().filter(|c| c.alive).map(|c| c.body.kinetic_energy()).sum::<f64>()
    }

    /// Makes the owner arrays match the particles (see [`ensure_arrays`]).
    pub(super) fn ensure_clump_arrays(&mut self) -> anyhow::Result<()> {
        ensure_arrays(&mut self.particles, &self.clumps)
    }

    /// Wraps the clump centres of mass into a periodic box (called by the rebuild, which wraps
    /// the members as particles).
    pub(super) fn wrap_clumps(&mut self) {
        if self.domain.periodic.iter().any(|&p| p) {
            for c in self.clumps.iter_mut().filter(|c| c.alive) {
                self.domain.wrap(&mut c.body.x);
            }
        }
    }

    /// Rebuilds the clump → member map from the owner arrays. With `repair`, clumps that lost
    /// members (deleted by an outside caller) are removed whole; without, that is an error.
    pub(super) fn index_clumps(&mut self, repair: bool) -> anyhow::Result<()> {
        self.clump_arms_valid = false;
        if self.clumps.is_empty() {
            self.clump_start.clear();
            self.clump_members.clear();
            return Ok(());
        }
        loop {
            let nc = self.clumps.len();
            let mut start = vec![0u32; nc + 1];
            for (c, cl) in self.clumps.iter().enumerate() {
                start[c + 1] = start[c] + if cl.alive { cl.offsets.len() as u32 } else { 0 };
            }
            let mut members = vec![u32::MAX; start[nc] as usize];
            let mut broken = vec![false; nc];
            let p = &self.particles;
            for k in 0..p.len() {
                let c = p.clump[k];
                if c == NO_CLUMP {
                    continue;
                }
                let (c, m) = (c as usize, p.member[k] as usize);
                if c >= nc {
                    bail!("particle id {}: clump {c} does not exist ({nc} clumps)", p.id[k]);
                }
                let slot = start[c] as usize + m;
                if !self.clumps[c].alive || m >= self.clumps[c].offsets.len() || members[slot] != u32::MAX {
                    bail!("particle id {}: member {m} of clump {c} is not a valid member", p.id[k]);
                }
                members[slot] = k as u32;
            }
            for c in 0..nc {
                let (a, b) = (start[c] as usize, start[c + 1] as usize);
                broken[c] = members[a..b].contains(&u32::MAX);
            }
            if !broken.iter().any(|&b| b) {
                self.clump_start = start;
                self.clump_members = members;
                return Ok(());
            }
            if !repair {
                bail!("checkpoint: a clump has lost members");
            }
            let keep: Vec<u32> = (0..p.len() as u32)
                .filter(|&k| {
                    let c = p.clump[k as usize];
                    c == NO_CLUMP || !broken[c as usize]
                })
                .collect();
            for (c, b) in broken.iter().enumerate() {
                if *b {
                    // a clump whose every member was removed (a deletion region took it whole)
                    // is simply gone; one that lost only some is removed whole, with a warning
                    let (a, e) = (start[c] as usize, start[c + 1] as usize);
                    if members[a..e].iter().all(|&m| m == u32::MAX) {
                        tracing::debug!("step {}: clump {c} removed whole", self.step_count);
                    } else {
                        tracing::warn!("step {}: clump {c} lost members; it is removed whole", self.step_count);
                    }
                    self.clumps[c].alive = false;
                }
            }
            self.particles.permute(&keep);
            self.particles.n_local = self.particles.len();
        }
    }

    /// Marks whole clumps for removal when one of their members is marked in `gone`, and
    /// marks those clumps removed.
    pub(super) fn extend_removal_to_clumps(&mut self, gone: &mut [bool]) {
        if self.clumps.is_empty() {
            return;
        }
        let p = &self.particles;
        let mut hit = vec![false; self.clumps.len()];
        for (k, g) in gone.iter().enumerate() {
            if *g && p.clump[k] != NO_CLUMP {
                hit[p.clump[k] as usize] = true;
            }
        }
        for (k, g) in gone.iter_mut().enumerate() {
            if p.clump[k] != NO_CLUMP && hit[p.clump[k] as usize] {
                *g = true;
            }
        }
        for (c, h) in hit.iter().enumerate() {
            if *h {
                self.clumps[c].alive = false;
            }
        }
    }

    /// Step part 1 for clumps: half kick with the last force and torque, drift, and members
    /// placed from the bodies. Returns the largest squared member displacement since the last
    /// build (m²) and whether a member moved more than the blow-up guard allows.
    pub(super) fn drift_clumps(&mut self) -> (f64, bool) {
        let dt = self.dt;
        // four bodies at a time through the rotor (the same bits as one at a time, faster);
        // a group with a removed clump, and the last few, go one at a time
        let one = |c: &mut Clump| {
            if c.alive {
                c.body.half_kick(c.force, c.torque, 0.5 * dt);
                c.body.drift(dt);
            }
        };
        let mut quads = self.clumps.par_chunks_exact_mut(4);
        quads.take_remainder().iter_mut().for_each(one);
        quads.with_min_len(16).for_each(|quad| match quad {
            [a, b, c, d] if a.alive && b.alive && c.alive && d.alive => {
                for x in [&mut *a, &mut *b, &mut *c, &mut *d] {
                    x.body.half_kick(x.force, x.torque, 0.5 * dt);
                }
                RigidBody::drift4([&mut a.body, &mut b.body, &mut c.body, &mut d.body], dt);
            }
            _ => quad.iter_mut().for_each(one),
        });
        let r = self.place_members(true);
        self.clump_arms_valid = true;
        r
    }

    /// Step part 7 for clumps: the second half kick, then the members' velocities. Returns
    /// true when a body's state is not finite.
    pub(super) fn kick_clumps(&mut self) -> bool {
        let dt = self.dt;
        let bad = self
            .clumps
            .par_iter_mut()
            .filter(|c| c.alive)
            .map(|c| {
                c.body.half_kick(c.force, c.torque, 0.5 * dt);
                !(c.body.v.iter().all(|x| x.is_finite()) && c.body.l_body.iter().all(|x| x.is_finite()))
            })
            .reduce(|| false, |a, b| a | b);
        self.place_members(false);
        self.clump_arms_valid = false;
        bad
    }

    /// Sets the members' kinematics from their bodies (clumps.md §4.1), in clump and member
    /// order; positions too when `positions`, which also stores the lever arms `R b_k` for the
    /// rest of the step (without, the stored arms are used when valid). On a periodic axis a
    /// member is placed at the image of `x + R b_k` nearest its previous position, so
    /// displacements stay continuous.
    fn place_members(&mut self, positions: bool) -> (f64, bool) {
        let len = self.domain.lengths();
        let periodic = self.domain.periodic;
        let inv_len = Vec3::new(1.0 / len[0], 1.0 / len[1], 1.0 / len[2]);
        let frac2 = self.max_step_fraction * self.max_step_fraction;
        let reuse = !positions && self.clump_arms_valid && self.clump_arms.len() == self.clump_members.len();
        if positions {
            self.clump_arms.resize(self.clump_members.len(), Vec3::zeros());
        }
        let p = &mut self.particles;
        let arms = &mut self.clump_arms;
        let (mut max_d2, mut bad) = (0.0f64, false);
        for (c, cl) in self.clumps.iter().enumerate() {
            if !cl.alive {
                continue;
            }
            let s = self.clump_start[c] as usize;
            let b = &cl.body;
            let w = b.omega_world();
            for (m, off) in cl.offsets.iter().enumerate() {
                let k = self.clump_members[s + m] as usize;
                let arm = if reuse { arms[s + m] } else { b.q * off };
                if positions {
                    arms[s + m] = arm;
                    let mut x = b.x + arm;
                    let old = p.pos[k];
                    for a in 0..3 {
                        // the nearest image differs only after the body or the member was
                        // wrapped at a rebuild; the test keeps `round` (a library call on
                        // baseline x86-64) out of the common case
                        let d = old[a] - x[a];
                        if periodic[a] && d.abs() >= 0.5 * len[a] {
                            x[a] += len[a] * (d * inv_len[a]).round();
                        }
                    }
                    let r = p.radius[k];
                    // written so that NaN fails the test
                    let ok = (x - old).norm_squared() <= frac2 * r * r && x.iter().all(|v| v.is_finite());
                    bad |= !ok;
                    max_d2 = max_d2.max((x - self.x_build[k]).norm_squared());
                    p.pos[k] = x;
                    p.orientation[k] = b.q;
                }
                p.vel[k] = b.v + w.cross(&arm);
                p.omega[k] = w;
            }
        }
        (max_d2, bad)
    }

    /// Removes gravity from the members' accumulators after the gather (gravity acts on the
    /// body as `M g`, added by the reduction).
    pub(super) fn clear_member_gravity(&mut self) {
        for &k in &self.clump_members {
            self.acc[k as usize].f = Vec3::zeros();
        }
    }

    /// The reduction (clumps.md §4.3): each clump's force `Σ F_k + M g` and torque about the
    /// centre of mass `Σ (R b_k) × F_k + τ_k`, summed in template member order.
    pub(super) fn reduce_clumps(&mut self) {
        let g = self.gravity;
        let p = &self.particles;
        let (start, members) = (&self.clump_start, &self.clump_members);
        let arms = (self.clump_arms_valid && self.clump_arms.len() == members.len()).then_some(&self.clump_arms);
        self.clumps.par_iter_mut().enumerate().filter(|(_, c)| c.alive).for_each(|(c, cl)| {
            let s = start[c] as usize;
            let (mut f, mut t) = (Vec3::zeros(), Vec3::zeros());
            for (m, off) in cl.offsets.iter().enumerate() {
                let k = members[s + m] as usize;
                let fk = p.force[k];
                let arm = arms.map_or_else(|| cl.body.q * off, |a| a[s + m]);
                f += fk;
                t += arm.cross(&fk) + p.torque[k];
            }
            cl.force = f + g * cl.body.mass();
            cl.torque = t;
        });
    }

    /// Feeds every alive clump's state into a state hash.
    pub(super) fn hash_clumps(&self, h: &mut crate::hash::StateHasher) {
        for c in &self.clumps {
            h.word(c.alive as u64);
            let b = &c.body;
            for v in [&b.x, &b.v, &b.l_body, &c.force, &c.torque] {
                for x in v.iter() {
                    h.f64(*x);
                }
            }
            for x in b.q.coords.iter() {
                h.f64(*x);
            }
        }
    }
}
