//! Bulk solid fraction and angle of repose of a poured bed or heap, from a run's final snapshot
//! (the library side of `dem heap`).
//!
//! Input: a [`Bed`], the members of a snapshot (every sphere, with its clump when it belongs
//! to one) and the clump table when there is one, read from a `dem run` output folder by
//! [`Bed::read_final`] or from named files by [`Bed::read`]. Units are SI (m, kg).
//!
//! # Solid fraction in a sampling region
//!
//! [`solid_fraction`] gives two estimates in a [`Region`] (a box, or a vertical cylinder)
//! that should lie well inside the bed (two or more particle diameters from walls, the plate
//! and the free surface, where the packing is ordered or loose):
//!
//! - **`lattice`** (the reading): the fraction of sample points inside the region that lie
//!   inside at least one sphere; one point at a pseudo-random place in each cell of a cubic
//!   lattice of spacing `h` (default h = r_min / 8; stratified sampling, so that a packing
//!   aligned with the lattice is not biased, and the same points every time). A point inside two members of one clump (their overlap) counts once, so a clump
//!   counts with its union volume whatever mass-properties mode the run used; overlaps at
//!   contacts (δ/r ~ 10⁻³) count once too. For a region holding hundreds of spheres the
//!   sampling error is below 10⁻³ in φ (the unit tests: a cubic lattice of spheres, φ = π/6,
//!   within 2·10⁻³; at h = r/8 a single sphere is within about 1 % of its volume, and these
//!   errors have random sign over many spheres).
//! - **`centres`** (a check): Σ V_b / V_region over the bodies whose centre of mass lies in the
//!   region, with V_b a body's union volume (a free sphere 4/3 π r³; a clump the sum of its
//!   members minus the lens of every overlapping pair, exact for two-member clumps and chains
//!   of spacing ≥ r, where no point lies in three members). The clump table's centre of mass is
//!   used when given, else the volume-weighted mean of the member centres. Bodies cut by the
//!   region's boundary count whole or not at all, so this estimate is noisier (about
//!   √N_boundary / N), but unbiased in a homogeneous bed.
//!
//! Porosity is 1 − φ. Periodic images are not added: in a bed periodic in x or y, keep the
//! region a diameter or more inside the periodic sides, where no sphere reaches across.
//!
//! # Angle of repose of a heap on a plate with free edges
//!
//! [`angle_of_repose`] takes a heap poured onto a horizontal disc of radius R (the plate; the
//! heap's base radius once it covers the plate) and measures the free surface:
//!
//! 1. the axis is the given centre (default: the mean x, y of the members on the plate), the
//!    base height the lowest sphere bottom (z − r) within R of the axis, or the given plate
//!    top `plate_z` when the plate is a rough layer of fixed spheres (spheres with centres
//!    below it are left out: spheres without rolling resistance roll off a smooth plate);
//! 2. the plate is divided into radial bins of width w (default 2 mean member diameters) and
//!    `sectors` equal azimuthal sectors (default 8); in each cell the surface height is the top
//!    of its highest sphere (z + r) above the base;
//! 3. h(r) = h₀ − r tan θ is fitted by least squares to the cells with bin centres in
//!    [f₁ R, f₂ R] (default f = [0.2, 0.8]), one fit per sector and one to the mean profile (the
//!    sector mean of each bin): the window leaves out the rounded apex, where the pour lands,
//!    and the toe near the free edge, where grains roll off;
//! 4. θ is the fit of the mean profile; its uncertainty is the standard error of the sector
//!    angles, s.d./√n (sectors are nearly independent samples of the surface). The top of the
//!    highest sphere overestimates the surface by up to a diameter, the same at every radius, so
//!    it shifts h₀, not θ (the unit test: a cone of spheres on a lattice gives its angle within
//!    1.5°).
//!
//! The same fit is used in heap studies with a fixed base (Zhou et al. 2002; Zhou & Ooi 2009
//! fit the surface of a pile between its apex and toe); the plate with free edges fixes the
//! base radius, so the angle does not depend on how much was poured once the heap covers the
//! plate.
//!
//! [`heap_core_region`] is a default sampling region for a heap: a vertical cylinder on the
//! axis of radius f₁ R, from two mean diameters above the base to two below the fitted surface
//! at its rim.

mod read;

use crate::validate::bad;
use dem_core::Vec3;
use serde::Serialize;
use std::collections::HashMap;
use std::f64::consts::PI;
use std::path::{Path, PathBuf};

/// One sphere of a snapshot: a free sphere or a clump member.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Member {
    /// Stable particle id.
    pub id: u64,
    /// Centre (m).
    pub pos: Vec3,
    /// Radius (m), > 0.
    pub radius: f64,
    /// The owning clump's index (the `clump_id` of the snapshot), `None` for a free sphere.
    pub clump: Option<u64>,
}

/// One row of a clump table.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClumpRow {
    /// The clump's index (`clump_id`).
    pub id: u64,
    /// Centre of mass (m).
    pub com: Vec3,
    /// Mass (kg).
    pub mass: f64,
}

/// A snapshot as the heap analysis sees it.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Bed {
    /// Simulated time (s; NaN when the file does not say).
    pub time: f64,
    /// Every sphere (free spheres and clump members).
    pub members: Vec<Member>,
    /// The clump table (empty without one).
    pub clumps: Vec<ClumpRow>,
}

/// The last particle snapshot of a `dem run` output folder (the `particles_SSSSSSSSS.vtu` of
/// the largest step) and the clump table of that step when the folder has it.
pub fn final_snapshot(dir: &Path) -> anyhow::Result<(PathBuf, Option<PathBuf>)> {
    read::final_snapshot(dir)
}

/// One rigid body: a free sphere or a clump.
#[derive(Clone, Debug, PartialEq)]
pub struct Body {
    /// Centre of mass (m).
    pub centre: Vec3,
    /// Union volume of its spheres (m³).
    pub volume: f64,
    /// Indices of its spheres in [`Bed::members`].
    pub members: Vec<usize>,
}

impl Bed {
    /// Reads a particle VTU written by `dem run` and, when given, the clump table of the same
    /// step. Errors are [`CgInputError`](crate::validate::CgInputError)s naming the file.
    pub fn read(vtu: &Path, clumps: Option<&Path>) -> anyhow::Result<Self> {
        read::read_bed(vtu, clumps)
    }

    /// Reads the last snapshot (largest step) of a `dem run` output folder, with its clump
    /// table when the folder has one; also returns the paths read.
    pub fn read_final(dir: &Path) -> anyhow::Result<(Self, PathBuf, Option<PathBuf>)> {
        let (vtu, table) = read::final_snapshot(dir)?;
        Ok((read::read_bed(&vtu, table.as_deref())?, vtu, table))
    }

    /// The rigid bodies: one per free sphere and one per clump (in order of first member).
    pub fn bodies(&self) -> Vec<Body> {
        let com: HashMap<u64, Vec3> = self.clumps.iter().map(|c| (c.id, c.com)).collect();
        let mut of_clump: HashMap<u64, usize> = HashMap::new();
        let mut bodies: Vec<Body> = Vec::new();
        for (k, m) in self.members.iter().enumerate() {
            match m.clump {
                None => bodies.push(Body {
                    centre: m.pos,
                    volume: sphere_volume(m.radius),
                    members: vec![k],
                }),
                Some(c) => {
                    let b = *of_clump.entry(c).or_insert_with(|| {
                        bodies.push(Body {
                            centre: Vec3::zeros(),
                            volume: 0.0,
                            members: Vec::new(),
                        });
                        bodies.len() - 1
                    });
                    bodies[b].members.push(k);
                }
            }
        }
        for (&c, &b) in &of_clump {
            let ms: Vec<&Member> = bodies[b].members.iter().map(|&k| &self.members[k]).collect();
            let mut v = 0.0;
            let mut centre = Vec3::zeros();
            for (i, a) in ms.iter().enumerate() {
                let va = sphere_volume(a.radius);
                v += va;
                centre += a.pos * va;
                for bm in &ms[i + 1..] {
                    let lens = lens_volume(a.radius, bm.radius, (a.pos - bm.pos).norm());
                    v -= lens;
                }
            }
            let wsum: f64 = ms.iter().map(|a| sphere_volume(a.radius)).sum();
            bodies[b].volume = v;
            bodies[b].centre = com.get(&c).copied().unwrap_or(centre / wsum);
        }
        bodies
    }

    /// The bed without the spheres whose centre lies below `z` (m): a rough plate of fixed
    /// spheres under a heap (clumps with a member below `z` are left out whole).
    pub fn above(&self, z: f64) -> Bed {
        let low: std::collections::HashSet<u64> = self.members.iter().filter(|m| m.pos.z < z).filter_map(|m| m.clump).collect();
        let keep = |m: &&Member| m.pos.z >= z && m.clump.is_none_or(|c| !low.contains(&c));
        Bed {
            time: self.time,
            members: self.members.iter().filter(keep).copied().collect(),
            clumps: self.clumps.iter().filter(|c| !low.contains(&c.id)).copied().collect(),
        }
    }

    /// The smallest and the mean sphere radius (m); (NaN, NaN) for an empty bed.
    pub fn radii(&self) -> (f64, f64) {
        if self.members.is_empty() {
            return (f64::NAN, f64::NAN);
        }
        let min = self.members.iter().map(|m| m.radius).fold(f64::INFINITY, f64::min);
        let mean = self.members.iter().map(|m| m.radius).sum::<f64>() / self.members.len() as f64;
        (min, mean)
    }
}

/// Volume of a sphere of radius `r` (m³).
pub fn sphere_volume(r: f64) -> f64 {
    4.0 / 3.0 * PI * r * r * r
}

/// Volume (m³) of the intersection of two spheres of radii `a`, `b` (m) at centre distance `d`
/// (m): 0 when apart, the smaller sphere when one holds the other (the lens of the clump mass
/// properties, [`dem_core::clump::mass::lens`], at unit density).
pub fn lens_volume(a: f64, b: f64, d: f64) -> f64 {
    dem_core::clump::mass::lens([0.0, d], [a, b], 1.0).mass
}

/// A sampling region (m).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(tag = "shape", rename_all = "snake_case")]
pub enum Region {
    /// An axis-aligned box `lo..hi`.
    Box {
        /// Lower corner (m).
        lo: [f64; 3],
        /// Upper corner (m).
        hi: [f64; 3],
    },
    /// A vertical cylinder (axis along z) of `radius` about (`x`, `y`), from `z_lo` to `z_hi`.
    Cylinder {
        /// Axis position x (m).
        x: f64,
        /// Axis position y (m).
        y: f64,
        /// Radius (m).
        radius: f64,
        /// Bottom (m).
        z_lo: f64,
        /// Top (m).
        z_hi: f64,
    },
}

impl Region {
    /// The bounding box (m).
    pub fn bounds(&self) -> ([f64; 3], [f64; 3]) {
        match *self {
            Region::Box { lo, hi } => (lo, hi),
            Region::Cylinder { x, y, radius, z_lo, z_hi } => ([x - radius, y - radius, z_lo], [x + radius, y + radius, z_hi]),
        }
    }

    /// Whether `p` lies inside.
    pub fn contains(&self, p: &Vec3) -> bool {
        match *self {
            Region::Box { lo, hi } => (0..3).all(|a| p[a] >= lo[a] && p[a] < hi[a]),
            Region::Cylinder { x, y, radius, z_lo, z_hi } => {
                p.z >= z_lo && p.z < z_hi && (p.x - x).powi(2) + (p.y - y).powi(2) < radius * radius
            }
        }
    }

    /// Volume (m³).
    pub fn volume(&self) -> f64 {
        match *self {
            Region::Box { lo, hi } => (0..3).map(|a| hi[a] - lo[a]).product(),
            Region::Cylinder { radius, z_lo, z_hi, .. } => PI * radius * radius * (z_hi - z_lo),
        }
    }

    /// Checks that the region is finite and not empty; the message names `what`.
    pub fn check(&self, what: &str) -> anyhow::Result<()> {
        let (lo, hi) = self.bounds();
        if !(lo.iter().chain(hi.iter()).all(|c| c.is_finite()) && (0..3).all(|a| hi[a] > lo[a])) {
            return Err(bad(format!(
                "{what}: the sampling region {self:?} is empty or not finite; allowed: finite bounds with hi > lo \
                 (and radius > 0) on every axis"
            )));
        }
        Ok(())
    }
}

/// The two solid-fraction estimates of a region ([`solid_fraction`]).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SolidFraction {
    /// The region.
    pub region: Region,
    /// Fraction of the lattice points in the region covered by a sphere (the reading).
    pub lattice: f64,
    /// Σ body volume / region volume over the bodies whose centre lies in it (a check).
    pub centres: f64,
    /// Lattice spacing used (m).
    pub spacing: f64,
    /// Lattice points in the region.
    pub points: u64,
    /// Bodies whose centre lies in the region.
    pub bodies: usize,
}

/// A deterministic pseudo-random number in [0, 1) for cell (i, j, k) and axis a (splitmix64).
fn jitter(i: usize, j: usize, k: usize, a: usize) -> f64 {
    let mut z = (i as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
        ^ (j as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F)
        ^ (k as u64).wrapping_mul(0x1656_67B1_9E37_79F9)
        ^ (a as u64).wrapping_mul(0xD6E8_FEB8_6659_FD93);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    (z >> 11) as f64 / (1u64 << 53) as f64
}

/// Most lattice points sampled; a finer `spacing` is coarsened to stay below.
pub const MAX_POINTS: f64 = 4.0e7;

/// The solid fraction of `bed` in `region` (see the module docs), on a lattice of `spacing`
/// (m; default r_min / 8, coarsened to at most [`MAX_POINTS`] points).
pub fn solid_fraction(bed: &Bed, region: &Region, spacing: Option<f64>) -> anyhow::Result<SolidFraction> {
    region.check("solid fraction")?;
    let (rmin, _) = bed.radii();
    if bed.members.is_empty() {
        return Err(bad("solid fraction: the snapshot has no particles".into()));
    }
    let mut h = spacing.unwrap_or(rmin / 8.0);
    if !(h > 0.0 && h.is_finite()) {
        return Err(bad(format!("solid fraction: lattice spacing {h} m; allowed: finite and > 0")));
    }
    let (lo, hi) = region.bounds();
    let cells = |h: f64| -> [usize; 3] { std::array::from_fn(|a| (((hi[a] - lo[a]) / h).round() as usize).max(1)) };
    while cells(h).iter().map(|&c| c as f64).product::<f64>() > MAX_POINTS {
        h *= 1.25;
    }
    let n = cells(h);
    // one spacing per axis so that the cells tile the bounding box exactly; one point per cell
    // at a pseudo-random place in it (stratified sampling: unbiased whatever the packing's
    // alignment with the lattice, and the same points in every run)
    let hs: [f64; 3] = std::array::from_fn(|a| (hi[a] - lo[a]) / n[a] as f64);
    let point = |i: usize, j: usize, k: usize| {
        let c = [i, j, k];
        Vec3::from_fn(|a, _| lo[a] + (c[a] as f64 + jitter(i, j, k, a)) * hs[a])
    };
    let idx = |i: usize, j: usize, k: usize| (k * n[1] + j) * n[0] + i;
    let mut covered = vec![false; n[0] * n[1] * n[2]];
    for m in &bed.members {
        let r = m.radius;
        let range = |a: usize| -> Option<(usize, usize)> {
            let a0 = ((m.pos[a] - r - lo[a]) / hs[a]).floor().max(0.0);
            let a1 = ((m.pos[a] + r - lo[a]) / hs[a]).floor().min(n[a] as f64 - 1.0);
            (a1 >= a0).then_some((a0 as usize, a1 as usize))
        };
        let (Some((i0, i1)), Some((j0, j1)), Some((k0, k1))) = (range(0), range(1), range(2)) else {
            continue;
        };
        for k in k0..=k1 {
            for j in j0..=j1 {
                for i in i0..=i1 {
                    if (point(i, j, k) - m.pos).norm_squared() <= r * r {
                        covered[idx(i, j, k)] = true;
                    }
                }
            }
        }
    }
    let (mut inside, mut hit) = (0u64, 0u64);
    for k in 0..n[2] {
        for j in 0..n[1] {
            for i in 0..n[0] {
                if region.contains(&point(i, j, k)) {
                    inside += 1;
                    hit += covered[idx(i, j, k)] as u64;
                }
            }
        }
    }
    if inside == 0 {
        return Err(bad(format!(
            "solid fraction: no lattice point of spacing {h:e} m falls in the region {region:?}; make it larger"
        )));
    }
    let mut vol = 0.0;
    let mut count = 0;
    for b in bed.bodies() {
        if region.contains(&b.centre) {
            vol += b.volume;
            count += 1;
        }
    }
    Ok(SolidFraction {
        region: *region,
        lattice: hit as f64 / inside as f64,
        centres: vol / region.volume(),
        spacing: h,
        points: inside,
        bodies: count,
    })
}

/// How to measure a heap's angle of repose ([`angle_of_repose`]).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ReposeConfig {
    /// The plate's (and the heap's) base radius R (m).
    pub base_radius: f64,
    /// The heap's axis (x, y) (m); `None`: the mean x, y of the members within the plate.
    pub centre: Option<[f64; 2]>,
    /// The fit window [f₁, f₂] in fractions of R, 0 ≤ f₁ < f₂ ≤ 1.
    pub fit: [f64; 2],
    /// Radial bin width (m); `None`: two mean member diameters.
    pub bin_width: Option<f64>,
    /// Azimuthal sectors, ≥ 1.
    pub sectors: usize,
    /// The plate's top surface z (m) when the plate is a rough base of spheres: spheres whose
    /// centre lies below it are the plate, left out, and heights are measured from it; `None`:
    /// every sphere counts and the base is the lowest sphere bottom.
    pub plate_z: Option<f64>,
}

impl ReposeConfig {
    /// The defaults for a plate of radius `base_radius` (m): fit window [0.2, 0.8], bins of two
    /// mean diameters, 8 sectors.
    pub fn new(base_radius: f64) -> Self {
        ReposeConfig {
            base_radius,
            centre: None,
            fit: [0.2, 0.8],
            bin_width: None,
            sectors: 8,
            plate_z: None,
        }
    }
}

/// The angle of repose of a heap and its surface profile.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Repose {
    /// Angle of repose θ (degrees): the fit of the sector-mean profile.
    pub angle_deg: f64,
    /// Standard error of θ (degrees): s.d. of the sector angles / √sectors.
    pub std_error_deg: f64,
    /// Standard deviation of the sector angles (degrees).
    pub sector_sd_deg: f64,
    /// The angle of each sector (degrees; NaN where a sector had fewer than 2 cells).
    pub sector_angles_deg: Vec<f64>,
    /// The fitted height on the axis h₀ (m above the base).
    pub apex_height: f64,
    /// The axis (x, y) used (m).
    pub centre: [f64; 2],
    /// The base height (m): the lowest sphere bottom on the plate.
    pub base_z: f64,
    /// The radial bin width used (m).
    pub bin_width: f64,
    /// The sector-mean profile: (bin centre r (m), surface height above the base (m)).
    pub profile: Vec<[f64; 2]>,
    /// The spheres on the plate (within R of the axis).
    pub members_on_plate: usize,
}

/// Least-squares line y = a + b x: (a, b); None with fewer than two distinct x.
fn line_fit(pts: &[(f64, f64)]) -> Option<(f64, f64)> {
    let n = pts.len() as f64;
    if pts.len() < 2 {
        return None;
    }
    let mx = pts.iter().map(|p| p.0).sum::<f64>() / n;
    let my = pts.iter().map(|p| p.1).sum::<f64>() / n;
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    (sxx > 0.0).then(|| (my - sxy / sxx * mx, sxy / sxx))
}

/// The angle of repose of the heap in `bed` (see the module docs).
pub fn angle_of_repose(bed: &Bed, cfg: &ReposeConfig) -> anyhow::Result<Repose> {
    let big_r = cfg.base_radius;
    if !(big_r > 0.0 && big_r.is_finite()) {
        return Err(bad(format!("angle of repose: plate radius {big_r} m; allowed: finite and > 0")));
    }
    let [f1, f2] = cfg.fit;
    if !((0.0..1.0).contains(&f1) && f2 > f1 && f2 <= 1.0) {
        return Err(bad(format!(
            "angle of repose: fit window [{f1}, {f2}]; allowed: 0 ≤ f1 < f2 ≤ 1 (fractions of the plate radius)"
        )));
    }
    if cfg.sectors == 0 || cfg.sectors > 360 {
        return Err(bad(format!("angle of repose: {} sectors; allowed: 1 to 360", cfg.sectors)));
    }
    if let Some(z) = cfg.plate_z {
        if !z.is_finite() {
            return Err(bad(format!("angle of repose: plate z {z} m; allowed: finite")));
        }
    }
    let above;
    let bed = match cfg.plate_z {
        Some(z) => {
            above = bed.above(z);
            &above
        }
        None => bed,
    };
    if let Some(c) = cfg.centre {
        if !c.iter().all(|v| v.is_finite()) {
            return Err(bad(format!("angle of repose: centre {c:?}; allowed: finite (m)")));
        }
    }
    let (_, rmean) = bed.radii();
    let w = cfg.bin_width.unwrap_or(4.0 * rmean);
    if !(w > 0.0 && w.is_finite() && w < big_r) {
        return Err(bad(format!(
            "angle of repose: radial bin width {w} m; allowed: finite, > 0 and below the plate radius {big_r} m"
        )));
    }
    let centre = match cfg.centre {
        Some(c) => c,
        None => {
            // the mean of the members above the lowest sphere bottom (what fell past the plate
            // is gone or far below), iterated once on the plate
            let mut c = [0.0; 2];
            for pass in 0..2 {
                let on: Vec<&Member> = bed
                    .members
                    .iter()
                    .filter(|m| pass == 0 || (m.pos.x - c[0]).hypot(m.pos.y - c[1]) < big_r)
                    .collect();
                if on.is_empty() {
                    break;
                }
                let n = on.len() as f64;
                c = [
                    on.iter().map(|m| m.pos.x).sum::<f64>() / n,
                    on.iter().map(|m| m.pos.y).sum::<f64>() / n,
                ];
            }
            c
        }
    };
    let on: Vec<&Member> = bed
        .members
        .iter()
        .filter(|m| (m.pos.x - centre[0]).hypot(m.pos.y - centre[1]) < big_r)
        .collect();
    if on.len() < 10 {
        return Err(bad(format!(
            "angle of repose: {} spheres within {big_r} m of the axis ({:e}, {:e}) m; a heap needs many more (plate radius or centre wrong?)",
            on.len(),
            centre[0],
            centre[1]
        )));
    }
    let base_z = cfg
        .plate_z
        .unwrap_or_else(|| on.iter().map(|m| m.pos.z - m.radius).fold(f64::INFINITY, f64::min));
    let bins = (big_r / w).ceil() as usize;
    let ns = cfg.sectors;
    let mut top = vec![f64::NAN; bins * ns];
    for m in &on {
        let (dx, dy) = (m.pos.x - centre[0], m.pos.y - centre[1]);
        let b = ((dx.hypot(dy) / w) as usize).min(bins - 1);
        let phi = dy.atan2(dx) + PI;
        let s = ((phi / (2.0 * PI) * ns as f64) as usize).min(ns - 1);
        let t = m.pos.z + m.radius - base_z;
        let cell = &mut top[s * bins + b];
        if cell.is_nan() || t > *cell {
            *cell = t;
        }
    }
    let rc = |b: usize| (b as f64 + 0.5) * w;
    let in_window = |b: usize| rc(b) >= f1 * big_r && rc(b) <= f2 * big_r;
    let mut profile = Vec::new();
    let mut mean_pts = Vec::new();
    for b in 0..bins {
        let hs: Vec<f64> = (0..ns).map(|s| top[s * bins + b]).filter(|h| !h.is_nan()).collect();
        if hs.is_empty() {
            continue;
        }
        let h = hs.iter().sum::<f64>() / hs.len() as f64;
        profile.push([rc(b), h]);
        if in_window(b) {
            mean_pts.push((rc(b), h));
        }
    }
    let (h0, slope) = line_fit(&mean_pts).ok_or_else(|| {
        bad(format!(
            "angle of repose: fewer than two radial bins of width {w:e} m with particles in the fit window \
             [{f1}, {f2}] × {big_r} m; widen the window or narrow the bins"
        ))
    })?;
    let angle = (-slope).atan().to_degrees();
    let sector_angles: Vec<f64> = (0..ns)
        .map(|s| {
            let pts: Vec<(f64, f64)> = (0..bins)
                .filter(|&b| in_window(b) && !top[s * bins + b].is_nan())
                .map(|b| (rc(b), top[s * bins + b]))
                .collect();
            line_fit(&pts).map_or(f64::NAN, |(_, sl)| (-sl).atan().to_degrees())
        })
        .collect();
    let good: Vec<f64> = sector_angles.iter().copied().filter(|a| a.is_finite()).collect();
    let sd = if good.len() > 1 {
        let m = good.iter().sum::<f64>() / good.len() as f64;
        (good.iter().map(|a| (a - m).powi(2)).sum::<f64>() / (good.len() - 1) as f64).sqrt()
    } else {
        f64::NAN
    };
    Ok(Repose {
        angle_deg: angle,
        std_error_deg: sd / (good.len() as f64).sqrt(),
        sector_sd_deg: sd,
        sector_angles_deg: sector_angles,
        apex_height: h0,
        centre,
        base_z,
        bin_width: w,
        profile,
        members_on_plate: on.len(),
    })
}

/// A default sampling region inside a heap measured by `repose`: a vertical cylinder on the axis
/// of radius f₁ R (the inner end of the fit window), from two mean diameters above the base to
/// two mean diameters below the fitted surface at the cylinder's rim. `None` when that leaves
/// nothing (a heap too flat for a core sample).
pub fn heap_core_region(bed: &Bed, repose: &Repose, cfg: &ReposeConfig) -> Option<Region> {
    let (_, rmean) = bed.radii();
    let rs = cfg.fit[0] * cfg.base_radius;
    let surface = repose.apex_height - rs * repose.angle_deg.to_radians().tan();
    let z_lo = repose.base_z + 4.0 * rmean;
    let z_hi = repose.base_z + surface - 4.0 * rmean;
    (rs > 0.0 && z_hi > z_lo).then_some(Region::Cylinder {
        x: repose.centre[0],
        y: repose.centre[1],
        radius: rs,
        z_lo,
        z_hi,
    })
}
