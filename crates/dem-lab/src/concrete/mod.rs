//! The bonded-concrete virtual test of bond-model.md §5, run by `dem concrete` ([`suite`]) and
//! the `concrete_small` test: radius-expansion packing (§5.2, method 1), bonding with a
//! contact-radius multiplier chosen for a target bond coordination (§1.11, §5.3), uniaxial
//! compression between two plane platens (§5.4, §5.5) and the Brazilian disc test (§5.7).
//!
//! Both tests are stage programs ([`program`]) run by the scenario runner of `dem-io` in their
//! own folder: they checkpoint, stop on SIGINT/SIGTERM and continue bit for bit
//! ([`run_compression`] with a stop flag, or `dem resume DIR`), and write the common output
//! (`series.csv`, `events.csv` with every bond break, `summary.json`; with [`Params::vtu`] the
//! particle and bond VTU/PVD snapshots at the start and the end). The results are read from
//! that output ([`reading`]). Packing and the choice of the multiplier happen before, in
//! process, and are deterministic for a seed.

pub mod material;
pub mod pictures;
pub mod program;
pub mod reading;
pub mod report;
pub mod suite;

pub use program::{Program, Test};
pub use reading::{Brazilian, Compression, Sample};

use crate::program_run::{run_in_folder, PROGRAM_FILE};
use dem_bond::runtime::{BondSet, Creation, Criterion, Strengths};
use dem_bond::{Strength, TimoshenkoBondConfig};
use dem_contact::HertzMindlinConfig;
use dem_core::{Domain, Particles, Vec3};
use dem_geometry::{pack, Container, PackingConfig, PackingReport, PorosityBasis, SizeDistribution};
use dem_io::run::Progress;
use std::f64::consts::PI;
use std::path::Path;
use std::sync::atomic::AtomicUsize;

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

/// A bearing strip between a platen and the Brazilian disc (ASTM C496: plywood 3.2 mm thick,
/// 25 mm wide for a 150 mm cylinder; EN 12390-6: hardboard 4 mm thick, 15 mm wide): a
/// rectangular platen of the strip's width over the disc's thickness whose contacts are Hertzian
/// against the strip's modulus (its thickness is not modelled).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BearingStrip {
    /// Width across the loaded line (m).
    pub width: f64,
    /// Young's modulus of the strip material (Pa).
    pub youngs_modulus: f64,
}

/// Everything that the pipeline lets a caller choose (the material file of `dem concrete`,
/// [`material::ConcreteMaterial`], sets every field).
#[derive(Clone, Debug)]
pub struct Params {
    /// Particle radius distribution (m), §5.1: uniform by number on [1.28, 3.02] mm.
    pub distribution: SizeDistribution,
    /// Target porosity of the packing (−), §5.1: 0.37.
    pub porosity: f64,
    /// Where the porosity is measured: the interior (§5.2, default) or the whole cylinder.
    pub porosity_basis: PorosityBasis,
    /// Particle density (kg/m³).
    pub density: f64,
    /// Particle Young's modulus (Pa), §5.1: G = 16 GPa with ν = 0.25.
    pub youngs_modulus: f64,
    /// Particle Poisson ratio (−), §5.1.
    pub poisson_ratio: f64,
    /// Friction coefficient between touching spheres that are not bonded (−).
    pub friction: f64,
    /// Restitution coefficient between touching spheres (−).
    pub restitution: f64,
    /// Target bond coordination Z = 2 bonds / particles (§5.1: 9.58); the contact-radius
    /// multiplier is chosen for it ([`choose_multiplier`]).
    pub bonds_per_particle: f64,
    /// Weibull modulus of the strengths when [`Params::normal_cov`] is `None` (§1.9: 1.1 →
    /// CoV 0.910).
    pub weibull_modulus: f64,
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
    /// Steps between two samples of the loading curves (`series.csv` rows).
    pub sample_every: u64,
    /// The peak of the `peak_passed` stop counts only above this stress (Pa; P/(Dt) for the
    /// disc). `None`: the stress the affine modulus ([`Params::affine_estimate`]) gives at
    /// 0.1 ‰ strain in compression, 0.01 ‰ for the disc.
    pub peak_min_stress: Option<f64>,
    /// Seed of the packing and of the bond strengths.
    pub seed: u64,
    /// Inter-particle friction of the first packing stage (`PackingConfig::initial_friction`).
    pub pack_friction: f64,
    /// Local damping during packing (`PackingConfig::local_damping`).
    pub pack_damping: f64,
    /// Largest locked-in stress of the packing (Pa) (`PackingConfig::max_stress`).
    pub pack_max_stress: f64,
    /// Bearing strips of the Brazilian test: `None` loads the disc between plane steel
    /// platens.
    pub bearing_strip: Option<BearingStrip>,
    /// Particle and bond snapshots (VTU, with `particles.pvd` and `bonds.pvd`) at the start and
    /// the end of the loading, in the test's folder.
    pub vtu: bool,
}

impl Default for Params {
    fn default() -> Self {
        Self {
            distribution: SizeDistribution::Uniform {
                min: RADII.0,
                max: RADII.1,
            },
            porosity: POROSITY,
            porosity_basis: PorosityBasis::Interior,
            density: RHO,
            youngs_modulus: E_PARTICLE,
            poisson_ratio: NU_PARTICLE,
            friction: 1.0,
            restitution: 0.5,
            bonds_per_particle: TARGET_Z,
            weibull_modulus: WEIBULL_MODULUS,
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
            peak_min_stress: None,
            seed: 2014,
            pack_friction: 0.05,
            pack_damping: 0.3,
            pack_max_stress: 1e5,
            bearing_strip: None,
            vtu: false,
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
                scale: mean / gamma(1.0 + 1.0 / self.weibull_modulus),
                modulus: self.weibull_modulus,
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

/// Packs a cylinder of `radius` × `height` (m) on the z axis (base at z = 0) with the radius
/// law and porosity of `params` (§5.1: uniform on [1.28, 3.02] mm, 0.37).
pub fn pack_cylinder(radius: f64, height: f64, params: &Params, seed: u64) -> anyhow::Result<(Particles, PackingReport)> {
    let mut cfg = PackingConfig::new(Container::Cylinder { radius, height }, params.distribution.clone(), params.porosity);
    cfg.porosity_basis = params.porosity_basis;
    cfg.density = params.density;
    cfg.youngs_modulus = params.youngs_modulus;
    cfg.poisson_ratio = params.poisson_ratio;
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

/// Bounding box of the spheres (their surfaces), (low corner, high corner) (m).
pub(crate) fn bounds(p: &Particles) -> (Vec3, Vec3) {
    let mut lo = Vec3::repeat(f64::INFINITY);
    let mut hi = Vec3::repeat(f64::NEG_INFINITY);
    for (x, r) in p.pos.iter().zip(&p.radius) {
        lo = lo.inf(&(x - Vec3::repeat(*r)));
        hi = hi.sup(&(x + Vec3::repeat(*r)));
    }
    (lo, hi)
}

/// How a test run ended.
#[derive(Debug)]
pub enum TestOutcome<T> {
    /// The run finished (now or earlier) and was read.
    Done(T),
    /// Stopped by a signal after writing a checkpoint in the test's folder; calling the same
    /// function again (or `dem resume DIR`) continues it.
    Stopped {
        /// The signal number.
        signal: usize,
    },
}

/// Writes the program of `test` into `dir` ([`PROGRAM_FILE`] and its particle file) and runs,
/// continues or reads back its run there (see [`crate::program_run`]).
fn run_test(prog: &Program, dir: &Path, stop: &AtomicUsize, progress: &mut dyn FnMut(&Progress<'_>)) -> anyhow::Result<Option<usize>> {
    run_in_folder(
        dir,
        &[(PROGRAM_FILE, &prog.scenario), (program::PARTICLES_FILE, &prog.particles_csv)],
        stop,
        progress,
    )
}

/// Writes the program of `test` on the packed particles `p` into `dir` ([`PROGRAM_FILE`] and
/// its particle file) without running it: `dem run DIR/program.toml --out OUT` runs it with the
/// bits of [`run_compression`] / [`run_brazilian`], and the results are read from `OUT` with
/// [`reading::read_compression`] / [`reading::read_brazilian`].
pub fn write_program(p: &Particles, params: &Params, mu: f64, test: Test, dir: &Path) -> anyhow::Result<Program> {
    let prog = program::program(p, params, mu, test)?;
    std::fs::create_dir_all(dir).map_err(|e| anyhow::anyhow!("{}: cannot create the folder: {e}", dir.display()))?;
    dem_io::write_atomic(&dir.join(PROGRAM_FILE), prog.scenario.as_bytes())?;
    dem_io::write_atomic(&dir.join(program::PARTICLES_FILE), prog.particles_csv.as_bytes())?;
    Ok(prog)
}

/// A progress callback that logs every tenth of the loading's step budget.
fn tenths(log: &mut dyn FnMut(&str)) -> impl FnMut(&Progress<'_>) + '_ {
    let mut next = 0.1;
    move |p: &Progress<'_>| {
        let total = p.planned_steps.max(1) as f64;
        if p.step as f64 >= next * total {
            next += 0.1;
            log(&format!("  step {} of at most {}", p.step, p.planned_steps));
        }
    }
}

/// Uniaxial compression of the packed cylinder `p` (axis z) in the folder `dir`: bonds, loads
/// past the peak, reads the results (§5.5). `stop` holds a signal number once the run should
/// stop (it then checkpoints and returns [`TestOutcome::Stopped`]).
pub fn run_compression(
    p: &Particles,
    params: &Params,
    mu: f64,
    dir: &Path,
    stop: &AtomicUsize,
    progress: &mut dyn FnMut(&Progress<'_>),
) -> anyhow::Result<TestOutcome<Compression>> {
    let prog = program::program(p, params, mu, Test::Compression)?;
    Ok(match run_test(&prog, dir, stop, progress)? {
        Some(signal) => TestOutcome::Stopped { signal },
        None => TestOutcome::Done(reading::read_compression(&prog, mu, dir)?),
    })
}

/// [`run_compression`] to the end, logging the specimen and the progress to `log`.
pub fn compression(p: Particles, params: &Params, mu: f64, dir: &Path, log: &mut dyn FnMut(&str)) -> anyhow::Result<Compression> {
    let prog = program::program(&p, params, mu, Test::Compression)?;
    log(&format!(
        "compression: {} spheres, {} bonds (Z = {:.2}, μ_c = {mu:.4}), h0 = {:.1} mm, R0 = {:.1} mm, dt = {:.3e} s, in {}",
        prog.n,
        prog.n_bonds,
        prog.z,
        prog.gap0 * 1e3,
        prog.r0 * 1e3,
        prog.dt,
        dir.display()
    ));
    let mut cb = tenths(log);
    match run_test(&prog, dir, &AtomicUsize::new(0), &mut cb)? {
        Some(signal) => anyhow::bail!("compression: stopped by signal {signal}"),
        None => reading::read_compression(&prog, mu, dir),
    }
}

/// Brazilian test of the packed disc `p` (a cylinder of diameter `d` and thickness `t` (m) on
/// the z axis), loaded diametrically along x between two plane platens, in the folder `dir`.
pub fn run_brazilian(
    p: &Particles,
    params: &Params,
    mu: f64,
    (d, t): (f64, f64),
    dir: &Path,
    stop: &AtomicUsize,
    progress: &mut dyn FnMut(&Progress<'_>),
) -> anyhow::Result<TestOutcome<Brazilian>> {
    let prog = program::program(p, params, mu, Test::Brazilian { d, t })?;
    Ok(match run_test(&prog, dir, stop, progress)? {
        Some(signal) => TestOutcome::Stopped { signal },
        None => TestOutcome::Done(reading::read_brazilian(&prog, d, t, dir)?),
    })
}

/// [`run_brazilian`] to the end, logging to `log`.
pub fn brazilian(
    p: Particles,
    params: &Params,
    mu: f64,
    d: f64,
    t: f64,
    dir: &Path,
    log: &mut dyn FnMut(&str),
) -> anyhow::Result<Brazilian> {
    let prog = program::program(&p, params, mu, Test::Brazilian { d, t })?;
    log(&format!(
        "brazilian: {} spheres, {} bonds (Z = {:.2}), D = {:.0} mm, t = {:.0} mm, dt = {:.3e} s, in {}",
        prog.n,
        prog.n_bonds,
        prog.z,
        d * 1e3,
        t * 1e3,
        prog.dt,
        dir.display()
    ));
    let mut cb = tenths(log);
    match run_test(&prog, dir, &AtomicUsize::new(0), &mut cb)? {
        Some(signal) => anyhow::bail!("brazilian: stopped by signal {signal}"),
        None => reading::read_brazilian(&prog, d, t, dir),
    }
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
