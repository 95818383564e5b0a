//! `[[stage]]` and `[output]`: the stages of a run and how often each kind of output is
//! written, validated into a [`Stage`] list and an [`OutputPlan`].

// Key paths are built with `at![...]` (a Vec) and passed as slices.
#![allow(clippy::useless_vec)]

use super::ScenarioFile;
use crate::at;
use crate::locate::{ScenarioError, Seg, Source};
use dem_core::{StageAction, StageConditionConfig};
use serde::Deserialize;
use std::sync::Arc;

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
    /// Stage conditions ([`dem_core::stage`]): a table whose keys name conditions
    /// (`until = { wall_stress = { wall = "platen", ge = 2e4 } }`), or an array of one-key
    /// tables. Any condition that holds ends the stage (tested after every step).
    #[serde(default)]
    pub until: Option<toml::Value>,
    /// Actions run in order when the stage starts (`on_start = [{ remove_wall = "die" }]`).
    #[serde(default)]
    pub on_start: Vec<toml::Value>,
    /// Actions run in order when the stage ends.
    #[serde(default)]
    pub on_end: Vec<toml::Value>,
    /// Quantities sampled after every step and summarised into readings at the end
    /// ([`dem_core::stage::monitor`]).
    #[serde(default)]
    pub monitor: Vec<dem_core::stage::Monitor>,
    /// Contact network and `dem cg` dumps during this stage only: at its first state (the step
    /// that ended the previous stage) and every this many steps into it, ≥ 1 (default none;
    /// e.g. snapshots of a steady window for a time average).
    #[serde(default)]
    pub contacts_every: Option<u64>,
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
    /// Contact network (VTU lines) and `dem cg` dumps every N steps, and at the last step
    /// (default: none).
    #[serde(default)]
    pub contacts_every: Option<u64>,
    /// Contact network and `dem cg` dumps every this much simulated time (s).
    #[serde(default)]
    pub contacts_interval: Option<f64>,
    /// Contact network and `dem cg` dumps at the last step only (default false).
    #[serde(default)]
    pub contacts_at_end: bool,
    /// The contact laws' history fields (e.g. the tangential spring `xi_x`, `xi_y`, `xi_z`)
    /// as cell arrays `history_<field>` of the contact network (default false; needs contact
    /// output).
    #[serde(default)]
    pub contacts_history: bool,
    /// Extra `series.csv` columns, after the built-in ones: each a quantity of the `record`
    /// action (`{ name, quantity, wall?, id?, ids?, ... }`, see
    /// [`dem_core::stage::RecordReading`]), sampled at every row, its column named `name`
    /// (e.g. a strain gauge: `{ name = "gauge_lo", quantity = "group_z", ids = [0, 99] }`).
    #[serde(default)]
    pub series: Vec<dem_core::stage::RecordReading>,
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

/// A stage's `until` conditions with the key that names each, in the file's order.
pub type Conditions = Vec<(String, Arc<dyn StageConditionConfig>)>;

/// A validated stage.
#[derive(Clone, Debug)]
pub struct Stage {
    /// Stage-end conditions, with the key that names each (in the file's order).
    pub until: Conditions,
    /// Actions when the stage starts.
    pub on_start: Vec<Arc<dyn StageAction>>,
    /// Actions when the stage ends.
    pub on_end: Vec<Arc<dyn StageAction>>,
    /// Monitors: sampled after every step, summarised into readings at the end.
    pub monitor: Vec<dem_core::stage::Monitor>,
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
    /// Contact dumps every this many steps of the stage, from its start (see
    /// [`StageSpec::contacts_every`]).
    pub contacts_every: Option<u64>,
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
    /// Contact networks and `dem cg` dumps (`None`: not written; `Some(Every::Never)`: at the
    /// last step only).
    pub contacts: Option<Every>,
    /// The law history fields in the contact network.
    pub contacts_history: bool,
}

/// One `{ key = value }` entry as the externally tagged plugin it names; the error names the
/// key and lists the registered ones.
fn plugin<T: ?Sized>(
    src: &Source,
    path: Vec<Seg>,
    key: &str,
    value: &toml::Value,
    what: &str,
    known: &[&str],
) -> Result<Box<T>, ScenarioError>
where
    Box<T>: serde::de::DeserializeOwned,
{
    let mut t = toml::Table::new();
    t.insert(key.to_string(), value.clone());
    toml::Value::Table(t).try_into::<Box<T>>().map_err(|err| {
        let msg = err.message().trim().to_string();
        if msg.contains("unknown variant") || !known.contains(&key) {
            let hint = crate::locate::suggest(key, known.iter().copied())
                .map(|s| format!("; did you mean `{s}`?"))
                .unwrap_or_default();
            return src.error_at(
                &path,
                format!(
                    "key `{key}`: unknown {what}; allowed: {}{hint}",
                    known.iter().map(|k| format!("`{k}`")).collect::<Vec<_>>().join(", ")
                ),
            );
        }
        // a wrong or unknown parameter: point at it when it can be found
        let words = crate::locate::backticked(&msg);
        let located = words.iter().find_map(|w| src.find_key_under(&path, w));
        match located {
            Some((p, _)) => {
                let k = match p.last() {
                    Some(Seg::Key(k)) => k.clone(),
                    _ => key.to_string(),
                };
                src.error_at(&p, format!("key `{k}` ({what} `{key}`): {msg}"))
            }
            None => src.error_at(&path, format!("key `{key}` ({what}): {msg}")),
        }
    })
}

/// Names of the registered stage plugins of one kind.
pub fn stage_plugin_names(kind: &str) -> Vec<&'static str> {
    dem_core::stage::registered()
        .into_iter()
        .filter(|d| d.kind == kind)
        .map(|d| d.name)
        .collect()
}

fn conditions(src: &Source, i: usize, name: &str, until: Option<&toml::Value>) -> Result<Conditions, ScenarioError> {
    let known = stage_plugin_names("stage condition");
    let mut out = Vec::new();
    let mut one = |path: Vec<Seg>, k: &str, v: &toml::Value| -> Result<(), ScenarioError> {
        let c: Box<dyn StageConditionConfig> = plugin(src, path, k, v, "stage condition", &known)?;
        out.push((k.to_string(), Arc::from(c)));
        Ok(())
    };
    match until {
        None => {}
        Some(toml::Value::Table(t)) => {
            for (k, v) in t {
                one(at!["stage", i, "until", k.as_str()], k, v)?;
            }
        }
        Some(toml::Value::Array(a)) => {
            for (j, item) in a.iter().enumerate() {
                match item {
                    toml::Value::Table(t) if t.len() == 1 => {
                        for (k, v) in t {
                            one(at!["stage", i, "until", j, k.as_str()], k, v)?;
                        }
                    }
                    _ => {
                        return Err(src.error_at(
                            &at!["stage", i, "until", j],
                            format!("key `until` (stage `{name}`): entry {j} must be a table with one key, the condition's name, e.g. {{ wall_stress = {{ wall = \"platen\", ge = 2e4 }} }}"),
                        ))
                    }
                }
            }
        }
        Some(_) => {
            return Err(src.error_at(
                &at!["stage", i, "until"],
                format!("key `until` (stage `{name}`): allowed: a table of conditions, e.g. until = {{ wall_stress = {{ wall = \"platen\", ge = 2e4 }} }}, or an array of such tables"),
            ))
        }
    }
    Ok(out)
}

fn actions(src: &Source, i: usize, key: &str, list: &[toml::Value]) -> Result<Vec<Arc<dyn StageAction>>, ScenarioError> {
    let known = stage_plugin_names("stage action");
    let mut out = Vec::new();
    for (j, item) in list.iter().enumerate() {
        match item {
            toml::Value::Table(t) if t.len() == 1 => {
                for (k, v) in t {
                    let a: Box<dyn StageAction> = plugin(src, at!["stage", i, key, j, k.as_str()], k, v, "stage action", &known)?;
                    out.push(Arc::from(a));
                }
            }
            _ => {
                return Err(src.error_at(
                    &at!["stage", i, key, j],
                    format!("key `{key}`: entry {j} must be a table with one key, the action's name, e.g. {{ remove_wall = \"die\" }}"),
                ))
            }
        }
    }
    Ok(out)
}

/// Validates the stages and the output plan of `spec`.
pub(super) fn stages_and_output(src: &Source, spec: &ScenarioFile) -> Result<(Vec<Stage>, OutputPlan), ScenarioError> {
    let e = |p: Vec<Seg>, m: String| src.error_at(&p, m);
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
                format!(
                    "stage `{name}`: give `time` (s) or `steps` as an upper bound; `until` or `kinetic_energy_below` may end it earlier"
                ),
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
        if s.contacts_every == Some(0) {
            return Err(e(
                p("contacts_every"),
                format!("key `contacts_every` = 0 (stage `{name}`); allowed: ≥ 1 (steps)"),
            ));
        }
        let until = conditions(src, i, &name, s.until.as_ref())?;
        let on_start = actions(src, i, "on_start", &s.on_start)?;
        let on_end = actions(src, i, "on_end", &s.on_end)?;
        stages.push(Stage {
            until,
            on_start,
            on_end,
            monitor: s.monitor.clone(),
            name,
            steps: s.steps,
            time: s.time,
            ke_below: s.kinetic_energy_below,
            ke_ratio_below: s.kinetic_energy_ratio_below,
            min_time: s.min_time,
            check_every: s.check_every.unwrap_or(100),
            contacts_every: s.contacts_every,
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
        contacts: match every(
            o.contacts_every,
            o.contacts_interval,
            "contacts_every",
            "contacts_interval",
            Every::Never,
        )? {
            Every::Never if !o.contacts_at_end => None,
            c => Some(c),
        },
        contacts_history: o.contacts_history,
    };
    if output.contacts_history && output.contacts.is_none() && stages.iter().all(|s| s.contacts_every.is_none()) {
        return Err(src.error_at(
            &at!["output", "contacts_history"],
            "key `contacts_history` = true needs contact output; allowed: with `contacts_every`, `contacts_interval` or `contacts_at_end = true` (or a stage's `contacts_every`)".to_string(),
        ));
    }
    Ok((stages, output))
}

/// Checks every stage condition and action against the built simulation (wall names, wall
/// types, areas); the error points at the entry.
pub(super) fn check_stage_plugins(src: &Source, stages: &[Stage], sim: &dem_core::Simulation) -> Result<(), ScenarioError> {
    for (i, st) in stages.iter().enumerate() {
        for (key, c) in &st.until {
            if let Err(err) = c.build(sim) {
                let base = at!["stage", i, "until"];
                let path = src.find_key_under(&base, key).map(|x| x.0).unwrap_or(base);
                return Err(super::located_plugin_error(src, path, &err, key));
            }
        }
        for (j, m) in st.monitor.iter().enumerate() {
            if let Err(err) = m.check(sim) {
                return Err(super::located_plugin_error(src, at!["stage", i, "monitor", j], &err, "monitor"));
            }
        }
        for (list, actions) in [("on_start", &st.on_start), ("on_end", &st.on_end)] {
            for (j, a) in actions.iter().enumerate() {
                if let Err(err) = a.check(sim) {
                    let name = a.typetag_name();
                    return Err(super::located_plugin_error(src, at!["stage", i, list, j, name], &err, name));
                }
            }
        }
    }
    Ok(())
}

/// Checks the `[output] series` columns against the built simulation: unique names that a CSV
/// header can hold, none equal to a built-in column, and quantities that the simulation can
/// measure now (wall names, ids); the error points at the entry.
pub(super) fn check_series(
    src: &Source,
    series: &[dem_core::stage::RecordReading],
    builtin: &[String],
    sim: &dem_core::Simulation,
) -> Result<(), ScenarioError> {
    for (j, c) in series.iter().enumerate() {
        let name = c.name.trim();
        let bad = |m: String| src.error_at(&at!["output", "series", j], m);
        if name.is_empty() || name.contains([',', '"', '\n', '\r']) || name != c.name {
            return Err(bad(format!(
                "key `name` = {:?}; allowed: a non-empty column name without commas, quotes, line breaks or surrounding spaces",
                c.name
            )));
        }
        if builtin.iter().any(|b| b == name) {
            return Err(bad(format!(
                "key `name` = \"{name}\" is a built-in column of series.csv; allowed: another name"
            )));
        }
        if series[..j].iter().any(|o| o.name == c.name) {
            return Err(bad(format!("key `name` = \"{name}\" is given twice; allowed: a name per column")));
        }
        if let Err(err) = dem_core::StageAction::check(c, sim) {
            return Err(super::located_plugin_error(src, at!["output", "series", j], &err, "series"));
        }
    }
    Ok(())
}

/// The built-in columns of `series.csv` for `n_walls` walls, in order: step, time (s), kinetic
/// energy (J), contacts, coordination; per wall its force (N); per wall its torque about its
/// reference point (N·m) and the reference point (m); per wall its compressive normal load (N);
/// per wall its servo target load (N; 0 while the wall is not servo-controlled).
pub fn builtin_series_columns(n_walls: usize) -> Vec<String> {
    let mut h: Vec<String> = ["step", "time", "kinetic_energy", "contacts", "coordination"]
        .map(String::from)
        .to_vec();
    for k in 0..n_walls {
        h.extend([format!("wall{k}_fx"), format!("wall{k}_fy"), format!("wall{k}_fz")]);
    }
    for k in 0..n_walls {
        for c in ["tx", "ty", "tz", "x", "y", "z"] {
            h.push(format!("wall{k}_{c}"));
        }
    }
    for k in 0..n_walls {
        h.push(format!("wall{k}_fn"));
    }
    for k in 0..n_walls {
        h.push(format!("wall{k}_target"));
    }
    h
}
