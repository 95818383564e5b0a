//! The TOML scenario format: what a run simulates, in SI units.
//!
//! ```toml
//! description = "what this scenario is for"     # optional
//! gravity = [0.0, 0.0, -9.81]                   # m/s², default [0, 0, 0]
//! dt = 2e-6                                     # s, optional: default 0.2 × stability limit
//! force_dt = false                              # accept dt above the stability limit
//! skin = 1e-4                                   # m, neighbour skin, default 0.2 × mean radius
//! seed = 1                                      # seed of particle generation
//!
//! [domain]
//! lo = [0, 0, 0]                                # m
//! hi = [0.02, 0.02, 0.05]                       # m, hi > lo on every axis
//! periodic = [false, false, false]
//!
//! [[material]]
//! name = "glass"
//! density = 2500.0                              # kg/m³
//! youngs_modulus = 1e7                          # Pa (inf: rigid)
//! poisson_ratio = 0.3                           # -1 < ν < 0.5
//!
//! [[interaction]]
//! materials = ["glass", "glass"]
//! law = { type = "hertz_mindlin", restitution = 0.5, friction = 0.5 }
//!
//! [[wall]]
//! type = "plane"
//! material = "steel"
//! point = [0, 0, 0]
//! normal = [0, 0, 1]
//!
//! [[particles]]                                 # one table per source
//! material = "glass"
//! random = { lo = [0, 0, 0.01], hi = [0.02, 0.02, 0.05], count = 2000 }
//! # or: lattice = { lo = [...], hi = [...], spacing = 2.2e-3, count = 500 }
//! # or: file = "bed.csv"                        # CSV id,x,y,z[,r], relative to this file
//! radius_range = [0.9e-3, 1.1e-3]               # m, or radius = 1e-3
//!
//! [[stage]]
//! name = "settle"
//! time = 0.5                                    # s, upper bound (or steps = N)
//! kinetic_energy_ratio_below = 1e-3             # end early below 1e-3 of the stage's peak
//!
//! [output]
//! vtu_interval = 0.01                           # s (or vtu_every = steps)
//! csv_every = 100                               # steps (or csv_interval = s)
//! checkpoint_interval = 0.1                     # s (or checkpoint_every = steps)
//! ```
//!
//! Every table denies unknown keys. [`KEYS`] documents every key (it is printed by
//! `dem models --markdown`).

// Key paths are built with `at![...]` (a Vec) and passed as slices.
#![allow(clippy::useless_vec)]

use crate::at;
use crate::locate::{backticked, path_string, suggest, ScenarioError, Seg, Source};
use crate::rng::SplitMix64;
use dem_core::{ContactLawConfig, Domain, Material, Particles, Simulation, SimulationBuilder, Vec3, WallConfig};
use serde::Deserialize;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// The scenario file as written (see the module docs).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioFile {
    /// Free text describing the scenario.
    #[serde(default)]
    pub description: Option<String>,
    /// The simulation box.
    pub domain: DomainSpec,
    /// Gravitational acceleration (m/s²); default no gravity.
    #[serde(default)]
    pub gravity: [f64; 3],
    /// Time step (s); default 0.2 × the stability limit of the stiffest law.
    #[serde(default)]
    pub dt: Option<f64>,
    /// Accept a `dt` above the stability limit (default false).
    #[serde(default)]
    pub force_dt: bool,
    /// Neighbour-list skin (m), ≥ 0; default 0.2 × the mean radius.
    #[serde(default)]
    pub skin: Option<f64>,
    /// Seed of the particle generators (default 0); a `[[particles]]` table may override it.
    #[serde(default)]
    pub seed: u64,
    /// Materials of particles and walls.
    #[serde(rename = "material", default)]
    pub materials: Vec<Material>,
    /// Contact laws by material pair.
    #[serde(rename = "interaction", default)]
    pub interactions: Vec<InteractionSpec>,
    /// Walls (`type` selects the wall type, see `dem models`).
    #[serde(rename = "wall", default)]
    pub walls: Vec<Box<dyn WallConfig>>,
    /// Particle sources, in order.
    #[serde(rename = "particles", default)]
    pub particles: Vec<ParticleSource>,
    /// Stages, run in order.
    #[serde(rename = "stage", default)]
    pub stages: Vec<StageSpec>,
    /// Output files and their intervals.
    #[serde(default)]
    pub output: OutputSpec,
}

/// `[domain]`: the box.
#[derive(Debug, Deserialize, Clone)]
#[serde(deny_unknown_fields)]
pub struct DomainSpec {
    /// Lower corner (m).
    pub lo: [f64; 3],
    /// Upper corner (m); hi > lo on every axis.
    pub hi: [f64; 3],
    /// Periodicity per axis (default none).
    #[serde(default)]
    pub periodic: [bool; 3],
}

/// `[[interaction]]`: the contact law between two materials (order does not matter).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InteractionSpec {
    /// The two material names.
    pub materials: [String; 2],
    /// The law, `{ type = "hertz_mindlin", ... }` (see `dem models`).
    pub law: Box<dyn ContactLawConfig>,
}

/// `[[particles]]`: one source of particles; exactly one of `file`, `lattice`, `random`.
#[derive(Debug, Deserialize, Clone)]
#[serde(deny_unknown_fields)]
pub struct ParticleSource {
    /// Material name.
    pub material: String,
    /// CSV file `id,x,y,z[,r]` (m), relative to the scenario file; `#` lines and a header
    /// line starting with `id` are skipped.
    #[serde(default)]
    pub file: Option<String>,
    /// Simple cubic lattice in a box.
    #[serde(default)]
    pub lattice: Option<LatticeSpec>,
    /// Random sequential insertion in a box (no overlaps).
    #[serde(default)]
    pub random: Option<RandomSpec>,
    /// Radius (m), > 0 (for a CSV file: of the rows without an `r` column).
    #[serde(default)]
    pub radius: Option<f64>,
    /// Uniform radius distribution [r_min, r_max] (m), 0 < r_min ≤ r_max.
    #[serde(default)]
    pub radius_range: Option<[f64; 2]>,
    /// Initial velocity (m/s).
    #[serde(default)]
    pub velocity: [f64; 3],
    /// Initial angular velocity (rad/s).
    #[serde(default)]
    pub angular_velocity: [f64; 3],
    /// Seed of this source's generator (default: the scenario `seed` plus the source index).
    #[serde(default)]
    pub seed: Option<u64>,
    /// Id of the first generated particle (default: one more than the largest id so far).
    #[serde(default)]
    pub first_id: Option<u64>,
    /// Largest overlap accepted with these particles, as a fraction of the smaller radius, in
    /// [0, 0.5] (default 0; settled beds from other codes may need 0.01).
    #[serde(default)]
    pub max_overlap: f64,
}

/// `lattice = { ... }`: simple cubic sites filling a box.
#[derive(Debug, Deserialize, Clone)]
#[serde(deny_unknown_fields)]
pub struct LatticeSpec {
    /// Lower corner of the box (m).
    pub lo: [f64; 3],
    /// Upper corner of the box (m).
    pub hi: [f64; 3],
    /// Site spacing (m), ≥ 2 r_max; default 2.1 r_max.
    #[serde(default)]
    pub spacing: Option<f64>,
    /// Number of particles (default: every site of the box).
    #[serde(default)]
    pub count: Option<usize>,
}

/// `random = { ... }`: random sequential insertion in a box.
#[derive(Debug, Deserialize, Clone)]
#[serde(deny_unknown_fields)]
pub struct RandomSpec {
    /// Lower corner of the box (m).
    pub lo: [f64; 3],
    /// Upper corner of the box (m).
    pub hi: [f64; 3],
    /// Number of particles, ≥ 1.
    pub count: usize,
    /// Attempts per particle before giving up (default 1000).
    #[serde(default)]
    pub max_attempts: Option<u64>,
}

/// `[[stage]]`: runs until one of its conditions holds. `time` or `steps` is required as an
/// upper bound; the kinetic-energy conditions may end it earlier.
#[derive(Debug, Deserialize, Clone)]
#[serde(deny_unknown_fields)]
pub struct StageSpec {
    /// Name for reports (default `stage N`).
    #[serde(default)]
    pub name: Option<String>,
    /// Duration (s), > 0.
    #[serde(default)]
    pub time: Option<f64>,
    /// Number of steps, ≥ 1.
    #[serde(default)]
    pub steps: Option<u64>,
    /// End when the kinetic energy (translational + rotational) is below this (J), ≥ 0.
    #[serde(default)]
    pub kinetic_energy_below: Option<f64>,
    /// End when the kinetic energy is below this fraction of its peak in the stage, in (0, 1).
    #[serde(default)]
    pub kinetic_energy_ratio_below: Option<f64>,
    /// Kinetic-energy conditions are not tested before this time into the stage (s), ≥ 0.
    #[serde(default)]
    pub min_time: f64,
    /// Test the kinetic-energy conditions every this many steps (default 100).
    #[serde(default)]
    pub check_every: Option<u64>,
}

/// `[output]`: files written into the output folder and how often. For each kind give
/// `*_every` (steps) or `*_interval` (s of simulated time), not both.
#[derive(Debug, Deserialize, Clone, Default)]
#[serde(deny_unknown_fields)]
pub struct OutputSpec {
    /// VTU snapshot every N steps (default: none besides the first and the last).
    #[serde(default)]
    pub vtu_every: Option<u64>,
    /// VTU snapshot every this much simulated time (s).
    #[serde(default)]
    pub vtu_interval: Option<f64>,
    /// CSV time-series row every N steps (default 100).
    #[serde(default)]
    pub csv_every: Option<u64>,
    /// CSV time-series row every this much simulated time (s).
    #[serde(default)]
    pub csv_interval: Option<f64>,
    /// Checkpoint every N steps (default: only at the end and on SIGINT/SIGTERM).
    #[serde(default)]
    pub checkpoint_every: Option<u64>,
    /// Checkpoint every this much simulated time (s).
    #[serde(default)]
    pub checkpoint_interval: Option<f64>,
}

/// How often one kind of output is written.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Every {
    /// Only at the start and the end.
    Never,
    /// Every N steps.
    Steps(u64),
    /// Every this many seconds of simulated time.
    Interval(f64),
}

/// A validated stage.
#[derive(Clone, Debug)]
pub struct Stage {
    /// Name for reports.
    pub name: String,
    /// Upper bound in steps, if given.
    pub steps: Option<u64>,
    /// Upper bound in simulated time (s), if given.
    pub time: Option<f64>,
    /// Kinetic-energy threshold (J).
    pub ke_below: Option<f64>,
    /// Kinetic-energy threshold relative to the stage's peak (-).
    pub ke_ratio_below: Option<f64>,
    /// Earliest time into the stage at which kinetic-energy conditions count (s).
    pub min_time: f64,
    /// Steps between kinetic-energy tests.
    pub check_every: u64,
}

impl Stage {
    /// Upper bound of the stage in steps at time step `dt` (s).
    pub fn max_steps(&self, dt: f64) -> u64 {
        let by_time = self.time.map(|t| (t / dt - 0.5).ceil().max(1.0) as u64);
        match (self.steps, by_time) {
            (Some(a), Some(b)) => a.min(b),
            (Some(a), None) => a,
            (None, Some(b)) => b,
            (None, None) => 0,
        }
    }
}

/// The validated output plan.
#[derive(Clone, Copy, Debug)]
pub struct OutputPlan {
    /// VTU/PVD snapshots.
    pub vtu: Every,
    /// CSV time series.
    pub csv: Every,
    /// Checkpoints.
    pub checkpoint: Every,
}

/// Where a particle came from, for error messages.
#[derive(Clone, Debug)]
enum Origin {
    Csv { file: String, line: usize, source: usize },
    Generated { source: usize },
}

impl Origin {
    fn source(&self) -> usize {
        match self {
            Origin::Csv { source, .. } | Origin::Generated { source } => *source,
        }
    }
    fn describe(&self) -> String {
        match self {
            Origin::Csv { file, line, .. } => format!("{file}:{line}"),
            Origin::Generated { source } => format!("generated by particles[{source}]"),
        }
    }
}

/// A loaded, validated scenario with its simulation built and ready to step.
pub struct Scenario {
    /// The scenario file as the user named it.
    pub name: String,
    /// Its full text (checkpoints carry a copy).
    pub text: String,
    /// The simulation at step 0 (or at the checkpoint, once restored).
    pub sim: Simulation,
    /// Stages in order.
    pub stages: Vec<Stage>,
    /// Output plan.
    pub output: OutputPlan,
    /// Generator state after particle generation.
    pub rng_state: u64,
    /// Largest stable time step (s) and the law that sets it.
    pub stability_limit: (f64, String),
    /// The scenario's `description`.
    pub description: Option<String>,
}

impl std::fmt::Debug for Scenario {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Scenario")
            .field("name", &self.name)
            .field("particles", &self.sim.particles.len())
            .finish()
    }
}

/// Reads and validates a scenario file and builds its simulation. Nothing is written anywhere.
pub fn load(path: &Path) -> Result<Scenario, ScenarioError> {
    let name = path.display().to_string();
    let text =
        std::fs::read_to_string(path).map_err(|e| ScenarioError::file_level(&name, format!("cannot read the scenario file: {e}")))?;
    let base = path.parent().map(Path::to_path_buf).unwrap_or_default();
    from_text(&name, &text, &base, None)
}

/// Parses only (no validation, no files read): the typed scenario or a located error.
pub fn parse(src: &Source) -> Result<ScenarioFile, ScenarioError> {
    toml::from_str::<ScenarioFile>(&src.text).map_err(|e| toml_error(src, &e))
}

fn toml_error(src: &Source, e: &toml::de::Error) -> ScenarioError {
    let msg = e.message().trim().to_string();
    let span = e.span().unwrap_or(0..0);
    let mut offset = span.start;
    let mut out = msg.clone();
    let words = backticked(&msg);
    let mut path: Option<Vec<Seg>> = None;
    if (msg.starts_with("unknown field") || msg.starts_with("unknown variant")) && !words.is_empty() {
        let bad = words[0];
        let candidates: Vec<&str> = words[1..].to_vec();
        if let Some(s) = suggest(bad, candidates.iter().copied()) {
            out.push_str(&format!("; did you mean `{s}`?"));
        }
        let key = if msg.starts_with("unknown field") { Some(bad) } else { None };
        let found = match key {
            Some(k) => src.find_key_in_span(k, &span),
            None => src.find_key_in_span("type", &span).or_else(|| src.find_key_in_span("model", &span)),
        };
        if let Some((p, s)) = found {
            offset = s.start;
            path = Some(p);
        }
    }
    if path.is_none() && msg.starts_with("invalid ") {
        // a wrong type inside a table deserialised as a whole (a law): find the value
        let lit = msg
            .split_once(": ")
            .and_then(|(_, rest)| rest.split_once(", expected").map(|(a, _)| a))
            .map(|a| {
                a.trim_start_matches(|c: char| c.is_alphabetic() || c == ' ')
                    .trim_matches('`')
                    .to_string()
            });
        if let Some((p, s)) = lit.and_then(|l| src.find_value_in_span(&l, &span)) {
            offset = s.start;
            path = Some(p);
        }
    }
    let path = path.or_else(|| src.key_at(offset));
    match path.filter(|p| !p.is_empty()) {
        Some(p) => out = format!("key `{}`: {out}", path_string(&p)),
        None => {
            // unparsable text: name what stands left of `=` on the line
            let (line, _) = src.line_col(offset);
            if let Some((k, _)) = src.text.lines().nth(line - 1).and_then(|l| l.split_once('=')) {
                let k = k.trim();
                if !k.is_empty() && !k.starts_with('[') {
                    out = format!("key `{k}`: {out}");
                }
            }
        }
    }
    src.error_at_offset(offset, out)
}

/// Validates `text` (the scenario file `name`, whose relative paths start at `base`) and builds
/// the simulation. With `particles` given (resuming a checkpoint) the particle sources are not
/// read or generated.
pub fn from_text(name: &str, text: &str, base: &Path, particles: Option<Particles>) -> Result<Scenario, ScenarioError> {
    let src = Source::new(name, text);
    let spec = parse(&src)?;
    build(&src, spec, base, particles)
}

fn finite3(v: &[f64; 3]) -> bool {
    v.iter().all(|c| c.is_finite())
}

fn fmt3(v: &[f64; 3]) -> String {
    format!("[{}, {}, {}]", v[0], v[1], v[2])
}

fn build(src: &Source, spec: ScenarioFile, base: &Path, particles: Option<Particles>) -> Result<Scenario, ScenarioError> {
    let e = |p: Vec<Seg>, m: String| src.error_at(&p, m);
    // domain
    let d = &spec.domain;
    for (key, v) in [("lo", &d.lo), ("hi", &d.hi)] {
        if !finite3(v) {
            return Err(e(
                at!["domain", key],
                format!("key `{key}` = {}; allowed: finite coordinates (m)", fmt3(v)),
            ));
        }
    }
    for a in 0..3 {
        if d.hi[a] <= d.lo[a] {
            return Err(e(
                at!["domain", "hi"],
                format!(
                    "key `hi` = {}: the domain is empty on axis {} (hi = {} m ≤ lo = {} m); allowed: hi > lo on every axis",
                    fmt3(&d.hi),
                    ["x", "y", "z"][a],
                    d.hi[a],
                    d.lo[a]
                ),
            ));
        }
    }
    let domain = Domain::new(Vec3::from(d.lo), Vec3::from(d.hi), d.periodic);
    if !finite3(&spec.gravity) {
        return Err(e(
            at!["gravity"],
            format!("key `gravity` = {}; allowed: finite (m/s²)", fmt3(&spec.gravity)),
        ));
    }
    if let Some(dt) = spec.dt {
        if !(dt > 0.0 && dt.is_finite()) {
            return Err(e(
                at!["dt"],
                format!("key `dt` = {dt} s; allowed: a finite value > 0 (or leave it out: 0.2 × the stability limit)"),
            ));
        }
    }
    if let Some(s) = spec.skin {
        if !(s >= 0.0 && s.is_finite()) {
            return Err(e(at!["skin"], format!("key `skin` = {s} m; allowed: a finite value ≥ 0")));
        }
    }
    // materials
    if spec.materials.is_empty() {
        return Err(src.error_at_offset(0, "no [[material]] table: at least one material is required"));
    }
    let mut mat_index: HashMap<String, u16> = HashMap::new();
    for (i, m) in spec.materials.iter().enumerate() {
        let p = |k: &str| at!["material", i, k];
        if mat_index.insert(m.name.clone(), i as u16).is_some() {
            return Err(e(p("name"), format!("key `name` = \"{}\": this material is defined twice", m.name)));
        }
        if !(m.density > 0.0 && m.density.is_finite()) {
            return Err(e(
                p("density"),
                format!(
                    "key `density` = {} kg/m³ (material `{}`); allowed: a finite value > 0",
                    m.density, m.name
                ),
            ));
        }
        if m.youngs_modulus.is_nan() || m.youngs_modulus <= 0.0 {
            return Err(e(
                p("youngs_modulus"),
                format!(
                    "key `youngs_modulus` = {} Pa (material `{}`); allowed: > 0 (inf for a rigid wall)",
                    m.youngs_modulus, m.name
                ),
            ));
        }
        if !(m.poisson_ratio > -1.0 && m.poisson_ratio < 0.5) {
            return Err(e(
                p("poisson_ratio"),
                format!(
                    "key `poisson_ratio` = {} (material `{}`); allowed: -1 < ν < 0.5",
                    m.poisson_ratio, m.name
                ),
            ));
        }
    }
    let names: Vec<&str> = spec.materials.iter().map(|m| m.name.as_str()).collect();
    let lookup = |name: &str, p: Vec<Seg>, key: &str| -> Result<u16, ScenarioError> {
        mat_index.get(name).copied().ok_or_else(|| {
            let hint = suggest(name, names.iter().copied())
                .map(|s| format!("; did you mean `{s}`?"))
                .unwrap_or_default();
            src.error_at(
                &p,
                format!(
                    "key `{key}`: unknown material `{name}`; defined materials: {}{hint}",
                    names.iter().map(|n| format!("`{n}`")).collect::<Vec<_>>().join(", ")
                ),
            )
        })
    };
    // interactions
    let mut seen_pairs = HashMap::new();
    for (i, it) in spec.interactions.iter().enumerate() {
        let ia = lookup(&it.materials[0], at!["interaction", i, "materials", 0], "materials")?;
        let ib = lookup(&it.materials[1], at!["interaction", i, "materials", 1], "materials")?;
        if let Some(j) = seen_pairs.insert((ia.min(ib), ia.max(ib)), i) {
            return Err(e(
                at!["interaction", i, "materials"],
                format!(
                    "key `materials`: the interaction `{}`-`{}` is already defined by interaction[{j}]",
                    it.materials[0], it.materials[1]
                ),
            ));
        }
        let law_err = |err: anyhow::Error| {
            let msg = format!("{err:#}");
            let lp = at!["interaction", i, "law"];
            let located = backticked(&msg)
                .into_iter()
                .find_map(|w| src.find_key_under(&lp, w.rsplit('.').next().unwrap_or(w)));
            let m = format!(
                "{} (interaction `{}`-`{}`)",
                plugin_message(&msg, &located, "law"),
                it.materials[0],
                it.materials[1]
            );
            src.error_at(&located.map(|x| x.0).unwrap_or(lp), m)
        };
        it.law.validate().map_err(law_err)?;
        it.law
            .build(&spec.materials[ia as usize], &spec.materials[ib as usize])
            .map_err(law_err)?;
    }
    // walls
    let mut walls = Vec::new();
    for (i, w) in spec.walls.iter().enumerate() {
        let m = lookup(w.material(), at!["wall", i, "material"], "material")?;
        let wall = w.build(m).map_err(|err| {
            let msg = format!("{err:#}");
            let wp = at!["wall", i];
            let located = backticked(&msg).into_iter().find_map(|k| src.find_key_under(&wp, k));
            let m = format!("{} (wall[{i}])", plugin_message(&msg, &located, "type"));
            src.error_at(&located.map(|x| x.0).unwrap_or(wp), m)
        })?;
        walls.push(wall);
    }
    // stages
    if spec.stages.is_empty() {
        return Err(src.error_at_offset(0, "no [[stage]] table: at least one stage (with `time` or `steps`) is required"));
    }
    let mut stages = Vec::new();
    for (i, s) in spec.stages.iter().enumerate() {
        let p = |k: &str| at!["stage", i, k];
        let name = s.name.clone().unwrap_or_else(|| format!("stage {}", i + 1));
        if s.time.is_none() && s.steps.is_none() {
            return Err(e(
                at!["stage", i],
                format!("stage `{name}`: give `time` (s) or `steps` as an upper bound; `kinetic_energy_below` may end it earlier"),
            ));
        }
        if let Some(t) = s.time {
            if !(t > 0.0 && t.is_finite()) {
                return Err(e(
                    p("time"),
                    format!("key `time` = {t} s (stage `{name}`); allowed: a finite value > 0"),
                ));
            }
        }
        if s.steps == Some(0) {
            return Err(e(p("steps"), format!("key `steps` = 0 (stage `{name}`); allowed: ≥ 1")));
        }
        if let Some(k) = s.kinetic_energy_below {
            if !(k >= 0.0 && k.is_finite()) {
                return Err(e(
                    p("kinetic_energy_below"),
                    format!("key `kinetic_energy_below` = {k} J (stage `{name}`); allowed: a finite value ≥ 0"),
                ));
            }
        }
        if let Some(r) = s.kinetic_energy_ratio_below {
            if !(r > 0.0 && r < 1.0) {
                return Err(e(
                    p("kinetic_energy_ratio_below"),
                    format!("key `kinetic_energy_ratio_below` = {r} (stage `{name}`); allowed: 0 < ratio < 1"),
                ));
            }
        }
        if !(s.min_time >= 0.0 && s.min_time.is_finite()) {
            return Err(e(
                p("min_time"),
                format!("key `min_time` = {} s (stage `{name}`); allowed: a finite value ≥ 0", s.min_time),
            ));
        }
        if s.check_every == Some(0) {
            return Err(e(p("check_every"), format!("key `check_every` = 0 (stage `{name}`); allowed: ≥ 1")));
        }
        stages.push(Stage {
            name,
            steps: s.steps,
            time: s.time,
            ke_below: s.kinetic_energy_below,
            ke_ratio_below: s.kinetic_energy_ratio_below,
            min_time: s.min_time,
            check_every: s.check_every.unwrap_or(100),
        });
    }
    // output
    let o = &spec.output;
    let every = |steps: Option<u64>, interval: Option<f64>, ks: &str, ki: &str, default: Every| -> Result<Every, ScenarioError> {
        match (steps, interval) {
            (Some(_), Some(_)) => Err(e(
                at!["output", ki],
                format!("keys `{ks}` and `{ki}` are both given; allowed: one of them"),
            )),
            (Some(0), None) => Err(e(at!["output", ks], format!("key `{ks}` = 0; allowed: ≥ 1 (steps)"))),
            (Some(n), None) => Ok(Every::Steps(n)),
            (None, Some(t)) if !(t > 0.0 && t.is_finite()) => {
                Err(e(at!["output", ki], format!("key `{ki}` = {t} s; allowed: a finite value > 0")))
            }
            (None, Some(t)) => Ok(Every::Interval(t)),
            (None, None) => Ok(default),
        }
    };
    let output = OutputPlan {
        vtu: every(o.vtu_every, o.vtu_interval, "vtu_every", "vtu_interval", Every::Never)?,
        csv: every(o.csv_every, o.csv_interval, "csv_every", "csv_interval", Every::Steps(100))?,
        checkpoint: every(
            o.checkpoint_every,
            o.checkpoint_interval,
            "checkpoint_every",
            "checkpoint_interval",
            Every::Never,
        )?,
    };
    // particles
    let mut rng_state = spec.seed;
    let particles = match particles {
        Some(p) => p,
        None => {
            let (p, st) = make_particles(src, &spec, &domain, base, &mat_index)?;
            rng_state = st;
            p
        }
    };
    if particles.is_empty() {
        return Err(src.error_at_offset(0, "the scenario has no particles: add a [[particles]] table"));
    }
    // build
    let mut b = SimulationBuilder::new(domain);
    for m in &spec.materials {
        b.material(m.clone());
    }
    let ScenarioFile {
        interactions,
        dt,
        skin,
        force_dt,
        gravity,
        description,
        ..
    } = spec;
    let has_dt = dt.is_some();
    for it in interactions {
        let [a, c] = it.materials;
        b.interaction(&a, &c, it.law);
    }
    for w in walls {
        b.wall(w);
    }
    b.set_particles(particles).gravity(Vec3::from(gravity)).force_dt(force_dt);
    if let Some(dt) = dt {
        b.dt(dt);
    }
    if let Some(s) = skin {
        b.skin(s);
    }
    let sim = b.build().map_err(|err| {
        let msg = format!("{err:#}");
        if let (Some(rest), true) = (msg.strip_prefix("dt "), has_dt) {
            src.error_at(&at!["dt"], format!("key `dt` {rest}; set `force_dt = true` to run it anyway"))
        } else if msg.starts_with("domain: periodic") {
            src.error_at(&at!["domain", "periodic"], format!("key `periodic`: {msg}"))
        } else if let Some(rest) = msg.strip_prefix("skin ") {
            src.error_at(&at!["skin"], format!("key `skin` {rest}"))
        } else {
            src.error_at_offset(0, msg)
        }
    })?;
    if sim.laws.is_empty() {
        tracing::warn!("{}: no [[interaction]]: particles will not touch each other or the walls", src.name);
    }
    let stability_limit = sim.stability_limit();
    if sim.dt > stability_limit.0 {
        tracing::warn!(
            "dt = {:.4e} s is above the stability limit {:.4e} s (force_dt = true)",
            sim.dt,
            stability_limit.0
        );
    }
    Ok(Scenario {
        name: src.name.clone(),
        text: src.text.clone(),
        sim,
        stages,
        output,
        rng_state,
        stability_limit,
        description,
    })
}

/// A plugin's validation message as "key `k`: ..." when the key it names was found.
fn plugin_message(msg: &str, located: &Option<(Vec<Seg>, std::ops::Range<usize>)>, fallback: &str) -> String {
    let key = match located.as_ref().and_then(|(p, _)| p.last()) {
        Some(Seg::Key(k)) => k.clone(),
        _ => return format!("key `{fallback}`: {msg}"),
    };
    if msg.starts_with(&format!("`{key}`")) || msg.starts_with(&format!("`rolling.{key}`")) {
        format!("key {msg}")
    } else {
        format!("key `{key}`: {msg}")
    }
}

/// Radius distribution of a source: (r_min, r_max), validated.
fn radii(src: &Source, s: &ParticleSource, i: usize, needed: bool) -> Result<Option<(f64, f64)>, ScenarioError> {
    let p = |k: &str| at!["particles", i, k];
    match (s.radius, s.radius_range) {
        (Some(_), Some(_)) => Err(src.error_at(
            &p("radius_range"),
            "keys `radius` and `radius_range` are both given; allowed: one of them",
        )),
        (Some(r), None) => {
            if !(r > 0.0 && r.is_finite()) {
                return Err(src.error_at(&p("radius"), format!("key `radius` = {r} m; allowed: a finite value > 0")));
            }
            Ok(Some((r, r)))
        }
        (None, Some([a, b])) => {
            if !(a > 0.0 && a.is_finite() && b.is_finite()) {
                return Err(src.error_at(
                    &p("radius_range"),
                    format!("key `radius_range` = [{a}, {b}] m; allowed: 0 < r_min ≤ r_max, finite"),
                ));
            }
            if b < a {
                return Err(src.error_at(
                    &p("radius_range"),
                    format!("key `radius_range` = [{a}, {b}] m: r_max < r_min; allowed: 0 < r_min ≤ r_max"),
                ));
            }
            Ok(Some((a, b)))
        }
        (None, None) if needed => Err(src.error_at(
            &at!["particles", i],
            format!("particles[{i}]: give `radius` (m) or `radius_range` = [r_min, r_max] (m)"),
        )),
        (None, None) => Ok(None),
    }
}

fn check_box(src: &Source, i: usize, kind: &str, lo: &[f64; 3], hi: &[f64; 3], domain: &Domain, rmax: f64) -> Result<(), ScenarioError> {
    let p = |k: &str| at!["particles", i, kind, k];
    for (k, v) in [("lo", lo), ("hi", hi)] {
        if !finite3(v) {
            return Err(src.error_at(&p(k), format!("key `{k}` = {}; allowed: finite coordinates (m)", fmt3(v))));
        }
    }
    for a in 0..3 {
        if hi[a] - lo[a] < 2.0 * rmax {
            return Err(src.error_at(
                &p("hi"),
                format!(
                    "key `hi` = {}: the {kind} box is {:.4e} m wide on axis {}, less than one particle diameter {:.4e} m; allowed: hi - lo ≥ 2 r_max",
                    fmt3(hi),
                    hi[a] - lo[a],
                    ["x", "y", "z"][a],
                    2.0 * rmax
                ),
            ));
        }
        if lo[a] < domain.lo[a] || hi[a] > domain.hi[a] {
            let k = if lo[a] < domain.lo[a] { "lo" } else { "hi" };
            return Err(src.error_at(
                &p(k),
                format!(
                    "key `{k}`: the {kind} box [{}, {}] m on axis {} is outside the domain [{}, {}] m; allowed: inside the domain",
                    lo[a],
                    hi[a],
                    ["x", "y", "z"][a],
                    domain.lo[a],
                    domain.hi[a]
                ),
            ));
        }
    }
    Ok(())
}

/// A uniform hash grid for overlap tests during generation and validation.
struct Grid {
    cell: f64,
    lo: Vec3,
    len: Vec3,
    periodic: [bool; 3],
    ncell: [i64; 3],
    map: HashMap<[i64; 3], Vec<u32>>,
}

impl Grid {
    fn new(domain: &Domain, cell: f64) -> Self {
        let len = domain.lengths();
        let mut ncell = [0i64; 3];
        for a in 0..3 {
            let n = (len[a] / cell).floor() as i64;
            ncell[a] = if domain.periodic[a] && n >= 3 { n } else { 0 };
        }
        Self {
            cell,
            lo: domain.lo,
            len,
            periodic: domain.periodic,
            ncell,
            map: HashMap::new(),
        }
    }
    fn key(&self, x: &Vec3) -> [i64; 3] {
        let mut k = [0i64; 3];
        for a in 0..3 {
            if self.periodic[a] && self.ncell[a] == 0 {
                k[a] = 0;
                continue;
            }
            let c = ((x[a] - self.lo[a]) / self.cell).floor() as i64;
            k[a] = if self.ncell[a] > 0 { c.rem_euclid(self.ncell[a]) } else { c };
        }
        k
    }
    fn insert(&mut self, x: &Vec3, k: u32) {
        let key = self.key(x);
        self.map.entry(key).or_default().push(k);
    }
    fn sep(&self, a: &Vec3, b: &Vec3) -> f64 {
        let mut d = a - b;
        for ax in 0..3 {
            if self.periodic[ax] {
                d[ax] -= self.len[ax] * (d[ax] / self.len[ax]).round();
            }
        }
        d.norm()
    }
    /// Candidates near `x` (the 27 surrounding cells, deduplicated).
    fn near(&self, x: &Vec3, out: &mut Vec<u32>) {
        out.clear();
        let c = self.key(x);
        let mut keys = Vec::with_capacity(27);
        for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    let mut k = [c[0] + dx, c[1] + dy, c[2] + dz];
                    for (a, ka) in k.iter_mut().enumerate() {
                        if self.periodic[a] {
                            *ka = if self.ncell[a] == 0 { 0 } else { ka.rem_euclid(self.ncell[a]) };
                        }
                    }
                    if !keys.contains(&k) {
                        keys.push(k);
                    }
                }
            }
        }
        for k in keys {
            if let Some(v) = self.map.get(&k) {
                out.extend_from_slice(v);
            }
        }
    }
}

struct CsvRow {
    id: u64,
    pos: [f64; 3],
    r: Option<f64>,
    line: usize,
}

/// Reads a particle CSV file `id,x,y,z[,r]` (m). Lines starting with `#` and a header line
/// starting with `id` are skipped.
fn read_csv(file_name: &str, text: &str) -> Result<Vec<CsvRow>, ScenarioError> {
    let mut rows = Vec::new();
    let fe = |line: usize, col: usize, m: String| ScenarioError {
        file: file_name.to_string(),
        line,
        column: col,
        message: m,
        snippet: None,
    };
    for (ln, raw) in text.lines().enumerate() {
        let line = ln + 1;
        let l = raw.trim();
        if l.is_empty() || l.starts_with('#') || (rows.is_empty() && l.to_ascii_lowercase().starts_with("id")) {
            continue;
        }
        let fields: Vec<&str> = l.split(',').map(str::trim).collect();
        if fields.len() != 4 && fields.len() != 5 {
            return Err(fe(
                line,
                1,
                format!("{} columns; expected 4 (id,x,y,z) or 5 (id,x,y,z,r)", fields.len()),
            ));
        }
        let id: u64 = fields[0]
            .parse()
            .map_err(|_| fe(line, 1, format!("column `id` = `{}` is not a non-negative integer", fields[0])))?;
        let mut v = [0.0; 4];
        let names = ["x", "y", "z", "r"];
        for c in 1..fields.len() {
            let x: f64 = fields[c]
                .parse()
                .map_err(|_| fe(line, c + 1, format!("column `{}` = `{}` is not a number", names[c - 1], fields[c])))?;
            if !x.is_finite() {
                return Err(fe(line, c + 1, format!("column `{}` = {x}; allowed: finite", names[c - 1])));
            }
            v[c - 1] = x;
        }
        let r = if fields.len() == 5 {
            if v[3] <= 0.0 {
                return Err(fe(line, 5, format!("column `r` = {} m; allowed: radius > 0", v[3])));
            }
            Some(v[3])
        } else {
            None
        };
        rows.push(CsvRow {
            id,
            pos: [v[0], v[1], v[2]],
            r,
            line,
        });
    }
    Ok(rows)
}

fn make_particles(
    src: &Source,
    spec: &ScenarioFile,
    domain: &Domain,
    base: &Path,
    mat_index: &HashMap<String, u16>,
) -> Result<(Particles, u64), ScenarioError> {
    let names: Vec<&str> = spec.materials.iter().map(|m| m.name.as_str()).collect();
    // pass 1: validate sources, read files, find r_max
    let mut csv: Vec<Option<(String, Vec<CsvRow>)>> = Vec::new();
    let mut rmax: f64 = 0.0;
    for (i, s) in spec.particles.iter().enumerate() {
        let p = |k: &str| at!["particles", i, k];
        if !mat_index.contains_key(&s.material) {
            let hint = suggest(&s.material, names.iter().copied())
                .map(|x| format!("; did you mean `{x}`?"))
                .unwrap_or_default();
            return Err(src.error_at(&p("material"), format!("key `material`: unknown material `{}`{hint}", s.material)));
        }
        let n_kinds = s.file.is_some() as u8 + s.lattice.is_some() as u8 + s.random.is_some() as u8;
        if n_kinds != 1 {
            return Err(src.error_at(
                &at!["particles", i],
                format!("particles[{i}]: give exactly one of `file`, `lattice` or `random` (found {n_kinds})"),
            ));
        }
        if !(s.max_overlap >= 0.0 && s.max_overlap <= 0.5) {
            return Err(src.error_at(
                &p("max_overlap"),
                format!(
                    "key `max_overlap` = {}; allowed: 0 ≤ max_overlap ≤ 0.5 (fraction of the smaller radius)",
                    s.max_overlap
                ),
            ));
        }
        for (k, v) in [("velocity", &s.velocity), ("angular_velocity", &s.angular_velocity)] {
            if !finite3(v) {
                return Err(src.error_at(&p(k), format!("key `{k}` = {}; allowed: finite", fmt3(v))));
            }
        }
        let rr = radii(src, s, i, s.file.is_none())?;
        if let Some(f) = &s.file {
            let path = base.join(f);
            let text = std::fs::read_to_string(&path).map_err(|err| {
                src.error_at(
                    &p("file"),
                    format!("key `file` = \"{f}\": cannot read the particle file {}: {err}", path.display()),
                )
            })?;
            let fname = path.display().to_string();
            let rows = read_csv(&fname, &text)?;
            if rows.is_empty() {
                return Err(src.error_at(
                    &p("file"),
                    format!("key `file` = \"{f}\": the particle file {fname} lists no particles"),
                ));
            }
            for row in &rows {
                let r = match (row.r, rr) {
                    (Some(r), _) => r,
                    (None, Some((a, _))) => a,
                    (None, None) => {
                        return Err(ScenarioError {
                            file: fname.clone(),
                            line: row.line,
                            column: 1,
                            message: format!(
                                "no radius: this row has no `r` column and particles[{i}] of {} gives no `radius` (m)",
                                src.name
                            ),
                            snippet: None,
                        })
                    }
                };
                rmax = rmax.max(r);
            }
            csv.push(Some((fname, rows)));
        } else {
            rmax = rmax.max(rr.map(|x| x.1).unwrap_or(0.0));
            csv.push(None);
        }
    }
    let mut particles = Particles::default();
    let mut origin: Vec<Origin> = Vec::new();
    let mut grid = Grid::new(domain, (2.0 * rmax).max(1e-300));
    let mut near = Vec::new();
    let mut rng_state = spec.seed;
    for (i, s) in spec.particles.iter().enumerate() {
        let mat = mat_index[&s.material];
        let rho = spec.materials[mat as usize].density;
        let v = Vec3::from(s.velocity);
        let w = Vec3::from(s.angular_velocity);
        let push = |particles: &mut Particles, origin: &mut Vec<Origin>, grid: &mut Grid, id: u64, x: Vec3, r: f64, o: Origin| {
            let k = particles.len();
            particles.push_sphere(id, x, r, rho, mat);
            particles.vel[k] = v;
            particles.omega[k] = w;
            origin.push(o);
            grid.insert(&x, k as u32);
        };
        if let Some((fname, rows)) = &csv[i] {
            let r0 = s.radius.or(s.radius_range.map(|x| x[0]));
            for row in rows {
                let x = Vec3::from(row.pos);
                for a in 0..3 {
                    if !domain.periodic[a] && (x[a] < domain.lo[a] || x[a] > domain.hi[a]) {
                        return Err(ScenarioError {
                            file: fname.clone(),
                            line: row.line,
                            column: 1,
                            message: format!(
                                "particle id {} at {} = {} m is outside the domain [{}, {}] m (non-periodic axis); allowed: inside the domain",
                                row.id,
                                ["x", "y", "z"][a],
                                x[a],
                                domain.lo[a],
                                domain.hi[a]
                            ),
                            snippet: None,
                        });
                    }
                }
                let r = row.r.or(r0).unwrap_or(0.0);
                push(
                    &mut particles,
                    &mut origin,
                    &mut grid,
                    row.id,
                    x,
                    r,
                    Origin::Csv {
                        file: fname.clone(),
                        line: row.line,
                        source: i,
                    },
                );
            }
            continue;
        }
        let (rmin_s, rmax_s) = radii(src, s, i, true)?.unwrap_or((0.0, 0.0));
        let mut rng = SplitMix64::new(s.seed.unwrap_or(spec.seed.wrapping_add(i as u64)));
        let first = match s.first_id {
            Some(f) => f,
            None => particles.id.iter().max().map_or(1, |m| m + 1),
        };
        let radius = |rng: &mut SplitMix64| {
            if rmax_s > rmin_s {
                rng.range(rmin_s, rmax_s)
            } else {
                rmin_s
            }
        };
        if let Some(l) = &s.lattice {
            let sp = l.spacing.unwrap_or(2.1 * rmax_s);
            if !(sp >= 2.0 * rmax_s && sp.is_finite()) {
                return Err(src.error_at(
                    &at!["particles", i, "lattice", "spacing"],
                    format!("key `spacing` = {sp} m; allowed: ≥ 2 r_max = {:.4e} m (no overlaps)", 2.0 * rmax_s),
                ));
            }
            check_box(src, i, "lattice", &l.lo, &l.hi, domain, rmax_s)?;
            let n: Vec<usize> = (0..3)
                .map(|a| (((l.hi[a] - l.lo[a] - 2.0 * rmax_s) / sp).floor() as usize) + 1)
                .collect();
            let sites = n[0] * n[1] * n[2];
            let count = l.count.unwrap_or(sites);
            if count == 0 || count > sites {
                return Err(src.error_at(
                    &at!["particles", i, "lattice", "count"],
                    format!("key `count` = {count}; allowed: 1 ≤ count ≤ {sites} (sites of the box at spacing {sp:.4e} m)"),
                ));
            }
            let mut id = first;
            'outer: for kz in 0..n[2] {
                for ky in 0..n[1] {
                    for kx in 0..n[0] {
                        if (id - first) as usize >= count {
                            break 'outer;
                        }
                        let x = Vec3::new(
                            l.lo[0] + rmax_s + kx as f64 * sp,
                            l.lo[1] + rmax_s + ky as f64 * sp,
                            l.lo[2] + rmax_s + kz as f64 * sp,
                        );
                        let r = radius(&mut rng);
                        push(&mut particles, &mut origin, &mut grid, id, x, r, Origin::Generated { source: i });
                        id += 1;
                    }
                }
            }
        } else if let Some(rs) = &s.random {
            check_box(src, i, "random", &rs.lo, &rs.hi, domain, rmax_s)?;
            if rs.count == 0 {
                return Err(src.error_at(&at!["particles", i, "random", "count"], "key `count` = 0; allowed: ≥ 1"));
            }
            let attempts = rs.max_attempts.unwrap_or(1000).max(1);
            for q in 0..rs.count {
                let r = radius(&mut rng);
                let mut placed = false;
                for _ in 0..attempts {
                    let x = Vec3::new(
                        rng.range(rs.lo[0] + r, rs.hi[0] - r),
                        rng.range(rs.lo[1] + r, rs.hi[1] - r),
                        rng.range(rs.lo[2] + r, rs.hi[2] - r),
                    );
                    grid.near(&x, &mut near);
                    if near
                        .iter()
                        .all(|&k| grid.sep(&x, &particles.pos[k as usize]) >= r + particles.radius[k as usize])
                    {
                        push(
                            &mut particles,
                            &mut origin,
                            &mut grid,
                            first + q as u64,
                            x,
                            r,
                            Origin::Generated { source: i },
                        );
                        placed = true;
                        break;
                    }
                }
                if !placed {
                    let vol: f64 = (0..3).map(|a| rs.hi[a] - rs.lo[a]).product();
                    return Err(src.error_at(
                        &at!["particles", i, "random", "count"],
                        format!(
                            "key `count` = {}: could only insert {q} particles without overlap ({attempts} attempts each; solid fraction so far {:.3}); \
                             allowed: fewer particles or a larger box (random insertion jams near a solid fraction of 0.3)",
                            rs.count,
                            particles.radius.iter().map(|r| 4.0 / 3.0 * std::f64::consts::PI * r * r * r).sum::<f64>() / vol
                        ),
                    ));
                }
            }
        }
        rng_state = rng.state;
    }
    // ids unique, no overlaps beyond the allowed ones
    let mut ids: HashMap<u64, usize> = HashMap::new();
    for k in 0..particles.len() {
        if let Some(j) = ids.insert(particles.id[k], k) {
            let msg = format!(
                "particle id {} appears twice ({} and {}); allowed: unique ids",
                particles.id[k],
                origin[j].describe(),
                origin[k].describe()
            );
            return Err(located(src, &origin[k], msg));
        }
    }
    for k in 0..particles.len() {
        grid.near(&particles.pos[k], &mut near);
        for &j in near.iter() {
            let j = j as usize;
            if j >= k {
                continue;
            }
            let (ri, rj) = (particles.radius[k], particles.radius[j]);
            let overlap = ri + rj - grid.sep(&particles.pos[k], &particles.pos[j]);
            let tol = spec.particles[origin[k].source()]
                .max_overlap
                .max(spec.particles[origin[j].source()].max_overlap)
                * ri.min(rj);
            if overlap > tol {
                let msg = format!(
                    "particles id {} ({}) and id {} ({}) overlap by {:.4e} m ({:.2} % of the smaller radius); allowed: ≤ max_overlap × r = {:.4e} m \
                     (set `max_overlap` in [[particles]] to accept settled beds)",
                    particles.id[j],
                    origin[j].describe(),
                    particles.id[k],
                    origin[k].describe(),
                    overlap,
                    100.0 * overlap / ri.min(rj),
                    tol
                );
                return Err(located(src, &origin[k], msg));
            }
        }
    }
    Ok((particles, rng_state))
}

fn located(src: &Source, o: &Origin, msg: String) -> ScenarioError {
    match o {
        Origin::Csv { file, line, .. } => ScenarioError {
            file: file.clone(),
            line: *line,
            column: 1,
            message: msg,
            snippet: None,
        },
        Origin::Generated { source } => {
            let s = &at!["particles", *source];
            let key = ["random", "lattice"]
                .into_iter()
                .find(|k| src.span_of(&[s[0].clone(), s[1].clone(), Seg::from(*k)]).is_some());
            match key {
                Some(k) => src.error_at(&at!["particles", *source, k], format!("key `{k}`: {msg}")),
                None => src.error_at(s, msg),
            }
        }
    }
}

/// The resolved absolute directory of a scenario file (for relative particle files).
pub fn base_dir(path: &Path) -> PathBuf {
    path.parent().map(Path::to_path_buf).unwrap_or_default()
}

/// Every scenario key: (table, key, unit, default, meaning). Printed by `dem models --markdown`.
pub const KEYS: &[(&str, &str, &str, &str, &str)] = &[
    ("(top level)", "description", "-", "none", "free text describing the scenario"),
    ("(top level)", "gravity", "m/s²", "[0, 0, 0]", "gravitational acceleration"),
    (
        "(top level)",
        "dt",
        "s",
        "0.2 × stability limit",
        "time step; refused above the stability limit unless `force_dt`",
    ),
    ("(top level)", "force_dt", "-", "false", "accept a `dt` above the stability limit"),
    ("(top level)", "skin", "m", "0.2 × mean radius", "neighbour-list skin, ≥ 0"),
    ("(top level)", "seed", "-", "0", "seed of the particle generators"),
    ("[domain]", "lo", "m", "required", "lower corner [x, y, z]"),
    ("[domain]", "hi", "m", "required", "upper corner; hi > lo on every axis"),
    (
        "[domain]",
        "periodic",
        "-",
        "[false, false, false]",
        "periodicity per axis; a periodic axis must be ≥ 3 interaction cells long",
    ),
    (
        "[[material]]",
        "name",
        "-",
        "required",
        "name used by interactions, walls and particles",
    ),
    ("[[material]]", "density", "kg/m³", "2500", "density, > 0"),
    (
        "[[material]]",
        "youngs_modulus",
        "Pa",
        "required",
        "Young's modulus E > 0 (`inf`: rigid)",
    ),
    ("[[material]]", "poisson_ratio", "-", "required", "Poisson's ratio, −1 < ν < 0.5"),
    (
        "[[interaction]]",
        "materials",
        "-",
        "required",
        "the two material names, [\"a\", \"b\"]",
    ),
    (
        "[[interaction]]",
        "law",
        "-",
        "required",
        "contact law `{ type = \"...\", ... }`; see the contact laws below",
    ),
    (
        "[[wall]]",
        "type",
        "-",
        "required",
        "wall type; see the walls below (other keys are the wall's parameters)",
    ),
    ("[[particles]]", "material", "-", "required", "material name"),
    (
        "[[particles]]",
        "file",
        "-",
        "-",
        "CSV `id,x,y,z[,r]` (m) relative to the scenario; `#` lines and an `id,...` header skipped",
    ),
    (
        "[[particles]]",
        "lattice",
        "-",
        "-",
        "`{ lo, hi, spacing = 2.1 r_max, count = all sites }`: simple cubic sites in a box (m)",
    ),
    (
        "[[particles]]",
        "random",
        "-",
        "-",
        "`{ lo, hi, count, max_attempts = 1000 }`: random sequential insertion in a box, no overlaps",
    ),
    (
        "[[particles]]",
        "radius",
        "m",
        "-",
        "radius, > 0 (one of `radius`, `radius_range` for generated particles)",
    ),
    (
        "[[particles]]",
        "radius_range",
        "m",
        "-",
        "uniform radii in [r_min, r_max], 0 < r_min ≤ r_max",
    ),
    ("[[particles]]", "velocity", "m/s", "[0, 0, 0]", "initial velocity"),
    (
        "[[particles]]",
        "angular_velocity",
        "rad/s",
        "[0, 0, 0]",
        "initial angular velocity",
    ),
    (
        "[[particles]]",
        "seed",
        "-",
        "seed + source index",
        "seed of this source's generator",
    ),
    (
        "[[particles]]",
        "first_id",
        "-",
        "largest id so far + 1",
        "id of the first generated particle",
    ),
    (
        "[[particles]]",
        "max_overlap",
        "-",
        "0",
        "accepted overlap as a fraction of the smaller radius, in [0, 0.5]",
    ),
    ("[[stage]]", "name", "-", "stage N", "name for reports"),
    (
        "[[stage]]",
        "time",
        "s",
        "-",
        "duration (upper bound); `time` or `steps` is required",
    ),
    ("[[stage]]", "steps", "-", "-", "number of steps (upper bound)"),
    (
        "[[stage]]",
        "kinetic_energy_below",
        "J",
        "-",
        "end early when the kinetic energy is below this",
    ),
    (
        "[[stage]]",
        "kinetic_energy_ratio_below",
        "-",
        "-",
        "end early when the kinetic energy is below this fraction of its peak in the stage, in (0, 1)",
    ),
    (
        "[[stage]]",
        "min_time",
        "s",
        "0",
        "kinetic-energy conditions count only after this time into the stage",
    ),
    ("[[stage]]", "check_every", "-", "100", "steps between kinetic-energy tests"),
    (
        "[output]",
        "vtu_every / vtu_interval",
        "steps / s",
        "first and last only",
        "VTU snapshots (particles and walls) with PVD series",
    ),
    (
        "[output]",
        "csv_every / csv_interval",
        "steps / s",
        "100 steps",
        "rows of series.csv (time, kinetic energy, contacts, wall forces)",
    ),
    (
        "[output]",
        "checkpoint_every / checkpoint_interval",
        "steps / s",
        "end and SIGINT/SIGTERM only",
        "checkpoint.ckpt (atomic rewrite)",
    ),
];
