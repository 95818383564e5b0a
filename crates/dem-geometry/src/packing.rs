//! Dense packing by radius expansion (bond-model.md §5.2, method 1, after the PFC "genesis"
//! procedure of Potyondy & Cundall 2004), with the target porosity reached by lowering the
//! inter-particle friction between expansion stages (the YADE "internal compaction" practice).
//!
//! 1. Radii are drawn from the distribution: a given count, or until the solid volume that the
//!    vessel holds at the target porosity is reached, allowing for the looser layer at the walls
//!    (`wall_layer`: solid fraction `(1 − n)(1 − wall_layer · A r̄ / V)` for wall area `A`).
//! 2. The spheres are placed without overlap at `initial_scale` of that size inside a rigid,
//!    frictionless vessel (a cylinder with two end plates, or a box of six planes).
//! 3. All radii grow by a common factor each cycle of `cycle_steps` steps, under Hertz contacts
//!    with friction μ and local (Cundall) damping. The growth is log-proportional to the stress
//!    error, `g = 0.3 ε_t ln(p_t / p)` clipped to ±`growth` (ε_t: the Hertz strain of a typical
//!    contact at p_t), which drives the isotropic stress p to `p_t = max_stress / 2` and holds
//!    it there: a jammed packing with low locked-in stress.
//! 4. A stage ends when the stress has stayed near p_t with little motion for 15 cycles (or
//!    after `max_cycles_per_stage`). While the interior porosity is still above the target
//!    (by more than 0.3 `porosity_tolerance`), μ is lowered (× `friction_factor`, then 0) and
//!    step 3 repeats: the packing densifies further at the same low stress.
//!
//! With `porosity_basis = "whole"` the target is the porosity of the whole vessel instead (the
//! count of step 1 without the wall layer, and step 4 compares the global porosity): what a
//! specimen's solid volume over its outer volume gives, as a specimen table usually states it.
//!
//! Reported: interior porosity (the vessel less a layer of 2 r_max, as bond-model.md §5.2
//! prescribes), global porosity, the isotropic locked-in stress (Love–Weber mean stress over
//! all particle-particle and particle-wall contacts over the vessel volume), the floater
//! (rattler) fraction and the mean coordination. The final radii are the drawn ones times the
//! common factor at which the packing jammed; the report gives their range.

use crate::cylinder::{CylinderSide, CylinderWall};
use crate::insertion::{place_spheres, sphere_volume, Region, Rng, SizeDistribution};
use crate::plane::PlaneWall;
use dem_core::material::{effective_youngs, Material};
use dem_core::{ContactLawConfig, Domain, Particles, Simulation, SimulationBuilder, Vec3};
use serde::{Deserialize, Serialize};

/// The rigid vessel; its base is at z = 0.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(tag = "shape", rename_all = "snake_case", deny_unknown_fields)]
pub enum Container {
    /// Cylinder of `radius` and `height` (m) on the z axis, base centre at the origin.
    Cylinder {
        /// Radius (m), > 0.
        radius: f64,
        /// Height (m), > 0.
        height: f64,
    },
    /// Box `[0, size]` (m).
    Box {
        /// Edge lengths (m), > 0.
        size: [f64; 3],
    },
}

impl Container {
    /// Volume (m³).
    pub fn volume(&self) -> f64 {
        match self {
            Container::Cylinder { radius, height } => std::f64::consts::PI * radius * radius * height,
            Container::Box { size } => size.iter().product(),
        }
    }

    /// Wall area (m²).
    pub fn area(&self) -> f64 {
        match self {
            Container::Cylinder { radius, height } => std::f64::consts::TAU * radius * (radius + height),
            Container::Box { size } => 2.0 * (size[0] * size[1] + size[1] * size[2] + size[0] * size[2]),
        }
    }

    /// The container as an insertion region.
    pub fn region(&self) -> Region {
        match self {
            Container::Cylinder { radius, height } => Region::Cylinder {
                centre: [0.0; 3],
                axis: [0.0, 0.0, 1.0],
                radius: *radius,
                height: *height,
            },
            Container::Box { size } => Region::Box { lo: [0.0; 3], hi: *size },
        }
    }
}

/// Where the target porosity of a packing is measured.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum PorosityBasis {
    /// The vessel less a boundary layer of 2 r_max (bond-model.md §5.2).
    #[default]
    Interior,
    /// The whole vessel: 1 − solid volume / vessel volume.
    Whole,
}

/// Parameters of a radius-expansion packing.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PackingConfig {
    /// The vessel.
    pub container: Container,
    /// Radius distribution (before the common scale factor of step 1).
    pub distribution: SizeDistribution,
    /// Target porosity n (-), in (0.2, 0.9).
    pub porosity: f64,
    /// Allowed deviation of the final porosity (-), in (0, 0.1]. Default 0.01.
    #[serde(default = "d_tol")]
    pub porosity_tolerance: f64,
    /// Number of particles; default: drawn until the solid volume is reached.
    #[serde(default)]
    pub count: Option<usize>,
    /// Particle density (kg/m³). Default 2500.
    #[serde(default = "d_rho")]
    pub density: f64,
    /// Particle Young's modulus (Pa). Default 40 GPa (G = 16 GPa, ν = 0.25).
    #[serde(default = "d_e")]
    pub youngs_modulus: f64,
    /// Particle Poisson's ratio. Default 0.25.
    #[serde(default = "d_nu")]
    pub poisson_ratio: f64,
    /// Restitution of the (frictionless) packing contacts, in [0.05, 1]. Default 0.3.
    #[serde(default = "d_e_rest")]
    pub restitution: f64,
    /// Local (Cundall) damping coefficient in [0, 1). Default 0.7.
    #[serde(default = "d_alpha")]
    pub local_damping: f64,
    /// Initial radius scale in (0, 1). Default 0.6.
    #[serde(default = "d_s0")]
    pub initial_scale: f64,
    /// Largest accepted isotropic locked-in stress (Pa), > 0. Default 0.1 MPa (≈ 0.2–0.3 % of
    /// a concrete UCS).
    #[serde(default = "d_p")]
    pub max_stress: f64,
    /// Relative radius growth per cycle during expansion, in (0, 0.05]. Default 0.003.
    #[serde(default = "d_growth")]
    pub growth: f64,
    /// Steps per growth cycle, ≥ 1. Default 20.
    #[serde(default = "d_cycle")]
    pub cycle_steps: u64,
    /// A particle with fewer contacts (walls included) is a floater. Default 3.
    #[serde(default = "d_minc")]
    pub min_contacts: u32,
    /// Inter-particle friction of the first expansion stage, in [0, 2]. Default 0.2.
    #[serde(default = "d_mu0")]
    pub initial_friction: f64,
    /// Factor on the friction between stages, in (0, 1). Default 0.6.
    #[serde(default = "d_mu_f")]
    pub friction_factor: f64,
    /// Largest number of growth cycles at one friction value, ≥ 1. Default 300.
    #[serde(default = "d_cps")]
    pub max_cycles_per_stage: usize,
    /// Wall-layer coefficient of the particle count estimate (step 1), in [0, 1]. Default 0.25.
    /// Not used with [`PorosityBasis::Whole`].
    #[serde(default = "d_wl")]
    pub wall_layer: f64,
    /// Where [`porosity`](Self::porosity) is measured. Default interior.
    #[serde(default)]
    pub porosity_basis: PorosityBasis,
    /// Step budget, ≥ 1. Default 200 000.
    #[serde(default = "d_steps")]
    pub max_steps: u64,
    /// RNG seed.
    #[serde(default)]
    pub seed: u64,
}

fn d_tol() -> f64 {
    0.01
}
fn d_rho() -> f64 {
    2500.0
}
fn d_e() -> f64 {
    40e9
}
fn d_nu() -> f64 {
    0.25
}
fn d_e_rest() -> f64 {
    0.3
}
fn d_alpha() -> f64 {
    0.7
}
fn d_s0() -> f64 {
    0.6
}
fn d_p() -> f64 {
    1e5
}
fn d_growth() -> f64 {
    0.003
}
fn d_cycle() -> u64 {
    20
}
fn d_minc() -> u32 {
    3
}
fn d_mu0() -> f64 {
    0.2
}
fn d_mu_f() -> f64 {
    0.6
}
fn d_cps() -> usize {
    300
}
fn d_wl() -> f64 {
    0.25
}
fn d_steps() -> u64 {
    200_000
}

impl PackingConfig {
    /// A configuration with the defaults above.
    pub fn new(container: Container, distribution: SizeDistribution, porosity: f64) -> Self {
        Self {
            container,
            distribution,
            porosity,
            porosity_tolerance: d_tol(),
            count: None,
            density: d_rho(),
            youngs_modulus: d_e(),
            poisson_ratio: d_nu(),
            restitution: d_e_rest(),
            local_damping: d_alpha(),
            initial_scale: d_s0(),
            max_stress: d_p(),
            growth: d_growth(),
            cycle_steps: d_cycle(),
            min_contacts: d_minc(),
            initial_friction: d_mu0(),
            friction_factor: d_mu_f(),
            max_cycles_per_stage: d_cps(),
            wall_layer: d_wl(),
            porosity_basis: PorosityBasis::Interior,
            max_steps: d_steps(),
            seed: 0,
        }
    }

    /// Checks every key; the message names the key and its allowed range.
    pub fn validate(&self) -> anyhow::Result<()> {
        let range = |k: &str, x: f64, lo: f64, hi: f64| {
            if x >= lo && x <= hi {
                Ok(())
            } else {
                Err(anyhow::anyhow!("packing: `{k}` = {x}; allowed: {lo} ≤ {k} ≤ {hi}"))
            }
        };
        match &self.container {
            Container::Cylinder { radius, height } => {
                if !(*radius > 0.0 && *height > 0.0 && radius.is_finite() && height.is_finite()) {
                    anyhow::bail!("packing: container `radius` = {radius}, `height` = {height} m; allowed: finite values > 0");
                }
            }
            Container::Box { size } => {
                if !size.iter().all(|s| *s > 0.0 && s.is_finite()) {
                    anyhow::bail!("packing: container `size` = {size:?} m; allowed: finite values > 0");
                }
            }
        }
        self.distribution.validate()?;
        range("porosity", self.porosity, 0.2, 0.9)?;
        range("porosity_tolerance", self.porosity_tolerance, 1e-6, 0.1)?;
        if self.count == Some(0) {
            anyhow::bail!("packing: `count` = 0; allowed: ≥ 1");
        }
        range("density", self.density, 1e-3, 1e6)?;
        range("youngs_modulus", self.youngs_modulus, 1e3, 1e13)?;
        range("poisson_ratio", self.poisson_ratio, -0.99, 0.49)?;
        range("restitution", self.restitution, 0.05, 1.0)?;
        range("local_damping", self.local_damping, 0.0, 0.99)?;
        range("initial_scale", self.initial_scale, 0.05, 0.99)?;
        range("max_stress", self.max_stress, 1e-12, 1e12)?;
        range("growth", self.growth, 1e-6, 0.05)?;
        range("initial_friction", self.initial_friction, 0.0, 2.0)?;
        range("friction_factor", self.friction_factor, 1e-3, 0.999)?;
        range("wall_layer", self.wall_layer, 0.0, 1.0)?;
        if self.max_cycles_per_stage == 0 {
            anyhow::bail!("packing: `max_cycles_per_stage` = 0; allowed: ≥ 1");
        }
        if self.cycle_steps == 0 || self.max_steps == 0 {
            anyhow::bail!("packing: `cycle_steps` and `max_steps` must be ≥ 1");
        }
        Ok(())
    }
}

/// Result of a packing.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct PackingReport {
    /// Number of particles.
    pub n: usize,
    /// Final porosity of the interior (-): the container shrunk by a boundary layer of 2 r_max
    /// on every wall (bond-model.md §5.2), estimated from 400 000 seeded random points.
    pub porosity: f64,
    /// Global porosity 1 − Σ V_sphere / V_container (-), wall layers included.
    pub global_porosity: f64,
    /// Inter-particle friction coefficients of the expansion stages, last = final.
    pub friction_stages: Vec<f64>,
    /// Isotropic locked-in stress p = tr σ / 3 (Pa), compression positive.
    pub mean_stress: f64,
    /// Fraction of floaters (fewer than `min_contacts` contacts, walls included).
    pub rattler_fraction: f64,
    /// Mean particle-particle contacts per particle.
    pub coordination: f64,
    /// Smallest and largest final radius (m).
    pub radius_range: (f64, f64),
    /// Steps taken.
    pub steps: u64,
    /// Wall-clock time (s).
    pub wall_time: f64,
}

/// State of the packing simulation.
struct Packer {
    sim: Simulation,
    base: Vec<f64>,
    scale: Vec<f64>,
    volume: f64,
    estar_wall: f64,
    steps: u64,
}

impl Packer {
    fn set_radii(&mut self) -> anyhow::Result<()> {
        let (base, scale) = (&self.base, &self.scale);
        self.sim.set_radii(|id, _| base[id as usize] * scale[id as usize])
    }

    fn run(&mut self, n: u64) -> anyhow::Result<()> {
        self.sim.run(n)?;
        self.steps += n;
        Ok(())
    }

    fn porosity(&self) -> f64 {
        1.0 - self.sim.particles.radius.iter().map(|r| sphere_volume(*r)).sum::<f64>() / self.volume
    }

    /// (mean stress Pa, contacts per particle incl. walls, pair contacts)
    fn measure(&self) -> anyhow::Result<(f64, Vec<u32>, usize)> {
        let p = &self.sim.particles;
        let mut contacts = vec![0u32; p.len()];
        let mut virial = 0.0;
        let mut npair = 0usize;
        let (pairs, outs) = self
            .sim
            .pair_list()
            .ok_or_else(|| anyhow::anyhow!("packing: no recorded pair forces (internal: measure before a force pass)"))?;
        for (pr, o) in pairs.iter().zip(outs) {
            let (i, j) = (pr[0] as usize, pr[1] as usize);
            let d = p.pos[i] - p.pos[j];
            if d.norm() < p.radius[i] + p.radius[j] {
                contacts[i] += 1;
                contacts[j] += 1;
                npair += 1;
                virial += o.f.dot(&d);
            }
        }
        for w in &self.sim.walls {
            for (k, c) in contacts.iter_mut().enumerate() {
                let q = w.query(&p.pos[k]);
                let delta = p.radius[k] - q.distance;
                if delta > 0.0 {
                    *c += 1;
                    let f = 4.0 / 3.0 * self.estar_wall * (p.radius[k] * delta).sqrt() * delta;
                    virial += f * q.distance.max(0.0);
                }
            }
        }
        Ok((virial / (3.0 * self.volume), contacts, npair))
    }

    fn kinetic_per_particle(&self) -> f64 {
        self.sim.particles.kinetic_energy() / self.sim.particles.len().max(1) as f64
    }
}

/// The contact law of the packing, as a function of a restitution coefficient and a friction
/// coefficient (both dimensionless): any law registered with the core, e.g. a Hertz–Mindlin
/// law of `dem-contact` with that restitution and friction. The packing lowers the friction
/// between stages, so it asks for a new law each time and swaps it in with
/// [`Simulation::replace_law`]; every law it gets must have the same history layout (the
/// simulation refuses a swap that does not).
pub type PackingLaw<'a> = &'a dyn Fn(f64, f64) -> Box<dyn ContactLawConfig>;

/// Packs spheres densely by radius expansion in the vessel of `cfg` under the contact law `law`
/// (see the module docs); returns the particles (at rest, ids 0..n, masses for the final radii,
/// material index 0) and the report. The caller checks the report: a vessel whose jamming
/// porosity lies outside the tolerance band ends at the band's edge with the stress that takes.
pub fn pack(cfg: &PackingConfig, law: PackingLaw<'_>) -> anyhow::Result<(Particles, PackingReport)> {
    cfg.validate()?;
    let clock = std::time::Instant::now();
    let vol = cfg.container.volume();
    let mut rng = Rng::new(cfg.seed);
    let r_bar = {
        let mut r2 = Rng::new(cfg.seed ^ 0xabc);
        (0..1000).map(|_| cfg.distribution.sample(&mut r2)).sum::<f64>() / 1000.0
    };
    let wall_layer = match cfg.porosity_basis {
        PorosityBasis::Interior => cfg.wall_layer,
        PorosityBasis::Whole => 0.0,
    };
    let solid = (1.0 - cfg.porosity) * vol * (1.0 - wall_layer * cfg.container.area() * r_bar / vol).max(0.1);
    let mut radii: Vec<f64> = match cfg.count {
        Some(n) => (0..n).map(|_| cfg.distribution.sample(&mut rng)).collect(),
        None => {
            let mut v = Vec::new();
            let mut s = 0.0;
            while s < solid {
                let r = cfg.distribution.sample(&mut rng);
                s += sphere_volume(r);
                v.push(r);
                if v.len() > 50_000_000 {
                    anyhow::bail!("packing: more than 5e7 particles needed; allowed: a smaller container or larger radii");
                }
            }
            v
        }
    };
    let s_fit = (solid / radii.iter().map(|r| sphere_volume(*r)).sum::<f64>()).cbrt();
    for r in radii.iter_mut() {
        *r *= s_fit;
    }
    let n = radii.len();
    let s0 = cfg.initial_scale;
    let small: Vec<f64> = radii.iter().map(|r| r * s0).collect();
    let (placed, failed) = place_spheres(&cfg.container.region(), &small, &[], &mut rng, 100_000)?;
    if !failed.is_empty() {
        anyhow::bail!(
            "packing: {} of {n} particles found no initial place at `initial_scale` = {s0}; allowed: a smaller initial_scale",
            failed.len()
        );
    }
    // particles: masses for the full size; radius 1.1 × full so that the core's search
    // range covers all later growth (set to the initial size right after the build)
    let mut p = Particles::default();
    let mut base = vec![0.0; n];
    for (k, s) in placed.iter().enumerate() {
        let r = s.radius / s0;
        base[k] = r;
        let m = cfg.density * sphere_volume(r);
        p.push(k as u64, s.pos, Vec3::zeros(), Vec3::zeros(), r * 1.1, m, 0.4 * m * r * r, 0);
    }
    let (lo, hi) = {
        let (l, h) = cfg.container.region().bounds();
        let m = Vec3::repeat(0.05 * (h - l).max());
        (l - m, h + m)
    };
    let mut b = SimulationBuilder::new(Domain::new(lo, hi, [false; 3]));
    let grain = Material::new("grain", cfg.density, cfg.youngs_modulus, cfg.poisson_ratio);
    let vessel = Material::new("vessel", cfg.density, f64::INFINITY, cfg.poisson_ratio);
    let estar_wall = effective_youngs(&grain, &vessel);
    b.material(grain.clone());
    let vm = b.material(vessel);
    b.interaction("grain", "grain", law(cfg.restitution, 0.0));
    b.interaction("grain", "vessel", law(cfg.restitution, 0.0));
    match &cfg.container {
        Container::Cylinder { radius, height } => {
            b.wall(Box::new(CylinderWall::new(
                Vec3::zeros(),
                Vec3::z(),
                *radius,
                *height,
                CylinderSide::Inside,
                vm,
            )?));
            b.wall(Box::new(PlaneWall::new(Vec3::zeros(), Vec3::z(), Vec3::zeros(), vm)?));
            b.wall(Box::new(PlaneWall::new(
                Vec3::new(0.0, 0.0, *height),
                -Vec3::z(),
                Vec3::zeros(),
                vm,
            )?));
        }
        Container::Box { size } => {
            for a in 0..3 {
                let mut e = Vec3::zeros();
                e[a] = 1.0;
                b.wall(Box::new(PlaneWall::new(Vec3::zeros(), e, Vec3::zeros(), vm)?));
                b.wall(Box::new(PlaneWall::new(e * size[a], -e, Vec3::zeros(), vm)?));
            }
        }
    }
    let r_min = radii.iter().copied().fold(f64::INFINITY, f64::min);
    let r_mean = radii.iter().sum::<f64>() / n as f64;
    let t_r = dem_core::timestep::rayleigh_time(r_min, cfg.density, grain.shear_modulus(), cfg.poisson_ratio);
    b.dt(0.25 * t_r).skin(0.1 * r_mean).track_orientation(false).set_particles(p);
    b.hook(Box::new(dem_core::damping::LocalDamping::forces_only(cfg.local_damping)?));
    let mut sim = b.build()?;
    // the stress measurement reads every pair's force
    sim.record_pair_forces = true;
    let mut pk = Packer {
        sim,
        base,
        scale: vec![s0; n],
        volume: vol,
        estar_wall,
        steps: 0,
    };
    pk.set_radii()?;
    pk.sim.rebuild()?;
    pk.sim.refresh_forces()?;
    let cycle = cfg.cycle_steps;
    let budget = cfg.max_steps;
    let p_t = 0.5 * cfg.max_stress;
    // strain scale: Hertz overlap of a typical contact at the target stress
    let f_t = 1.5 * p_t * (2.0 * r_mean).powi(2);
    let delta_t = (3.0 * f_t / (4.0 * effective_youngs(&grain, &grain) * (0.5 * r_mean).sqrt())).powf(2.0 / 3.0);
    let eps_t = delta_t / r_mean;
    let ke_tol = f_t * delta_t;
    let inner = inner_region(
        &cfg.container,
        2.0 * cfg.distribution.max_radius().min(radii.iter().copied().fold(0.0, f64::max)),
    );
    let mut mu = cfg.initial_friction;
    let mut friction_used = Vec::new();
    loop {
        pk.sim.replace_law(0, law(cfg.restitution, mu).as_ref())?;
        friction_used.push(mu);
        // stress-controlled expansion: log-proportional growth towards p_t, until the stress
        // has stayed near p_t with little motion for 15 cycles
        let mut calm = 0;
        for _ in 0..cfg.max_cycles_per_stage {
            if pk.steps >= budget {
                break;
            }
            let (pm, _, _) = pk.measure()?;
            let lr = (p_t / pm.max(1e-9 * p_t)).ln();
            let g = (0.3 * eps_t * lr).clamp(-cfg.growth, cfg.growth);
            pk.scale.iter_mut().for_each(|x| *x *= 1.0 + g);
            pk.set_radii()?;
            pk.run(cycle)?;
            if lr.abs() < 0.3 && pk.kinetic_per_particle() < ke_tol {
                calm += 1;
                if calm >= 15 {
                    break;
                }
            } else {
                calm = 0;
            }
        }
        let n_in = match cfg.porosity_basis {
            PorosityBasis::Interior => interior_porosity(&pk.sim.particles, &inner, cfg.seed ^ 0x5eed, 100_000),
            PorosityBasis::Whole => pk.porosity(),
        };
        if n_in <= cfg.porosity + 0.3 * cfg.porosity_tolerance || mu == 0.0 || pk.steps >= budget {
            break;
        }
        mu = if mu > 0.01 { mu * cfg.friction_factor } else { 0.0 };
    }
    // settle at the reached size
    for _ in 0..50 {
        if pk.kinetic_per_particle() < ke_tol {
            break;
        }
        pk.run(cycle)?;
    }

    let (pm, contacts, npair) = pk.measure()?;
    let por = interior_porosity(&pk.sim.particles, &inner, cfg.seed ^ 0x5eed, 400_000);
    let global = pk.porosity();
    let floaters = contacts.iter().filter(|c| **c < cfg.min_contacts).count();
    let mut out = Particles::default();
    let order = pk.sim.particles.index_by_id();
    let sp = &pk.sim.particles;
    for (id, k) in order {
        let k = k as usize;
        let r = sp.radius[k];
        let m = cfg.density * sphere_volume(r);
        out.push(id, sp.pos[k], Vec3::zeros(), Vec3::zeros(), r, m, 0.4 * m * r * r, 0);
    }
    let rr = out.radius.iter().fold((f64::INFINITY, 0.0f64), |(a, b), r| (a.min(*r), b.max(*r)));
    let report = PackingReport {
        n,
        porosity: por,
        global_porosity: global,
        friction_stages: friction_used,
        mean_stress: pm,
        rattler_fraction: floaters as f64 / n as f64,
        coordination: 2.0 * npair as f64 / n as f64,
        radius_range: rr,
        steps: pk.steps,
        wall_time: clock.elapsed().as_secs_f64(),
    };
    Ok((out, report))
}

/// The container shrunk by `layer` (m) on every wall.
fn inner_region(c: &Container, layer: f64) -> Region {
    match c {
        Container::Cylinder { radius, height } => Region::Cylinder {
            centre: [0.0, 0.0, layer],
            axis: [0.0, 0.0, 1.0],
            radius: (radius - layer).max(1e-3 * radius),
            height: (height - 2.0 * layer).max(1e-3 * height),
        },
        Container::Box { size } => Region::Box {
            lo: size.map(|s| layer.min(0.499 * s)),
            hi: size.map(|s| (s - layer).max(0.501 * s)),
        },
    }
}

/// Porosity of `region` from `points` seeded random points (standard error
/// ≈ 0.5/√points).
pub fn interior_porosity(p: &Particles, region: &Region, seed: u64, points: usize) -> f64 {
    let r_max = p.radius.iter().copied().fold(0.0, f64::max);
    if p.is_empty() || r_max <= 0.0 {
        return 1.0;
    }
    let (lo, hi) = region.bounds();
    let h = 2.0 * r_max;
    let lo = lo - Vec3::repeat(h);
    let n = [0, 1, 2].map(|a| (((hi[a] + h - lo[a]) / h).ceil() as usize).max(1));
    let mut cells: Vec<Vec<u32>> = vec![Vec::new(); n[0] * n[1] * n[2]];
    let cell = |x: &Vec3| [0, 1, 2].map(|a| (((x[a] - lo[a]) / h).floor().max(0.0) as usize).min(n[a] - 1));
    for (k, x) in p.pos.iter().enumerate() {
        if (0..3).all(|a| x[a] >= lo[a] && x[a] <= hi[a] + h) {
            let c = cell(x);
            cells[(c[2] * n[1] + c[1]) * n[0] + c[0]].push(k as u32);
        }
    }
    let mut rng = Rng::new(seed);
    let m = points.max(1);
    let mut solid = 0usize;
    for _ in 0..m {
        let Some(x) = region.sample_centre(0.0, &mut rng) else { return 1.0 };
        let c = cell(&x);
        let mut hit = false;
        'o: for dz in 0..3usize {
            for dy in 0..3usize {
                for dx in 0..3usize {
                    let q = [c[0] + dx, c[1] + dy, c[2] + dz];
                    if q.contains(&0) || (0..3).any(|a| q[a] > n[a]) {
                        continue;
                    }
                    for &k in &cells[((q[2] - 1) * n[1] + q[1] - 1) * n[0] + q[0] - 1] {
                        let k = k as usize;
                        if (p.pos[k] - x).norm_squared() < p.radius[k] * p.radius[k] {
                            hit = true;
                            break 'o;
                        }
                    }
                }
            }
        }
        solid += hit as usize;
    }
    1.0 - solid as f64 / m as f64
}
