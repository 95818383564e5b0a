//! A constant external force and torque on chosen particles (a tip load on a cantilever, a
//! pull on an anchor): the scenario key `[[particles]] force` / `torque`, LIGGGHTS'
//! `fix addforce` on a group.

use crate::hook::{ForceHook, HookContext};
use crate::Vec3;

/// Adds `force` (N) and `torque` (N·m, about the particle's centre, world frame) to every
/// owned particle whose stable id is in the set, in every step.
#[derive(Clone, Debug)]
pub struct ConstantLoad {
    name: String,
    ids: Vec<u64>,
    force: Vec3,
    torque: Vec3,
}

impl ConstantLoad {
    /// The load `force` (N), `torque` (N·m) on the particles with the stable ids `ids`;
    /// `name` is the hook's name in reports.
    pub fn new(name: &str, mut ids: Vec<u64>, force: Vec3, torque: Vec3) -> Self {
        ids.sort_unstable();
        ids.dedup();
        Self {
            name: name.to_string(),
            ids,
            force,
            torque,
        }
    }

    /// The ids it loads, sorted.
    pub fn ids(&self) -> &[u64] {
        &self.ids
    }
}

impl ForceHook for ConstantLoad {
    fn name(&self) -> &str {
        &self.name
    }
    fn as_any(&self) -> Option<&dyn std::any::Any> {
        Some(self)
    }
    fn as_any_mut(&mut self) -> Option<&mut dyn std::any::Any> {
        Some(self)
    }
    /// The loaded ids (a scenario resumed from a checkpoint no longer knows which source made
    /// which particle).
    fn state(&self) -> Vec<f64> {
        self.ids.iter().map(|&id| f64::from_bits(id)).collect()
    }
    fn set_state(&mut self, s: &[f64]) -> anyhow::Result<()> {
        self.ids = s.iter().map(|x| x.to_bits()).collect();
        if self.ids.windows(2).any(|w| w[0] >= w[1]) {
            anyhow::bail!("{}: the checkpoint's particle ids are not sorted and unique", self.name);
        }
        Ok(())
    }
    fn apply(&mut self, ctx: &mut HookContext<'_>) -> anyhow::Result<()> {
        let p = &mut *ctx.particles;
        for k in 0..p.n_local.min(p.len()) {
            if self.ids.binary_search(&p.id[k]).is_ok() {
                p.force[k] += self.force;
                p.torque[k] += self.torque;
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use crate::{Domain, Material, SimulationBuilder};

    /// A free sphere under a constant load accelerates at F/m (velocity Verlet is exact for a
    /// constant force): x(t) = F t² / (2m).
    #[test]
    fn a_free_sphere_accelerates_at_f_over_m() {
        let mut b = SimulationBuilder::new(Domain::new(Vec3::new(-1.0, -1.0, -1.0), Vec3::new(1.0, 1.0, 1.0), [false; 3]));
        let m = b.material(Material::new("m", 1000.0, 1e7, 0.3));
        b.particles_mut().push_sphere(7, Vec3::zeros(), 0.01, 1000.0, m);
        b.particles_mut().push_sphere(8, Vec3::new(0.5, 0.0, 0.0), 0.01, 1000.0, m);
        b.hook(Box::new(ConstantLoad::new(
            "load",
            vec![7],
            Vec3::new(0.0, 2e-3, 0.0),
            Vec3::zeros(),
        )));
        b.dt(1e-3);
        let mut sim = b.build().unwrap();
        sim.run(100).unwrap();
        let mass = 1000.0 * 4.0 / 3.0 * std::f64::consts::PI * 1e-6;
        let t = sim.time;
        let y = sim.particles.pos[sim.particles.find(7).unwrap()].y;
        let want = 2e-3 * t * t / (2.0 * mass);
        assert!((y - want).abs() < 1e-12 * want.abs().max(1.0) + 1e-9 * want, "y = {y}, want {want}");
        // the other sphere feels nothing
        assert_eq!(sim.particles.pos[sim.particles.find(8).unwrap()].y, 0.0);
    }
}
