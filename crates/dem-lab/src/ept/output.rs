//! The files of a sweep, every one written atomically (a temporary name, `fsync`, a rename):
//! per-run CSVs, `flow_function.csv`, two PNG plots and `summary.json`; each run's folder is
//! the output folder of its stage program's runner ([`super::point`]: `particles.pvd` and
//! `walls.pvd` list the snapshots at the start and at every stage end). Runs are
//! named by σc in Pa and the seed ([`run_name`]: `run_sc5000_seed1.csv`, `run_sc5000_seed1/`).
//! A killed `dem ept` leaves each file either absent, as it was, or complete; a temporary left
//! by a kill is removed by the next sweep into the folder ([`remove_stale_temporaries`]).

use super::store::RUNS_DIR;
use super::sweep::{Sweep, SweepState};
use crate::plot;
use anyhow::Context;
use std::path::Path;

/// Writes `bytes` to `path` through a temporary name and a rename; errors name the path.
pub use dem_io::write_atomic;

/// Suffix of the temporary a PNG is drawn into before its rename (the plot library picks the
/// image format from the extension, so the name ends in `.png`).
const PNG_TMP: &str = ".tmp.png";

/// Draws a PNG through `draw(tmp)` into a temporary beside `path`, then renames it.
pub(crate) fn png_atomic(path: &Path, draw: impl FnOnce(&Path) -> anyhow::Result<()>) -> anyhow::Result<()> {
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(PNG_TMP);
    let tmp = std::path::PathBuf::from(tmp);
    draw(&tmp)?;
    std::fs::File::open(&tmp)
        .and_then(|f| f.sync_all())
        .and_then(|_| std::fs::rename(&tmp, path))
        .with_context(|| format!("{}: cannot write", path.display()))
}

/// The name of the run at σc = `sigma_c` (Pa, rounded to whole pascals) and `seed`, shared by
/// its CSV (`<name>.csv`) and its snapshot folder (`<name>/`): `run_sc5000_seed1`.
pub fn run_name(sigma_c: f64, seed: u64) -> String {
    format!("run_sc{sigma_c:.0}_seed{seed}")
}

/// Name of the PVD time series of a run's particle snapshots, in its snapshot folder.
pub const PARTICLES_PVD: &str = "particles.pvd";

/// Name of the PVD time series of a run's wall snapshots, in its snapshot folder.
pub const WALLS_PVD: &str = "walls.pvd";

/// Which files of a folder an entry name belongs to.
#[derive(Clone, Copy, PartialEq)]
enum Folder {
    /// The output folder.
    Out,
    /// `runs/`, the stored runs.
    Runs,
    /// A run's snapshot folder.
    Snapshots,
}

/// Whether `name` has the form `<pre><σc>_seed<digits><post>`.
fn run_like(name: &str, pre: &str, post: &str) -> bool {
    name.strip_prefix(pre)
        .and_then(|r| r.strip_suffix(post))
        .and_then(|m| m.split_once("_seed"))
        .is_some_and(|(a, b)| !a.is_empty() && !b.is_empty() && b.chars().all(|c| c.is_ascii_digit()))
}

/// A step-named snapshot of the runner, `<kind>_<digits>.vtu` (kind `particles` or `walls`).
fn step_snapshot(name: &str, kind: &str) -> bool {
    name.strip_prefix(kind)
        .and_then(|r| r.strip_prefix('_'))
        .and_then(|r| r.strip_suffix(".vtu"))
        .is_some_and(|d| !d.is_empty() && d.chars().all(|c| c.is_ascii_digit()))
}

/// A step-named contact dump of the runner, `<kind>_<digits>.csv`.
fn step_dump(name: &str, kind: &str) -> bool {
    name.strip_prefix(kind)
        .and_then(|r| r.strip_prefix('_'))
        .and_then(|r| r.strip_suffix(".csv"))
        .is_some_and(|d| !d.is_empty() && d.chars().all(|c| c.is_ascii_digit()))
}

/// Whether `name` is a file name `dem ept` writes into the folder `folder`.
fn ours(name: &str, folder: Folder) -> bool {
    match folder {
        Folder::Runs => run_like(name, "sc", ".json"),
        Folder::Snapshots => {
            matches!(
                name,
                PARTICLES_PVD
                    | WALLS_PVD
                    | super::point::PROGRAM_FILE
                    | "scenario.toml"
                    | "series.csv"
                    | "summary.json"
                    | "checkpoint.ckpt"
                    | "manifest.json"
            ) || step_snapshot(name, "particles")
                || step_snapshot(name, "walls")
                || step_snapshot(name, "contacts")
                || name == "contacts.pvd"
                || step_dump(name, "cg_particles")
                || step_dump(name, "cg_contacts")
                || name
                    .strip_prefix("fill_seed")
                    .and_then(|r| r.strip_suffix(".csv"))
                    .is_some_and(|d| !d.is_empty() && d.chars().all(|c| c.is_ascii_digit()))
        }
        Folder::Out => {
            matches!(
                name,
                "flow_function.csv"
                    | "flow_function.png"
                    | "unconfined_stress_strain.png"
                    | "compressibility.png"
                    | "height_profile.png"
                    | "shear_band.png"
                    | "summary.json"
                    | "material.toml"
                    | "rate_check.csv"
                    | "rate_check.png"
                    | "plastic_vs_elastic.png"
                    | "rate_check.json"
            ) || run_like(name, "run_sc", ".csv")
        }
    }
}

/// Removes the temporaries of dem ept's own files (`<name>.tmp`, `<name>.png.tmp.png`) that a
/// killed sweep left in `out`, `out/runs` and the runs' snapshot folders; any other file is
/// left alone.
pub fn remove_stale_temporaries(out: &Path) {
    let mut dirs = vec![(out.to_path_buf(), Folder::Out), (out.join(RUNS_DIR), Folder::Runs)];
    if let Ok(entries) = std::fs::read_dir(out) {
        dirs.extend(
            entries
                .flatten()
                .filter(|e| run_like(&e.file_name().to_string_lossy(), "run_sc", "") && e.path().is_dir())
                .map(|e| (e.path(), Folder::Snapshots)),
        );
    }
    for (dir, folder) in dirs {
        let Ok(entries) = std::fs::read_dir(&dir) else {
            continue;
        };
        for e in entries.flatten() {
            let name = e.file_name().to_string_lossy().to_string();
            let base = name.strip_suffix(".tmp").or_else(|| name.strip_suffix(PNG_TMP));
            if base.is_some_and(|b| ours(b, folder)) && e.path().is_file() {
                let _ = std::fs::remove_file(e.path());
            }
        }
    }
}

/// The pictures drawn from the picture runs' contact dumps ([`super::bed_fields`]):
/// `height_profile.png` and `shear_band.png`, when at least one run has the dumps. A dump that
/// cannot be read is reported as a warning and left out.
fn write_field_pictures(s: &Sweep, out: &Path) -> anyhow::Result<()> {
    let (mut profiles, mut slices) = (Vec::new(), Vec::new());
    for r in &s.runs {
        let dir = out.join(run_name(r.sigma_c, r.seed));
        match super::bed_fields::height_profile(r, &dir) {
            Ok(Some(p)) => profiles.push(p),
            Ok(None) => {}
            Err(e) => tracing::warn!("{}: no height profile: {e:#}", dir.display()),
        }
        match super::bed_fields::shear_band(r, &dir) {
            Ok(Some(p)) => slices.push(p),
            Ok(None) => {}
            Err(e) => tracing::warn!("{}: no shear-band slice: {e:#}", dir.display()),
        }
    }
    if !profiles.is_empty() {
        png_atomic(&out.join("height_profile.png"), |p| {
            super::pictures::height_profile_png(p, &profiles)
        })?;
    }
    if !slices.is_empty() {
        png_atomic(&out.join("shear_band.png"), |p| super::pictures::shear_band_png(p, &slices))?;
    }
    Ok(())
}

/// Writes per-run CSVs, `flow_function.csv`, the PNG plots and `summary.json` into `out`
/// (the plots only when there is at least one finished run). `summary.json` records the
/// sweep's state: `"complete"`, or `"interrupted"` with the signal and the missing runs, and
/// every run's warnings (`"warnings"`).
pub fn write_outputs(s: &Sweep, out: &Path) -> anyhow::Result<()> {
    std::fs::create_dir_all(out).with_context(|| format!("{}: cannot create the output folder", out.display()))?;
    for r in &s.runs {
        let mut csv = String::from("stage,time_s,height_m,strain,sigma_v_pa,sigma_h_pa,porosity,coordination,kinetic_energy_j\n");
        for w in &r.rows {
            csv += &format!(
                "{},{:.9e},{:.9e},{:.6e},{:.6e},{:.6e},{:.6e},{:.4},{:.4e}\n",
                w.stage, w.time, w.height, w.strain, w.sigma_v, w.sigma_h, w.porosity, w.coordination, w.kinetic_energy
            );
        }
        write_atomic(&out.join(format!("{}.csv", run_name(r.sigma_c, r.seed))), csv.as_bytes())?;
    }
    let mut ff = String::from("sigma_c,sigma_u,ffc,sigma_u_std,sigma_u_cv,n\n");
    for f in &s.flow_function {
        ff += &format!(
            "{:.6e},{:.6e},{:.6e},{:.6e},{:.6e},{}\n",
            f.sigma_c, f.sigma_u, f.ffc, f.sigma_u_std, f.sigma_u_cv, f.n
        );
    }
    write_atomic(&out.join("flow_function.csv"), ff.as_bytes())?;
    if !s.runs.is_empty() {
        png_atomic(&out.join("flow_function.png"), |p| {
            plot::flow_function_png(p, &s.flow_function, &s.runs)
        })?;
        png_atomic(&out.join("unconfined_stress_strain.png"), |p| plot::stress_strain_png(p, &s.runs))?;
        png_atomic(&out.join("compressibility.png"), |p| {
            super::pictures::compressibility_png(p, &s.runs)
        })?;
        write_field_pictures(s, out)?;
    }
    let (state, signal, missing) = match &s.state {
        SweepState::Complete => ("complete", None, Vec::new()),
        SweepState::Interrupted { signal, missing } => (
            "interrupted",
            Some(*signal),
            missing
                .iter()
                .map(|(sc, seed)| serde_json::json!({ "sigma_c": sc, "seed": seed }))
                .collect(),
        ),
    };
    let warnings: Vec<String> = s
        .runs
        .iter()
        .flat_map(|r| {
            r.warnings
                .iter()
                .map(move |w| format!("σc = {} Pa, seed {}: {w}", r.sigma_c, r.seed))
        })
        .collect();
    let summary = serde_json::json!({
        "state": state,
        "warnings": warnings,
        "sigma_u_definition": "the unconfined stress is smoothed over test.smooth_strain; sigma_u is its first peak (a running maximum that stays the maximum for test.peak_drop_strain and drops by test.peak_drop within it) when that comes at most test.peak_drop_strain after the plateau onset and the mean stress over test.plateau_strain after it is at least test.softening_drop below it (a brittle failure), else (no_peak) the plateau stress: the mean smoothed stress over test.plateau_strain from the plateau onset (the tangent modulus below test.plateau_modulus_fraction of the steepest loading modulus); sigma_u_max is the global maximum, for comparison",
        "signal": signal,
        "finished_runs": s.runs.len(),
        "total_runs": s.runs.len() + missing.len(),
        "missing_runs": missing,
        "reused_runs": s.reused,
        "continue": "run the same `dem ept` command again with the same --out: finished runs (runs/*.json) are kept, the rest are computed",
        "runs": s.runs,
        "flow_function": s.flow_function,
        "slope": s.slope,
        "intercept_pa": s.intercept,
        "micro_fit": { "slope": s.micro_fit.0, "intercept": s.micro_fit.1, "r2": s.micro_fit.2,
                        "x": "(1 - porosity_consolidated) * coordination_at_peak", "y": "sigma_u d^2 / pull_off_at_peak" },
        "wall_seconds": s.wall_seconds,
    });
    write_atomic(&out.join("summary.json"), serde_json::to_string_pretty(&summary)?.as_bytes())?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::{ours, run_name, Folder};

    #[test]
    fn only_our_names_count_as_ours() {
        for n in ["flow_function.csv", "summary.json", "run_sc5000_seed1.csv", "material.toml"] {
            assert!(ours(n, Folder::Out), "{n}");
        }
        assert!(ours("sc0_seed17.json", Folder::Runs));
        for n in ["notes.csv", "run_sc_seed1.csv", "run_sc5_seedx.csv", "my.tmp"] {
            assert!(!ours(n, Folder::Out), "{n}");
        }
        assert!(!ours("sc0_seed1.json", Folder::Out));
        for n in [
            "particles.pvd",
            "walls.pvd",
            "particles_000001200.vtu",
            "walls_000000000.vtu",
            "program.toml",
            "fill_seed12.csv",
            "series.csv",
            "checkpoint.ckpt",
        ] {
            assert!(ours(n, Folder::Snapshots), "{n}");
        }
        for n in [
            "fill_particles.vtu",
            "particles_.vtu",
            "particles_12a.vtu",
            "fill_seed.csv",
            "notes.csv",
            "my.pvd",
        ] {
            assert!(!ours(n, Folder::Snapshots), "{n}");
        }
    }

    #[test]
    fn runs_are_named_by_the_stress_in_pascals() {
        assert_eq!(run_name(5.0e3, 1), "run_sc5000_seed1");
        assert_eq!(run_name(2.0e4, 17), "run_sc20000_seed17");
    }
}
