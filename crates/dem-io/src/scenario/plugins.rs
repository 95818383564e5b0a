//! Checks shared by the plugin tables (walls, bonds, stage actions and conditions): wall
//! names, and plugin errors pointed at the key their message names.

use super::ScenarioFile;
use crate::at;
use crate::locate::{backticked, path_string, ScenarioError, Seg, Source};

/// The `name` of each wall, checked: non-empty and unique.
pub(super) fn wall_names(src: &Source, spec: &ScenarioFile) -> Result<Vec<Option<String>>, ScenarioError> {
    let mut names: Vec<Option<String>> = Vec::new();
    for (i, w) in spec.walls.iter().enumerate() {
        let n = w.name().map(str::to_string);
        if let Some(n) = &n {
            if n.trim().is_empty() {
                return Err(src.error_at(
                    &at!["wall", i, "name"],
                    "key `name` is empty; allowed: a non-empty name, unique among the walls",
                ));
            }
            if let Some(j) = names.iter().position(|m| m.as_deref() == Some(n.as_str())) {
                return Err(src.error_at(
                    &at!["wall", i, "name"],
                    format!("key `name` = \"{n}\" is already the name of wall[{j}]; allowed: a name unique among the walls"),
                ));
            }
        }
        names.push(n);
    }
    Ok(names)
}

/// The error of a plugin table `path` (`[[bond]]`, ...), pointing at the key its message names.
pub(crate) fn located_plugin_error(src: &Source, path: Vec<Seg>, err: &anyhow::Error, fallback: &str) -> ScenarioError {
    let msg = format!("{err:#}");
    let located = backticked(&msg).into_iter().find_map(|k| src.find_key_under(&path, k));
    let m = format!("{} ({})", plugin_message(&msg, &located, fallback), path_string(&path));
    src.error_at(&located.map(|x| x.0).unwrap_or(path), m)
}

/// A plugin's validation message as "key `k`: ..." when the key it names was found.
pub(super) fn plugin_message(msg: &str, located: &Option<(Vec<Seg>, std::ops::Range<usize>)>, fallback: &str) -> String {
    if msg.starts_with("key `") {
        return msg.to_string();
    }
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
