//! Coarse-graining after the run, from dump files: the library side of the planned `dem cg`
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
//! read by [`load_config`] are taken relative to the file's folder.

use crate::fields::{CgConfig, Fields, TimeAverage};
use crate::output::{write_fields_csv, write_fields_profile_png};
use crate::snapshot::Snapshot;
use crate::vtk::{write_fields_vti, VtkFormat};
use anyhow::{bail, Context};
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
}

/// Reads a TOML config and makes its relative paths relative to the config file's folder.
pub fn load_config(path: &Path) -> anyhow::Result<CgFilesConfig> {
    let text = std::fs::read_to_string(path).with_context(|| format!("{}: cannot read the cg config", path.display()))?;
    let mut cfg: CgFilesConfig = toml::from_str(&text).with_context(|| format!("{}: invalid cg config", path.display()))?;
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
    Ok(cfg)
}

/// Coarse-grains the snapshots of `cfg` (time-averaged when several), writes the requested
/// outputs and returns the fields. Paths are used as given (see [`load_config`]).
pub fn cg_from_files(cfg: &CgFilesConfig) -> anyhow::Result<Fields> {
    if cfg.snapshots.is_empty() {
        bail!("cg: no snapshots given; add at least one [[snapshots]] with `particles` and `contacts`");
    }
    let mut avg = TimeAverage::new(cfg.cg.clone());
    for s in &cfg.snapshots {
        let snap = Snapshot::read_csv(&s.particles, &s.contacts)?;
        avg.push(&snap).with_context(|| format!("cg: snapshot {}", s.particles.display()))?;
    }
    let f = avg.finish()?;
    let o = &cfg.output;
    if let Some(p) = &o.vti {
        write_fields_vti(&f, p, o.format)?;
    }
    if let Some(p) = &o.csv {
        write_fields_csv(&f, p)?;
    }
    if let Some(p) = &o.png {
        let axes: Vec<usize> = (0..3).filter(|&a| f.grid.cells[a] > 1).collect();
        if axes.len() != 1 {
            bail!(
                "cg: a PNG profile needs more than one cell on exactly one axis; the grid has {:?}",
                f.grid.cells
            );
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

/// [`load_config`] then [`cg_from_files`]: what `dem cg CONFIG` runs.
pub fn cg_from_config_file(path: &Path) -> anyhow::Result<Fields> {
    cg_from_files(&load_config(path)?)
}
