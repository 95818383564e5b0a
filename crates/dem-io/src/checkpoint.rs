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
pub const FORMAT_VERSION: u32 = 2;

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
    /// Next output time (s) for interval-based VTU, CSV, checkpoint and contact output.
    pub next_time: [f64; 4],
    /// Step of the last VTU snapshot, CSV row, checkpoint and contact output (u64::MAX: none
    /// yet).
    pub last_step: [u64; 4],
    /// Contact outputs written so far: (time (s), step).
    pub contact_steps: Vec<(f64, u64)>,
    /// Readings recorded by `record` actions so far, by name (SI units).
    pub readings: dem_core::stage::Readings,
    /// State of each `until` condition of the current stage (start values, running maxima).
    pub condition_state: Vec<Vec<f64>>,
    /// State of each monitor of the current stage (running mean, variance, extremes, integral).
    pub monitor_state: Vec<Vec<f64>>,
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

impl Checkpoint {
    /// Checks that every particle array has one entry per particle (a decoded but corrupt
    /// checkpoint must not index out of range later).
    fn check_shapes(&self) -> anyhow::Result<()> {
        let p = &self.particles;
        let n = p.id.len();
        let lens = [
            ("pos", p.pos.len()),
            ("vel", p.vel.len()),
            ("omega", p.omega.len()),
            ("force", p.force.len()),
            ("torque", p.torque.len()),
            ("orientation", p.orientation.len()),
            ("radius", p.radius.len()),
            ("mass", p.mass.len()),
            ("inv_mass", p.inv_mass.len()),
            ("inv_inertia", p.inv_inertia.len()),
            ("material", p.material.len()),
            ("coordination", p.coordination.len()),
        ];
        if let Some((a, l)) = lens.iter().find(|(_, l)| *l != n) {
            anyhow::bail!("particle array `{a}` has {l} entries for {n} particles");
        }
        if p.n_local > n {
            anyhow::bail!("{} local particles of {n}", p.n_local);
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

/// Writes a checkpoint atomically (temporary file, then rename). Refuses a non-finite
/// particle state (see [`crate::check_finite_particles`]): nothing non-finite is ever written.
pub fn write(path: &Path, c: &Checkpoint) -> anyhow::Result<()> {
    crate::check_finite_particles(&c.particles, c.step_count, c.time, &format!("the checkpoint {}", path.display()))?;
    let bytes = to_bytes(c)?;
    Ok(write_atomic(path, &bytes)?)
}

/// Header length: magic, version, reserved, payload length.
const HEADER: usize = 24;
/// Trailer length: the checksum.
const TRAILER: usize = 8;

/// Checks magic, version and the payload length against the file length `file_len` (all
/// arithmetic checked: a corrupt length can neither overflow nor allocate); returns the payload
/// length.
fn check_header(name: &str, head: &[u8], file_len: u64) -> anyhow::Result<usize> {
    if head.len() < HEADER || &head[..8] != MAGIC {
        anyhow::bail!("{name}: not a dem checkpoint (the file does not start with the checkpoint magic bytes)");
    }
    let version = u32::from_le_bytes([head[8], head[9], head[10], head[11]]);
    if version != FORMAT_VERSION {
        anyhow::bail!(
            "{name}: checkpoint format version {version}, but this dem ({}) reads version {FORMAT_VERSION} only; \
             resume it with the dem version that wrote it, or rerun the scenario",
            env!("CARGO_PKG_VERSION")
        );
    }
    let mut w = [0u8; 8];
    w.copy_from_slice(&head[16..24]);
    let len = u64::from_le_bytes(w);
    let expected = len.checked_add((HEADER + TRAILER) as u64);
    if expected != Some(file_len) {
        let exp = expected
            .map(|e| format!("{e} bytes"))
            .unwrap_or_else(|| "more than 2^64 bytes".into());
        anyhow::bail!("{name}: truncated or corrupt checkpoint ({file_len} bytes, its header says {exp})");
    }
    usize::try_from(len).map_err(|_| anyhow::anyhow!("{name}: checkpoint payload of {len} bytes is too large for this machine"))
}

/// Parses a checkpoint file's bytes; `name` is used in messages.
pub fn from_bytes(name: &str, b: &[u8]) -> anyhow::Result<Checkpoint> {
    let len = check_header(name, b, b.len() as u64)?;
    let payload = &b[HEADER..HEADER + len];
    let mut w = [0u8; 8];
    w.copy_from_slice(&b[HEADER + len..]);
    if u64::from_le_bytes(w) != fnv(payload) {
        anyhow::bail!("{name}: checkpoint checksum mismatch (the file is corrupt)");
    }
    use bincode::Options;
    // the encoding of `bincode::serialize`, with every length bounded by the payload
    let opts = bincode::DefaultOptions::new()
        .with_fixint_encoding()
        .allow_trailing_bytes()
        .with_limit(len as u64);
    let ck: Checkpoint = opts
        .deserialize(payload)
        .map_err(|e| anyhow::anyhow!("{name}: cannot decode the checkpoint: {e}"))?;
    ck.check_shapes().map_err(|e| anyhow::anyhow!("{name}: corrupt checkpoint: {e}"))?;
    Ok(ck)
}

/// Reads a checkpoint file. The header is checked against the file size before the payload
/// is read, so a corrupt length cannot cause a huge allocation.
pub fn read(path: &Path) -> anyhow::Result<Checkpoint> {
    use std::io::Read;
    let name = path.display().to_string();
    let cannot = |e: std::io::Error| anyhow::anyhow!("{name}: cannot read the checkpoint: {e}");
    let mut f = std::fs::File::open(path).map_err(cannot)?;
    let meta = f.metadata().map_err(cannot)?;
    if !meta.is_file() {
        anyhow::bail!("{name}: cannot read the checkpoint: not a file");
    }
    let mut head = [0u8; HEADER];
    let got = read_up_to(&mut f, &mut head).map_err(cannot)?;
    check_header(&name, &head[..got], meta.len())?;
    let mut b = Vec::new();
    b.try_reserve_exact(meta.len() as usize)
        .map_err(|e| anyhow::anyhow!("{name}: cannot allocate {} bytes for the checkpoint: {e}", meta.len()))?;
    b.extend_from_slice(&head);
    f.read_to_end(&mut b).map_err(cannot)?;
    from_bytes(&name, &b)
}

fn read_up_to(f: &mut impl std::io::Read, buf: &mut [u8]) -> std::io::Result<usize> {
    let mut n = 0;
    while n < buf.len() {
        match f.read(&mut buf[n..])? {
            0 => break,
            k => n += k,
        }
    }
    Ok(n)
}

/// Reads only the step count and time (s) of a checkpoint, without loading its payload
/// (the header, the leading strings and two numbers are read with bounds checked).
pub fn peek(path: &Path) -> anyhow::Result<(u64, f64)> {
    use std::io::{Read, Seek, SeekFrom};
    let name = path.display().to_string();
    let cannot = |e: std::io::Error| anyhow::anyhow!("{name}: cannot read the checkpoint: {e}");
    let mut f = std::fs::File::open(path).map_err(cannot)?;
    let file_len = f.metadata().map_err(cannot)?.len();
    let mut head = [0u8; HEADER];
    let got = read_up_to(&mut f, &mut head).map_err(cannot)?;
    let len = check_header(&name, &head[..got], file_len)? as u64;
    // Checkpoint's leading fields: four strings (u64 length + bytes), then time, step_count
    let mut pos = 0u64;
    let mut word = [0u8; 8];
    let mut next_word = |f: &mut std::fs::File, pos: &mut u64| -> anyhow::Result<[u8; 8]> {
        if pos.checked_add(8).is_none_or(|e| e > len) {
            anyhow::bail!("{name}: corrupt checkpoint (its leading fields run past the payload)");
        }
        f.read_exact(&mut word).map_err(cannot)?;
        *pos += 8;
        Ok(word)
    };
    for _ in 0..4 {
        let n = u64::from_le_bytes(next_word(&mut f, &mut pos)?);
        match pos.checked_add(n) {
            Some(e) if e <= len => pos = e,
            _ => anyhow::bail!("{name}: corrupt checkpoint (a string length runs past the payload)"),
        }
        f.seek(SeekFrom::Start(HEADER as u64 + pos)).map_err(cannot)?;
    }
    let time = f64::from_le_bytes(next_word(&mut f, &mut pos)?);
    let step = u64::from_le_bytes(next_word(&mut f, &mut pos)?);
    Ok((step, time))
}
