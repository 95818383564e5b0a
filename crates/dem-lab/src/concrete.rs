//! The bonded-concrete virtual test of bond-model.md §5, used by the `concrete_cylinder`
//! example and the `concrete_small` test: radius-expansion packing (§5.2, method 1), bonding with a
//! contact-radius multiplier chosen for a target bond coordination (§1.11, §5.3), uniaxial
//! compression between two plane platens (§5.4, §5.5) and the Brazilian disc test (§5.7).
//! Optionally, both tests write their bonds (intact and broken, as lines: crack maps) after
//! bonding, at the peak and at the end as `bonds_NNNNNN.vtu` (NNNNNN = step) with a `bonds.pvd`
//! collection.

use dem_bond::runtime::{BondSet, Creation, Criterion, Strengths};
use dem_bond::vtu::{bonds_vtu, write_atomic, write_pvd, VtuEncoding};
use dem_bond::{LocalDamping, Strength, TimoshenkoBondConfig, TimoshenkoBonds};
use dem_contact::HertzMindlinConfig;
use dem_core::{Domain, Material, Particles, Simulation, SimulationBuilder, Vec3, WallId};
use dem_geometry::{pack, Container, Motion, PackingConfig, PackingReport, PlaneWall, SizeDistribution};
use std::f64::consts::PI;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Particle density (kg/m³); not given in §5.1, ordinary concrete.
pub const RHO: f64 = 2500.0;
/// Particle Young's modulus (Pa): G = 16 GPa with ν = 0.25 (§5.1).
pub const E_PARTICLE: f64 = 40e9;
/// Particle Poisson ratio (§5.1).
pub const NU_PARTICLE: f64 = 0.25;
/// Smallest and largest radius of the §5.1 distribution (m).
pub const RADII: (f64, f64) = (1.28e-3, 3.02e-3);
/// Target porosity (§5.1).
pub const POROSITY: f64 = 0.37;
/// Target bond coordination Z = 2 bonds / particles (§5.1: "9.58 bonds/particle").
pub const TARGET_Z: f64 = 9.58;

/// Everything that the pipeline lets a caller choose.
#[derive(Clone, Debug)]
pub struct Params {
    /// Bond Young's modulus E_b (Pa), §5.1: 35 GPa.
    pub bond_e: f64,
    /// Bond Poisson ratio ν_b, §5.1: 0.2.
    pub bond_nu: f64,
    /// Bond radius multiplier λ (not given in §5.1; §5.6: λ ≈ 1 for concrete-like E).
    pub lambda: f64,
    /// Mean bond tensile strength (Pa), §5.1: 50 MPa.
    pub tensile_mean: f64,
    /// Mean bond shear strength (Pa), §5.1: 100 MPa.
    pub shear_mean: f64,
    /// Strength law: `None` = Weibull with modulus 1.1 (CoV 0.91, the §5.1 "0.9" read with
    /// §1.9); `Some(c)` = truncated normal with CoV c.
    pub normal_cov: Option<f64>,
    /// Total platen closing speed (m/s), both platens together (§5.4: 0.01–0.05 m/s).
    pub speed: f64,
    /// Cundall local damping α during loading (§5.4 allows α ≤ 0.1).
    pub local_damping: f64,
    /// Platen–particle friction coefficient (§5.4: a model choice).
    pub platen_friction: f64,
    /// Time step as a fraction of the bonds' stability limit.
    pub dt_fraction: f64,
    /// Loading stops after the peak once the stress is below this fraction of the peak.
    pub stop_fraction: f64,
    /// Loading stops at this axial (platen) strain at the latest.
    pub max_strain: f64,
    /// Steps between two samples of the loading curves.
    pub sample_every: u64,
    /// Seed of the packing and of the bond strengths.
    pub seed: u64,
    /// Inter-particle friction of the first packing stage (`PackingConfig::initial_friction`).
    pub pack_friction: f64,
    /// Local damping during packing (`PackingConfig::local_damping`).
    pub pack_damping: f64,
    /// Largest locked-in stress of the packing (Pa) (`PackingConfig::max_stress`).
    pub pack_max_stress: f64,
    /// Folder for the bond snapshots (`bonds_NNNNNN.vtu`, `bonds.pvd`) of the compression test;
    /// the Brazilian test writes into its `brazilian` subfolder. `None`: no snapshots.
    pub vtu_dir: Option<PathBuf>,
}

impl Default for Params {
    fn default() -> Self {
        Self {
            bond_e: 35e9,
            bond_nu: 0.2,
            lambda: 1.0,
            tensile_mean: 50e6,
            shear_mean: 100e6,
            normal_cov: None,
            speed: 0.05,
            local_damping: 0.1,
            platen_friction: 0.0,
            dt_fraction: 0.7,
            stop_fraction: 0.5,
            max_strain: 0.012,
            sample_every: 100,
            seed: 2014,
            pack_friction: 0.05,
            pack_damping: 0.3,
            pack_max_stress: 1e5,
            vtu_dir: None,
        }
    }
}

/// Γ(x) for x in [1, 2] (Lanczos, g = 7, accurate to ~1e-13).
fn gamma(x: f64) -> f64 {
    const C: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    let x = x - 1.0;
    let mut a = C[0];
    let t = x + 7.5;
    for (k, c) in C.iter().enumerate().skip(1) {
        a += c / (x + k as f64);
    }
    (2.0 * PI).sqrt() * t.powf(x + 0.5) * (-t).exp() * a
}

/// Weibull modulus standing for the §5.1 CoV "0.9(?)" (§1.9: m = 1.1 → CoV 0.910).
pub const WEIBULL_MODULUS: f64 = 1.1;

impl Params {
    /// The strength law with mean `mean` (Pa).
    pub fn strength(&self, mean: f64) -> Strength {
        match self.normal_cov {
            Some(cov) => Strength::Normal { mean, cov },
            None => Strength::Weibull {
                scale: mean / gamma(1.0 + 1.0 / WEIBULL_MODULUS),
                modulus: WEIBULL_MODULUS,
            },
        }
    }

    /// The bond configuration with contact-radius multiplier `mu`.
    pub fn bond_config(&self, mu: f64) -> TimoshenkoBondConfig {
        let mut c = TimoshenkoBondConfig::new(self.bond_e, self.bond_nu, self.lambda);
        c.contact_radius_multiplier = Some(mu);
        c.materials = vec!["concrete".into()];
        c.tensile_strength = self.strength(self.tensile_mean);
        c.shear_strength = self.strength(self.shear_mean);
        c.compressive_strength = Strength::Unbreakable; // not given in §5.1
        c.seed = self.seed;
        c
    }

    /// Affine (Voigt) estimate of the specimen modulus (Pa) and Poisson ratio (§5.6) for bond
    /// coordination `z` and solid fraction `phi`.
    pub fn affine_estimate(&self, z: f64, phi: f64) -> (f64, f64) {
        let l = self.lambda;
        let phi_s = 5.0 / 3.0 * (1.0 + self.bond_nu) * l * l; // Φ at L = 2R, κ = 0.9
                                                              // per unit R (k ∝ R, E independent of R)
        let kn = self.bond_e * PI * l * l / 2.0;
        let ks = 3.0 / 8.0 * PI * self.bond_e * l.powi(4) / (1.0 + phi_s);
        let e = z * phi / (2.0 * PI) * kn * (2.0 * kn + 3.0 * ks) / (4.0 * kn + ks);
        (e, (kn - ks) / (4.0 * kn + ks))
    }
}

/// Packs a cylinder of `radius` × `height` (m) on the z axis (base at z = 0) with the §5.1
/// radius law (uniform on [1.28, 3.02] mm) to porosity 0.37 ± 0.01.
pub fn pack_cylinder(radius: f64, height: f64, params: &Params, seed: u64) -> anyhow::Result<(Particles, PackingReport)> {
    let mut cfg = PackingConfig::new(
        Container::Cylinder { radius, height },
        SizeDistribution::Uniform {
            min: RADII.0,
            max: RADII.1,
        },
        POROSITY,
    );
    cfg.density = RHO;
    cfg.youngs_modulus = E_PARTICLE;
    cfg.poisson_ratio = NU_PARTICLE;
    cfg.seed = seed;
    cfg.initial_friction = params.pack_friction;
    cfg.local_damping = params.pack_damping;
    cfg.max_stress = params.pack_max_stress;
    pack(&cfg, &|e, mu| {
        Box::new(HertzMindlinConfig {
            restitution: e,
            friction: mu,
            rolling: Default::default(),
            tangential_history: dem_contact::TangentialHistory::Total,
        })
    })
}

/// Bond coordination Z that the contact-radius multiplier `mu` gives on `p`.
pub fn coordination_for(p: &Particles, params: &Params, mu: f64) -> anyhow::Result<f64> {
    let set = BondSet::new(
        params.bond_config(mu).model(),
        Creation {
            time: 0.0,
            materials: Vec::new(),
            criterion: Criterion::ContactRadius(mu),
        },
        Strengths::default(),
    );
    let (lo, hi) = bounds(p);
    let pad = Vec3::repeat(0.5 * (hi - lo).max() + 0.01);
    let dom = Domain::new(lo - pad, hi + pad, [false; 3]);
    Ok(2.0 * set.candidate_pairs(p, &dom)?.len() as f64 / p.len().max(1) as f64)
}

/// The multiplier μ_c ∈ [1, 1.5] whose bond coordination is closest to `target` (bisection;
/// Z grows monotonically with μ_c), and the Z it gives.
pub fn choose_multiplier(p: &Particles, params: &Params, target: f64) -> anyhow::Result<(f64, f64)> {
    let (mut lo, mut hi) = (1.0, 1.5);
    if coordination_for(p, params, lo)? >= target {
        return Ok((lo, coordination_for(p, params, lo)?));
    }
    for _ in 0..30 {
        let mid = 0.5 * (lo + hi);
        if coordination_for(p, params, mid)? < target {
            lo = mid;
        } else {
            hi = mid;
        }
        if hi - lo < 1e-5 {
            break;
        }
    }
    let (zl, zh) = (coordination_for(p, params, lo)?, coordination_for(p, params, hi)?);
    Ok(if (zl - target).abs() < (zh - target).abs() {
        (lo, zl)
    } else {
        (hi, zh)
    })
}

fn bounds(p: &Particles) -> (Vec3, Vec3) {
    let mut lo = Vec3::repeat(f64::INFINITY);
    let mut hi = Vec3::repeat(f64::NEG_INFINITY);
    for (x, r) in p.pos.iter().zip(&p.radius) {
        lo = lo.inf(&(x - Vec3::repeat(*r)));
        hi = hi.sup(&(x + Vec3::repeat(*r)));
    }
    (lo, hi)
}

/// A bonded specimen between two plane platens normal to `axis`, closing at `params.speed`.
pub struct Specimen {
    /// The simulation: its walls are the two platens ([`platens`](Self::platens)).
    pub sim: Simulation,
    /// The bond hook: `sim.hook(bonds)?.bonds()`.
    pub bonds: TimoshenkoBonds,
    /// The platens: [low side (normal +axis), high side (normal −axis)].
    pub platens: [WallId<PlaneWall>; 2],
    /// Loading axis (0 = x, 1 = y, 2 = z).
    pub axis: usize,
    /// Initial platen gap (m).
    pub gap0: f64,
    /// Bond coordination at creation.
    pub z: f64,
    /// Number of bonds at creation.
    pub n_bonds: usize,
    /// Ramp time of the platen speed (s).
    pub ramp: f64,
}

/// Builds the bonded specimen from packed particles `p` (material 0 = concrete).
pub fn specimen(p: Particles, params: &Params, mu: f64, axis: usize) -> anyhow::Result<Specimen> {
    let (lo, hi) = bounds(&p);
    let pad = Vec3::repeat(0.25 * (hi - lo).max());
    let mut b = SimulationBuilder::new(Domain::new(lo - pad, hi + pad, [false; 3]));
    b.material(Material::new("concrete", RHO, E_PARTICLE, NU_PARTICLE));
    let steel = b.material(Material::new("steel", 7800.0, 200e9, 0.3));
    b.set_particles(p);
    b.interaction(
        "concrete",
        "concrete",
        Box::new(HertzMindlinConfig {
            restitution: 0.5,
            friction: 1.0,
            rolling: Default::default(),
            tangential_history: Default::default(),
        }),
    );
    b.interaction(
        "concrete",
        "steel",
        Box::new(HertzMindlinConfig {
            restitution: 0.5,
            friction: params.platen_friction,
            rolling: Default::default(),
            tangential_history: Default::default(),
        }),
    );
    let gap0 = hi[axis] - lo[axis];
    // ramp the speed up over the first ~2 % of the time to 3 ‰ strain (no shock, §5.4)
    let ramp = 0.02 * 0.003 * gap0 / params.speed;
    let mut n = Vec3::zeros();
    n[axis] = 1.0;
    let mut p0 = Vec3::zeros();
    p0[axis] = lo[axis];
    let mut p1 = Vec3::zeros();
    p1[axis] = hi[axis];
    let mut platen = |point: Vec3, normal: Vec3| -> anyhow::Result<WallId<PlaneWall>> {
        let v: [f64; 3] = (normal * (0.5 * params.speed)).into();
        let w = PlaneWall::new(point, normal, Vec3::zeros(), steel)?.with_motion(
            Motion::VelocityTable {
                times: vec![0.0, ramp],
                velocities: vec![[0.0; 3], v],
            },
            None,
        )?;
        Ok(b.add_wall(w))
    };
    let platens = [platen(p0, n)?, platen(p1, -n)?];
    // the bonds are read (time-step limit, counts) before they join the builder
    let hook = params.bond_config(mu).hook(&mut b)?;
    let (n_bonds, limit, z) = {
        let set = hook.bonds();
        let np = b.particles_mut().len();
        let limit = set.time_step_limit(b.particles_mut());
        (set.len(), limit, set.coordination(np))
    };
    let bonds = b.add_hook(hook);
    if params.local_damping > 0.0 {
        b.hook(Box::new(LocalDamping::new(params.local_damping)?));
    }
    b.dt(params.dt_fraction * limit);
    let sim = b.build()?;
    Ok(Specimen {
        sim,
        bonds,
        platens,
        axis,
        gap0,
        z,
        n_bonds,
        ramp,
    })
}

impl Specimen {
    /// Distance between the platens along the loading axis now (m): the high platen's point
    /// minus the low platen's.
    pub fn platen_gap(&self) -> anyhow::Result<f64> {
        let [lo, hi] = self.platens;
        Ok(self.sim.wall(hi)?.point()[self.axis] - self.sim.wall(lo)?.point()[self.axis])
    }
}

/// The bonds of a specimen now, as a binary VTU file: (step, time (s), bytes).
type Snapshot = (u64, f64, Vec<u8>);

/// Takes a [`Snapshot`] of the specimen's bonds.
fn snapshot(s: &Specimen) -> anyhow::Result<Snapshot> {
    let set = s.sim.hook(s.bonds)?.bonds();
    let bytes = bonds_vtu(set, &s.sim.particles, &s.sim.domain, s.sim.time, VtuEncoding::Binary)?;
    Ok((s.sim.step_count, s.sim.time, bytes))
}

/// Writes the snapshots as `dir/bonds_NNNNNN.vtu` (NNNNNN = step; one file per step) and their
/// collection `dir/bonds.pvd`; returns the file names.
fn write_snapshots(dir: &Path, snaps: &[Snapshot]) -> anyhow::Result<Vec<String>> {
    std::fs::create_dir_all(dir)?;
    let mut entries: Vec<(u64, f64, String)> = Vec::new();
    for (step, time, bytes) in snaps {
        if entries.iter().any(|e| e.0 == *step) {
            continue;
        }
        let name = format!("bonds_{step:06}.vtu");
        write_atomic(&dir.join(&name), bytes)?;
        entries.push((*step, *time, name));
    }
    entries.sort_by_key(|e| e.0);
    let pvd: Vec<(f64, String)> = entries.iter().map(|e| (e.1, e.2.clone())).collect();
    write_pvd(&dir.join("bonds.pvd"), &pvd)?;
    Ok(entries.into_iter().map(|e| e.2).collect())
}

/// One sample of the compression test.
#[derive(Clone, Copy, Debug, Default)]
pub struct Sample {
    /// Time (s).
    pub time: f64,
    /// Axial strain from the platen gap (-), compression positive.
    pub platen_strain: f64,
    /// Axial strain between two interior gauge layers at 1/4 and 3/4 height (-).
    pub gauge_strain: f64,
    /// Lateral strain of the middle third (-), extension positive.
    pub lateral_strain: f64,
    /// Stress on the top platen (Pa).
    pub stress_top: f64,
    /// Stress on the bottom platen (Pa).
    pub stress_bottom: f64,
    /// Broken bonds: tensile, compressive, shear.
    pub broken: [usize; 3],
}

impl Sample {
    /// Mean of the two platen stresses (Pa).
    pub fn stress(&self) -> f64 {
        0.5 * (self.stress_top + self.stress_bottom)
    }
}

/// Results of the compression test.
#[derive(Clone, Debug)]
pub struct Compression {
    /// Number of particles.
    pub n: usize,
    /// Bonds at creation.
    pub n_bonds: usize,
    /// Bond coordination at creation.
    pub z: f64,
    /// Contact-radius multiplier used.
    pub mu: f64,
    /// Time step (s).
    pub dt: f64,
    /// Specimen height (platen gap) and radius (m).
    pub h0: f64,
    /// Specimen radius (m).
    pub r0: f64,
    /// The loading curve.
    pub samples: Vec<Sample>,
    /// Index of the peak sample.
    pub i_peak: usize,
    /// Peak stress (Pa).
    pub ucs: f64,
    /// 10–40 % chord modulus from the gauge strain (Pa).
    pub e_gauge: f64,
    /// 10–40 % chord modulus from the platen strain (Pa).
    pub e_platen: f64,
    /// Poisson ratio from the chord (lateral over gauge strain).
    pub nu: f64,
    /// Largest |top − bottom|/mean platen force between 10 % of the peak and the peak.
    pub balance_max: f64,
    /// Mean of that ratio over the same samples.
    pub balance_mean: f64,
    /// Broken bonds by mode at the peak.
    pub broken_at_peak: [usize; 3],
    /// Broken bonds by mode at the end.
    pub broken_end: [usize; 3],
    /// Lowest stress after the peak relative to the peak.
    pub min_after_peak: f64,
    /// Steps and wall time (s) of the loading.
    pub steps: u64,
    /// Wall-clock time of the loading (s).
    pub wall_time: f64,
}

/// Chord between the first pre-peak samples at 10 % and 40 % of the peak stress:
/// (i10, i40).
fn chord(samples: &[Sample], i_peak: usize) -> (usize, usize) {
    let fc = samples[i_peak].stress();
    let pre = &samples[..=i_peak];
    let at = |f: f64| pre.iter().position(|s| s.stress() >= f * fc).unwrap_or(0);
    (at(0.1), at(0.4))
}

/// Uniaxial compression of the packed cylinder `p` (axis z): bonds, loads past the peak,
/// measures (§5.5). `log` receives progress lines.
pub fn compression(p: Particles, params: &Params, mu: f64, log: &mut dyn FnMut(&str)) -> anyhow::Result<Compression> {
    let n = p.len();
    // lateral radius: from the packed particles (cylinder on the z axis)
    let (lo, hi) = bounds(&p);
    let r0 = 0.25 * ((hi.x - lo.x) + (hi.y - lo.y));
    let mut s = specimen(p, params, mu, 2)?;
    let h0 = s.gap0;
    let area = PI * r0 * r0;
    log(&format!(
        "compression: {n} spheres, {} bonds (Z = {:.2}, μ_c = {mu:.4}), h0 = {:.1} mm, R0 = {:.1} mm, dt = {:.3e} s",
        s.n_bonds,
        s.z,
        h0 * 1e3,
        r0 * 1e3,
        s.sim.dt
    ));
    // gauges, by id: layers at 1/4 and 3/4 height; the middle third for the lateral strain
    let p = &s.sim.particles;
    let zlo = lo.z;
    let r_max = RADII.1 * 1.05;
    let z1 = zlo + 0.25 * h0;
    let z3 = zlo + 0.75 * h0;
    let ids = |f: &dyn Fn(&Vec3) -> bool| -> Vec<usize> { (0..n).filter(|&k| f(&p.pos[k])).map(|k| p.id[k] as usize).collect() };
    let g_lo = ids(&|x| (x.z - z1).abs() < r_max);
    let g_hi = ids(&|x| (x.z - z3).abs() < r_max);
    let mid = ids(&|x| x.z > zlo + h0 / 3.0 && x.z < zlo + 2.0 * h0 / 3.0);
    let max_id = p.id.iter().copied().max().unwrap_or(0) as usize;
    let by_id = |sim: &Simulation| -> Vec<usize> {
        let mut v = vec![usize::MAX; max_id + 1];
        for (k, id) in sim.particles.id.iter().enumerate() {
            v[*id as usize] = k;
        }
        v
    };
    let mean_z = |sim: &Simulation, idx: &[usize], set: &[usize]| -> f64 {
        set.iter().map(|id| sim.particles.pos[idx[*id]].z).sum::<f64>() / set.len().max(1) as f64
    };
    // radial positions of the middle third about its own centroid
    let radial = |sim: &Simulation, idx: &[usize]| -> Vec<f64> {
        let c = mid.iter().map(|id| sim.particles.pos[idx[*id]]).sum::<Vec3>() / mid.len().max(1) as f64;
        mid.iter()
            .map(|id| {
                let x = sim.particles.pos[idx[*id]];
                ((x.x - c.x).powi(2) + (x.y - c.y).powi(2)).sqrt()
            })
            .collect()
    };
    let idx = by_id(&s.sim);
    let gz0 = mean_z(&s.sim, &idx, &g_hi) - mean_z(&s.sim, &idx, &g_lo);
    let rad0 = radial(&s.sim, &idx);
    let rad0_sum: f64 = rad0.iter().sum();
    // bond snapshots: after bonding, at the (latest) peak, at the end
    let vtu = params.vtu_dir.is_some();
    let mut snaps: Vec<Snapshot> = Vec::new();
    if vtu {
        snaps.push(snapshot(&s)?);
    }
    let mut peak_snap: Option<Snapshot> = None;
    let t0 = Instant::now();
    let mut samples: Vec<Sample> = Vec::new();
    let mut i_peak = 0usize;
    let max_steps = (params.max_strain * h0 / params.speed / s.sim.dt) as u64 + 1;
    let mut next_log = 0.1;
    while s.sim.step_count < max_steps {
        s.sim.run(params.sample_every)?;
        let idx = by_id(&s.sim);
        let gap = s.platen_gap()?;
        let rad = radial(&s.sim, &idx);
        let d_rad: f64 = rad.iter().zip(&rad0).map(|(a, b)| a - b).sum();
        let sm = Sample {
            time: s.sim.time,
            platen_strain: 1.0 - gap / h0,
            gauge_strain: 1.0 - (mean_z(&s.sim, &idx, &g_hi) - mean_z(&s.sim, &idx, &g_lo)) / gz0,
            lateral_strain: d_rad / rad0_sum,
            stress_top: s.sim.wall_load(s.platens[1]).force.z.abs() / area,
            stress_bottom: s.sim.wall_load(s.platens[0]).force.z.abs() / area,
            broken: s.sim.hook(s.bonds)?.bonds().broken_by_mode(),
        };
        samples.push(sm);
        if sm.stress() > samples[i_peak].stress() || samples.len() == 1 {
            i_peak = samples.len() - 1;
            if vtu {
                peak_snap = Some(snapshot(&s)?);
            }
        }
        let peak = samples[i_peak].stress();
        if sm.platen_strain >= next_log * params.max_strain {
            next_log += 0.1;
            log(&format!(
                "  ε = {:.3} ‰, σ = {:.2} MPa (peak {:.2}), broken {:?}, {:.0} s",
                sm.platen_strain * 1e3,
                sm.stress() / 1e6,
                peak / 1e6,
                sm.broken,
                t0.elapsed().as_secs_f64()
            ));
        }
        // past the peak: stop when the stress has dropped to stop_fraction of it
        if samples.len() > i_peak + 5 && sm.stress() < params.stop_fraction * peak {
            break;
        }
    }
    let wall_time = t0.elapsed().as_secs_f64();
    if let Some(dir) = &params.vtu_dir {
        snaps.extend(peak_snap);
        snaps.push(snapshot(&s)?);
        let files = write_snapshots(dir, &snaps)?;
        log(&format!(
            "compression: bonds after bonding, at the peak and at the end: {} + bonds.pvd in {}",
            files.join(", "),
            dir.display()
        ));
    }
    let fc = samples[i_peak].stress();
    let (i1, i4) = chord(&samples, i_peak);
    let (a, b) = (samples[i1], samples[i4]);
    let e_gauge = (b.stress() - a.stress()) / (b.gauge_strain - a.gauge_strain);
    let e_platen = (b.stress() - a.stress()) / (b.platen_strain - a.platen_strain);
    let nu = (b.lateral_strain - a.lateral_strain) / (b.gauge_strain - a.gauge_strain);
    let bal: Vec<f64> = samples[i1..=i_peak]
        .iter()
        .map(|s| (s.stress_top - s.stress_bottom).abs() / s.stress().max(1e-30))
        .collect();
    let min_after_peak = samples[i_peak..].iter().map(|s| s.stress()).fold(f64::INFINITY, f64::min) / fc;
    Ok(Compression {
        n,
        n_bonds: s.n_bonds,
        z: s.z,
        mu,
        dt: s.sim.dt,
        h0,
        r0,
        i_peak,
        ucs: fc,
        e_gauge,
        e_platen,
        nu,
        balance_max: bal.iter().copied().fold(0.0, f64::max),
        balance_mean: bal.iter().sum::<f64>() / bal.len().max(1) as f64,
        broken_at_peak: samples[i_peak].broken,
        broken_end: samples.last().map(|s| s.broken).unwrap_or_default(),
        min_after_peak,
        steps: s.sim.step_count,
        wall_time,
        samples,
    })
}

/// Results of the Brazilian test.
#[derive(Clone, Debug)]
pub struct Brazilian {
    /// Number of particles.
    pub n: usize,
    /// Bonds at creation.
    pub n_bonds: usize,
    /// Bond coordination at creation.
    pub z: f64,
    /// Disc diameter and thickness (m).
    pub d: f64,
    /// Disc thickness (m).
    pub t: f64,
    /// (platen displacement m, load N) samples.
    pub curve: Vec<(f64, f64, f64)>,
    /// Peak load (N).
    pub p_max: f64,
    /// Tensile splitting strength 2 P/(π D t) (Pa).
    pub sigma_t: f64,
    /// Broken bonds by mode at the end.
    pub broken: [usize; 3],
    /// Fraction of broken bonds within D/6 of the loaded diameter.
    pub central_fraction: f64,
    /// Steps.
    pub steps: u64,
    /// Wall time of the loading (s).
    pub wall_time: f64,
}

/// Brazilian test of the packed disc `p` (a cylinder of radius `d`/2 and thickness `t` on the
/// z axis), loaded diametrically along x between two plane platens.
pub fn brazilian(p: Particles, params: &Params, mu: f64, d: f64, t: f64, log: &mut dyn FnMut(&str)) -> anyhow::Result<Brazilian> {
    let n = p.len();
    let mut s = specimen(p, params, mu, 0)?;
    log(&format!(
        "brazilian: {n} spheres, {} bonds (Z = {:.2}), D = {:.0} mm, t = {:.0} mm, dt = {:.3e} s",
        s.n_bonds,
        s.z,
        d * 1e3,
        t * 1e3,
        s.sim.dt
    ));
    let vtu_dir = params.vtu_dir.as_ref().map(|d| d.join("brazilian"));
    let mut snaps: Vec<Snapshot> = Vec::new();
    if vtu_dir.is_some() {
        snaps.push(snapshot(&s)?);
    }
    let mut peak_snap: Option<Snapshot> = None;
    let t0 = Instant::now();
    let mut curve = Vec::new();
    let mut p_max = 0.0f64;
    let max_steps = (params.max_strain * d / params.speed / s.sim.dt) as u64 + 1;
    let mut i_peak = 0;
    while s.sim.step_count < max_steps {
        s.sim.run(params.sample_every)?;
        let load = 0.5 * (s.sim.wall_load(s.platens[0]).force.x.abs() + s.sim.wall_load(s.platens[1]).force.x.abs());
        let gap = s.platen_gap()?;
        let nb = s.sim.hook(s.bonds)?.bonds().n_broken() as f64;
        curve.push((s.gap0 - gap, load, nb));
        if load > p_max || curve.len() == 1 {
            p_max = p_max.max(load);
            i_peak = curve.len() - 1;
            if vtu_dir.is_some() {
                peak_snap = Some(snapshot(&s)?);
            }
        }
        if curve.len() > i_peak + 5 && load < params.stop_fraction * p_max {
            break;
        }
    }
    if let Some(dir) = &vtu_dir {
        snaps.extend(peak_snap);
        snaps.push(snapshot(&s)?);
        let files = write_snapshots(dir, &snaps)?;
        log(&format!(
            "brazilian: bonds after bonding, at the peak and at the end: {} + bonds.pvd in {}",
            files.join(", "),
            dir.display()
        ));
    }
    let set = s.sim.hook(s.bonds)?.bonds();
    // the loaded diameter is the x axis through the disc centre (y = 0)
    let central = set.events.iter().filter(|e| e.position.y.abs() < d / 6.0).count();
    Ok(Brazilian {
        n,
        n_bonds: s.n_bonds,
        z: s.z,
        d,
        t,
        curve,
        p_max,
        sigma_t: 2.0 * p_max / (PI * d * t),
        broken: set.broken_by_mode(),
        central_fraction: central as f64 / set.n_broken().max(1) as f64,
        steps: s.sim.step_count,
        wall_time: t0.elapsed().as_secs_f64(),
    })
}

/// Eurocode 2 (EN 1992-1-1) for a mean compressive strength `f_cm` (Pa): (f_ctm, f_ct,sp)
/// with f_ck = f_cm − 8 MPa, f_ctm = 0.30 f_ck^(2/3) (≤ C50/60) or 2.12 ln(1 + f_cm/10)
/// above, and the splitting strength f_ctm/0.9 (§5.7).
pub fn eurocode_tensile(f_cm: f64) -> (f64, f64) {
    let fcm = f_cm / 1e6;
    let fck = (fcm - 8.0).max(0.0);
    let fctm = if fck <= 50.0 {
        0.30 * fck.powf(2.0 / 3.0)
    } else {
        2.12 * (1.0 + fcm / 10.0).ln()
    };
    (fctm * 1e6, fctm / 0.9 * 1e6)
}

/// Eurocode 2 Eq. 3.14 stress (Pa) at strain `eps` for mean strength `f_cm` (Pa) (§5.6).
pub fn eurocode_curve(f_cm: f64, eps: f64) -> f64 {
    let fcm = f_cm / 1e6;
    let ecm = 22e3 * (fcm / 10.0).powf(0.3); // MPa
    let ec1 = (0.7 * fcm.powf(0.31)).min(2.8) * 1e-3;
    let k = 1.05 * ecm * ec1 / fcm;
    let eta = eps / ec1;
    f_cm * (k * eta - eta * eta) / (1.0 + (k - 2.0) * eta)
}
