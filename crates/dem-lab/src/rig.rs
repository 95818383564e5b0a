//! What the lab's rigs built in Rust share: the materials and contact laws of an
//! [`EptMaterial`] declared on a [`SimulationBuilder`] (the powder tester's trial rig of
//! [`crate::ept::plan`]), and the random loose fill of the powder tester and the blade box. The tests themselves run as stage programs (`ept::program`,
//! `blade::program`, `concrete::program`), whose walls change only through stage actions.

use crate::ept::{EptMaterial, WallSpec};
use anyhow::Context;
use dem_core::{ContactLawConfig, Material, Particles, SimulationBuilder, Vec3};
use dem_geometry::insertion::{place_spheres, push_spheres, Rng};
use dem_geometry::Region;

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

/// The loose fill of a rig: spheres of `radii` (m, in that order) placed at random without
/// overlaps in `region` (at most 20,000 attempts each), with material 1 (`powder`) of `density`
/// (kg/m³), at rest. A sphere that finds no place is an error of `test`, which names the key
/// `fraction_key` that sets how densely the region is filled.
pub(crate) fn random_fill(
    test: &str,
    region: &Region,
    radii: &[f64],
    density: f64,
    rng: &mut Rng,
    fraction_key: &str,
) -> anyhow::Result<Particles> {
    let (placed, failed) = place_spheres(region, radii, &[], rng, 20_000)?;
    if !failed.is_empty() {
        anyhow::bail!(
            "{test} fill: {} of {} particles found no place; lower `{fraction_key}`",
            failed.len(),
            radii.len()
        );
    }
    let mut p = Particles::default();
    push_spheres(&mut p, &placed, 1, density, 0, Vec3::zeros());
    Ok(p)
}
