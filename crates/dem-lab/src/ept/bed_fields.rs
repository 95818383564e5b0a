//! Coarse-grained fields of a picture run (the first seed at each σc, [`super::program::pictures_run`]),
//! from the contact dumps its program writes:
//!
//! * **the stress profile with height after consolidation** ([`height_profile`]): the dump at the
//!   start of `unloading` (the end of the hold), coarse-grained with a Gaussian kernel of width
//!   w = d̄ (cut-off 3w, `dem-analysis`) on a column of cells 0.5 d̄ high, averaged over the
//!   square inscribed in the die (|x|, |y| ≤ R/√2, clear of the die wall); σzz and the lateral
//!   stress (σxx + σyy)/2 against the height z (Pa, compressive positive). With a frictionless
//!   die σzz is uniform with height (no Janssen arching): the profile checks the consolidation;
//! * **the failure mode** ([`shear_band`]): the displacement increment of every particle across
//!   the σu reading (ε = `strain_at_peak`: the first peak of a softening curve, the plateau onset
//!   of a ductile one), from the dump before to the dump after the one nearest it (dumps every [`super::program::DUMP_STRAIN`] from the start of the unconfined
//!   stage: an increment of about 2 % strain centred on the reading, where the bands form), coarse-grained on the vertical slice y = 0 with the same
//!   kernel about the particles' reference positions: u(x, z) = Σ φ u_p / Σ φ; the in-plane strain
//!   by central differences, and the largest shear strain γ = √(((εxx − εzz)/2)² + εxz²) (−),
//!   where conjugate shear bands show as two inclined bands of large γ. Nodes where the
//!   kernel-weighted solid fraction Σ V_p φ is below 0.25 lie outside the sample and are left
//!   out (NaN).
//!
//! The die radius R and the sample height are taken from the particles of the dump (the
//! largest |(x, y)| + r and z + r).

use super::RunResult;
use anyhow::Context;
use dem_analysis::{compute_fields, CgConfig, Kernel, Snapshot};
use dem_core::Vec3;
use std::collections::HashMap;
use std::f64::consts::PI;
use std::path::Path;

/// The stress profile of one run after consolidation.
#[derive(Clone, Debug)]
pub struct HeightProfile {
    /// Consolidation stress of the run (Pa).
    pub sigma_c: f64,
    /// Cell-centre heights above the pedestal (m).
    pub z: Vec<f64>,
    /// Vertical stress σzz (Pa, compressive positive).
    pub sigma_zz: Vec<f64>,
    /// Lateral stress (σxx + σyy)/2 (Pa, compressive positive).
    pub sigma_lateral: Vec<f64>,
}

/// The largest shear strain on the slice y = 0 of one run at its σu reading.
#[derive(Clone, Debug)]
pub struct StrainSlice {
    /// Consolidation stress of the run (Pa).
    pub sigma_c: f64,
    /// Axial strains (−) of the two dumps the displacement increment is taken between (the dumps
    /// before and after the one nearest the σu reading).
    pub strain: (f64, f64),
    /// Nodes along x and z.
    pub nx: usize,
    /// Nodes along z.
    pub nz: usize,
    /// First node (x, z) (m).
    pub origin: (f64, f64),
    /// Node spacing (m).
    pub spacing: f64,
    /// γ per node, x fastest (−; NaN outside the sample).
    pub gamma: Vec<f64>,
}

/// The stage end steps of the run in `dir`, by name.
fn stage_ends(dir: &Path) -> anyhow::Result<HashMap<String, u64>> {
    let s = crate::program_run::summary(dir).with_context(|| format!("{}: no readable summary.json", dir.display()))?;
    Ok(s["stages"]
        .as_array()
        .map(|a| {
            a.iter()
                .filter_map(|x| Some((x["name"].as_str()?.to_string(), x["end_step"].as_u64()?)))
                .collect()
        })
        .unwrap_or_default())
}

fn read_dump(dir: &Path, step: u64) -> anyhow::Result<Option<Snapshot>> {
    let (p, c) = dem_io::run::cg_dump_names(step);
    if !dir.join(&p).is_file() {
        return Ok(None);
    }
    Snapshot::read_csv(&dir.join(p), &dir.join(c)).map(Some)
}

/// Mean diameter, die radius and sample top (m) of a snapshot's particles.
fn extents(s: &Snapshot) -> (f64, f64, f64) {
    let n = s.particles.len().max(1) as f64;
    let d = 2.0 * s.particles.iter().map(|p| p.radius).sum::<f64>() / n;
    let r = s
        .particles
        .iter()
        .map(|p| (p.pos.x * p.pos.x + p.pos.y * p.pos.y).sqrt() + p.radius)
        .fold(0.0, f64::max);
    let top = s.particles.iter().map(|p| p.pos.z + p.radius).fold(0.0, f64::max);
    (d, r, top)
}

/// The stress profile of run `r` in its folder `dir`, or `None` when the run wrote no dump of
/// its consolidated state (not a picture run).
pub fn height_profile(r: &RunResult, dir: &Path) -> anyhow::Result<Option<HeightProfile>> {
    let ends = stage_ends(dir)?;
    let Some(&step) = ends.get("hold_end") else { return Ok(None) };
    let Some(snap) = read_dump(dir, step)? else { return Ok(None) };
    let (d, radius, top) = extents(&snap);
    let half = radius / 2f64.sqrt();
    let nz = ((top / (0.5 * d)).round() as usize).max(1);
    let mut cfg = CgConfig::new(
        Kernel::Gaussian {
            width: d,
            cutoff_factor: 3.0,
        },
        [1, 1, nz],
    );
    cfg.average = [true, true, false];
    cfg.lo = Some([-half, -half, 0.0]);
    cfg.hi = Some([half, half, nz as f64 * 0.5 * d]);
    let f = compute_fields(&snap, &cfg)?;
    let mut p = HeightProfile {
        sigma_c: r.sigma_c,
        z: Vec::new(),
        sigma_zz: Vec::new(),
        sigma_lateral: Vec::new(),
    };
    for c in 0..f.len() {
        let s = f.stress(c);
        p.z.push(f.grid.centre(c).z);
        p.sigma_zz.push(s[(2, 2)]);
        p.sigma_lateral.push(0.5 * (s[(0, 0)] + s[(1, 1)]));
    }
    Ok(Some(p))
}

/// The shear-strain slice of run `r` at its σu reading, or `None` when the run wrote no
/// unconfined dumps (not a picture run).
pub fn shear_band(r: &RunResult, dir: &Path) -> anyhow::Result<Option<StrainSlice>> {
    let ends = stage_ends(dir)?;
    let (Some(&start), Some(&end)) = (ends.get("relax"), ends.get("unconfined")) else {
        return Ok(None);
    };
    if read_dump(dir, start)?.is_none() {
        return Ok(None);
    }
    // the time of the σu reading: the unconfined row whose strain is nearest strain_at_peak
    let unconfined = || r.rows.iter().filter(|w| w.stage == "unconfined");
    let Some(t_peak) = unconfined()
        .min_by(|a, b| (a.strain - r.strain_at_peak).abs().total_cmp(&(b.strain - r.strain_at_peak).abs()))
        .map(|w| w.time)
    else {
        return Ok(None);
    };
    let mut dumps = Vec::new();
    for k in dem_io::run::cg_dump_steps(dir)?.into_iter().filter(|&k| k >= start && k <= end) {
        if let Some(s) = read_dump(dir, k)? {
            dumps.push(s);
        }
    }
    let Some(ip) = (0..dumps.len()).min_by(|&a, &b| (dumps[a].time - t_peak).abs().total_cmp(&(dumps[b].time - t_peak).abs())) else {
        return Ok(None);
    };
    // the increment across the peak: from the dump before it to the dump after it
    let (a, b) = (ip.saturating_sub(1), (ip + 1).min(dumps.len() - 1));
    if a == b {
        return Ok(None);
    }
    let strain_at = |t: f64| {
        unconfined()
            .min_by(|x, y| (x.time - t).abs().total_cmp(&(y.time - t).abs()))
            .map_or(f64::NAN, |w| w.strain)
    };
    // the first dump is the start of the stage: strain 0
    let (e0, e1) = (if a == 0 { 0.0 } else { strain_at(dumps[a].time) }, strain_at(dumps[b].time));
    Ok(Some(strain_slice(&dumps[a], &dumps[b], r.sigma_c, (e0, e1))))
}

/// The largest shear strain on the slice y = 0 for the displacements from `s0` to `s1` (see the
/// module docs), labelled with the run's σc (Pa) and the axial strains of `s0` and `s1` (−).
pub fn strain_slice(s0: &Snapshot, s1: &Snapshot, sigma_c: f64, strain: (f64, f64)) -> StrainSlice {
    let now: HashMap<u64, Vec3> = s1.particles.iter().map(|p| (p.id, p.pos)).collect();
    // (reference position, displacement, volume) of every particle present in both dumps
    let parts: Vec<(Vec3, Vec3, f64)> = s0
        .particles
        .iter()
        .filter_map(|p| Some((p.pos, now.get(&p.id)? - p.pos, 4.0 / 3.0 * PI * p.radius.powi(3))))
        .collect();
    let (d, radius, top) = extents(s0);
    let h = 0.5 * d;
    let nx = ((2.0 * radius / h).round() as usize).max(3);
    let nz = ((top / h).round() as usize).max(3);
    let origin = (-radius + 0.5 * h, 0.5 * h);
    let w = d;
    let norm = 1.0 / ((2.0 * PI).powf(1.5) * w * w * w);
    let cut2 = (3.0 * w) * (3.0 * w);
    let mut u = vec![[f64::NAN; 2]; nx * nz];
    for k in 0..nz {
        for i in 0..nx {
            let node = Vec3::new(origin.0 + i as f64 * h, 0.0, origin.1 + k as f64 * h);
            let (mut sw, mut su, mut nu) = (0.0, [0.0; 2], 0.0);
            for (x, du, v) in &parts {
                let r2 = (x - node).norm_squared();
                if r2 < cut2 {
                    let phi = norm * (-0.5 * r2 / (w * w)).exp();
                    sw += phi;
                    su[0] += phi * du.x;
                    su[1] += phi * du.z;
                    nu += phi * v;
                }
            }
            if nu >= 0.25 && sw > 0.0 {
                u[k * nx + i] = [su[0] / sw, su[1] / sw];
            }
        }
    }
    let at = |i: usize, k: usize| u[k * nx + i];
    let mut gamma = vec![f64::NAN; nx * nz];
    for k in 1..nz - 1 {
        for i in 1..nx - 1 {
            let (xm, xp, zm, zp) = (at(i - 1, k), at(i + 1, k), at(i, k - 1), at(i, k + 1));
            let dx = |a: [f64; 2], b: [f64; 2], c: usize| (b[c] - a[c]) / (2.0 * h);
            let exx = dx(xm, xp, 0);
            let ezz = dx(zm, zp, 1);
            let exz = 0.5 * (dx(zm, zp, 0) + dx(xm, xp, 1));
            let g = ((0.5 * (exx - ezz)).powi(2) + exz * exz).sqrt();
            if g.is_finite() && at(i, k)[0].is_finite() {
                gamma[k * nx + i] = g;
            }
        }
    }
    StrainSlice {
        sigma_c,
        strain,
        nx,
        nz,
        origin,
        spacing: h,
        gamma,
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use dem_analysis::ParticleRecord;
    use dem_core::Domain;

    /// Spheres of radius 0.5 mm on a 1 mm cubic lattice filling a cylinder of radius 4.5 mm,
    /// 10 mm high, and the same spheres displaced by `u(x)`.
    fn pair(u: impl Fn(Vec3) -> Vec3) -> (Snapshot, Snapshot) {
        let mut p0 = Vec::new();
        let mut id = 0;
        for k in 0..10 {
            for j in -4..=4 {
                for i in -4..=4 {
                    let x = Vec3::new(i as f64 * 1e-3, j as f64 * 1e-3, (k as f64 + 0.5) * 1e-3);
                    if (x.x * x.x + x.y * x.y).sqrt() <= 4.0e-3 {
                        p0.push(ParticleRecord {
                            id,
                            pos: x,
                            vel: Vec3::zeros(),
                            radius: 0.5e-3,
                            mass: 1e-6,
                        });
                        id += 1;
                    }
                }
            }
        }
        let snap = |particles: Vec<ParticleRecord>| Snapshot {
            time: 0.0,
            domain: Domain::new(Vec3::repeat(-0.01), Vec3::repeat(0.02), [false; 3]),
            particles,
            pairs: Vec::new(),
            walls: Vec::new(),
        };
        let p1 = p0
            .iter()
            .map(|p| ParticleRecord {
                pos: p.pos + u(p.pos),
                ..*p
            })
            .collect();
        (snap(p0), snap(p1))
    }

    /// γ at the nodes at least 3 kernel widths and one node inside the sample.
    fn interior(s: &StrainSlice) -> Vec<f64> {
        let mut v = Vec::new();
        for k in 0..s.nz {
            for i in 0..s.nx {
                let (x, z) = (s.origin.0 + i as f64 * s.spacing, s.origin.1 + k as f64 * s.spacing);
                if x.abs() < 4.0e-3 - 3.5e-3 && z > 3.5e-3 && z < 10.0e-3 - 3.5e-3 {
                    v.push(s.gamma[k * s.nx + i]);
                }
            }
        }
        v
    }

    /// Homogeneous fields give their exact shear strain in the interior: simple shear
    /// u_x = g z gives γ = g/2; axial compression εzz = −0.02 with εxx = 0.01 gives γ = 0.015.
    #[test]
    fn homogeneous_displacements_give_their_shear_strain() {
        let (a, b) = pair(|x| Vec3::new(0.01 * x.z, 0.0, 0.0));
        let s = strain_slice(&a, &b, 1e4, (0.0, 0.05));
        let g = interior(&s);
        assert!(g.len() >= 4, "{} interior nodes", g.len());
        for v in &g {
            assert!((v - 0.005).abs() < 1e-6, "simple shear: γ = {v}");
        }
        let (a, b) = pair(|x| Vec3::new(0.01 * x.x, 0.01 * x.y, -0.02 * x.z));
        let s = strain_slice(&a, &b, 1e4, (0.0, 0.02));
        for v in interior(&s) {
            assert!((v - 0.015).abs() < 1e-6, "axial compression: γ = {v}");
        }
        // outside the sample: no value
        assert!(s.gamma[0].is_nan());
    }
}
