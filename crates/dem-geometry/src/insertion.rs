//! Particle insertion: size distributions sampled with a seeded, portable RNG (PCG64 "Mcg"),
//! random sequential insertion without overlaps in a box or a cylinder (a cell grid makes it
//! O(n)), pouring at a rate between steps ([`Pourer`]) and insertion at a mass or number rate
//! over a time window with checkpointable state ([`RateSource`]).
//!
//! Radii are in m, masses in kg, densities in kg/m³, rates in particles/s or kg/s. Every
//! sample is a deterministic function of the seed.

use dem_core::{Particles, Simulation, Vec3};
use rand_core::{Rng as _, SeedableRng};
use serde::{Deserialize, Serialize};

/// A seeded deterministic random number generator (PCG64 MCG, `rand_pcg::Pcg64Mcg`).
#[derive(Clone, Debug)]
pub struct Rng(rand_pcg::Pcg64Mcg);

impl Rng {
    /// A generator from a seed.
    pub fn new(seed: u64) -> Self {
        Self(rand_pcg::Pcg64Mcg::seed_from_u64(seed))
    }
    /// Uniform in [0, 1) with 53 random bits.
    pub fn uniform(&mut self) -> f64 {
        (self.0.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
    /// Uniform in the open interval (0, 1).
    pub fn open01(&mut self) -> f64 {
        ((self.0.next_u64() >> 11) as f64 + 0.5) * (1.0 / (1u64 << 53) as f64)
    }
}

mod ks;
mod rate;
mod size;
pub use ks::*;
pub use rate::*;
pub use size::*;

/// Where particles are inserted; a particle of radius r is placed with its whole sphere inside.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(tag = "shape", rename_all = "snake_case", deny_unknown_fields)]
pub enum Region {
    /// Axis-aligned box [lo, hi] (m).
    Box {
        /// Lower corner (m).
        lo: [f64; 3],
        /// Upper corner (m).
        hi: [f64; 3],
    },
    /// Cylinder from the base centre `centre` along `axis` for `height`, of `radius` (m).
    Cylinder {
        /// Base centre (m).
        centre: [f64; 3],
        /// Axis direction (normalised; non-zero).
        axis: [f64; 3],
        /// Radius (m), > 0.
        radius: f64,
        /// Height (m), > 0.
        height: f64,
    },
}

impl Region {
    /// Checks the parameters.
    pub fn validate(&self) -> anyhow::Result<()> {
        match self {
            Region::Box { lo, hi } => {
                if !(0..3).all(|a| hi[a] > lo[a] && lo[a].is_finite() && hi[a].is_finite()) {
                    anyhow::bail!("region box: `lo` = {lo:?}, `hi` = {hi:?}; allowed: finite with hi > lo on every axis");
                }
            }
            Region::Cylinder {
                centre,
                axis,
                radius,
                height,
            } => {
                if !centre.iter().all(|c| c.is_finite()) {
                    anyhow::bail!("region cylinder: `centre` = {centre:?}; allowed: finite numbers");
                }
                let a = Vec3::from(*axis);
                if !(a.norm() > 0.0 && a.norm().is_finite()) {
                    anyhow::bail!("region cylinder: `axis` = {axis:?}; allowed: a non-zero finite vector");
                }
                if !(*radius > 0.0 && radius.is_finite()) {
                    anyhow::bail!("region cylinder: `radius` = {radius} m; allowed: a finite value > 0");
                }
                if !(*height > 0.0 && height.is_finite()) {
                    anyhow::bail!("region cylinder: `height` = {height} m; allowed: a finite value > 0");
                }
            }
        }
        Ok(())
    }

    /// Volume (m³).
    pub fn volume(&self) -> f64 {
        match self {
            Region::Box { lo, hi } => (0..3).map(|a| hi[a] - lo[a]).product(),
            Region::Cylinder { radius, height, .. } => std::f64::consts::PI * radius * radius * height,
        }
    }

    /// Axis-aligned bounding box (m).
    pub fn bounds(&self) -> (Vec3, Vec3) {
        match self {
            Region::Box { lo, hi } => (Vec3::from(*lo), Vec3::from(*hi)),
            Region::Cylinder {
                centre,
                axis,
                radius,
                height,
            } => {
                let a = Vec3::from(*axis).normalize();
                let c0 = Vec3::from(*centre);
                let c1 = c0 + a * *height;
                let e = Vec3::from_fn(|i, _| radius * (1.0 - a[i] * a[i]).max(0.0).sqrt());
                (c0.inf(&c1) - e, c0.sup(&c1) + e)
            }
        }
    }

    /// Is the point `x` (m) inside the region (boundary included)? A deletion region removes
    /// the particles whose centre it contains.
    pub fn contains(&self, x: &Vec3) -> bool {
        match self {
            Region::Box { lo, hi } => (0..3).all(|a| x[a] >= lo[a] && x[a] <= hi[a]),
            Region::Cylinder {
                centre,
                axis,
                radius,
                height,
            } => {
                let a = Vec3::from(*axis).normalize();
                let d = x - Vec3::from(*centre);
                let z = d.dot(&a);
                z >= 0.0 && z <= *height && (d - a * z).norm_squared() <= radius * radius
            }
        }
    }

    /// Does a sphere of radius `r` (m) fit inside the region at all?
    pub fn fits(&self, r: f64) -> bool {
        match self {
            Region::Box { lo, hi } => (0..3).all(|a| hi[a] - lo[a] >= 2.0 * r),
            Region::Cylinder { radius, height, .. } => *radius >= r && *height >= 2.0 * r,
        }
    }

    /// A uniformly random centre for a sphere of radius `r` fully inside, or `None` when it
    /// does not fit.
    pub fn sample_centre(&self, r: f64, rng: &mut Rng) -> Option<Vec3> {
        match self {
            Region::Box { lo, hi } => {
                let mut x = Vec3::zeros();
                for a in 0..3 {
                    let (l, h) = (lo[a] + r, hi[a] - r);
                    if h < l {
                        return None;
                    }
                    x[a] = l + rng.uniform() * (h - l);
                }
                Some(x)
            }
            Region::Cylinder {
                centre,
                axis,
                radius,
                height,
            } => {
                let (rr, hh) = (radius - r, height - 2.0 * r);
                if rr < 0.0 || hh < 0.0 {
                    return None;
                }
                let a = Vec3::from(*axis).normalize();
                let (u, v) = crate::basis(&a);
                let rho = rr * rng.uniform().sqrt();
                let phi = std::f64::consts::TAU * rng.uniform();
                let z = r + hh * rng.uniform();
                Some(Vec3::from(*centre) + a * z + (u * phi.cos() + v * phi.sin()) * rho)
            }
        }
    }
}

/// An inserted sphere: centre (m) and radius (m).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sphere {
    /// Centre (m).
    pub pos: Vec3,
    /// Radius (m).
    pub radius: f64,
}

/// Scenario configuration of a random sequential insertion (`[particles] generate`).
/// Exactly one of `count` and `mass` is given.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct InsertionConfig {
    /// Where to insert.
    pub region: Region,
    /// Radius distribution.
    pub distribution: SizeDistribution,
    /// Number of particles.
    #[serde(default)]
    pub count: Option<usize>,
    /// Total mass (kg): radii are drawn until it is reached (the last one crossing it).
    #[serde(default)]
    pub mass: Option<f64>,
    /// Particle density (kg/m³) for `mass`, > 0. Default 2500.
    #[serde(default = "default_density")]
    pub density: f64,
    /// Seed of the RNG.
    #[serde(default)]
    pub seed: u64,
    /// Placement attempts per particle before giving up, ≥ 1. Default 10 000.
    #[serde(default = "default_attempts")]
    pub max_attempts: usize,
}

fn default_density() -> f64 {
    2500.0
}
fn default_attempts() -> usize {
    10_000
}

/// Volume of a sphere of radius `r` (m³).
pub fn sphere_volume(r: f64) -> f64 {
    4.0 / 3.0 * std::f64::consts::PI * r * r * r
}

impl InsertionConfig {
    /// Checks every key.
    pub fn validate(&self) -> anyhow::Result<()> {
        self.region.validate()?;
        self.distribution.validate()?;
        match (self.count, self.mass) {
            (Some(_), None) => {}
            (None, Some(m)) => {
                if !(m > 0.0 && m.is_finite()) {
                    anyhow::bail!("insertion: `mass` = {m} kg; allowed: a finite value > 0");
                }
            }
            _ => anyhow::bail!("insertion: give exactly one of `count` and `mass` (kg)"),
        }
        if !(self.density > 0.0 && self.density.is_finite()) {
            anyhow::bail!("insertion: `density` = {} kg/m³; allowed: a finite value > 0", self.density);
        }
        if self.max_attempts == 0 {
            anyhow::bail!("insertion: `max_attempts` = 0; allowed: ≥ 1");
        }
        Ok(())
    }

    /// The radii to insert, in sampling order.
    pub fn radii(&self, rng: &mut Rng) -> Vec<f64> {
        if let Some(n) = self.count {
            return (0..n).map(|_| self.distribution.sample(rng)).collect();
        }
        let target = self.mass.unwrap_or(0.0) / self.density;
        let mut v = Vec::new();
        let mut vol = 0.0;
        while vol < target {
            let r = self.distribution.sample(rng);
            vol += sphere_volume(r);
            v.push(r);
        }
        v
    }

    /// Runs the insertion; `existing` spheres are avoided too.
    pub fn insert(&self, existing: &[Sphere]) -> anyhow::Result<Vec<Sphere>> {
        self.validate()?;
        let mut rng = Rng::new(self.seed);
        let radii = self.radii(&mut rng);
        let (placed, failed) = place_spheres(&self.region, &radii, existing, &mut rng, self.max_attempts)?;
        if !failed.is_empty() {
            anyhow::bail!(
                "insertion: placed {} of {} particles; {} found no free place in {} attempts each (solid fraction {:.3}); \
                 allowed: fewer particles, a larger region or more `max_attempts`",
                placed.len(),
                radii.len(),
                failed.len(),
                self.max_attempts,
                radii.iter().map(|r| sphere_volume(*r)).sum::<f64>() / self.region.volume()
            );
        }
        Ok(placed)
    }
}

/// Uniform cell grid over a box for overlap checks (cell edge ≥ the largest diameter).
struct Grid {
    lo: Vec3,
    h: f64,
    n: [usize; 3],
    cells: Vec<Vec<u32>>,
}

impl Grid {
    fn new(lo: Vec3, hi: Vec3, h: f64) -> anyhow::Result<Self> {
        let n = [0, 1, 2].map(|a| (((hi[a] - lo[a]) / h).ceil() as usize).max(1));
        let total = n[0].saturating_mul(n[1]).saturating_mul(n[2]);
        if total > 1 << 26 {
            anyhow::bail!(
                "insertion: the region needs {total} grid cells of {h:.3e} m; allowed: ≤ 2^26 (use a smaller region or larger particles)"
            );
        }
        Ok(Self {
            lo,
            h,
            n,
            cells: vec![Vec::new(); total],
        })
    }
    fn cell(&self, x: &Vec3) -> [usize; 3] {
        [0, 1, 2].map(|a| (((x[a] - self.lo[a]) / self.h).floor().max(0.0) as usize).min(self.n[a] - 1))
    }
    fn index(&self, c: [usize; 3]) -> usize {
        (c[2] * self.n[1] + c[1]) * self.n[0] + c[0]
    }
    fn insert(&mut self, x: &Vec3, k: u32) {
        let i = self.index(self.cell(x));
        self.cells[i].push(k);
    }
    fn overlaps(&self, x: &Vec3, r: f64, all: &[Sphere]) -> bool {
        let c = self.cell(x);
        for dz in -1i64..=1 {
            for dy in -1i64..=1 {
                for dx in -1i64..=1 {
                    let q = [c[0] as i64 + dx, c[1] as i64 + dy, c[2] as i64 + dz];
                    if (0..3).any(|a| q[a] < 0 || q[a] >= self.n[a] as i64) {
                        continue;
                    }
                    let i = self.index([q[0] as usize, q[1] as usize, q[2] as usize]);
                    for &k in &self.cells[i] {
                        let s = &all[k as usize];
                        let rr = r + s.radius;
                        if (s.pos - x).norm_squared() < rr * rr {
                            return true;
                        }
                    }
                }
            }
        }
        false
    }
}

/// Random sequential placement of spheres of the given radii in `region`, without overlaps
/// among themselves or with `existing`, largest first. Returns the placed spheres and the radii
/// that found no place in `max_attempts` tries. Expected cost O(n) for moderate densities.
/// Periodic images are not checked.
pub fn place_spheres(
    region: &Region,
    radii: &[f64],
    existing: &[Sphere],
    rng: &mut Rng,
    max_attempts: usize,
) -> anyhow::Result<(Vec<Sphere>, Vec<f64>)> {
    place_spheres_where(region, radii, existing, rng, max_attempts, usize::MAX, &|_, _| true)
}

/// [`place_spheres`] with one more test and a bound on the work: a candidate centre `x` (m)
/// for a sphere of radius `r` (m) is taken only when `accept(x, r)` holds as well (e.g. clear
/// of every wall), and at most `max_total` candidates are tried in all; the radii not placed
/// when it runs out (or after `max_attempts` tries each) are returned as failed.
pub fn place_spheres_where(
    region: &Region,
    radii: &[f64],
    existing: &[Sphere],
    rng: &mut Rng,
    max_attempts: usize,
    max_total: usize,
    accept: &dyn Fn(&Vec3, f64) -> bool,
) -> anyhow::Result<(Vec<Sphere>, Vec<f64>)> {
    region.validate()?;
    if let Some(r) = radii.iter().find(|r| !(**r > 0.0 && r.is_finite())) {
        anyhow::bail!("insertion: radius {r} m; allowed: finite values > 0");
    }
    if radii.is_empty() {
        return Ok((Vec::new(), Vec::new()));
    }
    let (lo, hi) = region.bounds();
    let r_new = radii.iter().copied().fold(0.0, f64::max);
    let near: Vec<Sphere> = existing
        .iter()
        .filter(|s| (0..3).all(|a| s.pos[a] + s.radius > lo[a] && s.pos[a] - s.radius < hi[a]))
        .copied()
        .collect();
    let r_old = near.iter().map(|s| s.radius).fold(0.0, f64::max);
    let h = 2.0 * r_new.max(r_old);
    let margin = Vec3::repeat(h);
    let mut grid = Grid::new(lo - margin, hi + margin, h)?;
    let mut all: Vec<Sphere> = near;
    for (k, s) in all.iter().enumerate() {
        grid.insert(&s.pos, k as u32);
    }
    let n_old = all.len();
    let mut order: Vec<usize> = (0..radii.len()).collect();
    order.sort_by(|&a, &b| radii[b].total_cmp(&radii[a]).then(a.cmp(&b)));
    let mut failed = Vec::new();
    let mut left = max_total;
    for k in order {
        let r = radii[k];
        let mut ok = false;
        for _ in 0..max_attempts {
            if left == 0 {
                break;
            }
            left -= 1;
            let Some(x) = region.sample_centre(r, rng) else { break };
            if !grid.overlaps(&x, r, &all) && accept(&x, r) {
                grid.insert(&x, all.len() as u32);
                all.push(Sphere { pos: x, radius: r });
                ok = true;
                break;
            }
        }
        if !ok {
            failed.push(r);
        }
    }
    Ok((all.split_off(n_old), failed))
}

/// Appends spheres as particles at rest with velocity `velocity` (m/s), density `density`
/// (kg/m³), material index `material` and ids from `first_id` on; returns the next free id.
pub fn push_spheres(p: &mut Particles, spheres: &[Sphere], first_id: u64, density: f64, material: u16, velocity: Vec3) -> u64 {
    let mut id = first_id;
    for s in spheres {
        let m = density * sphere_volume(s.radius);
        p.push(
            id,
            s.pos,
            velocity,
            Vec3::zeros(),
            s.radius,
            m,
            0.4 * m * s.radius * s.radius,
            material,
        );
        id += 1;
    }
    id
}

/// The spheres of a particle set.
pub fn spheres_of(p: &Particles) -> Vec<Sphere> {
    p.pos.iter().zip(&p.radius).map(|(x, r)| Sphere { pos: *x, radius: *r }).collect()
}

/// Configuration of pouring: particles appear in `region` (a zone above the bed) at `rate`
/// particles per second from `start` until `count` are in.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PourConfig {
    /// Insertion zone.
    pub region: Region,
    /// Radius distribution.
    pub distribution: SizeDistribution,
    /// Insertion rate (particles/s), > 0.
    pub rate: f64,
    /// Total number of particles to pour.
    pub count: usize,
    /// Start time (s). Default 0.
    #[serde(default)]
    pub start: f64,
    /// Particle density (kg/m³), > 0. Default 2500.
    #[serde(default = "default_density")]
    pub density: f64,
    /// Initial velocity (m/s).
    #[serde(default)]
    pub velocity: [f64; 3],
    /// Seed of the RNG.
    #[serde(default)]
    pub seed: u64,
    /// Placement attempts per particle per call, ≥ 1. Default 200.
    #[serde(default = "default_pour_attempts")]
    pub max_attempts: usize,
}

fn default_pour_attempts() -> usize {
    200
}

/// A pourer: call [`due`](Self::due) (or [`pour`](Self::pour)) between steps; it returns the
/// particles whose time has come. Particles that find no free place in the zone now are kept
/// and retried at the next call, so none is lost.
#[derive(Clone, Debug)]
pub struct Pourer {
    /// The configuration.
    pub config: PourConfig,
    rng: Rng,
    drawn: usize,
    placed: usize,
    pending: Vec<f64>,
}

impl Pourer {
    /// A pourer; checks the configuration.
    pub fn new(config: PourConfig) -> anyhow::Result<Self> {
        config.region.validate()?;
        config.distribution.validate()?;
        if !(config.rate > 0.0 && config.rate.is_finite()) {
            anyhow::bail!("pour: `rate` = {} 1/s; allowed: a finite value > 0", config.rate);
        }
        if !(config.density > 0.0 && config.density.is_finite()) {
            anyhow::bail!("pour: `density` = {} kg/m³; allowed: a finite value > 0", config.density);
        }
        if config.max_attempts == 0 {
            anyhow::bail!("pour: `max_attempts` = 0; allowed: ≥ 1");
        }
        let rng = Rng::new(config.seed);
        Ok(Self {
            config,
            rng,
            drawn: 0,
            placed: 0,
            pending: Vec::new(),
        })
    }

    /// Particles placed so far.
    pub fn placed(&self) -> usize {
        self.placed
    }

    /// True when all `count` particles are in.
    pub fn finished(&self) -> bool {
        self.placed >= self.config.count
    }

    /// The spheres due at `time` (s), placed without overlap with each other and `existing`.
    pub fn due(&mut self, time: f64, existing: &[Sphere]) -> anyhow::Result<Vec<Sphere>> {
        let c = &self.config;
        let target = (((time - c.start) * c.rate).floor().max(0.0) as usize).min(c.count);
        while self.drawn < target {
            self.pending.push(c.distribution.sample(&mut self.rng));
            self.drawn += 1;
        }
        if self.pending.is_empty() {
            return Ok(Vec::new());
        }
        let radii = std::mem::take(&mut self.pending);
        let (placed, failed) = place_spheres(&c.region, &radii, existing, &mut self.rng, c.max_attempts)?;
        self.pending = failed;
        self.placed += placed.len();
        Ok(placed)
    }

    /// Adds the particles due at the simulation's time to it (material index `material`, ids
    /// after the largest present); returns how many were added.
    pub fn pour(&mut self, sim: &mut Simulation, material: u16) -> anyhow::Result<usize> {
        let existing = spheres_of(&sim.particles);
        let s = self.due(sim.time, &existing)?;
        if s.is_empty() {
            return Ok(0);
        }
        let first = sim.particles.id.iter().copied().max().map_or(0, |m| m + 1);
        let mut p = Particles::default();
        push_spheres(&mut p, &s, first, self.config.density, material, Vec3::from(self.config.velocity));
        sim.add_particles(p)?;
        Ok(s.len())
    }
}

#[cfg(test)]
mod tests;
