//! Failures a run must stop on, with what a user needs to fix them: blow-ups (non-finite or
//! runaway particles) and allocations too large for the machine.
//!
//! Both are typed errors carried through `anyhow`, so a front end can tell them apart with
//! `downcast_ref` (the `dem` command exits with code 3 on a [`BlowUp`] and 2 on a
//! [`MemoryLimit`]).

use std::fmt;

/// Which quantity of a particle went wrong.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BlowUpKind {
    /// The position is NaN or infinite.
    Position,
    /// The velocity or angular velocity is NaN or infinite.
    Velocity,
    /// The force or torque is NaN or infinite.
    Force,
    /// The particle moved more than the allowed fraction of its radius in one step.
    Displacement,
}

impl BlowUpKind {
    fn name(self) -> &'static str {
        match self {
            Self::Position => "position",
            Self::Velocity => "velocity",
            Self::Force => "force",
            Self::Displacement => "displacement per step",
        }
    }
}

/// A particle whose state became non-finite or moved too far in one step. The simulation
/// stops before any output is written from the broken state.
#[derive(Clone, Debug)]
pub struct BlowUp {
    /// Stable id of the first offending particle (in id order).
    pub id: u64,
    /// Step at which it was detected (the step being taken).
    pub step: u64,
    /// Simulated time at the end of that step (s).
    pub time: f64,
    /// The quantity that failed.
    pub kind: BlowUpKind,
    /// The offending value: the largest component (m, m/s or N), or the displacement (m).
    pub value: f64,
    /// The particle's radius (m).
    pub radius: f64,
    /// Number of particles that failed the same check at this step.
    pub count: usize,
    /// Likely cause, in words.
    pub cause: String,
}

impl fmt::Display for BlowUp {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "blow-up at step {} (t = {:.6e} s): particle id {} has {} = {:e}",
            self.step,
            self.time,
            self.id,
            self.kind.name(),
            self.value
        )?;
        if self.kind == BlowUpKind::Displacement {
            write!(f, " m (radius {:e} m)", self.radius)?;
        }
        if self.count > 1 {
            write!(f, "; {} particles failed this check", self.count)?;
        }
        write!(f, ". Likely cause: {}", self.cause)
    }
}

impl std::error::Error for BlowUp {}

/// A planned allocation above the memory limit.
#[derive(Clone, Debug)]
pub struct MemoryLimit {
    /// What would be allocated, in words (e.g. "500000000 particles").
    pub what: String,
    /// Estimated bytes.
    pub bytes: f64,
    /// The limit in force (bytes).
    pub limit: f64,
}

impl fmt::Display for MemoryLimit {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} would need about {} of memory, above the limit of {} (half the physical memory by default); \
             reduce the size, or raise the limit with the environment variable {MEMORY_LIMIT_ENV} (bytes, e.g. 64e9)",
            self.what,
            human_bytes(self.bytes),
            human_bytes(self.limit)
        )
    }
}

impl std::error::Error for MemoryLimit {}

/// Invalid input found by a library (a material file, a configuration, a dump): the command
/// line reports it with exit code 2, like a scenario error. The message names the file, the
/// key and the allowed range.
#[derive(Clone, Debug)]
pub struct BadInput(pub String);

impl fmt::Display for BadInput {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for BadInput {}

/// Environment variable that overrides the memory limit (bytes; accepts `64e9`).
pub const MEMORY_LIMIT_ENV: &str = "DEM_MEMORY_LIMIT";

/// Estimated bytes per particle of a running simulation: the particle arrays, the packed
/// copies of the force pass, the build positions and about 40 neighbour pairs with a 9-word
/// history each (a generous upper bound for dense beds).
pub const BYTES_PER_PARTICLE: f64 = 2000.0;

/// Formats a byte count as "1.23 GB".
pub fn human_bytes(b: f64) -> String {
    if b >= 1e12 {
        format!("{:.2} TB", b / 1e12)
    } else if b >= 1e9 {
        format!("{:.2} GB", b / 1e9)
    } else if b >= 1e6 {
        format!("{:.1} MB", b / 1e6)
    } else {
        format!("{:.0} kB", b / 1e3)
    }
}

/// Physical memory of this machine (bytes), from `/proc/meminfo`; 8 GB where unknown.
pub fn physical_memory() -> f64 {
    let fallback = 8e9;
    let Ok(text) = std::fs::read_to_string("/proc/meminfo") else {
        return fallback;
    };
    text.lines()
        .find(|l| l.starts_with("MemTotal:"))
        .and_then(|l| l.split_whitespace().nth(1))
        .and_then(|kb| kb.parse::<f64>().ok())
        .map(|kb| kb * 1024.0)
        .unwrap_or(fallback)
}

/// The memory limit in force (bytes): `DEM_MEMORY_LIMIT` when set to a positive number,
/// otherwise half the physical memory.
pub fn memory_limit() -> f64 {
    if let Ok(v) = std::env::var(MEMORY_LIMIT_ENV) {
        if let Ok(x) = v.trim().parse::<f64>() {
            if x > 0.0 && x.is_finite() {
                return x;
            }
        }
    }
    0.5 * physical_memory()
}

/// Refuses an allocation of about `bytes` (described by `what`) above [`memory_limit`].
/// Non-finite estimates are refused too.
pub fn check_memory(what: impl Into<String>, bytes: f64) -> Result<(), MemoryLimit> {
    let limit = memory_limit();
    if !(bytes.is_finite() && bytes <= limit) {
        return Err(MemoryLimit {
            what: what.into(),
            bytes: if bytes.is_finite() { bytes } else { f64::INFINITY },
            limit,
        });
    }
    Ok(())
}

/// Refuses `n` particles whose estimated footprint ([`BYTES_PER_PARTICLE`] each) is above
/// the limit.
pub fn check_particle_count(n: f64, what: &str) -> Result<(), MemoryLimit> {
    check_memory(format!("{what} ({n:.0} particles)"), n * BYTES_PER_PARTICLE)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn huge_counts_are_refused_with_the_estimate() {
        let e = check_particle_count(1e12, "particles source 1").unwrap_err();
        let msg = e.to_string();
        assert!(msg.contains("1000000000000 particles"), "{msg}");
        assert!(msg.contains("TB"), "{msg}");
        assert!(msg.contains(MEMORY_LIMIT_ENV), "{msg}");
        assert!(check_particle_count(1e4, "bed").is_ok());
        assert!(check_memory("nan", f64::NAN).is_err());
    }

    #[test]
    fn blow_up_message_names_particle_step_and_cause() {
        let b = BlowUp {
            id: 42,
            step: 7,
            time: 7e-6,
            kind: BlowUpKind::Displacement,
            value: 1e-3,
            radius: 1e-4,
            count: 3,
            cause: "the time step is too large".into(),
        };
        let m = b.to_string();
        for s in ["particle id 42", "step 7", "displacement", "3 particles", "time step"] {
            assert!(m.contains(s), "{m}");
        }
    }
}
