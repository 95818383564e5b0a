//! # dem-io
//!
//! Scenario files ([`scenario`]), running them with stages and outputs ([`run`]), the output
//! folder's manifest and lock ([`outdir`]), VTU/PVD output for ParaView ([`vtu`]), checkpoints
//! that resume bit for bit ([`checkpoint`]), the model reference ([`models`]) and located error
//! messages ([`locate`]).

pub mod checkpoint;
pub mod locate;
pub mod models;
pub mod outdir;
pub mod rng;
pub mod run;
pub mod scenario;
pub mod vtu;

pub use locate::ScenarioError;
pub use scenario::{load, Scenario};

use std::io::Write;
use std::path::{Path, PathBuf};

/// The temporary file [`write_atomic`] writes before renaming it over `path`: `path` + `.tmp`.
pub fn tmp_path(path: &Path) -> PathBuf {
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    PathBuf::from(tmp)
}

/// An I/O error that names the file: "cannot write /x/y.vtu: Permission denied" (`verb` is
/// "write", "read", "create", ...). The error kind is kept.
pub fn io_error(verb: &str, path: &Path, e: std::io::Error) -> std::io::Error {
    std::io::Error::new(e.kind(), format!("cannot {verb} {}: {e}", path.display()))
}

/// Writes `bytes` to `path` atomically: into `path.tmp` in the same folder, flushed to disk,
/// then renamed over `path`, so readers never see a half-written file (a crash or SIGKILL
/// leaves at most a stale `path.tmp`, which the next write replaces). Errors name the file.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let tmp = tmp_path(path);
    let res = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()
    })();
    if let Err(e) = res {
        let _ = std::fs::remove_file(&tmp);
        return Err(io_error("write", path, e));
    }
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        io_error("write", path, e)
    })
}

/// Refuses to write a non-finite particle state: the first particle (in id order of its
/// array position) whose position, velocity, angular velocity, force or torque is NaN or
/// infinite, as a [`dem_core::BlowUp`] (exit code 3 in the `dem` command). `what` names the
/// output about to be written. The step's own blow-up guard normally stops a run earlier; this
/// is the writers' last line of defence, so no output file ever holds NaN or inf.
pub fn check_finite_state(sim: &dem_core::Simulation, what: &str) -> Result<(), dem_core::BlowUp> {
    check_finite_particles(&sim.particles, sim.step_count, sim.time, what)
}

/// [`check_finite_state`] of the particle arrays `p` at `step` and `time` (s).
pub fn check_finite_particles(p: &dem_core::Particles, step: u64, time: f64, what: &str) -> Result<(), dem_core::BlowUp> {
    use dem_core::BlowUpKind as K;
    let arrays: [(&str, &Vec<dem_core::Vec3>, K); 5] = [
        ("position", &p.pos, K::Position),
        ("velocity", &p.vel, K::Velocity),
        ("angular velocity", &p.omega, K::Velocity),
        ("force", &p.force, K::Force),
        ("torque", &p.torque, K::Force),
    ];
    for (name, a, kind) in arrays {
        let bad: Vec<usize> = (0..a.len()).filter(|&k| !a[k].iter().all(|x| x.is_finite())).collect();
        if let Some(&k) = bad.iter().min_by_key(|&&k| p.id.get(k).copied().unwrap_or(u64::MAX)) {
            let v = a[k];
            let value = v.iter().copied().find(|x| !x.is_finite()).unwrap_or(f64::NAN);
            return Err(dem_core::BlowUp {
                id: p.id.get(k).copied().unwrap_or(k as u64),
                step,
                time,
                kind,
                value,
                radius: p.radius.get(k).copied().unwrap_or(f64::NAN),
                count: bad.len(),
                cause: format!(
                    "the {name} is not finite; refusing to write {what} from this state (the last good checkpoint and snapshots \
                     are kept). Check the time step against the stability limit (`dem check`), overlaps at the start and \
                     missing wall laws"
                ),
            });
        }
    }
    if !time.is_finite() {
        return Err(dem_core::BlowUp {
            id: 0,
            step,
            time,
            kind: K::Position,
            value: time,
            radius: f64::NAN,
            count: 0,
            cause: format!("the simulated time is not finite; refusing to write {what}"),
        });
    }
    Ok(())
}
