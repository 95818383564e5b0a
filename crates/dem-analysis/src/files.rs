//! Coarse-graining after the run, from dump files: the library side of the `dem cg`
//! subcommand.
//!
//! A config (TOML) names the snapshot dumps (written by [`Snapshot::write_csv`]), the grid and
//! kernel ([`CgConfig`]) and the outputs:
//!
//! ```toml
//! [[snapshots]]
//! particles = "out/particles_000100.csv"
//! contacts = "out/contacts_000100.csv"
//!
//! [cg]
//! kernel = { type = "gaussian", width = 5e-4 }
//! cells = [1, 1, 40]
//! average = [true, true, false]
//! lo = [0.0, 0.0, -0.002]
//! hi = [0.025, 0.025, 0.018]
//!
//! [output]
//! vti = "cg.vti"
//! csv = "cg.csv"
//! png = "szz.png"
//! png_quantities = ["s_zz"]
//! format = "binary"
//! ```
//!
//! Several snapshots are averaged in time ([`TimeAverage`]). Relative paths in a config file
//! read by [`load_config`] are taken relative to the file's folder; the folders of the outputs
//! are created when missing.
//!
//! Every key is checked before any work ([`validate_config`], [`CgConfig::grid`]) and the dumps
//! are read strictly ([`Snapshot::read_csv`]); bad input is refused with a
//! [`CgInputError`](crate::validate::CgInputError) naming the file and key (or line and
//! column), and nothing non-finite is ever written ([`check_fields_finite`]).

use crate::fields::{CgConfig, Fields, Grid, TimeAverage};
use crate::output::{write_fields_csv, write_fields_profile_png};
use crate::snapshot::Snapshot;
use crate::validate::{as_input, bad, check_fields_finite, validate_config};
use crate::vtk::{write_fields_vti, VtkFormat};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The two dump files of one snapshot.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SnapshotFiles {
    /// Particle dump (CSV).
    pub particles: PathBuf,
    /// Contact dump (CSV).
    pub contacts: PathBuf,
}

/// What to write; every output is optional.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CgOutput {
    /// VTK ImageData file of all fields.
    #[serde(default)]
    pub vti: Option<PathBuf>,
    /// Encoding of the VTI file (default binary).
    #[serde(default)]
    pub format: VtkFormat,
    /// CSV table of all fields.
    #[serde(default)]
    pub csv: Option<PathBuf>,
    /// PNG plot of a 1-D profile (the grid must have more than one cell on exactly one axis).
    #[serde(default)]
    pub png: Option<PathBuf>,
    /// Quantities to plot (CSV column names, e.g. `s_zz`, `density`); default `["s_zz"]`.
    #[serde(default)]
    pub png_quantities: Vec<String>,
}

/// A `dem cg` config: snapshots, grid and kernel, outputs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CgFilesConfig {
    /// Snapshots to coarse-grain and average in time (at least one).
    pub snapshots: Vec<SnapshotFiles>,
    /// Grid, kernel, averaging and frame.
    pub cg: CgConfig,
    /// Outputs.
    #[serde(default)]
    pub output: CgOutput,
    /// The config file it was read from ([`load_config`] sets it), named in the messages of
    /// checks that need the dumps; not a key of the file.
    #[serde(skip)]
    pub source: Option<PathBuf>,
}

/// Reads a TOML config, makes its relative paths relative to the config file's folder and
/// checks it ([`validate_config`]): every error is a
/// [`CgInputError`](crate::validate::CgInputError) (or a [`dem_core::MemoryLimit`]) naming the
/// file and the key.
pub fn load_config(path: &Path) -> anyhow::Result<CgFilesConfig> {
    let text = std::fs::read_to_string(path).map_err(|e| bad(format!("{}: cannot read the cg config: {e}", path.display())))?;
    let mut cfg: CgFilesConfig = toml::from_str(&text).map_err(|e| bad(format!("{}: invalid cg config: {e}", path.display())))?;
    let base = path.parent().unwrap_or(Path::new(""));
    let fix = |p: &mut PathBuf| {
        if p.is_relative() {
            *p = base.join(&*p);
        }
    };
    for s in cfg.snapshots.iter_mut() {
        fix(&mut s.particles);
        fix(&mut s.contacts);
    }
    for p in [&mut cfg.output.vti, &mut cfg.output.csv, &mut cfg.output.png]
        .into_iter()
        .flatten()
    {
        fix(p);
    }
    validate_config(&cfg, path)?;
    cfg.source = Some(path.to_path_buf());
    Ok(cfg)
}

/// Coarse-grains the snapshots of `cfg` (time-averaged when several), writes the requested
/// outputs and returns the fields. Paths are used as given (see [`load_config`]).
///
/// Order, so that bad input costs no work and leaves no file: every dump is read and checked
/// ([`Snapshot::read_csv`]) and the grid resolved against its box first (all snapshots must
/// give the same grid) and the output paths checked; then the fields are computed (the dumps
/// are read a second time, so that memory holds one snapshot at a time) and checked to be
/// finite ([`check_fields_finite`]); then the output folders are created (when missing) and the
/// outputs written. Bad input (and an output folder that cannot be created) is a
/// [`CgInputError`](crate::validate::CgInputError) or a [`dem_core::MemoryLimit`] in the error
/// chain; a failure to write an output is neither (it names the path).
pub fn cg_from_files(cfg: &CgFilesConfig) -> anyhow::Result<Fields> {
    if cfg.snapshots.is_empty() {
        return Err(bad(
            "cg: no snapshots given; add at least one [[snapshots]] with `particles` and `contacts`".into(),
        ));
    }
    let o = &cfg.output;
    let source = cfg.source.as_deref().unwrap_or(Path::new("cg config")).display();
    let mut first: Option<(Grid, &Path)> = None;
    for s in &cfg.snapshots {
        let snap = Snapshot::read_csv(&s.particles, &s.contacts)?;
        let grid = cfg
            .cg
            .grid(&snap.domain)
            .map_err(|e| as_input(e, &format!("{}: [cg] on the box of the dump {}", source, s.particles.display())))?;
        match &first {
            None => first = Some((grid, &s.particles)),
            Some((g0, p0)) if *g0 != grid => {
                return Err(bad(format!(
                    "{}: this snapshot's box gives the grid {:?}..{:?} m, the first snapshot {} gives {:?}..{:?} m; \
                     snapshots averaged in time need one grid: set [cg] lo and hi",
                    s.particles.display(),
                    grid.lo.as_slice(),
                    grid.hi.as_slice(),
                    p0.display(),
                    g0.lo.as_slice(),
                    g0.hi.as_slice()
                )))
            }
            Some(_) => {}
        }
    }
    // The output folders: refused now when an existing ancestor is not a folder, created only
    // once the fields are known to be finite (bad input leaves no folder behind).
    for p in o.paths() {
        if let Some(dir) = p.parent() {
            if let Some(a) = dir.ancestors().find(|a| a.exists()) {
                if !a.is_dir() {
                    return Err(bad(format!(
                        "{}: cannot create the output folder {}: {} is not a folder",
                        p.display(),
                        dir.display(),
                        a.display()
                    )));
                }
            }
        }
    }
    let mut avg = TimeAverage::new(cfg.cg.clone());
    for s in &cfg.snapshots {
        let snap = Snapshot::read_csv(&s.particles, &s.contacts)?;
        avg.push(&snap)
            .map_err(|e| as_input(e, &format!("cg: snapshot {}", s.particles.display())))?;
    }
    let f = avg.finish()?;
    check_fields_finite(&f)?;
    for p in o.paths() {
        if let Some(dir) = p.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(|e| bad(format!("{}: cannot create the output folder: {e}", dir.display())))?;
        }
    }
    if let Some(p) = &o.vti {
        write_fields_vti(&f, p, o.format)?;
    }
    if let Some(p) = &o.csv {
        write_fields_csv(&f, p)?;
    }
    if let Some(p) = &o.png {
        let axes: Vec<usize> = (0..3).filter(|&a| f.grid.cells[a] > 1).collect();
        if axes.len() != 1 {
            return Err(bad(format!(
                "cg: a PNG profile needs more than one cell on exactly one axis; the grid has {:?}",
                f.grid.cells
            )));
        }
        let q = if o.png_quantities.is_empty() {
            vec!["s_zz".to_string()]
        } else {
            o.png_quantities.clone()
        };
        write_fields_profile_png(&f, axes[0], &q, p)?;
    }
    Ok(f)
}

impl CgOutput {
    /// The output files the config names, in the order VTI, CSV, PNG.
    pub fn paths(&self) -> Vec<&Path> {
        [&self.vti, &self.csv, &self.png]
            .into_iter()
            .flatten()
            .map(|p| p.as_path())
            .collect()
    }
}

/// [`load_config`] then [`cg_from_files`]: what `dem cg CONFIG` runs.
pub fn cg_from_config_file(path: &Path) -> anyhow::Result<Fields> {
    cg_from_files(&load_config(path)?)
}
