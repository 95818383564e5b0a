//! What the lab's rigs share — the powder tester ([`crate::ept`]) and the blade box
//! ([`crate::blade`]): the materials and contact laws of an [`EptMaterial`], the bed surface,
//! the stress on a top platen, the servo that holds a consolidation stress, and the changes a
//! driver makes to a wall between steps.
//!
//! Walls are changed only through the typed handles of `dem-core`
//! ([`Simulation::wall_mut`], whose guard re-prepares the wall for the skin and the time step
//! and schedules a neighbour rebuild when dropped) and the motion helpers of
//! [`dem_geometry::control`]; no driver reaches into a wall by its index.

use crate::ept::{EptMaterial, WallSpec};
use anyhow::Context;
use dem_core::{ContactLawConfig, Material, Particles, Simulation, SimulationBuilder, Vec3, Wall, WallId};
use dem_geometry::control::{kinematics_mut, set_motion};
use dem_geometry::{Kinematics, Motion, ServoConfig};

/// A copy of a contact-law configuration (typetag configs are serde values: a round trip
/// through TOML clones them).
pub(crate) fn clone_law(l: &dyn ContactLawConfig) -> anyhow::Result<Box<dyn ContactLawConfig>> {
    let t = toml::to_string(l).context("law")?;
    toml::from_str(&t).context("law")
}

/// Declares the materials `powder` (the particles), `platen` and `side` (named `side`; the die
/// of the tester, the end walls of the blade box) and the laws between the powder and each:
/// `law`, `platen_law` and `die_law` of `m` (the last two default to `law`). Walls are steel
/// (7800 kg/m³) with the elastic constants of `m.walls`, rigid by default.
pub(crate) fn declare_materials(b: &mut SimulationBuilder, m: &EptMaterial, side: &str) -> anyhow::Result<()> {
    let p = &m.particles;
    b.material(Material::new("powder", p.density, p.youngs_modulus, p.poisson_ratio));
    let w = m.walls.clone().unwrap_or(WallSpec {
        youngs_modulus: f64::INFINITY,
        poisson_ratio: 0.3,
    });
    b.material(Material::new("platen", 7800.0, w.youngs_modulus, w.poisson_ratio));
    b.material(Material::new(side, 7800.0, w.youngs_modulus, w.poisson_ratio));
    b.interaction("powder", "powder", clone_law(m.law.as_ref())?);
    b.interaction("powder", "platen", clone_law(m.platen_law.as_deref().unwrap_or(m.law.as_ref()))?);
    b.interaction("powder", side, clone_law(m.die_law.as_deref().unwrap_or(m.law.as_ref()))?);
    Ok(())
}

/// Mean height of the top 5 % of (z + r) (m): a robust surface height for rough beds.
pub(crate) fn surface_height(p: &Particles) -> f64 {
    let mut tops: Vec<f64> = (0..p.len()).map(|k| p.pos[k].z + p.radius[k]).collect();
    tops.sort_by(|a, b| b.total_cmp(a));
    let n = (tops.len() / 20).max(1);
    tops[..n].iter().sum::<f64>() / n as f64
}

/// Height of the highest particle top, max (z + r) (m; 0 for no particles).
pub(crate) fn highest_top(p: &Particles) -> f64 {
    (0..p.len()).map(|k| p.pos[k].z + p.radius[k]).fold(0.0, f64::max)
}

/// Compressive stress (Pa) on the top platen `id` (normal −z) over `area` (m²), from the last
/// force pass.
pub(crate) fn top_stress<T>(sim: &Simulation, id: WallId<T>, area: f64) -> f64 {
    dem_geometry::normal_stress(&sim.wall_load(id), &(-Vec3::z()), area)
}

/// The PI servo that holds a top platen at the stress `sigma_c` (Pa) over `area` (m²), for a
/// bed whose stress rises by `slope` (Pa/m) per metre of platen travel: a closed-loop time
/// constant τ = 300 steps of `dt` (s), integral time 3τ, speed at most `max_velocity` (m/s).
pub(crate) fn hold_servo(sigma_c: f64, area: f64, slope: f64, dt: f64, max_velocity: f64) -> ServoConfig {
    let tau = 300.0 * dt;
    ServoConfig {
        direction: [0.0, 0.0, -1.0],
        target_force: None,
        target_stress: Some(sigma_c),
        area: Some(area),
        gain: 1.0 / (tau * slope),
        integral_time: Some(3.0 * tau),
        max_velocity: Some(max_velocity),
        skin_fraction: 0.1,
        start: 0.0,
    }
}

/// Gives the wall `id` the motion law `motion` from now on
/// ([`dem_geometry::control::set_motion`]: the velocity is that of the new law, a servo starts
/// with a zero integral). No neighbour rebuild is scheduled (see [`change_law`]).
pub(crate) fn set_wall_motion<T: Wall + 'static>(sim: &mut Simulation, id: WallId<T>, motion: Motion) -> anyhow::Result<()> {
    change_law(sim, id, |k| set_motion(k, motion))
}

/// Changes the motion law of wall `id` through the guard without a neighbour rebuild
/// ([`WallMut::keep_neighbours`](dem_core::WallMut::keep_neighbours)): a new law moves nothing,
/// and the drivers' results were computed without a rebuild there.
fn change_law<T: Wall + 'static>(
    sim: &mut Simulation,
    id: WallId<T>,
    f: impl FnOnce(&mut Kinematics) -> anyhow::Result<()>,
) -> anyhow::Result<()> {
    let mut w = sim.wall_mut(id)?.keep_neighbours();
    f(kinematics(&mut *w, id.index())?)
}

/// The motion state of wall `index`, a wall of `dem-geometry`.
fn kinematics(w: &mut dyn Wall, index: usize) -> anyhow::Result<&mut Kinematics> {
    let name = w.type_name().to_string();
    kinematics_mut(w).with_context(|| format!("wall {index} is a `{name}`, not a wall of dem-geometry"))
}

/// Moves the wall `id` by `by` (m) now, keeping its motion law (a teleport; the guard schedules
/// the neighbour rebuild).
pub(crate) fn move_wall<T: Wall + 'static>(sim: &mut Simulation, id: WallId<T>, by: Vec3) -> anyhow::Result<()> {
    let mut w = sim.wall_mut(id)?;
    kinematics(&mut *w, id.index())?.offset += by;
    Ok(())
}

/// Takes the wall `id` out of contact now (it stops and no longer touches particles; the guard
/// schedules the neighbour rebuild).
pub(crate) fn remove_wall<T: Wall + 'static>(sim: &mut Simulation, id: WallId<T>) -> anyhow::Result<()> {
    sim.wall_mut(id)?.set_active(false)
}
