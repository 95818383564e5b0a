//! # dem-io
//!
//! Scenario files ([`scenario`]), running them with stages and outputs ([`run`]), VTU/PVD output
//! for ParaView ([`vtu`]), checkpoints that resume bit for bit ([`checkpoint`]), the model
//! reference ([`models`]) and located error messages ([`locate`]).

pub mod checkpoint;
pub mod locate;
pub mod models;
pub mod rng;
pub mod run;
pub mod scenario;
pub mod vtu;

pub use locate::ScenarioError;
pub use scenario::{load, Scenario};

use std::io::Write;
use std::path::Path;

/// Writes `bytes` to `path` atomically: into `path.tmp` in the same folder, flushed to disk,
/// then renamed over `path`, so readers never see a half-written file.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    let tmp = std::path::PathBuf::from(tmp);
    {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
    }
    std::fs::rename(&tmp, path)
}
