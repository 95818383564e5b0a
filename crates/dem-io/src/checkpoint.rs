//! Checkpoints: everything needed to continue a run bit for bit.
//!
//! File layout (little endian):
//!
//! | bytes | content |
//! |---|---|
//! | 8 | magic `DEMCKPT\n` |
//! | 4 | format version ([`FORMAT_VERSION`]) |
//! | 4 | reserved (0) |
//! | 8 | payload length in bytes |
//! | n | payload: [`Checkpoint`] in `bincode` 1 (f64 as raw IEEE-754 bits: exact) |
//! | 8 | FNV-1a 64 of the payload |
//!
//! The file is written to `NAME.tmp` and renamed over `NAME`, so a crash never leaves a
//! half-written checkpoint. Reading checks the magic, the version (an incompatible version is
//! refused with a clear message before the payload is touched) and the checksum.

use crate::write_atomic;
use dem_core::simulation::NeighbourSnapshot;
use dem_core::{Particles, Simulation, Timers, Vec3, WallLoad};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The magic bytes that open every checkpoint file.
pub const MAGIC: &[u8; 8] = b"DEMCKPT\n";

/// Version of the checkpoint layout this build reads and writes. Bump on any change of
/// [`Checkpoint`] or of what the simulation state contains.
pub const FORMAT_VERSION: u32 = 1;

/// Progress through the scenario's stages and outputs (so a resumed run continues them exactly).
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct RunState {
    /// Index of the current stage (= number of stages when finished).
    pub stage: usize,
    /// Step count at which the current stage began.
    pub stage_start_step: u64,
    /// Simulated time at which the current stage began (s).
    pub stage_start_time: f64,
    /// Largest kinetic energy seen at the checks of the current stage (J).
    pub stage_peak_ke: f64,
    /// Finished stages: (name, end step, end time (s), why it ended).
    pub finished: Vec<(String, u64, f64, String)>,
    /// PVD entries written so far: (time (s), particle file, wall file or "").
    pub snapshots: Vec<(f64, String, String)>,
    /// Next output time (s) for interval-based VTU, CSV and checkpoint output.
    pub next_time: [f64; 3],
    /// Step of the last VTU snapshot, CSV row and checkpoint (u64::MAX: none yet).
    pub last_step: [u64; 3],
}

/// The complete state of a run at a step boundary.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Checkpoint {
    /// Version of the `dem` crates that wrote it.
    pub writer: String,
    /// The scenario file name as given when the run started.
    pub scenario_name: String,
    /// Absolute directory of the scenario file (relative particle files resolve from it).
    pub scenario_dir: String,
    /// A copy of the scenario text.
    pub scenario_text: String,
    /// Simulated time (s).
    pub time: f64,
    /// Steps taken.
    pub step_count: u64,
    /// Time step (s).
    pub dt: f64,
    /// Neighbour skin (m).
    pub skin: f64,
    /// Every particle array, in the simulation's current (cell-sorted) order.
    pub particles: Particles,
    /// Neighbour lists, contact history and wall-contact history.
    pub neighbours: NeighbourSnapshot,
    /// `Wall::state` of each wall.
    pub wall_states: Vec<Vec<f64>>,
    /// Last wall loads, force then torque (N, N·m), read by wall controllers.
    pub wall_loads: Vec<[f64; 6]>,
    /// `ForceHook::state` of each hook.
    pub hook_states: Vec<Vec<f64>>,
    /// Pairs excluded from the contact laws (stable ids).
    pub excluded: Vec<(u64, u64)>,
    /// Pending forced rebuild.
    pub force_rebuild: bool,
    /// Per-phase timers so far.
    pub timers: Timers,
    /// Stage and output progress.
    pub run: RunState,
    /// State of the particle generator.
    pub rng_state: u64,
    /// `Simulation::state_hash` at the checkpoint, verified after restoring.
    pub state_hash: u64,
    /// Wall-clock seconds spent in the run before this checkpoint.
    pub wall_seconds: f64,
}

impl Checkpoint {
    /// Captures the state of `sim` with the run's progress.
    pub fn capture(
        sim: &Simulation,
        scenario_name: &str,
        scenario_dir: &str,
        scenario_text: &str,
        run: &RunState,
        rng_state: u64,
        wall_seconds: f64,
    ) -> Self {
        Self {
            writer: env!("CARGO_PKG_VERSION").to_string(),
            scenario_name: scenario_name.to_string(),
            scenario_dir: scenario_dir.to_string(),
            scenario_text: scenario_text.to_string(),
            time: sim.time,
            step_count: sim.step_count,
            dt: sim.dt,
            skin: sim.skin,
            particles: sim.particles.clone(),
            neighbours: sim.neighbour_snapshot(),
            wall_states: sim.walls.iter().map(|w| w.state()).collect(),
            wall_loads: sim
                .wall_loads
                .iter()
                .map(|l| [l.force.x, l.force.y, l.force.z, l.torque.x, l.torque.y, l.torque.z])
                .collect(),
            hook_states: sim.hooks.iter().map(|h| h.state()).collect(),
            excluded: sim.excluded.iter().copied().collect(),
            force_rebuild: sim.force_rebuild,
            timers: sim.timers.clone(),
            run: run.clone(),
            rng_state,
            state_hash: sim.state_hash(),
            wall_seconds,
        }
    }

    /// Restores this state into `sim`, a simulation built from the same scenario, and checks
    /// the state hash.
    pub fn restore(self, sim: &mut Simulation) -> anyhow::Result<()> {
        if self.wall_states.len() != sim.walls.len() || self.hook_states.len() != sim.hooks.len() {
            anyhow::bail!(
                "checkpoint: {} walls and {} hooks, the scenario has {} and {}",
                self.wall_states.len(),
                self.hook_states.len(),
                sim.walls.len(),
                sim.hooks.len()
            );
        }
        sim.particles = self.particles;
        sim.time = self.time;
        sim.step_count = self.step_count;
        sim.dt = self.dt;
        sim.skin = self.skin;
        for (w, s) in sim.walls.iter_mut().zip(&self.wall_states) {
            w.set_state(s)?;
        }
        for (l, s) in sim.wall_loads.iter_mut().zip(&self.wall_loads) {
            *l = WallLoad {
                force: Vec3::new(s[0], s[1], s[2]),
                torque: Vec3::new(s[3], s[4], s[5]),
            };
        }
        for (h, s) in sim.hooks.iter_mut().zip(&self.hook_states) {
            h.set_state(s)?;
        }
        sim.excluded = self.excluded.into_iter().collect();
        sim.force_rebuild = self.force_rebuild;
        sim.timers = self.timers;
        sim.restore_neighbour_snapshot(self.neighbours)?;
        let h = sim.state_hash();
        if h != self.state_hash {
            anyhow::bail!(
                "checkpoint: the restored state hash {h:016x} differs from the saved {:016x}; the checkpoint does not match this build or scenario",
                self.state_hash
            );
        }
        Ok(())
    }
}

fn fnv(bytes: &[u8]) -> u64 {
    let mut h = dem_core::hash::StateHasher::default();
    for c in bytes.chunks(8) {
        let mut w = [0u8; 8];
        w[..c.len()].copy_from_slice(c);
        h.word(u64::from_le_bytes(w));
    }
    h.word(bytes.len() as u64);
    h.finish()
}

/// Serialises a checkpoint into the file format (see the module docs).
pub fn to_bytes(c: &Checkpoint) -> anyhow::Result<Vec<u8>> {
    let payload = bincode::serialize(c)?;
    let mut out = Vec::with_capacity(payload.len() + 32);
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    out.extend_from_slice(&0u32.to_le_bytes());
    out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    out.extend_from_slice(&payload);
    out.extend_from_slice(&fnv(&payload).to_le_bytes());
    Ok(out)
}

/// Writes a checkpoint atomically (temporary file, then rename).
pub fn write(path: &Path, c: &Checkpoint) -> anyhow::Result<()> {
    let bytes = to_bytes(c)?;
    write_atomic(path, &bytes).map_err(|e| anyhow::anyhow!("cannot write the checkpoint {}: {e}", path.display()))
}

/// Parses a checkpoint file's bytes; `name` is used in messages.
pub fn from_bytes(name: &str, b: &[u8]) -> anyhow::Result<Checkpoint> {
    if b.len() < 24 || &b[..8] != MAGIC {
        anyhow::bail!("{name}: not a dem checkpoint (the file does not start with the checkpoint magic bytes)");
    }
    let word = |r: std::ops::Range<usize>| -> [u8; 8] {
        let mut w = [0u8; 8];
        w[..r.len()].copy_from_slice(&b[r]);
        w
    };
    let version = u32::from_le_bytes([b[8], b[9], b[10], b[11]]);
    if version != FORMAT_VERSION {
        anyhow::bail!(
            "{name}: checkpoint format version {version}, but this dem ({}) reads version {FORMAT_VERSION} only; \
             resume it with the dem version that wrote it, or rerun the scenario",
            env!("CARGO_PKG_VERSION")
        );
    }
    let len = u64::from_le_bytes(word(16..24)) as usize;
    if b.len() != 24 + len + 8 {
        anyhow::bail!(
            "{name}: truncated or padded checkpoint ({} bytes, expected {})",
            b.len(),
            24 + len + 8
        );
    }
    let payload = &b[24..24 + len];
    let sum = u64::from_le_bytes(word(24 + len..32 + len));
    if sum != fnv(payload) {
        anyhow::bail!("{name}: checkpoint checksum mismatch (the file is corrupt)");
    }
    bincode::deserialize(payload).map_err(|e| anyhow::anyhow!("{name}: cannot decode the checkpoint: {e}"))
}

/// Reads a checkpoint file.
pub fn read(path: &Path) -> anyhow::Result<Checkpoint> {
    let name = path.display().to_string();
    let b = std::fs::read(path).map_err(|e| anyhow::anyhow!("{name}: cannot read the checkpoint: {e}"))?;
    from_bytes(&name, &b)
}
