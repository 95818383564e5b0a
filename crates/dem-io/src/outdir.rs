//! The output folder's safety rules: which folders a run may write ([`check_out_dir`],
//! [`check_run_dir`]), the manifest of the files dem wrote there ([`Manifest`]: the only files
//! dem ever deletes or replaces) and the lock that keeps two runs out of one folder
//! ([`OutLock`]).
//!
//! Decisions:
//!
//! - **Manifest** (`manifest.json`, written atomically): every file name dem writes in the
//!   folder is added to it *before* the file is created, so after any crash (SIGKILL included)
//!   every dem file in the folder, and every `NAME.tmp` of one, is listed. `dem run` into a
//!   folder of the same scenario and `--force` delete the listed files (and their `.tmp`) and
//!   nothing else: a user file is never deleted, whatever its name. Dem also refuses to replace
//!   an existing file that is not listed (a user's `series.csv`, `particles_000000000.vtu`):
//!   it names the file and asks to move it. A folder from a dem without manifests (a
//!   `scenario.toml`, no `manifest.json`) is taken as dem's for its fixed names
//!   (`scenario.toml`, `series.csv`, the PVDs, `checkpoint.ckpt`, `summary.json`; resume also
//!   adopts the snapshots its checkpoint names); its other files are left alone.
//! - **Lock** (`dem.lock`, the holder's pid): created with `O_EXCL` before anything in the
//!   folder changes, removed when the run ends. A second run on the folder exits with code 2
//!   naming the folder and the holder's pid. A lock whose pid is not running (no
//!   `/proc/<pid>`: the holder was killed) is taken over with a warning. Where `/proc` does not
//!   exist the holder cannot be checked and the lock is treated as held (the message says
//!   which file to delete). Two runs taking over one stale lock in the same instant can both
//!   succeed: the lock guards against mistakes, not against adversaries.
//! - **Unfinished runs**: `dem run` refuses a folder holding a checkpoint that is not the end
//!   of a finished run (its `summary.json` missing, `interrupted`, or at another step), naming
//!   the `dem resume` command; `--force` starts over.

use crate::run::{CHECKPOINT, SCENARIO_COPY, SUMMARY};
use crate::{checkpoint, tmp_path, write_atomic};
use std::collections::BTreeSet;
use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Name of the manifest in an output folder.
pub const MANIFEST: &str = "manifest.json";
/// Name of the lock file in an output folder.
pub const LOCK: &str = "dem.lock";

/// Why the output folder cannot be used (exit code 2 in the `dem` command).
#[derive(Debug)]
pub struct OutDirError(pub String);

impl std::fmt::Display for OutDirError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}
impl std::error::Error for OutDirError {}

/// Decides whether `dir` may receive the output of the scenario `text`, without changing
/// anything: a missing or empty folder, or one holding the output of the same scenario (its
/// `scenario.toml` equal to `text`), is accepted; any other non-empty folder only with `force`.
pub fn check_out_dir(dir: &Path, text: &str, force: bool) -> Result<(), OutDirError> {
    if !dir.exists() {
        return Ok(());
    }
    if !dir.is_dir() {
        return Err(OutDirError(format!("output folder {}: exists and is not a folder", dir.display())));
    }
    let entries: Vec<_> = fs::read_dir(dir)
        .map_err(|e| OutDirError(format!("output folder {}: cannot list it: {e}", dir.display())))?
        .filter_map(|e| e.ok())
        .collect();
    if entries.is_empty() || force {
        return Ok(());
    }
    match fs::read_to_string(dir.join(SCENARIO_COPY)) {
        Ok(t) if t == text => Ok(()),
        Ok(_) => Err(OutDirError(format!(
            "output folder {} holds the output of a different scenario (its {SCENARIO_COPY} differs); \
             choose another --out, or pass --force to write there (dem replaces only the files it wrote, listed in its {MANIFEST})",
            dir.display()
        ))),
        // a run killed while it started: only listed files (or none yet), the manifest, the lock
        Err(_) if only_dem_files(dir, &entries) => Ok(()),
        Err(_) => Err(OutDirError(format!(
            "output folder {} is not empty and is not a dem output folder; choose another --out, or pass --force \
             (dem then writes its own files there and leaves the others alone)",
            dir.display()
        ))),
    }
}

/// Is every entry of `dir` dem's: listed in its manifest (or a listed name's `.tmp`), the
/// manifest or the lock? False without a readable manifest.
fn only_dem_files(dir: &Path, entries: &[fs::DirEntry]) -> bool {
    if !dir.join(MANIFEST).is_file() {
        return false;
    }
    let Ok(m) = Manifest::load(dir) else {
        return false;
    };
    entries.iter().all(|e| {
        let n = e.file_name().to_string_lossy().to_string();
        let base = n.strip_suffix(".tmp").unwrap_or(&n);
        m.contains(base) || base == MANIFEST || n == LOCK
    })
}

/// The checks of `dem run` before it touches `dir`: no live lock ([`check_lock`]), then
/// [`check_out_dir`], then (without `force`) no unfinished run ([`check_unfinished`]).
pub fn check_run_dir(dir: &Path, text: &str, force: bool) -> Result<(), OutDirError> {
    check_lock(dir)?;
    check_out_dir(dir, text, force)?;
    if !force {
        check_unfinished(dir)?;
    }
    Ok(())
}

/// Refuses a folder holding a resumable checkpoint: one whose run did not finish (no
/// `summary.json`, or one that says `interrupted`, or a summary at another step than the
/// checkpoint). The message names the `dem resume` command and `--force`.
pub fn check_unfinished(dir: &Path) -> Result<(), OutDirError> {
    let ck = dir.join(CHECKPOINT);
    if !ck.is_file() {
        return Ok(());
    }
    let peek = checkpoint::peek(&ck);
    let summary: Option<serde_json::Value> = fs::read_to_string(dir.join(SUMMARY))
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok());
    if let (Some(s), Ok((step, _))) = (&summary, &peek) {
        if s["interrupted"] == serde_json::json!(false) && s["steps"].as_u64() == Some(*step) {
            return Ok(());
        }
    }
    if let Some(msg) = summary.as_ref().and_then(|s| s["failed"].as_str()) {
        let step = summary.as_ref().and_then(|s| s["failed_at_step"].as_u64()).unwrap_or(0);
        return Err(OutDirError(format!(
            "output folder {} holds a run that stopped on an error at step {step}:\n  {msg}\n\
             Resuming its last checkpoint would repeat that; fix the scenario and pass --force to start over \
             (deletes that run's output)",
            dir.display()
        )));
    }
    let at = match &peek {
        Ok((step, time)) => format!(" (its checkpoint is at step {step}, t = {time:.6} s)"),
        Err(e) => format!(" (its checkpoint cannot be read: {e:#})"),
    };
    Err(OutDirError(format!(
        "output folder {} holds an unfinished run{at}; `dem run` would start it over and lose it. \
         Continue it with:\n  dem resume {}\nor pass --force to start over (deletes that run's output)",
        dir.display(),
        ck.display()
    )))
}

/// A plain file name dem may list (no folder part, not `.` or `..`).
fn plain_name(n: &str) -> bool {
    !n.is_empty() && n != "." && n != ".." && !n.contains('/') && !n.contains('\\') && !n.contains('\0')
}

/// The files dem wrote in one output folder (see the module docs).
#[derive(Debug)]
pub struct Manifest {
    dir: PathBuf,
    files: BTreeSet<String>,
}

impl Manifest {
    /// Reads `dir/manifest.json` (an empty manifest where there is none).
    pub fn load(dir: &Path) -> Result<Self, OutDirError> {
        let path = dir.join(MANIFEST);
        let mut files = BTreeSet::new();
        match fs::read_to_string(&path) {
            Ok(t) => {
                let v: serde_json::Value = serde_json::from_str(&t).map_err(|e| {
                    OutDirError(format!(
                        "cannot read the manifest {}: {e}; it lists the files dem wrote in that folder: restore it, or delete it \
                         (dem then deletes none of the files there)",
                        path.display()
                    ))
                })?;
                for n in v["files"].as_array().into_iter().flatten().filter_map(|n| n.as_str()) {
                    if plain_name(n) {
                        files.insert(n.to_string());
                    } else {
                        tracing::warn!("{}: ignoring the entry `{n}` (not a file name in this folder)", path.display());
                    }
                }
            }
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(e) => return Err(OutDirError(format!("cannot read the manifest {}: {e}", path.display()))),
        }
        Ok(Self {
            dir: dir.to_path_buf(),
            files,
        })
    }

    /// Is `name` a file dem wrote here?
    pub fn contains(&self, name: &str) -> bool {
        self.files.contains(name)
    }

    /// The listed file names.
    pub fn files(&self) -> impl Iterator<Item = &str> {
        self.files.iter().map(String::as_str)
    }

    /// Refuses if any of `names` exists in the folder without being listed (a file dem did not
    /// write, which it would replace).
    pub fn check_free(&self, names: &[&str]) -> Result<(), OutDirError> {
        for n in names.iter().filter(|n| !n.is_empty()) {
            let p = self.dir.join(n);
            if !self.contains(n) && fs::symlink_metadata(&p).is_ok() {
                return Err(OutDirError(format!(
                    "{} exists and was not written by dem (it is not listed in {}); dem does not replace files it did not \
                     write: move it away, or choose another --out",
                    p.display(),
                    self.dir.join(MANIFEST).display()
                )));
            }
        }
        Ok(())
    }

    /// Lists `names` (after [`Manifest::check_free`]), writing the manifest when one is new.
    pub fn claim(&mut self, names: &[&str]) -> anyhow::Result<()> {
        self.check_free(names)?;
        self.adopt(names)
    }

    /// Lists `names` without checking them (files known to be dem's, e.g. named by a checkpoint).
    pub fn adopt(&mut self, names: &[&str]) -> anyhow::Result<()> {
        let mut new = false;
        for n in names.iter().filter(|n| !n.is_empty()) {
            if !plain_name(n) {
                anyhow::bail!("internal: `{n}` is not a file name");
            }
            new |= self.files.insert((*n).to_string());
        }
        if new {
            self.save()?;
        }
        Ok(())
    }

    fn save(&self) -> anyhow::Result<()> {
        let v = serde_json::json!({
            "about": "files written by dem in this folder: the only ones `dem run` and --force delete or replace",
            "writer": concat!("dem ", env!("CARGO_PKG_VERSION")),
            "files": self.files,
        });
        let text = serde_json::to_string_pretty(&v)?;
        write_atomic(&self.dir.join(MANIFEST), format!("{text}\n").as_bytes())?;
        Ok(())
    }

    /// Deletes stale temporary files (`NAME.tmp` of a listed `NAME`, and the manifest's own)
    /// left by a killed run.
    pub fn remove_stale_tmp(&self) -> anyhow::Result<()> {
        for n in self.files().chain([MANIFEST]) {
            remove_if_present(&tmp_path(&self.dir.join(n)))?;
        }
        Ok(())
    }

    /// Deletes every listed file (and its `.tmp`) and empties the manifest: the stale output
    /// of an earlier run. Files not listed are left alone.
    pub fn remove_all(&mut self) -> anyhow::Result<()> {
        self.remove_stale_tmp()?;
        for n in self.files() {
            remove_if_present(&self.dir.join(n))?;
        }
        self.files.clear();
        self.save()
    }
}

fn remove_if_present(p: &Path) -> anyhow::Result<()> {
    match fs::symlink_metadata(p) {
        Ok(m) if m.is_file() || m.file_type().is_symlink() => {
            fs::remove_file(p).map_err(|e| anyhow::anyhow!("cannot remove the stale {}: {e}", p.display()))
        }
        _ => Ok(()),
    }
}

/// Who holds a lock file.
enum Holder {
    /// A running process (or one that cannot be checked).
    Live(Option<u32>),
    /// A process that is not running any more.
    Dead(u32),
}

fn lock_holder(path: &Path) -> Holder {
    let text = fs::read_to_string(path).unwrap_or_default();
    let pid = text.split_whitespace().next().and_then(|w| w.parse::<u32>().ok());
    match pid {
        Some(p) if p != std::process::id() && Path::new("/proc/self").exists() && !Path::new(&format!("/proc/{p}")).exists() => {
            Holder::Dead(p)
        }
        Some(p) => Holder::Live(Some(p)),
        None => {
            // being written right now, or left empty by a crash: stale after a few seconds
            let old = fs::metadata(path)
                .and_then(|m| m.modified())
                .ok()
                .and_then(|t| t.elapsed().ok())
                .is_some_and(|d| d.as_secs() > 10);
            if old {
                Holder::Dead(0)
            } else {
                Holder::Live(None)
            }
        }
    }
}

fn held_error(dir: &Path, pid: Option<u32>) -> OutDirError {
    let lock = dir.join(LOCK);
    let who = pid.map(|p| format!("process {p}")).unwrap_or_else(|| "another process".into());
    OutDirError(format!(
        "output folder {} is in use: {who} is writing it (lock file {}); wait for it to end or choose another --out \
         (if no dem is running there, delete the lock file)",
        dir.display(),
        lock.display()
    ))
}

/// Refuses `dir` when another live process holds its lock (changes nothing).
pub fn check_lock(dir: &Path) -> Result<(), OutDirError> {
    let path = dir.join(LOCK);
    if fs::symlink_metadata(&path).is_err() {
        return Ok(());
    }
    match lock_holder(&path) {
        Holder::Live(pid) => Err(held_error(dir, pid)),
        Holder::Dead(_) => Ok(()),
    }
}

/// The lock of an output folder, held while a run writes it; removed on drop.
#[derive(Debug)]
pub struct OutLock {
    path: PathBuf,
}

impl OutLock {
    /// Takes the lock of the existing folder `dir` (see the module docs).
    pub fn acquire(dir: &Path) -> Result<Self, OutDirError> {
        let path = dir.join(LOCK);
        for _ in 0..3 {
            match fs::OpenOptions::new().write(true).create_new(true).open(&path) {
                Ok(mut f) => {
                    let me = std::process::id();
                    f.write_all(format!("{me}\n").as_bytes())
                        .and_then(|_| f.sync_all())
                        .map_err(|e| OutDirError(format!("cannot write the lock file {}: {e}", path.display())))?;
                    return Ok(Self { path });
                }
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => match lock_holder(&path) {
                    Holder::Live(pid) => return Err(held_error(dir, pid)),
                    Holder::Dead(pid) => {
                        tracing::warn!(
                            "{}: taking over the stale lock of process {pid}, which is not running (it was killed or crashed)",
                            path.display()
                        );
                        fs::remove_file(&path).map_err(|e| OutDirError(format!("cannot remove the stale lock {}: {e}", path.display())))?;
                    }
                },
                Err(e) => return Err(OutDirError(format!("cannot create the lock file {}: {e}", path.display()))),
            }
        }
        Err(held_error(dir, None))
    }
}

impl Drop for OutLock {
    fn drop(&mut self) {
        let mine = fs::read_to_string(&self.path)
            .ok()
            .and_then(|t| t.split_whitespace().next().and_then(|w| w.parse::<u32>().ok()))
            == Some(std::process::id());
        if mine {
            let _ = fs::remove_file(&self.path);
        }
    }
}
