//! `dem bench`: the benchmark bed of `shared/bench` (a settled bed of 10,000 spheres, d = 1 mm,
//! periodic 0.025 m × 0.025 m cell in x and y, a floor at z = 0, Hertz-Mindlin with E = 1e7 Pa,
//! ν = 0.3, e = 0.5, μ = 0.5, dt = 8.65e-6 s, skin 1e-4 m), tiled nx × ny, run for a warm-up and
//! then timed. Prints the same JSON fields as the LIGGGHTS peer script so the two can be divided.

use anyhow::{bail, Context};
use dem_core::{ContactLawConfig, Domain, Material, Particles, SimulationBuilder, Vec3};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Arguments of `dem bench`.
#[derive(Clone, Debug)]
pub struct BenchArgs {
    /// Tiles in x.
    pub nx: usize,
    /// Tiles in y.
    pub ny: usize,
    /// Timed steps.
    pub steps: u64,
    /// Worker threads.
    pub threads: usize,
    /// Untimed warm-up steps (contact history forms).
    pub warmup: u64,
    /// Contact law: `hertz_mindlin` or `eepa` (EEPA with the same elastic stiffness).
    pub law: String,
    /// Bed file (CSV id,x,y,z after two header lines); default: the shared bench bed.
    pub bed: Option<PathBuf>,
}

/// Side of the periodic cell of the bed (m).
const CELL: f64 = 0.025;
/// Particle radius (m) and density (kg/m³) of the bed.
const RADIUS: f64 = 0.0005;
const DENSITY: f64 = 2500.0;

/// The law of the bed, as a scenario-file table.
fn law_toml(name: &str) -> anyhow::Result<&'static str> {
    Ok(match name {
        "hertz_mindlin" => "type = \"hertz_mindlin\"\nrestitution = 0.5\nfriction = 0.5\n",
        // EEPA with n = 1.5 and k1 from E and ν: the same elastic (virgin) stiffness as Hertz.
        "eepa" => {
            "type = \"eepa\"\nrestitution = 0.5\nfriction = 0.5\nplasticity_ratio = 0.5\nsurface_energy = 0.0\npull_off_force = 0.0\n"
        }
        other => bail!("--law `{other}`; allowed: hertz_mindlin, eepa"),
    })
}

/// Finds the shared bed file: `$DEM_BENCH_BED`, or `shared/bench/bed10k.csv` beside or above
/// the current directory or this crate.
fn default_bed() -> anyhow::Result<PathBuf> {
    if let Ok(p) = std::env::var("DEM_BENCH_BED") {
        return Ok(PathBuf::from(p));
    }
    let mut roots = vec![std::env::current_dir()?];
    roots.push(PathBuf::from(env!("CARGO_MANIFEST_DIR")));
    for r in roots {
        for a in r.ancestors() {
            for c in [a.join("shared/bench/bed10k.csv"), a.join("../shared/bench/bed10k.csv")] {
                if c.is_file() {
                    return Ok(c);
                }
            }
        }
    }
    bail!("bench bed `shared/bench/bed10k.csv` not found; pass --bed FILE or set DEM_BENCH_BED")
}

/// Reads the bed: two header lines, then `id,x,y,z` (m).
pub fn read_bed(path: &Path) -> anyhow::Result<Vec<(u64, Vec3)>> {
    let text = std::fs::read_to_string(path).with_context(|| format!("{}: cannot read the bed file", path.display()))?;
    let mut out = Vec::new();
    for (ln, line) in text.lines().enumerate().skip(2) {
        if line.trim().is_empty() {
            continue;
        }
        let f: Vec<&str> = line.split(',').collect();
        if f.len() != 4 {
            bail!("{}:{}: expected `id,x,y,z`, found `{line}`", path.display(), ln + 1);
        }
        let num = |k: usize| -> anyhow::Result<f64> {
            f[k].trim()
                .parse::<f64>()
                .with_context(|| format!("{}:{}: `{}` is not a number", path.display(), ln + 1, f[k]))
        };
        let id = f[0]
            .trim()
            .parse::<u64>()
            .with_context(|| format!("{}:{}: bad id `{}`", path.display(), ln + 1, f[0]))?;
        out.push((id, Vec3::new(num(1)?, num(2)?, num(3)?)));
    }
    if out.is_empty() {
        bail!("{}: no particles", path.display());
    }
    Ok(out)
}

/// Builds the tiled bench bed as a simulation.
pub fn build_bed(args: &BenchArgs) -> anyhow::Result<dem_core::Simulation> {
    if args.nx == 0 || args.ny == 0 {
        bail!("--nx and --ny must be ≥ 1");
    }
    let bed = match &args.bed {
        Some(p) => read_bed(p)?,
        None => read_bed(&default_bed()?)?,
    };
    let n0 = bed.len() as u64;
    let mut p = Particles::default();
    let m = DENSITY * 4.0 / 3.0 * std::f64::consts::PI * RADIUS.powi(3);
    for ty in 0..args.ny {
        for tx in 0..args.nx {
            let tile = (ty * args.nx + tx) as u64;
            for (id, x) in &bed {
                let pos = x + Vec3::new(tx as f64 * CELL, ty as f64 * CELL, 0.0);
                p.push(
                    tile * n0 + id,
                    pos,
                    Vec3::zeros(),
                    Vec3::zeros(),
                    RADIUS,
                    m,
                    0.4 * m * RADIUS * RADIUS,
                    0,
                );
            }
        }
    }
    let domain = Domain::new(
        Vec3::new(0.0, 0.0, 0.0),
        Vec3::new(CELL * args.nx as f64, CELL * args.ny as f64, 0.04),
        [true, true, false],
    );
    let mut b = SimulationBuilder::new(domain);
    b.material(Material::new("bed", DENSITY, 1e7, 0.3));
    let law: Box<dyn ContactLawConfig> = toml::from_str(law_toml(&args.law)?).context("bench law")?;
    b.interaction("bed", "bed", law);
    b.wall(Box::new(dem_geometry::PlaneWall::new(Vec3::zeros(), Vec3::z(), Vec3::zeros(), 0)?));
    b.set_particles(p).gravity(Vec3::new(0.0, 0.0, -9.81)).dt(8.65e-6).skin(1e-4);
    // Like LIGGGHTS' nve/sphere, the bench does not integrate orientations.
    b.track_orientation(false);
    b.build()
}

/// The CPU the bench ran on: the model name, family and model numbers of `/proc/cpuinfo`
/// (Linux; `"unknown"` elsewhere) and the vector features detected at run time, so that a
/// figure is never quoted without its machine.
fn cpu_info() -> serde_json::Value {
    let info = std::fs::read_to_string("/proc/cpuinfo").unwrap_or_default();
    let field = |key: &str| {
        info.lines()
            .find(|l| l.split(':').next().is_some_and(|k| k.trim() == key))
            .and_then(|l| l.split_once(':'))
            .map_or_else(|| "unknown".to_string(), |(_, v)| v.trim().to_string())
    };
    #[cfg(target_arch = "x86_64")]
    let features: Vec<&str> = [
        ("avx2", std::is_x86_feature_detected!("avx2")),
        ("fma", std::is_x86_feature_detected!("fma")),
        ("avx512f", std::is_x86_feature_detected!("avx512f")),
    ]
    .into_iter()
    .filter_map(|(n, on)| on.then_some(n))
    .collect();
    #[cfg(not(target_arch = "x86_64"))]
    let features: Vec<&str> = Vec::new();
    serde_json::json!({
        "model_name": field("model name"),
        "vendor": field("vendor_id"),
        "family": field("cpu family"),
        "model": field("model"),
        "logical_cpus": std::thread::available_parallelism().map_or(0, |n| n.get()),
        "features": features,
    })
}

/// Runs the bench and returns its JSON line.
pub fn run(args: &BenchArgs) -> anyhow::Result<serde_json::Value> {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(args.threads.max(1)).build()?;
    pool.install(|| {
        let mut sim = build_bed(args)?;
        sim.run(args.warmup)?;
        sim.timers = Default::default();
        let t0 = Instant::now();
        sim.run(args.steps)?;
        let loop_s = t0.elapsed().as_secs_f64();
        let n = sim.particles.len();
        let phases: serde_json::Map<String, serde_json::Value> = dem_core::timers::PHASES
            .iter()
            .map(|p| (p.name().to_string(), serde_json::json!(sim.timers.get(*p))))
            .collect();
        Ok(serde_json::json!({
            "code": "dem-0.1",
            "law": args.law,
            "particles": n,
            "steps": args.steps,
            "threads": args.threads,
            "loop_s": loop_s,
            "particle_steps_per_s": n as f64 * args.steps as f64 / loop_s,
            "coordination": sim.coordination(),
            "rebuilds": sim.timers.rebuilds,
            "pairs": sim.n_pairs(),
            "phases_s": phases,
            "cpu": cpu_info(),
            "pair_kernel": dem_core::law::batch::pair_kernel_name(),
        }))
    })
}
