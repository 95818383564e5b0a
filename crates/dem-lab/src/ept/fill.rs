//! Stage 1, the fill: random insertion into the die and settling under gravity. The settled
//! simulation is kept whole ([`Fill`]: particles with their velocities, every contact's history
//! — plastic overlaps, adhesion, tangential springs, rolling torques —, the neighbour lists and
//! the walls' states), and every run of the seed continues that very simulation
//! ([`Fill::tester`]), so consolidation starts from the settled bed, not a re-settling copy.
//!
//! ## When a fill is settled
//!
//! The fill is checked every [`CHECK_STEPS`] steps after the free-fall time √(2 h_fill/g). It is
//! settled when either
//!
//! - the kinetic energy is small: E_kin < `test.settle_ke` · N m̄ g d̄ (ept.md §5.1, default
//!   10⁻⁶), or
//! - the bed has stopped moving: over the last [`CHECK_STEPS`] steps the mean particle
//!   displacement is below `test.settle_displacement` · r̄ (default 10⁻⁴ of the mean radius;
//!   off when `test.settle_ke` = 0 and `test.settle_displacement` is not given, so that such a
//!   fill settles by time only).
//!
//! The second is the criterion cohesive fills reach: an open adhesive packing keeps a small
//! elastic ringing of its contacts (kinetic energy well above 10⁻⁶ N m̄ g d̄ for a long time)
//! while its particles no longer move. A fill that meets neither by `test.max_settle_time` is
//! not settled: the run goes on, but the run result says so (`fill_settled = false`, with a
//! warning) and the progress line does not call it settled.
//!
//! The fill height h₀ is the mean top height (z + r) of the highest 5 % of the particles (a
//! robust surface height for rough cohesive fills); the fill porosity η_f = 1 − V_s/(A h₀) and
//! the bulk density ρ_b = M/(A h₀) are measured on the settled state that the runs continue.

use super::material::EptMaterial;
use super::tester::{build, geometry, TesterWalls};
use crate::rig::{highest_top, move_wall, surface_height};
use anyhow::{bail, Context};
use dem_core::simulation::NeighbourSnapshot;
use dem_core::{Particles, Simulation, Vec3, WallLoad};
use dem_geometry::insertion::{place_spheres, push_spheres, Rng};

use super::stages::Stop;

/// Steps between two settling checks.
pub const CHECK_STEPS: u64 = 500;

/// A settled fill: the complete state of its simulation and what was measured on it.
#[derive(Clone, Debug)]
pub struct Fill {
    /// Seed of the fill.
    pub seed: u64,
    /// Settling time (s).
    pub time: f64,
    /// Settling steps.
    pub steps: u64,
    /// Whether a settle criterion was met (see the module doc).
    pub settled: bool,
    /// E_kin / (N m̄ g d̄) at the end of the fill (−).
    pub ke_ratio: f64,
    /// Mean particle displacement over the last check interval over the mean radius (−).
    pub displacement_ratio: f64,
    /// Fill height h₀ (m).
    pub height: f64,
    /// Fill porosity η_f = 1 − V_s/(A h₀) (−).
    pub porosity: f64,
    /// Bulk density ρ_b = M/(A h₀) (kg/m³).
    pub bulk_density: f64,
    /// Platen height of the tester the fill was built in (m).
    platen_z: f64,
    state: SimState,
}

/// The state of a tester simulation that a copy needs to continue it bit for bit.
#[derive(Clone, Debug)]
struct SimState {
    particles: Particles,
    neighbours: NeighbourSnapshot,
    walls: Vec<Vec<f64>>,
    loads: Vec<WallLoad>,
    time: f64,
    step_count: u64,
    force_rebuild: bool,
    hash: u64,
}

impl SimState {
    fn capture(sim: &Simulation) -> Self {
        Self {
            particles: sim.particles.clone(),
            neighbours: sim.neighbour_snapshot(),
            walls: sim.walls.iter().map(|w| w.state()).collect(),
            loads: sim.wall_loads.clone(),
            time: sim.time,
            step_count: sim.step_count,
            force_rebuild: sim.force_rebuild,
            hash: sim.state_hash(),
        }
    }

    fn restore(&self, sim: &mut Simulation) -> anyhow::Result<()> {
        if self.walls.len() != sim.walls.len() || self.loads.len() != sim.wall_loads.len() {
            bail!("ept: the fill's walls do not match the tester");
        }
        sim.particles = self.particles.clone();
        sim.time = self.time;
        sim.step_count = self.step_count;
        for (w, s) in sim.walls.iter_mut().zip(&self.walls) {
            w.set_state(s)?;
        }
        sim.wall_loads.clone_from(&self.loads);
        sim.force_rebuild = self.force_rebuild;
        sim.restore_neighbour_snapshot(self.neighbours.clone())?;
        let h = sim.state_hash();
        if h != self.hash {
            bail!(
                "ept: the copy of the fill differs from the fill (state hash {h:016x}, expected {:016x})",
                self.hash
            );
        }
        Ok(())
    }
}

impl Fill {
    /// The particles of the settled fill.
    pub fn particles(&self) -> &Particles {
        &self.state.particles
    }

    /// `Simulation::state_hash` of the settled fill.
    pub fn state_hash(&self) -> u64 {
        self.state.hash
    }

    /// A copy of the settled fill's simulation (same walls, particles, contact history,
    /// neighbour lists, time and step count; checked by its state hash), with the top platen
    /// still where the fill left it.
    pub fn simulation(&self, m: &EptMaterial) -> anyhow::Result<Simulation> {
        Ok(self.copy(m)?.0)
    }

    /// [`simulation`](Self::simulation) with the handles of its walls.
    fn copy(&self, m: &EptMaterial) -> anyhow::Result<(Simulation, TesterWalls)> {
        let g = geometry(m, &self.state.particles.radius);
        let (mut sim, walls) = build(m, &g, self.state.particles.clone(), self.platen_z)?;
        self.state.restore(&mut sim)?;
        Ok((sim, walls))
    }

    /// The tester for the consolidation: a copy of the settled fill's simulation
    /// ([`simulation`](Self::simulation)) with the top platen lowered, at rest, to 0.05 mean
    /// diameters above the highest particle (no contact yet).
    pub fn tester(&self, m: &EptMaterial) -> anyhow::Result<Simulation> {
        Ok(self.rig(m)?.0)
    }

    /// [`tester`](Self::tester) with the handles of its walls.
    pub(crate) fn rig(&self, m: &EptMaterial) -> anyhow::Result<(Simulation, TesterWalls)> {
        let (mut sim, walls) = self.copy(m)?;
        let p = &sim.particles;
        let d_mean = 2.0 * p.radius.iter().sum::<f64>() / p.len().max(1) as f64;
        let top = highest_top(p);
        let drop = sim.wall(walls.platen)?.current_centre().z - (top + 0.05 * d_mean);
        move_wall(&mut sim, walls.platen, Vec3::new(0.0, 0.0, -drop.max(0.0)))?;
        Ok((sim, walls))
    }
}

/// Inserts and settles the fill for `seed` (see the module doc). Settling ends when a settle
/// criterion is met or at `test.max_settle_time` (at most max_settle_time/dt + 2 checks of
/// steps), whichever comes first.
pub fn fill(m: &EptMaterial, seed: u64, stop: &Stop) -> anyhow::Result<Fill> {
    stop.check()?;
    let mut rng = Rng::new(seed);
    let radii: Vec<f64> = (0..m.particles.count).map(|_| m.particles.distribution.sample(&mut rng)).collect();
    let g = geometry(m, &radii);
    let rmax = radii.iter().copied().fold(0.0, f64::max);
    let region = dem_geometry::Region::Cylinder {
        centre: [0.0, 0.0, 0.0],
        axis: [0.0, 0.0, 1.0],
        radius: g.radius,
        height: g.fill_height,
    };
    let (placed, failed) = place_spheres(&region, &radii, &[], &mut rng, 20_000)?;
    if !failed.is_empty() {
        bail!(
            "ept fill: {} of {} particles found no place; lower `test.fill_solid_fraction`",
            failed.len(),
            radii.len()
        );
    }
    let mut p = Particles::default();
    push_spheres(&mut p, &placed, 1, m.particles.density, 0, Vec3::zeros());
    let platen_z = g.fill_height + 2.0 * rmax + 2.0 * g.d_mean;
    let (mut sim, _) = build(m, &g, p, platen_z).context("ept fill")?;
    let n = m.particles.count as f64;
    let ke_ref = n * g.m_mean * m.test.gravity * g.d_mean;
    let r_mean = 0.5 * g.d_mean;
    let t_fall = (2.0 * g.fill_height / m.test.gravity).sqrt();
    let max_steps = (m.test.max_settle_time / sim.dt).ceil() as u64 + 2 * CHECK_STEPS;
    let (ke_ratio, disp_ratio, settled) = loop {
        let before = positions_by_id(&sim.particles);
        for _ in 0..CHECK_STEPS / super::POLL_STEPS {
            stop.check()?;
            sim.run(super::POLL_STEPS)?;
        }
        let ke_ratio = sim.particles.kinetic_energy() / ke_ref;
        let disp_ratio = mean_displacement(&before, &sim.particles) / r_mean;
        tracing::debug!(
            "ept fill of seed {seed}: t = {:.4} s, E_kin ratio {ke_ratio:.3e}, mean displacement {disp_ratio:.3e} r̄",
            sim.time
        );
        if sim.time > t_fall && (ke_ratio < m.test.settle_ke || disp_ratio < m.test.settle_displacement()) {
            break (ke_ratio, disp_ratio, true);
        }
        if sim.time > m.test.max_settle_time || sim.step_count >= max_steps {
            tracing::warn!(
                "ept fill of seed {seed}: not settled after {:.3} s (E_kin ratio {ke_ratio:.2e}, mean displacement {disp_ratio:.2e} r̄ per {CHECK_STEPS} steps)",
                sim.time
            );
            break (ke_ratio, disp_ratio, false);
        }
    };
    let h0 = surface_height(&sim.particles);
    let mass: f64 = sim.particles.mass.iter().sum();
    Ok(Fill {
        seed,
        time: sim.time,
        steps: sim.step_count,
        settled,
        ke_ratio,
        displacement_ratio: disp_ratio,
        height: h0,
        porosity: 1.0 - g.v_solid / (g.area * h0),
        bulk_density: mass / (g.area * h0),
        platen_z,
        state: SimState::capture(&sim),
    })
}

/// Positions (m) of the particles of `p` with their ids, sorted by id (a simulation may reorder
/// its particles).
pub fn positions_by_id(p: &Particles) -> Vec<(u64, Vec3)> {
    let mut v: Vec<(u64, Vec3)> = (0..p.len()).map(|k| (p.id[k], p.pos[k])).collect();
    v.sort_by_key(|e| e.0);
    v
}

/// Mean displacement (m) of the particles of `p` from the positions `before` (by id).
pub fn mean_displacement(before: &[(u64, Vec3)], p: &Particles) -> f64 {
    let now = positions_by_id(p);
    let mut sum = 0.0;
    let mut n = 0usize;
    for ((ia, a), (ib, b)) in before.iter().zip(&now) {
        if ia == ib {
            sum += (b - a).norm();
            n += 1;
        }
    }
    sum / n.max(1) as f64
}
