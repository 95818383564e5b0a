//! Generic checks of registered plugins (contact laws, walls, bond models, stage conditions and
//! actions), driven only by their descriptors (`dem_core::law::registered()`,
//! `dem_core::stage::registered()`): a plugin that passes is usable from a scenario exactly as
//! `dem models` documents it. Shared by `crates/dem-cli/tests/plugins.rs` (everything the `dem`
//! command line links) and `examples/custom-law/tests/plugins.rs` (a downstream crate's law);
//! see `docs/plugins.md`.
//!
//! For each plugin, from its parameter docs ([`ParamDoc`]):
//!
//! * the *minimal table* (every parameter without a default that has an `example`) must
//!   deserialise through the plugin's `typetag` trait under the descriptor's name, and its
//!   serialised form must carry the same tag (tag = descriptor name);
//! * every documented default that is a TOML value must deserialise when written into the
//!   minimal table, and give the same configuration as leaving the key out (numbers to 1e-4
//!   relative, so `0.285714` documents 2/7); defaults that are phrases (`the wall's area`,
//!   `none`) must not look like TOML (`{`, `[`, `"`);
//! * every example of an optional parameter must deserialise in the minimal table;
//! * every key of the serialised configuration must be documented, and every documented key
//!   must be a key of the configuration (seen in the serialised form, or accepted with a
//!   value);
//! * an unknown extra key must be refused, with a message naming it (`deny_unknown_fields`);
//! * every parameter has a unit and a doc, names are unique, the summary is not empty;
//! * contact laws and bond models: the minimal table passes `validate`; contact laws and walls:
//!   the runtime object built from it reports the descriptor's name (`ContactModel::name`,
//!   `Wall::type_name`); a wall whose build needs a file (`mesh`) is exempt from the build;
//! * every `typetag` name of each trait has a descriptor (read from the "unknown variant" error,
//!   which lists them).
#![allow(dead_code)]

use dem_core::bond::BondConfig;
use dem_core::law::{ContactLawConfig, ParamDoc};
use dem_core::stage::{StageAction, StageConditionConfig};
use dem_core::wall::WallConfig;
use dem_core::Material;
use std::collections::BTreeSet;

/// A registered plugin, from either registry.
#[derive(Clone, Copy, Debug)]
pub struct Plugin {
    /// "contact law", "wall", "bond model", "stage condition" or "stage action".
    pub kind: &'static str,
    /// Descriptor name (the scenario's `type` or key).
    pub name: &'static str,
    /// Summary.
    pub summary: &'static str,
    /// Parameter docs.
    pub params: &'static [ParamDoc],
}

/// Every registered plugin, from both registries.
pub fn registered() -> Vec<Plugin> {
    let laws = dem_core::law::registered().into_iter().map(|d| Plugin {
        kind: d.kind,
        name: d.name,
        summary: d.summary,
        params: d.params,
    });
    let stages = dem_core::stage::registered().into_iter().map(|d| Plugin {
        kind: d.kind,
        name: d.name,
        summary: d.summary,
        params: d.params,
    });
    laws.chain(stages).collect()
}

/// A deserialised configuration of one of the five plugin traits.
enum Config {
    Law(Box<dyn ContactLawConfig>),
    Wall(Box<dyn WallConfig>),
    Bond(Box<dyn BondConfig>),
    Condition(Box<dyn StageConditionConfig>),
    Action(Box<dyn StageAction>),
}

impl Config {
    fn json(&self) -> Result<serde_json::Value, String> {
        match self {
            Config::Law(c) => serde_json::to_value(c),
            Config::Wall(c) => serde_json::to_value(c),
            Config::Bond(c) => serde_json::to_value(c),
            Config::Condition(c) => serde_json::to_value(c),
            Config::Action(c) => serde_json::to_value(c),
        }
        .map_err(|e| format!("serialising the configuration failed: {e}"))
    }
}

const KINDS: [&str; 5] = ["contact law", "wall", "bond model", "stage condition", "stage action"];

fn internally_tagged(kind: &str) -> bool {
    matches!(kind, "contact law" | "wall" | "bond model")
}

/// True for an action whose value is one string (`remove_wall = "die"`): one param `value`.
fn value_plugin(p: &Plugin) -> bool {
    p.params.len() == 1 && p.params[0].name == "value"
}

/// The TOML text of the plugin's table with `entries` (key, TOML value), as a scenario holds
/// it: `type = "NAME"` plus the keys for laws, walls and bonds; `[NAME]` with the keys (or
/// `NAME = value`) for stage conditions and actions.
fn table(p: &Plugin, entries: &[(&str, &str)]) -> String {
    let body: String = entries.iter().map(|(k, v)| format!("{k} = {v}\n")).collect();
    if internally_tagged(p.kind) {
        format!("type = \"{}\"\n{body}", p.name)
    } else if value_plugin(p) {
        let v = entries.iter().find(|(k, _)| *k == "value").map(|(_, v)| *v).unwrap_or("\"\"");
        format!("{} = {v}\n", p.name)
    } else {
        format!("[{}]\n{body}", p.name)
    }
}

fn parse_as(kind: &str, text: &str) -> Result<Config, String> {
    let e = |e: toml::de::Error| e.to_string();
    Ok(match kind {
        "contact law" => Config::Law(toml::from_str(text).map_err(e)?),
        "wall" => Config::Wall(toml::from_str(text).map_err(e)?),
        "bond model" => Config::Bond(toml::from_str(text).map_err(e)?),
        "stage condition" => Config::Condition(toml::from_str(text).map_err(e)?),
        "stage action" => Config::Action(toml::from_str(text).map_err(e)?),
        k => return Err(format!("unknown plugin kind `{k}`; known: {KINDS:?}")),
    })
}

/// The tag and the fields (key → value) of a serialised configuration.
fn tag_and_fields(p: &Plugin, v: &serde_json::Value) -> Result<(String, serde_json::Map<String, serde_json::Value>), String> {
    let obj = v.as_object().ok_or_else(|| format!("serialised form is not a table: {v}"))?;
    if internally_tagged(p.kind) {
        let tag = obj.get("type").and_then(|t| t.as_str()).unwrap_or_default().to_string();
        let mut fields = obj.clone();
        fields.remove("type");
        return Ok((tag, fields));
    }
    let (tag, inner) = obj.iter().next().ok_or("serialised form is an empty table")?;
    let fields = match inner {
        serde_json::Value::Object(m) => m.clone(),
        other => serde_json::Map::from_iter([("value".to_string(), other.clone())]),
    };
    Ok((tag.clone(), fields))
}

/// Numbers equal to 1e-4 relative, everything else exactly.
fn close(a: &serde_json::Value, b: &serde_json::Value) -> bool {
    use serde_json::Value as V;
    match (a, b) {
        (V::Number(x), V::Number(y)) => {
            let (x, y) = (x.as_f64().unwrap_or(f64::NAN), y.as_f64().unwrap_or(f64::NAN));
            x == y || (x - y).abs() <= 1e-4 * x.abs().max(y.abs())
        }
        (V::Array(x), V::Array(y)) => x.len() == y.len() && x.iter().zip(y).all(|(x, y)| close(x, y)),
        (V::Object(x), V::Object(y)) => x.len() == y.len() && x.iter().all(|(k, v)| y.get(k).is_some_and(|w| close(v, w))),
        _ => a == b,
    }
}

/// `Some(true)` when `s` is a TOML value, `Some(false)` when it is not but looks like one.
fn toml_value(s: &str) -> Option<bool> {
    let ok = toml::from_str::<toml::Table>(&format!("x = {s}")).is_ok();
    if ok {
        Some(true)
    } else if s.starts_with(['{', '[', '"']) {
        Some(false)
    } else {
        None
    }
}

const UNKNOWN_KEY: &str = "no_such_key_for_the_plugin_check";

/// Every problem of plugin `p` (empty when it passes), each naming the plugin.
pub fn check(p: &Plugin) -> Vec<String> {
    let mut out = Vec::new();
    let mut bad = |m: String| out.push(format!("{} `{}`: {m}", p.kind, p.name));
    if !KINDS.contains(&p.kind) {
        bad(format!("unknown kind; known: {KINDS:?}"));
        return out;
    }
    if p.summary.trim().is_empty() {
        bad("empty summary".into());
    }
    let mut names = BTreeSet::new();
    for q in p.params {
        if !names.insert(q.name) {
            bad(format!("parameter `{}` documented twice", q.name));
        }
        if q.unit.trim().is_empty() {
            bad(format!("parameter `{}` has no unit (\"-\" when dimensionless)", q.name));
        }
        if q.doc.trim().is_empty() {
            bad(format!("parameter `{}` has no doc", q.name));
        }
        for (what, v) in [("default", q.default), ("example", q.example)] {
            if toml_value(v) == Some(false) {
                bad(format!(
                    "parameter `{}`: {what} `{v}` looks like TOML but is not a TOML value",
                    q.name
                ));
            }
        }
    }
    let minimal: Vec<(&str, &str)> = p
        .params
        .iter()
        .filter(|q| q.is_required() && !q.example.is_empty())
        .map(|q| (q.name, q.example))
        .collect();
    let text = table(p, &minimal);
    let base = match parse_as(p.kind, &text) {
        Ok(c) => c,
        Err(e) => {
            bad(format!(
                "the minimal table does not deserialise (give every required parameter an example):\n{text}{e}"
            ));
            return out;
        }
    };
    let base_json = match base.json() {
        Ok(v) => v,
        Err(e) => {
            bad(e);
            return out;
        }
    };
    let (tag, fields) = match tag_and_fields(p, &base_json) {
        Ok(x) => x,
        Err(e) => {
            bad(e);
            return out;
        }
    };
    if tag != p.name {
        bad(format!("typetag name `{tag}` differs from the descriptor name"));
    }
    for k in fields.keys() {
        if !names.contains(k.as_str()) {
            bad(format!("key `{k}` of the configuration is not documented"));
        }
    }
    // every documented key must exist: seen in the serialised form or accepted with a value
    let mut accepted: BTreeSet<&str> = minimal.iter().map(|(k, _)| *k).collect();
    for q in p.params.iter().filter(|q| !q.is_required() || q.example.is_empty()) {
        let values = [("default", q.default), ("example", q.example)];
        for (what, v) in values.into_iter().filter(|(_, v)| toml_value(v) == Some(true)) {
            if value_plugin(p) {
                continue;
            }
            let mut entries = minimal.clone();
            entries.push((q.name, v));
            let t = table(p, &entries);
            match parse_as(p.kind, &t).and_then(|c| c.json()) {
                Ok(json) => {
                    accepted.insert(q.name);
                    if what != "default" {
                        continue;
                    }
                    let explicit = tag_and_fields(p, &json).ok().and_then(|(_, f)| f.get(q.name).cloned());
                    let absent = fields.get(q.name).filter(|v| !v.is_null());
                    if let (Some(absent), Some(explicit)) = (absent, explicit) {
                        if !close(absent, &explicit) {
                            bad(format!(
                                "parameter `{}`: documented default `{v}` gives {explicit}, leaving it out gives {absent}",
                                q.name
                            ));
                        }
                    }
                }
                Err(e) => bad(format!("parameter `{}`: its {what} `{v}` is refused:\n{t}{e}", q.name)),
            }
        }
    }
    for q in p.params {
        if !accepted.contains(q.name) && !fields.contains_key(q.name) {
            bad(format!(
                "documented parameter `{}` is not a key of the configuration (or give it an example so the check can try it)",
                q.name
            ));
        }
    }
    if !value_plugin(p) {
        let mut entries = minimal.clone();
        entries.push((UNKNOWN_KEY, "1"));
        let t = table(p, &entries);
        match parse_as(p.kind, &t) {
            Ok(_) => bad("an unknown key is accepted (add #[serde(deny_unknown_fields)])".into()),
            Err(e) if !e.contains(UNKNOWN_KEY) => bad(format!("the error for an unknown key does not name it: {e}")),
            Err(_) => {}
        }
    }
    let mat = Material::new("grain", 2500.0, 1e9, 0.3);
    match &base {
        Config::Law(c) => {
            if let Err(e) = c.validate() {
                bad(format!("the minimal table fails validation: {e:#}"));
            }
            match c.build(&mat, &mat) {
                Ok(m) if m.name() != p.name => bad(format!("the runtime model is named `{}`", m.name())),
                Ok(_) => {}
                Err(e) => bad(format!("the minimal table does not build: {e:#}")),
            }
        }
        Config::Bond(c) => {
            if let Err(e) = c.validate() {
                bad(format!("the minimal table fails validation: {e:#}"));
            }
        }
        Config::Wall(c) => {
            let needs_file = p.params.iter().any(|q| q.name == "file");
            match c.build(0) {
                Ok(w) if w.type_name() != p.name => bad(format!("the runtime wall is named `{}`", w.type_name())),
                Ok(_) => {}
                Err(_) if needs_file => {}
                Err(e) => bad(format!("the minimal table does not build: {e:#}")),
            }
        }
        Config::Condition(_) | Config::Action(_) => {}
    }
    out
}

/// The `typetag` names registered for the trait of `kind`, read from the error for an unknown
/// name (serde's "unknown variant `x`, expected one of `a`, `b`").
pub fn typetag_names(kind: &str) -> Result<BTreeSet<String>, String> {
    let probe = "no_such_plugin_for_the_check";
    let text = if internally_tagged(kind) {
        format!("type = \"{probe}\"\n")
    } else {
        format!("[{probe}]\n")
    };
    let e = match parse_as(kind, &text) {
        Ok(_) => return Err(format!("{kind}: `{probe}` deserialised")),
        Err(e) => e,
    };
    if e.contains("there are no variants") {
        return Ok(BTreeSet::new()); // none of this kind linked
    }
    let tail = e
        .split_once("expected")
        .map(|(_, t)| t)
        .ok_or_else(|| format!("{kind}: no list of names in the error: {e}"))?;
    Ok(tail.split('`').skip(1).step_by(2).map(str::to_string).collect())
}

/// Problems of every plugin `keep` selects, and `typetag` names without a descriptor.
pub fn check_all(keep: impl Fn(&Plugin) -> bool) -> Vec<String> {
    let all = registered();
    let mut out: Vec<String> = all.iter().filter(|p| keep(p)).flat_map(check).collect();
    for kind in KINDS {
        let described: BTreeSet<&str> = all.iter().filter(|p| p.kind == kind).map(|p| p.name).collect();
        match typetag_names(kind) {
            Ok(names) => {
                for n in names.iter().filter(|n| !described.contains(n.as_str())) {
                    out.push(format!(
                        "{kind} `{n}`: registered with typetag but has no descriptor (use dem_core::plugin!)"
                    ));
                }
                for n in described.iter().filter(|n| !names.contains(**n)) {
                    out.push(format!("{kind} `{n}`: has a descriptor but no typetag implementation of that name"));
                }
            }
            Err(e) => out.push(e),
        }
    }
    out
}
