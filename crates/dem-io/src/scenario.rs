//! The TOML scenario format: what a run simulates, in SI units.
//!
//! ```toml
//! description = "what this scenario is for"     # optional
//! gravity = [0.0, 0.0, -9.81]                   # m/s², default [0, 0, 0]
//! dt = 2e-6                                     # s, optional: default 0.2 × stability limit
//! force_dt = false                              # accept dt above the stability limit
//! skin = 1e-4                                   # m, neighbour skin, default 0.2 × mean radius
//! seed = 1                                      # seed of particle generation
//! local_damping = 0.7                           # Cundall damping in [0, 1), quasi-static runs only
//!
//! [domain]
//! lo = [0, 0, 0]                                # m
//! hi = [0.02, 0.02, 0.05]                       # m, hi > lo on every axis
//! periodic = [false, false, false]
//! lost_particles = "warn"                       # or "remove" / "stop": particles leaving the box
//!
//! [[material]]
//! name = "glass"
//! density = 2500.0                              # kg/m³
//! youngs_modulus = 1e7                          # Pa (inf: rigid)
//! poisson_ratio = 0.3                           # -1 < ν < 0.5
//!
//! [[interaction]]                              # every pair that can touch needs one
//! materials = ["glass", "glass"]
//! law = { type = "hertz_mindlin", restitution = 0.5, friction = 0.5 }
//!
//! [[interaction]]
//! materials = ["glass", "steel"]
//! law = { type = "hertz_mindlin", restitution = 0.5, friction = 0.3 }
//! # or: interact = false                        # declared not to touch (no law)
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
//! [[template]]                                  # a particle kind for insertions
//! name = "beads"
//! material = "glass"
//! psd = { basis = "mass", passing = [[1.0e-3, 0.0], [1.5e-3, 0.6], [2.0e-3, 1.0]] }  # d (m), fraction
//!
//! [[insertion]]                                 # pour during the run (and [[deletion]]: an outlet)
//! template = "beads"
//! region = { shape = "box", lo = [0, 0, 0.04], hi = [0.02, 0.02, 0.05] }
//! mass_rate = 0.02                              # kg/s, over [start, end]
//! end = 0.2                                     # s
//!
//! [[stage]]
//! name = "settle"
//! time = 0.5                                    # s, upper bound (or steps = N)
//! kinetic_energy_ratio_below = 1e-3             # end early below 1e-3 of the stage's peak
//!
//! [[stage]]                                     # a stage program (walls found by `name`)
//! name = "consolidate"
//! time = 0.3                                    # s, upper bound
//! on_start = [{ servo = { wall = "platen", target_stress = 2e3, gain = 3e-5 } }]
//! until = { wall_stress = { wall = "platen", ge = 2e3 } }
//! on_end = [{ record = { name = "sigma", quantity = "wall_stress", wall = "platen" } }]
//!
//! [output]
//! vtu_interval = 0.01                           # s (or vtu_every = steps)
//! csv_every = 100                               # steps (or csv_interval = s)
//! checkpoint_interval = 0.1                     # s (or checkpoint_every = steps)
//! series = [{ name = "gauge", quantity = "group_z", ids = [0, 99] }]   # extra series.csv columns
//! ```
//!
//! Templates, insertion at a rate and deletion regions: [`insertion`] (the keys and the
//! decisions) and [`feed`] (what happens between steps). Bonds: `[[bond]]` tables with `type = "timoshenko"` and the model's parameters, created
//! after the particles (see `dem models`). Stage conditions and actions: [`dem_core::stage`]
//! and the run's order of events: [`crate::run`].
//!
//! Every table denies unknown keys. [`KEYS`] documents every key (it is printed by
//! `dem models --markdown`).
//!
//! Decisions made for robustness (issue 13):
//! - relative paths (particle CSV files, a wall's `file`, e.g. an STL mesh) are resolved
//!   against the scenario file's folder, never the current directory ([`wall_files`]);
//! - every material pair that can touch (particle–particle, particle–wall) needs an
//!   `[[interaction]]`: a law, or `interact = false` ([`pairs`]);
//! - particle counts are estimated against the memory limit before anything is generated, and
//!   the overlap grid hashes occupied cells only ([`particles`]);
//! - `[domain] lost_particles` chooses what happens to particles that leave a non-periodic
//!   axis: reported (`"warn"`, the default), removed, or the run stops.

// Key paths are built with `at![...]` (a Vec) and passed as slices.
#![allow(clippy::useless_vec)]

mod csv;
pub mod feed;
pub mod insertion;
mod keys;
pub mod pairs;
pub mod particles;
mod plan;
mod plugins;
mod schema;
#[cfg(test)]
mod tests;
pub mod wall_files;

pub use keys::KEYS;
pub use plan::{builtin_series_columns, Every, OutputPlan, OutputSpec, Stage, StageSpec};
pub(crate) use plugins::located_plugin_error;
use plugins::{plugin_message, wall_names};
pub use schema::{DomainSpec, InteractionSpec, LatticeSpec, ParticleSource, RandomSpec, ScenarioFile};

use crate::at;
use crate::locate::{backticked, path_string, suggest, ScenarioError, Seg, Source};
use dem_core::{Domain, LostPolicy, Particles, Simulation, SimulationBuilder, Vec3};
use std::collections::{BTreeSet, HashMap};
use std::path::{Path, PathBuf};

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
    /// What happens to particles that leave a non-periodic axis (`[domain] lost_particles`).
    pub lost_particles: LostPolicy,
    /// Insertion sources and deletion regions (`[[insertion]]`, `[[deletion]]`), if any.
    pub feed: Option<feed::Feed>,
    /// The extra `series.csv` columns (`[output] series`).
    pub series: Vec<dem_core::stage::RecordReading>,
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

pub(crate) fn toml_error(src: &Source, e: &toml::de::Error) -> ScenarioError {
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
            None => src
                .find_key_in_span("type", &span)
                .or_else(|| src.find_key_in_span("model", &span))
                .or_else(|| src.find_key_in_span("shape", &span)),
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
    let mut spec = parse(&src)?;
    wall_files::resolve_wall_files(&src, &mut spec, base)?;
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
        if !finite3(v) || v.iter().any(|c| c.abs() > dem_core::domain::MAX_COORDINATE) {
            return Err(e(
                at!["domain", key],
                format!(
                    "key `{key}` = {}; allowed: finite coordinates within ±{:e} m",
                    fmt3(v),
                    dem_core::domain::MAX_COORDINATE
                ),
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
    let lost_particles = match d.lost_particles.as_deref() {
        None | Some("warn") => LostPolicy::Warn,
        Some("remove") => LostPolicy::Remove,
        Some("stop") => LostPolicy::Stop,
        Some(other) => {
            let hint = suggest(other, ["warn", "remove", "stop"])
                .map(|s| format!("; did you mean `{s}`?"))
                .unwrap_or_default();
            return Err(e(
                at!["domain", "lost_particles"],
                format!("key `lost_particles` = \"{other}\"; allowed: \"warn\" (keep and report them), \"remove\" or \"stop\"{hint}"),
            ));
        }
    };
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
        let law = match (&it.law, it.interact) {
            (Some(_), Some(false)) => {
                return Err(e(
                    at!["interaction", i, "interact"],
                    format!(
                        "key `interact` = false with a `law` (interaction `{}`-`{}`); allowed: a `law`, or `interact = false` without one",
                        it.materials[0], it.materials[1]
                    ),
                ))
            }
            (None, Some(false)) => {
                seen_pairs.insert((ia.min(ib), ia.max(ib)), i);
                continue;
            }
            (Some(l), _) => l,
            (None, _) => {
                return Err(e(
                    at!["interaction", i],
                    format!(
                        "interaction[{i}] (`{}`-`{}`): no `law`; give `law = {{ type = \"...\", ... }}` (see `dem models`), \
                         or `interact = false` to declare that these materials do not touch",
                        it.materials[0], it.materials[1]
                    ),
                ))
            }
        };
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
        law.validate().map_err(law_err)?;
        law.build(&spec.materials[ia as usize], &spec.materials[ib as usize])
            .map_err(law_err)?;
    }
    // walls
    let mut walls = Vec::new();
    let mut wall_materials = Vec::new();
    for (i, w) in spec.walls.iter().enumerate() {
        let m = lookup(w.material(), at!["wall", i, "material"], "material")?;
        let wall = w.build(m).map_err(|err| located_plugin_error(src, at!["wall", i], &err, "type"))?;
        walls.push(wall);
        wall_materials.push(m);
    }
    let wall_names = wall_names(src, &spec)?;
    if let Some(a) = spec.local_damping {
        if !(0.0..1.0).contains(&a) {
            return Err(e(
                at!["local_damping"],
                format!("key `local_damping` = {a}; allowed: 0 ≤ local_damping < 1"),
            ));
        }
    }
    for (i, bc) in spec.bonds.iter().enumerate() {
        bc.validate()
            .map_err(|err| located_plugin_error(src, at!["bond", i], &err, "bond"))?;
    }
    let (stages, output) = plan::stages_and_output(src, &spec)?;
    let series = spec.output.series.clone();
    let feed_plan = insertion::plan(src, &spec, &domain, &mat_index)?;
    // every pair that can touch has an interaction (before the possibly slow generation)
    let mut particle_materials: BTreeSet<u16> = spec.particles.iter().filter_map(|s| mat_index.get(&s.material).copied()).collect();
    particle_materials.extend(feed_plan.iter().flat_map(|f| f.materials()));
    if let Some(p) = &particles {
        particle_materials.extend(p.material.iter().copied());
    }
    pairs::check_pairs(src, &spec, &seen_pairs, &particle_materials, &wall_materials)?;
    // particles
    let mut rng_state = spec.seed;
    // the stable ids of each source's particles (unknown on resume: the loads' checkpointed
    // state restores them)
    let mut source_ids: Vec<Vec<u64>> = vec![Vec::new(); spec.particles.len()];
    let particles = match particles {
        Some(p) => p,
        None => {
            let (p, st, sources) = particles::make_particles(src, &spec, &domain, base, &mat_index)?;
            rng_state = st;
            for (k, &s) in sources.iter().enumerate() {
                source_ids[s].push(p.id[k]);
            }
            p
        }
    };
    let inserts = feed_plan.as_ref().is_some_and(|f| !f.insertions.is_empty());
    if particles.is_empty() && !inserts {
        return Err(src.error_at_offset(0, "the scenario has no particles: add a [[particles]] or an [[insertion]] table"));
    }
    // the inserted particles' stability limit; the time step and skin of a scenario that
    // starts empty come from them
    let feed_limit = match &feed_plan {
        Some(f) => f.time_step_limit(src, &spec, &mat_index)?,
        None => (f64::INFINITY, String::new()),
    };
    if let (Some(dt), false) = (spec.dt, spec.force_dt) {
        if dt > feed_limit.0 {
            return Err(e(
                at!["dt"],
                format!(
                    "key `dt` = {dt:.4e} s is above the stability limit {:.4e} s set by {}; allowed: dt ≤ {:.4e} s, or set \
                     `force_dt = true` to run it anyway",
                    feed_limit.0, feed_limit.1, feed_limit.0
                ),
            ));
        }
    }
    let starts_empty = particles.is_empty();
    let next_id = particles.id.iter().max().map_or(Some(1), |m| m.checked_add(1));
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
        bonds,
        particles: spec_particles,
        local_damping,
        ..
    } = spec;
    let has_dt = dt.is_some();
    for it in interactions {
        let [a, c] = it.materials;
        if let Some(law) = it.law {
            b.interaction(&a, &c, law);
        }
    }
    for w in walls {
        b.wall(w);
    }
    for (i, n) in wall_names.iter().enumerate() {
        if let Some(n) = n {
            b.name_wall(i, n);
        }
    }
    b.set_particles(particles).gravity(Vec3::from(gravity)).force_dt(force_dt);
    let feed = match (feed_plan, next_id) {
        (Some(f), Some(id)) => Some(feed::Feed::attach(f, &mut b, id)),
        (Some(_), None) => {
            return Err(src.error_at(
                &at!["insertion"],
                format!("particle ids run past {}: no id is left for inserted particles", u64::MAX),
            ))
        }
        (None, _) => None,
    };
    if let (true, Some(f)) = (starts_empty, &feed) {
        if dt.is_none() && feed_limit.0.is_finite() {
            b.dt(0.2 * feed_limit.0);
        }
        if skin.is_none() {
            b.skin(0.2 * f.plan.mean_radius());
        }
    }
    for (i, ps) in spec_particles.iter().enumerate() {
        if ps.force.is_some() || ps.torque.is_some() {
            b.hook(Box::new(dem_core::body_force::ConstantLoad::new(
                &format!("particles[{i}] load"),
                std::mem::take(&mut source_ids[i]),
                Vec3::from(ps.force.unwrap_or_default()),
                Vec3::from(ps.torque.unwrap_or_default()),
            )));
        }
    }
    for (i, bc) in bonds.iter().enumerate() {
        bc.attach(&mut b)
            .map_err(|err| located_plugin_error(src, at!["bond", i], &err, "bond"))?;
    }
    if let Some(a) = local_damping {
        // last, so that it damps the total force
        let d = dem_core::damping::LocalDamping::new(a).map_err(|err| e(at!["local_damping"], format!("key `local_damping`: {err:#}")))?;
        b.hook(Box::new(d));
    }
    if let Some(dt) = dt {
        b.dt(dt);
    }
    if let Some(s) = skin {
        b.skin(s);
    }
    let mut sim = b.build().map_err(|err| {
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
        tracing::warn!(
            "{}: every [[interaction]] has `interact = false`: particles will not touch each other or the walls",
            src.name
        );
    }
    sim.set_lost_policy(lost_particles);
    plan::check_stage_plugins(src, &stages, &sim)?;
    plan::check_series(src, &series, &plan::builtin_series_columns(sim.walls.len()), &sim)?;
    let mut stability_limit = sim.stability_limit();
    if feed_limit.0 < stability_limit.0 {
        if !has_dt && sim.dt > 0.2 * feed_limit.0 {
            sim.set_dt(0.2 * feed_limit.0, false)
                .map_err(|err| src.error_at_offset(0, format!("{err:#}")))?;
        }
        stability_limit = feed_limit;
    }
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
        lost_particles,
        feed,
        series,
    })
}

/// The resolved absolute directory of a scenario file (for relative particle files).
pub fn base_dir(path: &Path) -> PathBuf {
    path.parent().map(Path::to_path_buf).unwrap_or_default()
}
