//! Files named by walls (`file = "hopper.stl"` of a `mesh` wall, or any wall type with a
//! string `file` key) are resolved against the scenario file's folder, like particle files,
//! not against the current directory: `dem run cases/a.toml` and `dem resume` from anywhere
//! read the same mesh (a checkpoint stores the scenario's absolute folder).
//!
//! A wall's configuration is an opaque plugin value once deserialised, so a wall whose `file`
//! is relative is deserialised a second time from the same table with the resolved path in
//! place of `file`; everything else is unchanged, and the scenario text (kept in outputs and
//! checkpoints) is not rewritten.

use super::{toml_error, ScenarioFile};
use crate::locate::{ScenarioError, Source};
use dem_core::WallConfig;
use std::path::Path;

/// Replaces every wall whose string `file` is relative by the same wall with `file` joined to
/// `base` (the scenario's folder). An empty `base` (a scenario in the current folder) leaves
/// the walls as they are.
pub(super) fn resolve_wall_files(src: &Source, spec: &mut ScenarioFile, base: &Path) -> Result<(), ScenarioError> {
    if base.as_os_str().is_empty() || spec.walls.is_empty() {
        return Ok(());
    }
    let doc: toml::Table = toml::from_str(&src.text).map_err(|e| toml_error(src, &e))?;
    let Some(toml::Value::Array(walls)) = doc.get("wall") else {
        return Ok(());
    };
    for (i, w) in walls.iter().enumerate() {
        let Some(t) = w.as_table() else { continue };
        let Some(toml::Value::String(f)) = t.get("file") else { continue };
        if Path::new(f).is_absolute() || i >= spec.walls.len() {
            continue;
        }
        let Some(resolved) = base.join(f).to_str().map(str::to_string) else {
            continue;
        };
        let mut t = t.clone();
        t.insert("file".to_string(), toml::Value::String(resolved));
        let cfg: Box<dyn WallConfig> = toml::Value::Table(t)
            .try_into()
            .map_err(|e: toml::de::Error| src.error_at(&crate::at!["wall", i], format!("wall[{i}]: {}", e.message().trim())))?;
        spec.walls[i] = cfg;
    }
    Ok(())
}
