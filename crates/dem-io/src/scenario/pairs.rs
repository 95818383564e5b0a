//! Every material pair that can touch needs a contact law, or an explicit `interact = false`.
//!
//! Pairs that can touch are every pair of particle materials (a material with itself included)
//! and every particle material with every wall material. A pair with neither a law nor
//! `interact = false` is an error: without it, particles pass through each other or fall
//! through the floor with no warning (issue 11a). Materials that no particle and no wall uses
//! need nothing, and walls never touch walls.
//!
//! ```toml
//! [[interaction]]
//! materials = ["glass", "steel"]
//! interact = false          # these two are declared not to touch; no `law`
//! ```

// Key paths are built with `at![...]` (a Vec) and passed as slices.
#![allow(clippy::useless_vec)]

use super::ScenarioFile;
use crate::at;
use crate::locate::{ScenarioError, Seg, Source};
use std::collections::{BTreeSet, HashMap};

/// A pair that lacks an `[[interaction]]`, with the key to point at.
struct Missing {
    a: u16,
    b: u16,
    at: Vec<Seg>,
    wall: Option<usize>,
}

/// Refuses the first material pair that can touch but has no `[[interaction]]` (a law or
/// `interact = false`), listing every such pair. `declared` holds the pairs (smaller index
/// first) of every `[[interaction]]`; `particle_materials` the material indices of the
/// particles (when resuming, those of the checkpoint); `wall_materials` those of the walls.
pub(super) fn check_pairs(
    src: &Source,
    spec: &ScenarioFile,
    declared: &HashMap<(u16, u16), usize>,
    particle_materials: &BTreeSet<u16>,
    wall_materials: &[u16],
) -> Result<(), ScenarioError> {
    let name = |m: u16| spec.materials.get(m as usize).map_or("?", |x| x.name.as_str());
    // where a particle material is used: its first [[particles]] table
    let source_of = |m: u16| -> Vec<Seg> {
        spec.particles
            .iter()
            .position(|s| s.material == name(m))
            .map_or_else(|| at!["interaction"], |i| at!["particles", i, "material"])
    };
    let has = |a: u16, b: u16| declared.contains_key(&(a.min(b), a.max(b)));
    let mut missing = Vec::new();
    let pm: Vec<u16> = particle_materials.iter().copied().collect();
    for (x, &a) in pm.iter().enumerate() {
        for &b in &pm[x..] {
            if !has(a, b) {
                missing.push(Missing {
                    a,
                    b,
                    at: source_of(b),
                    wall: None,
                });
            }
        }
    }
    for (i, &w) in wall_materials.iter().enumerate() {
        for &p in &pm {
            if !has(p, w)
                && !missing
                    .iter()
                    .any(|m: &Missing| (m.a.min(m.b), m.a.max(m.b)) == (p.min(w), p.max(w)))
            {
                missing.push(Missing {
                    a: p,
                    b: w,
                    at: at!["wall", i, "material"],
                    wall: Some(i),
                });
            }
        }
    }
    let Some(first) = missing.first() else {
        return Ok(());
    };
    let (a, b) = (name(first.a), name(first.b));
    let what = match first.wall {
        None if a == b => format!("the particles of material `{a}`: they would pass through each other"),
        None => format!("the particle materials `{a}` and `{b}`: their particles would pass through each other"),
        Some(i) => format!("the particle material `{a}` and wall[{i}]'s material `{b}`: the particles would pass through the wall"),
    };
    let others = if missing.len() > 1 {
        let list: Vec<String> = missing[1..].iter().map(|m| format!("`{}`-`{}`", name(m.a), name(m.b))).collect();
        format!(" Also without an interaction: {}.", list.join(", "))
    } else {
        String::new()
    };
    let key = if first.wall.is_some() || matches!(first.at.first(), Some(Seg::Key(k)) if k == "particles") {
        "key `material`: "
    } else {
        ""
    };
    Err(src.error_at(
        &first.at,
        format!(
            "{key}no [[interaction]] for {what}. Add an [[interaction]] with `materials = [\"{a}\", \"{b}\"]` and a `law` \
             (see `dem models`), or with `interact = false` to declare that they do not touch.{others}"
        ),
    ))
}
