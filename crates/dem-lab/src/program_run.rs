//! Running a lab test's stage program in its own folder with the scenario runner of `dem-io`:
//! the program's files are written beside the runner's output, a finished run is read back, an
//! interrupted one of the same program is continued from its checkpoint (bit for bit), anything
//! else is run afresh.

use anyhow::Context;
use dem_io::run::{Outcome, Progress, Runner};
use std::path::Path;
use std::sync::atomic::AtomicUsize;

/// Name of the program file in a test's folder.
pub const PROGRAM_FILE: &str = "program.toml";

/// The run's `summary.json`, if it is readable.
pub fn summary(dir: &Path) -> Option<serde_json::Value> {
    let t = std::fs::read_to_string(dir.join(dem_io::run::SUMMARY)).ok()?;
    serde_json::from_str(&t).ok()
}

/// Writes `files` ((name, text) pairs; the first is the program, [`PROGRAM_FILE`] by
/// convention) into `dir`, only where they differ, then runs, continues or reads back the run of
/// the program there (see the module docs). Returns `Some(signal)` when a signal in `stop`
/// stopped the run after it wrote a checkpoint, `None` when the run has finished (now or before).
pub fn run_in_folder(
    dir: &Path,
    files: &[(&str, &str)],
    stop: &AtomicUsize,
    progress: &mut dyn FnMut(&Progress<'_>),
) -> anyhow::Result<Option<usize>> {
    let (program_name, program_text) = *files.first().context("run_in_folder: no program")?;
    std::fs::create_dir_all(dir).with_context(|| format!("{}: cannot create the test folder", dir.display()))?;
    for (name, text) in files {
        let path = dir.join(name);
        if std::fs::read_to_string(&path).ok().as_deref() != Some(*text) {
            dem_io::write_atomic(&path, text.as_bytes())?;
        }
    }
    let path = dir.join(program_name);
    let ours = std::fs::read_to_string(dir.join(dem_io::run::SCENARIO_COPY)).ok().as_deref() == Some(program_text);
    let s = summary(dir);
    let finished = ours
        && s.as_ref()
            .is_some_and(|s| s["interrupted"] == false && s.get("failed").is_none() && s["stages"].is_array());
    if finished {
        return Ok(None);
    }
    let ck_path = dir.join(dem_io::run::CHECKPOINT);
    let resumable = ours && s.as_ref().is_some_and(|s| s["interrupted"] == true) && ck_path.is_file();
    let mut runner = if resumable {
        let ck = dem_io::checkpoint::read(&ck_path)?;
        Runner::resume(ck, dir)?
    } else {
        let sc = dem_io::load(&path)?;
        dem_io::run::check_out_dir(dir, &sc.text, true)?;
        Runner::new(sc, &path, dir)?
    };
    Ok(match runner.run(stop, progress)? {
        Outcome::Finished(_) => None,
        Outcome::Interrupted { signal, .. } => Some(signal),
    })
}

/// The columns `names` of `dir/series.csv`, one vector of values per row (in `names` order).
pub fn read_columns(dir: &Path, names: &[&str]) -> anyhow::Result<Vec<Vec<f64>>> {
    let path = dir.join(dem_io::run::SERIES);
    let text = std::fs::read_to_string(&path).with_context(|| format!("{}: cannot read", path.display()))?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().context("series.csv is empty")?.split(',').collect();
    let idx: Vec<usize> = names
        .iter()
        .map(|c| {
            header
                .iter()
                .position(|h| h == c)
                .with_context(|| format!("{}: no column `{c}`", path.display()))
        })
        .collect::<anyhow::Result<_>>()?;
    let mut rows = Vec::new();
    for l in lines {
        let f: Vec<&str> = l.split(',').collect();
        let row = idx
            .iter()
            .map(|&i| {
                f.get(i)
                    .and_then(|s| s.parse::<f64>().ok())
                    .with_context(|| format!("{}: row `{l}`: column {i} unreadable", path.display()))
            })
            .collect::<anyhow::Result<Vec<f64>>>()?;
        rows.push(row);
    }
    Ok(rows)
}

/// One row of `events.csv`.
#[derive(Clone, Debug, PartialEq)]
pub struct Event {
    /// Step.
    pub step: u64,
    /// Simulated time (s).
    pub time: f64,
    /// What happened, e.g. a bond's failure mode (`tensile`, `compressive`, `shear`).
    pub kind: String,
    /// The two particle ids, as the hook reports them.
    pub ids: [u64; 2],
    /// Position (m), e.g. the bond mid-point.
    pub pos: [f64; 3],
}

/// The rows of `dir/events.csv` (none when the file is missing: a run without hooks).
pub fn read_events(dir: &Path) -> anyhow::Result<Vec<Event>> {
    let path = dir.join(dem_io::run::EVENTS);
    let Ok(text) = std::fs::read_to_string(&path) else {
        return Ok(Vec::new());
    };
    let mut out = Vec::new();
    for l in text.lines().skip(1) {
        let f: Vec<&str> = l.split(',').collect();
        let bad = || format!("{}: row `{l}` unreadable", path.display());
        let num = |i: usize| f.get(i).and_then(|s| s.parse::<f64>().ok()).with_context(bad);
        let id = |i: usize| f.get(i).and_then(|s| s.parse::<u64>().ok()).with_context(bad);
        out.push(Event {
            step: id(0)?,
            time: num(1)?,
            kind: f.get(3).with_context(bad)?.to_string(),
            ids: [id(4)?, id(5)?],
            pos: [num(6)?, num(7)?, num(8)?],
        });
    }
    Ok(out)
}
