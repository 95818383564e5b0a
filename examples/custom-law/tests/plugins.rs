//! This crate's law passes the generic plugin checks that every built-in plugin passes
//! (`crates/dem-cli/tests/plugins/check.rs`; see `docs/plugins.md`): its minimal table
//! deserialises under its name, defaults and examples are accepted, unknown keys are refused,
//! documented and actual keys agree, units and docs are given, the runtime name is the
//! scenario name.
#![allow(clippy::unwrap_used)]

#[path = "../../../crates/dem-cli/tests/plugins/check.rs"]
mod check;

#[test]
fn the_custom_law_passes_the_generic_plugin_checks() {
    dem_custom_law::link();
    let problems = check::check_all(|p| p.name == dem_custom_law::DESCRIPTOR.name);
    assert!(problems.is_empty(), "{}", problems.join("\n"));
    assert!(check::registered().iter().any(|p| p.name == "custom_hysteretic_linear"));
}
