//! Particles outside a non-periodic axis of the box ("lost atoms" in LIGGGHTS): found at each
//! neighbour rebuild and handled by the simulation's [`LostPolicy`].

use super::{LostParticles, LostPolicy, Simulation};
use rayon::prelude::*;

/// How many ids a report lists.
const IDS_SHOWN: usize = 8;

impl Simulation {
    /// The policy for particles found outside the box on a non-periodic axis.
    pub fn lost_policy(&self) -> LostPolicy {
        self.lost_policy
    }

    /// Sets the policy for particles outside the box on a non-periodic axis (default
    /// [`LostPolicy::Warn`]). Applied at every neighbour rebuild.
    pub fn set_lost_policy(&mut self, p: LostPolicy) {
        self.lost_policy = p;
    }

    /// Indices of the particles outside `[lo, hi]` on a non-periodic axis (or with a
    /// non-finite coordinate), in index order.
    pub fn particles_outside(&self) -> Vec<u32> {
        let d = &self.domain;
        let p = &self.particles;
        (0..p.len() as u32)
            .into_par_iter()
            .with_min_len(4096)
            .filter(|&k| {
                let x = &p.pos[k as usize];
                (0..3).any(|a| !(d.periodic[a] || (x[a] >= d.lo[a] && x[a] <= d.hi[a])))
            })
            .collect()
    }

    /// Applies the lost-particle policy; called by the rebuild before the cell search.
    pub(super) fn handle_lost(&mut self) -> anyhow::Result<()> {
        if self.domain.periodic.iter().all(|&p| p) {
            return Ok(());
        }
        let out = self.particles_outside();
        if out.is_empty() {
            self.lost_reported = 0;
            return Ok(());
        }
        let mut ids: Vec<u64> = out.iter().map(|&k| self.particles.id[k as usize]).collect();
        ids.sort_unstable();
        let shown: Vec<u64> = ids.iter().copied().take(IDS_SHOWN).collect();
        match self.lost_policy {
            LostPolicy::Warn => {
                if out.len() > self.lost_reported {
                    tracing::warn!(
                        "step {}: {} particle(s) are outside the domain (first ids {:?}); they are kept and still interact, \
                         but the box no longer bounds them (lost_particles = \"remove\" deletes them, \"stop\" ends the run)",
                        self.step_count,
                        out.len(),
                        shown
                    );
                }
                self.lost_reported = out.len();
            }
            LostPolicy::Stop => {
                return Err(LostParticles {
                    count: out.len(),
                    ids: shown,
                    step: self.step_count,
                    time: self.time,
                }
                .into());
            }
            LostPolicy::Remove => {
                let n = self.particles.len();
                let mut gone = vec![false; n];
                for &k in &out {
                    gone[k as usize] = true;
                }
                // a clump leaves whole
                self.extend_removal_to_clumps(&mut gone);
                let keep: Vec<u32> = (0..n as u32).filter(|&k| !gone[k as usize]).collect();
                self.particles.permute(&keep);
                self.particles.n_local = self.particles.len();
                tracing::info!(
                    "step {}: removed {} particle(s) that left the domain (first ids {:?}); {} remain",
                    self.step_count,
                    n - self.particles.len(),
                    shown,
                    self.particles.len()
                );
                self.lost_reported = 0;
            }
        }
        Ok(())
    }
}
