//! `dem bench`: see [`dem::bench`] for the benchmark bed and its JSON line.
//!
//! Before anything is built, the tile counts are validated (≥ 1) and the particle count of the
//! tiled bed is estimated against the memory limit ([`dem_core::guard::check_particle_count`]),
//! so `--nx 1000 --ny 1000` (10¹⁰ particles) is refused with the estimate and exit code 2
//! instead of aborting in the allocator.

pub use dem::bench::BenchArgs;

use crate::InputError;
use std::path::PathBuf;

/// Particles of the shared benchmark bed (`shared/bench/bed10k.csv`), one tile.
pub const DEFAULT_BED_PARTICLES: f64 = 10_000.0;

/// Particles of one tile: the bed file's rows (`--bed` or `DEM_BENCH_BED`), else the shared
/// bed's 10,000.
fn tile_particles(args: &BenchArgs) -> anyhow::Result<f64> {
    let bed = args.bed.clone().or_else(|| std::env::var_os("DEM_BENCH_BED").map(PathBuf::from));
    match bed {
        Some(p) => {
            let bytes = std::fs::metadata(&p)
                .map_err(|e| InputError(format!("--bed {}: cannot read the bed file: {e}", p.display())))?
                .len() as f64;
            // the bed is read whole: its text and rows take a few times its size
            dem_core::guard::check_memory(format!("the bed file {}", p.display()), 4.0 * bytes)?;
            Ok(dem::bench::read_bed(&p).map_err(|e| InputError(format!("{e:#}")))?.len() as f64)
        }
        None => Ok(DEFAULT_BED_PARTICLES),
    }
}

/// Validates the arguments, refuses a bed above the memory limit, then runs the bench.
pub fn run(args: &BenchArgs) -> anyhow::Result<serde_json::Value> {
    if args.nx == 0 || args.ny == 0 {
        return Err(InputError(format!("--nx {} --ny {}: allowed: ≥ 1 tile on each axis", args.nx, args.ny)).into());
    }
    if args.threads == 0 {
        return Err(InputError("--threads 0: allowed: ≥ 1".into()).into());
    }
    let n = args.nx as f64 * args.ny as f64 * tile_particles(args)?;
    dem_core::guard::check_particle_count(n, &format!("the bench bed of {} × {} tiles", args.nx, args.ny))?;
    dem::bench::run(args)
}
