//! Input checks of coarse-graining: the error type of bad input ([`CgInputError`]), the
//! static checks of a `dem cg` config ([`validate_config`]), the work and memory estimates of
//! a grid ([`deposit_work`], [`grid_bytes`]) and the final check that nothing non-finite is
//! written ([`check_fields_finite`]).
//!
//! Decisions:
//! * Every bad input (config, dumps, a grid that does not fit the dumps' box, a grid above the
//!   memory limit) is refused before any field is computed or any file written; a run that
//!   exits with success wrote only finite numbers.
//! * Bad input carries a [`CgInputError`] (or a [`dem_core::MemoryLimit`]) in its error chain,
//!   so a front end can tell it from a run-time failure such as a full disk (`dem cg` exits
//!   with 2 for the former, 1 for the latter).
//! * Finite dumps can still overflow the sums (masses or velocities near 1e300): the fields are
//!   checked after the computation and such input is refused, naming the quantity and cell.

use crate::fields::{CgConfig, Fields, Grid, SUB_POINTS};
use crate::files::CgFilesConfig;
use crate::kernel::Kernel;
use crate::output::{column_value, columns};
use std::path::{Path, PathBuf};

/// Bad input to coarse-graining: a config key out of range, a malformed or non-finite dump,
/// a grid that does not fit the dumps. The message names the file, the key or line and column,
/// and what is allowed. `dem cg` exits with code 2 on it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct CgInputError(pub String);

impl std::fmt::Display for CgInputError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for CgInputError {}

/// A [`CgInputError`] as an `anyhow` error.
pub(crate) fn bad(msg: String) -> anyhow::Error {
    anyhow::Error::new(CgInputError(msg))
}

/// Marks an error as bad input with a prefix: kept as it is (with the prefix as context) when
/// its chain already holds a [`CgInputError`] or a [`dem_core::MemoryLimit`], otherwise turned
/// into a [`CgInputError`] with the whole chain in its message.
pub(crate) fn as_input(e: anyhow::Error, prefix: &str) -> anyhow::Error {
    let typed = e
        .chain()
        .any(|c| c.downcast_ref::<CgInputError>().is_some() || c.downcast_ref::<dem_core::MemoryLimit>().is_some());
    if typed {
        e.context(prefix.to_string())
    } else {
        bad(format!("{prefix}: {e:#}"))
    }
}

/// Estimated bytes per grid cell of a coarse-graining pass: four copies of the six linear
/// fields (208 bytes a cell each: the snapshot's fields, the time-average sum, the average and
/// a transient copy) and the output text (the fields CSV is about 1 kB a cell, the VTI about
/// 0.8 kB).
pub const BYTES_PER_CELL: f64 = 2500.0;

/// Most cell weights (kernel evaluations for the 2-D and 3-D Lucy kernel, which integrates
/// each cell with 4 points per axis) one deposit may touch: about 0.1 s of work and 160 MB of
/// buffer per thread. Wider kernels against finer cells are refused by [`CgConfig::grid`]:
/// they would run for hours (a kernel of 1 km over 1 mm cells would never finish).
pub const MAX_DEPOSIT_WORK: f64 = 1e7;

/// Cell weights one deposit touches at most (see [`MAX_DEPOSIT_WORK`]): per kept axis the
/// lattice cells overlapping the support, ⌊2c/h⌋ + 2, at most the axis' cells on a
/// non-periodic axis where out-of-grid cells are skipped (separable kernels and 1-D Lucy); for
/// the 2-D and 3-D Lucy kernel times the sub-cell quadrature points.
pub fn deposit_work(kernel: &Kernel, grid: &Grid) -> f64 {
    let c = kernel.support();
    let h = grid.spacing();
    let kept: Vec<usize> = (0..3).filter(|&a| !grid.average[a]).collect();
    let clamped = kernel.separable() || kept.len() <= 1;
    let mut work = 1.0;
    for &a in &kept {
        let mut m = (2.0 * c / h[a]).floor() + 2.0;
        if clamped && !grid.periodic[a] {
            m = m.min(grid.cells[a] as f64);
        }
        work *= m;
    }
    if !clamped {
        work *= (SUB_POINTS as f64).powi(kept.len() as i32);
    }
    work
}

/// Estimated peak memory of coarse-graining on a grid of `cells` (bytes): [`BYTES_PER_CELL`]
/// a cell, the per-chunk partial sums of [`compute_fields`](crate::fields::compute_fields) (up to 16 chunks of 208 bytes a
/// cell, fewer on large grids) and the deposit buffers of the worker threads (16 bytes per
/// weight of [`deposit_work`]). In f64, so a huge grid gives a huge estimate, never a wrapped one.
pub fn grid_bytes(cells: [usize; 3], deposit_work: f64) -> f64 {
    let n: f64 = cells.iter().map(|&c| c as f64).product();
    let chunks = (1e6 / n).floor().clamp(1.0, 16.0);
    let threads = rayon::current_num_threads().min(16) as f64;
    n * BYTES_PER_CELL + chunks * n * 208.0 + threads * deposit_work * 16.0
}

/// The checks of a `dem cg` config that need no dump (see the module docs); `file` is the
/// config's path, named in every message with the key.
///
/// Refused: no `[[snapshots]]`; an invalid kernel; a cell count of 0; a grid whose cell count
/// alone is above the memory limit (multiplied in f64 and with overflow checks, so
/// `[2^32, 2^32, 1]` is refused); `lo`/`hi` not finite or not lo < hi; a non-finite
/// `frame_offset`; no output; an unknown PNG quantity; a PNG profile on a grid that is not 1-D;
/// two outputs on one path, or an output on a dump or on the config itself; an output path
/// that is a folder.
pub fn validate_config(cfg: &CgFilesConfig, file: &Path) -> anyhow::Result<()> {
    let at = file.display();
    if cfg.snapshots.is_empty() {
        return Err(bad(format!(
            "{at}: no snapshots given; add at least one [[snapshots]] with `particles` and `contacts`"
        )));
    }
    let cg: &CgConfig = &cfg.cg;
    cg.kernel.validate().map_err(|e| bad(format!("{at}: [cg] {e}")))?;
    let mut cells = cg.cells;
    for a in 0..3 {
        let ax = ["x", "y", "z"][a];
        if cg.cells[a] == 0 {
            return Err(bad(format!(
                "{at}: [cg] cells = {:?}: cells[{a}] = 0 on axis {ax}; allowed: integers ≥ 1",
                cg.cells
            )));
        }
        if cg.average[a] {
            cells[a] = 1;
        }
    }
    let n: f64 = cells.iter().map(|&c| c as f64).product();
    dem_core::guard::check_memory(
        format!("{at}: [cg] cells = {:?}: a grid of {n:.0} cells", cg.cells),
        grid_bytes(cells, 0.0),
    )?;
    if cells.iter().try_fold(1usize, |p, &c| p.checked_mul(c)).is_none() {
        return Err(bad(format!("{at}: [cg] cells = {:?}: the number of cells overflows", cg.cells)));
    }
    for (key, v) in [("lo", cg.lo), ("hi", cg.hi), ("frame_offset", Some(cg.frame_offset))] {
        if let Some(v) = v {
            if v.iter().any(|x| !x.is_finite()) {
                return Err(bad(format!("{at}: [cg] {key} = {v:?} m; allowed: finite coordinates (m)")));
            }
        }
    }
    if let (Some(lo), Some(hi)) = (cg.lo, cg.hi) {
        for a in 0..3 {
            if !(hi[a] > lo[a] && (hi[a] - lo[a]).is_finite()) {
                return Err(bad(format!(
                    "{at}: [cg] lo = {lo:?}, hi = {hi:?} m: on axis {} hi must be greater than lo (and hi − lo finite)",
                    ["x", "y", "z"][a]
                )));
            }
        }
    }
    let o = &cfg.output;
    let outs: Vec<(&str, &PathBuf)> = [("vti", &o.vti), ("csv", &o.csv), ("png", &o.png)]
        .into_iter()
        .filter_map(|(k, p)| p.as_ref().map(|p| (k, p)))
        .collect();
    if outs.is_empty() {
        return Err(bad(format!(
            "{at}: [output]: nothing to write; set at least one of `vti`, `csv`, `png` (paths relative to the config's folder)"
        )));
    }
    let known = columns();
    for q in &o.png_quantities {
        if !known.iter().any(|k| k == q) {
            return Err(bad(format!(
                "{at}: [output] png_quantities: unknown quantity `{q}`; allowed: {}",
                known.join(", ")
            )));
        }
    }
    if o.png.is_some() && cells.iter().filter(|&&c| c > 1).count() != 1 {
        return Err(bad(format!(
            "{at}: [output] png: a PNG profile needs more than one cell on exactly one axis (the others averaged or of one cell); \
             [cg] cells = {:?}, average = {:?} give {cells:?}",
            cg.cells, cg.average
        )));
    }
    let same = |a: &Path, b: &Path| a == b || matches!((a.canonicalize(), b.canonicalize()), (Ok(x), Ok(y)) if x == y);
    for (k, (key, p)) in outs.iter().enumerate() {
        if p.is_dir() {
            return Err(bad(format!(
                "{at}: [output] {key} = {}: that is a folder; allowed: a file path",
                p.display()
            )));
        }
        for (key2, p2) in &outs[..k] {
            if same(p, p2) {
                return Err(bad(format!(
                    "{at}: [output] {key2} and {key} both write {}; allowed: a different file each",
                    p.display()
                )));
            }
        }
        for i in cfg.snapshots.iter().flat_map(|s| [&s.particles, &s.contacts]) {
            if same(p, i) {
                return Err(bad(format!(
                    "{at}: [output] {key} = {} would overwrite an input dump; allowed: a path that is not an input",
                    p.display()
                )));
            }
        }
        if same(p, file) {
            return Err(bad(format!("{at}: [output] {key} would overwrite the config itself")));
        }
    }
    Ok(())
}

/// Refuses fields holding a non-finite value in anything the outputs write (every CSV column,
/// the momentum density, the mean time), naming the first quantity and cell.
pub fn check_fields_finite(f: &Fields) -> anyhow::Result<()> {
    if !f.time.is_finite() {
        return Err(bad(format!(
            "cg: the mean time of the snapshots is {}; the dump times overflow",
            f.time
        )));
    }
    let names = columns();
    for c in 0..f.len() {
        let bad_value = names
            .iter()
            .map(|n| (n.as_str(), column_value(f, n, c).unwrap_or(f64::NAN)))
            .chain((0..3).map(|k| (["jx", "jy", "jz"][k], f.momentum[c][k])))
            .find(|(_, v)| !v.is_finite());
        if let Some((name, v)) = bad_value {
            let [i, j, k] = f.grid.ijk(c);
            let x = f.grid.centre(c);
            return Err(bad(format!(
                "cg: the coarse-grained `{name}` in cell ({i}, {j}, {k}) at ({}, {}, {}) m is {v}; nothing was written. \
                 The dump values are so large that the sums overflow (masses, velocities or forces near 1e300?)",
                x.x, x.y, x.z
            )));
        }
    }
    Ok(())
}
