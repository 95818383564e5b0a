//! What checkpoints and determinism checks read of a simulation: the state hash, the stability
//! limit, and the neighbour state a checkpoint holds for a bit-exact resume.

use super::Simulation;
use crate::store::ContactStore;
use crate::Vec3;
use anyhow::bail;

/// Saved neighbour lists of one law.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct LawSnapshot {
    /// Range in the global pair list.
    pub pair_range: (usize, usize),
    /// Pair keys and history.
    pub pairs: ContactStore,
    /// Wall contacts (wall index, particle index).
    pub wall_contacts: Vec<(u32, u32)>,
    /// Wall-contact keys and history.
    pub walls: ContactStore,
}

/// Everything of the neighbour state that a bit-exact resume needs.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct NeighbourSnapshot {
    /// Positions at the last build (m).
    pub x_build: Vec<Vec3>,
    /// Wall motion since the last build (m).
    pub wall_moved: f64,
    /// Global pair list (particle indices).
    pub pairs: Vec<[u32; 2]>,
    /// Per-law lists and history.
    pub laws: Vec<LawSnapshot>,
    /// The rigid clumps (bodies, members, last force and torque); their members' owner
    /// arrays travel with the particles. Empty in checkpoints written before clumps existed.
    #[serde(default)]
    pub clumps: Vec<super::Clump>,
}

impl Simulation {
    /// A hash of every bit of the dynamic state: particles (by id order), contact history (by key
    /// order), walls, time.
    pub fn state_hash(&self) -> u64 {
        let mut h = crate::hash::StateHasher::default();
        let p = &self.particles;
        for (_, k) in p.index_by_id() {
            let k = k as usize;
            h.word(p.id[k]);
            for v in [&p.pos[k], &p.vel[k], &p.omega[k], &p.force[k], &p.torque[k]] {
                for c in v.iter() {
                    h.f64(*c);
                }
            }
            for c in p.orientation[k].coords.iter() {
                h.f64(*c);
            }
        }
        for slot in &self.laws {
            for st in [&slot.pairs, &slot.walls] {
                let mut order: Vec<usize> = (0..st.len()).collect();
                order.sort_unstable_by_key(|&k| st.keys[k]);
                for k in order {
                    let (a, b) = st.keys[k];
                    let hs = &st.hist[k * st.stride..(k + 1) * st.stride];
                    if hs.iter().all(|x| *x == 0.0) {
                        continue; // untouched candidates carry no state
                    }
                    h.word(a);
                    h.word(b);
                    for x in hs {
                        h.f64(*x);
                    }
                }
            }
        }
        if !self.clumps.is_empty() {
            self.hash_clumps(&mut h);
        }
        for w in &self.walls {
            for x in w.state() {
                h.f64(x);
            }
        }
        h.f64(self.time);
        h.word(self.step_count);
        h.finish()
    }

    /// The largest stable time step over all laws (s), and the law that sets it.
    ///
    /// Free spheres: the law's limit for the smallest radius and mass of its materials. Clump
    /// members (clumps.md §6): the law's limit for the smallest member radius `r_min` and the
    /// free-sphere mass `m_s(r_min)` of the members' density, times
    /// `min(1, √(m_lb / m_s(r_min)))` with the clump's lower-bound effective mass `m_lb`; for a
    /// law whose limit scales as √m (linear spring) that is the limit at `m_lb`.
    pub fn stability_limit(&self) -> (f64, String) {
        let p = &self.particles;
        let mut best = (f64::INFINITY, String::new());
        for slot in &self.laws {
            let (a, b) = slot.materials;
            let mut rmin = f64::INFINITY;
            let mut mmin = f64::INFINITY;
            for k in 0..p.len() {
                if p.is_member(k) {
                    continue;
                }
                if p.material[k] == a || p.material[k] == b {
                    rmin = rmin.min(p.radius[k]);
                    mmin = mmin.min(p.mass[k]);
                }
            }
            let mut lim = if rmin.is_finite() {
                slot.model.max_time_step(rmin, mmin)
            } else {
                f64::INFINITY
            };
            for c in self
                .clumps
                .iter()
                .filter(|c| c.is_alive() && (c.material() == a || c.material() == b))
            {
                let r = c.min_radius();
                let ms = self.materials[c.material() as usize].density * 4.0 / 3.0 * std::f64::consts::PI * r * r * r;
                lim = lim.min(slot.model.max_time_step(r, ms) * (c.lower_bound_mass() / ms).sqrt().min(1.0));
            }
            if !lim.is_finite() {
                continue;
            }
            if lim < best.0 {
                best = (
                    lim,
                    format!(
                        "{} between `{}` and `{}`",
                        slot.model.name(),
                        self.materials[a as usize].name,
                        self.materials[b as usize].name
                    ),
                );
            }
        }
        best
    }

    /// The neighbour state a checkpoint must hold to resume bit for bit.
    pub fn neighbour_snapshot(&self) -> NeighbourSnapshot {
        NeighbourSnapshot {
            x_build: self.x_build.clone(),
            wall_moved: self.wall_moved,
            pairs: self.pairs.clone(),
            laws: self
                .laws
                .iter()
                .map(|s| LawSnapshot {
                    pair_range: (s.pair_range.start, s.pair_range.end),
                    pairs: s.pairs.clone(),
                    wall_contacts: s.wall_contacts.clone(),
                    walls: s.walls.clone(),
                })
                .collect(),
            clumps: self.clumps.clone(),
        }
    }

    /// Restores a [`NeighbourSnapshot`] taken with the same particle order.
    pub fn restore_neighbour_snapshot(&mut self, s: NeighbourSnapshot) -> anyhow::Result<()> {
        let n = self.particles.len();
        if s.x_build.len() != n || s.laws.len() != self.laws.len() {
            bail!(
                "checkpoint: neighbour state does not match the scenario ({} particles, {} laws)",
                n,
                self.laws.len()
            );
        }
        if s.pairs.iter().any(|p| p[0] as usize >= n || p[1] as usize >= n) {
            bail!("checkpoint: pair list refers to a particle out of range");
        }
        for (slot, l) in self.laws.iter_mut().zip(s.laws) {
            if l.pairs.stride != slot.model.history_len()
                || l.pair_range.1 > s.pairs.len()
                || l.pair_range.1 - l.pair_range.0 != l.pairs.len()
            {
                bail!("checkpoint: history of law `{}` does not match its layout", slot.model.name());
            }
            slot.pair_range = l.pair_range.0..l.pair_range.1;
            slot.pairs = l.pairs;
            slot.wall_contacts = l.wall_contacts;
            slot.walls = l.walls;
        }
        self.pairs = s.pairs;
        self.x_build = s.x_build;
        self.wall_moved = s.wall_moved;
        self.clumps = s.clumps;
        self.ensure_clump_arrays()?;
        self.index_clumps(false)?;
        self.finish_lists();
        Ok(())
    }
}
