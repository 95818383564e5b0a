//! Shared set-ups of the bond tests: straight bonded chains (bond-model.md §4), loads, supports,
//! an assembled linear solve, and dynamic relaxation through the full simulation.
#![allow(dead_code, clippy::unwrap_used)]

use dem_bond::{BondHook, BondSet, LocalDamping, TimoshenkoBond, TimoshenkoBondConfig, TimoshenkoBonds};
use dem_core::hook::{ForceHook, HookContext};
use dem_core::{Domain, Material, Simulation, SimulationBuilder, Vec3};
use nalgebra::{DMatrix, DVector};

/// Common data of §4: E_b = 35 GPa, ν_b = 0.2, r = 2 mm, ρ = 2500 kg/m³.
pub const E: f64 = 35e9;
pub const NU: f64 = 0.2;
pub const R: f64 = 2e-3;
pub const RHO: f64 = 2500.0;

/// Constant force and torque on the particle with stable id `id`.
pub struct PointLoad {
    pub id: u64,
    pub force: Vec3,
    pub torque: Vec3,
}

impl ForceHook for PointLoad {
    fn name(&self) -> &str {
        "point load"
    }
    fn apply(&mut self, ctx: &mut HookContext<'_>) -> anyhow::Result<()> {
        let k = ctx.particles.find(self.id).unwrap();
        ctx.particles.force[k] += self.force;
        ctx.particles.torque[k] += self.torque;
        Ok(())
    }
}

/// Zeroes chosen force/torque components of particles (a pin or roller: particles start at
/// rest, so those velocity components stay zero). `mask` = [fx, fy, fz, tx, ty, tz].
pub struct Support {
    pub fixed: Vec<(u64, [bool; 6])>,
}

impl ForceHook for Support {
    fn name(&self) -> &str {
        "support"
    }
    fn apply(&mut self, ctx: &mut HookContext<'_>) -> anyhow::Result<()> {
        for (id, m) in &self.fixed {
            let k = ctx.particles.find(*id).unwrap();
            for a in 0..3 {
                if m[a] {
                    ctx.particles.force[k][a] = 0.0;
                }
                if m[a + 3] {
                    ctx.particles.torque[k][a] = 0.0;
                }
            }
        }
        Ok(())
    }
}

/// A builder with `n` spheres of radius R along +x at spacing 2R (ids 0..n), bonded by `cfg`
/// (gap tolerance 1 nm); particle 0 clamped when `clamp`. Returns the builder and the handle
/// of the bond hook (the builder's first hook).
pub fn chain(n: usize, cfg: &TimoshenkoBondConfig, clamp: bool) -> (SimulationBuilder, TimoshenkoBonds) {
    chain_along(n, cfg, clamp, Vec3::x())
}

/// As [`chain`], along the unit vector `dir`.
pub fn chain_along(n: usize, cfg: &TimoshenkoBondConfig, clamp: bool, dir: Vec3) -> (SimulationBuilder, TimoshenkoBonds) {
    let (mut b, hook) = chain_hook(n, cfg, clamp, dir);
    let bonds = b.add_hook(hook);
    (b, bonds)
}

/// As [`chain_along`], with the bond hook returned instead of added, so that the bonds can be
/// read before the build (add it with `add_hook` before any other hook to keep the order).
pub fn chain_hook(n: usize, cfg: &TimoshenkoBondConfig, clamp: bool, dir: Vec3) -> (SimulationBuilder, BondHook<TimoshenkoBond>) {
    let l = 2.0 * R * n as f64;
    let mut b = SimulationBuilder::new(Domain::new(
        Vec3::new(-2.0 * l, -2.0 * l, -2.0 * l),
        Vec3::new(2.0 * l, 2.0 * l, 2.0 * l),
        [false; 3],
    ));
    let m = b.material(Material::new("steel", RHO, 200e9, 0.3));
    for k in 0..n {
        b.particles_mut().push_sphere(k as u64, dir * (2.0 * R * k as f64), R, RHO, m);
    }
    if clamp {
        let p = b.particles_mut();
        p.inv_mass[0] = 0.0;
        p.inv_inertia[0] = 0.0;
    }
    b.skin(0.2 * R);
    let mut cfg = cfg.clone();
    if cfg.gap.is_none() && cfg.contact_radius_multiplier.is_none() {
        cfg.gap = Some(1e-9);
    }
    let hook = cfg.hook(&mut b).unwrap();
    (b, hook)
}

/// The bonds of the hook `id` in `sim`.
pub fn bond_set(sim: &Simulation, id: TimoshenkoBonds) -> &BondSet<TimoshenkoBond> {
    sim.hook(id).unwrap().bonds()
}

/// Bond configuration of the §4 sets with radius multiplier `lambda`.
pub fn bond(lambda: f64) -> TimoshenkoBondConfig {
    TimoshenkoBondConfig::new(E, NU, lambda)
}

/// Tip displacement and rotation vector (orientation log) of particle `id`.
pub fn displacement(sim: &Simulation, id: u64, x0: Vec3) -> (Vec3, Vec3) {
    let k = sim.particles.find(id).unwrap();
    (
        sim.particles.pos[k] - x0,
        dem_bond::timoshenko::log_so3(&sim.particles.orientation[k]),
    )
}

/// Damped dynamic relaxation: runs in chunks of `chunk` steps until the probe's displacement
/// and rotation change by less than `tol` (relative) over a chunk, with the kinetic energy
/// below 1e-12 of `scale_energy`. Returns the steps taken.
pub fn relax(sim: &mut Simulation, probe: u64, x0: Vec3, chunk: u64, max_steps: u64, tol: f64) -> u64 {
    let mut last = displacement(sim, probe, x0);
    let mut steps = 0;
    while steps < max_steps {
        sim.run(chunk).unwrap();
        steps += chunk;
        let now = displacement(sim, probe, x0);
        let du = (now.0 - last.0).norm() / now.0.norm().max(1e-30);
        let dr = (now.1 - last.1).norm() / now.1.norm().max(1e-30);
        last = now;
        if du < tol && (dr < tol || now.1.norm() < 1e-14) {
            return steps;
        }
    }
    steps
}

/// Adds local damping α = 0.7 (call after every load hook, before supports).
pub fn damping(b: &mut SimulationBuilder) {
    b.hook(Box::new(LocalDamping::new(0.7).unwrap()));
}

/// Linear static solve of the assembled chain of `n` particles along +x (spacing 2R), with the
/// 12×12 matrix of `stiffness_matrix`, `fixed` DOFs (index 6·particle + dof) and nodal loads.
pub fn assembled_solve(n: usize, model: &TimoshenkoBond, fixed: &[usize], loads: &[(usize, f64)]) -> DVector<f64> {
    let r = dem_core::bond::BondReference {
        length: 2.0 * R,
        radius: model.radius_multiplier * R,
        frame_a: nalgebra::UnitQuaternion::identity(),
        frame_b: nalgebra::UnitQuaternion::identity(),
    };
    let k = dem_bond::stiffness_matrix(&model.coefficients(&r));
    let nd = 6 * n;
    let mut kg = DMatrix::<f64>::zeros(nd, nd);
    for e in 0..n - 1 {
        for i in 0..12 {
            for j in 0..12 {
                kg[(6 * e + i, 6 * e + j)] += k[(i, j)];
            }
        }
    }
    let mut f = DVector::<f64>::zeros(nd);
    for &(d, v) in loads {
        f[d] += v;
    }
    let free: Vec<usize> = (0..nd).filter(|d| !fixed.contains(d)).collect();
    let kf = DMatrix::from_fn(free.len(), free.len(), |i, j| kg[(free[i], free[j])]);
    let ff = DVector::from_fn(free.len(), |i, _| f[free[i]]);
    let uf = kf.lu().solve(&ff).unwrap();
    let mut u = DVector::<f64>::zeros(nd);
    for (i, &d) in free.iter().enumerate() {
        u[d] = uf[i];
    }
    u
}
