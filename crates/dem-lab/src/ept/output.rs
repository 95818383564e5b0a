//! The files of a sweep, every one written atomically (a temporary name, `fsync`, a rename):
//! per-run CSVs, `flow_function.csv`, two PNG plots and `summary.json`. A killed `dem ept`
//! leaves each file either absent, as it was, or complete; a temporary left by a kill is
//! removed by the next sweep into the folder ([`remove_stale_temporaries`]).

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
fn png_atomic(path: &Path, draw: impl FnOnce(&Path) -> anyhow::Result<()>) -> anyhow::Result<()> {
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(PNG_TMP);
    let tmp = std::path::PathBuf::from(tmp);
    draw(&tmp)?;
    std::fs::File::open(&tmp)
        .and_then(|f| f.sync_all())
        .and_then(|_| std::fs::rename(&tmp, path))
        .with_context(|| format!("{}: cannot write", path.display()))
}

/// Whether `name` is a file name `dem ept` writes into its output folder (or, with `runs`, into
/// its `runs/` folder).
fn ours(name: &str, runs: bool) -> bool {
    let split = |n: &str, pre: &str, post: &str| n.strip_prefix(pre).and_then(|r| r.strip_suffix(post)).map(str::to_string);
    let run_like = |mid: Option<String>| {
        mid.and_then(|m| {
            m.split_once("_seed")
                .map(|(a, b)| !a.is_empty() && !b.is_empty() && b.chars().all(|c| c.is_ascii_digit()))
        })
        .unwrap_or(false)
    };
    if runs {
        return run_like(split(name, "sc", ".json"));
    }
    matches!(
        name,
        "flow_function.csv" | "flow_function.png" | "unconfined_stress_strain.png" | "summary.json" | "material.toml"
    ) || run_like(split(name, "run_sc", ".csv"))
}

/// Removes the temporaries of dem ept's own files (`<name>.tmp`, `<name>.png.tmp.png`) that a
/// killed sweep left in `out` and `out/runs`; any other file is left alone.
pub fn remove_stale_temporaries(out: &Path) {
    for (dir, runs) in [(out.to_path_buf(), false), (out.join(RUNS_DIR), true)] {
        let Ok(entries) = std::fs::read_dir(&dir) else {
            continue;
        };
        for e in entries.flatten() {
            let name = e.file_name().to_string_lossy().to_string();
            let base = name.strip_suffix(".tmp").or_else(|| name.strip_suffix(PNG_TMP));
            if base.is_some_and(|b| ours(b, runs)) && e.path().is_file() {
                let _ = std::fs::remove_file(e.path());
            }
        }
    }
}

/// Writes per-run CSVs, `flow_function.csv`, the two PNG plots and `summary.json` into `out`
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
        write_atomic(&out.join(format!("run_sc{:.0}_seed{}.csv", r.sigma_c, r.seed)), csv.as_bytes())?;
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
        "sigma_u_definition": "the unconfined stress is smoothed over test.smooth_strain; sigma_u is its first peak (a running maximum that stays the maximum for test.peak_drop_strain and drops by test.peak_drop within it) when that comes at most test.peak_drop_strain after the plateau onset, else (no_peak) the plateau onset (tangent modulus below test.plateau_modulus_fraction of the initial loading modulus); sigma_u_max is the global maximum, for comparison",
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
    use super::ours;

    #[test]
    fn only_our_names_count_as_ours() {
        for n in ["flow_function.csv", "summary.json", "run_sc5000_seed1.csv", "material.toml"] {
            assert!(ours(n, false), "{n}");
        }
        assert!(ours("sc0_seed17.json", true));
        for n in ["notes.csv", "run_sc_seed1.csv", "run_sc5_seedx.csv", "my.tmp"] {
            assert!(!ours(n, false), "{n}");
        }
        assert!(!ours("sc0_seed1.json", false));
    }
}
