//! Every plugin the `dem` command line links (contact laws, walls, bond models, stage
//! conditions and actions) passes the generic checks of `plugins/check.rs`: its minimal table
//! deserialises under its descriptor's name, documented defaults are accepted and equal the
//! defaults in effect, unknown keys are refused by name, documented and actual keys agree,
//! every parameter has a unit and a doc, the runtime name equals the scenario name. A second
//! test makes sure the check sees what `dem models` lists; a third that it finds the faults of
//! a deliberately broken plugin.
#![allow(clippy::unwrap_used)]

#[path = "plugins/check.rs"]
mod check;

use dem_core::__private::typetag;
use dem_core::law::{ContactLawConfig, ContactModel, LawAdapter, LawDescriptor, PairLaw, ParamDoc};
use dem_core::{Contact, ContactForce, Material};
use serde::{Deserialize, Serialize};
use std::collections::BTreeSet;

/// Prefix of the broken plugins defined below, left out of the check of the real ones.
const BROKEN: &str = "zz_broken_";

/// The registrations the `dem` binary links (`dem_cli::main_with`).
fn link() {
    dem_contact::link();
    dem_geometry::link();
    dem::link();
}

#[test]
fn every_plugin_linked_into_dem_passes_the_generic_checks() {
    link();
    let plugins = check::registered();
    for kind in ["contact law", "wall", "bond model", "stage condition", "stage action"] {
        assert!(plugins.iter().any(|p| p.kind == kind), "no {kind} registered");
    }
    let problems: Vec<String> = check::check_all(|p| !p.name.starts_with(BROKEN))
        .into_iter()
        .filter(|m| !m.contains(BROKEN))
        .collect();
    assert!(problems.is_empty(), "{} problems:\n{}", problems.len(), problems.join("\n"));
}

#[test]
fn the_check_sees_every_plugin_that_dem_models_lists() {
    link();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_dem"))
        .args(["models", "--markdown"])
        .output()
        .unwrap();
    assert!(out.status.success());
    let md = String::from_utf8(out.stdout).unwrap();
    // plugin sections are `## Title` with one `### \`name\`` per plugin, before the key table
    let plugins = md.split("## Scenario file keys").next().unwrap();
    let listed: BTreeSet<&str> = plugins
        .lines()
        .filter_map(|l| l.strip_prefix("### `").and_then(|l| l.strip_suffix('`')))
        .collect();
    let here: BTreeSet<&str> = check::registered()
        .iter()
        .map(|p| p.name)
        .filter(|n| !n.starts_with(BROKEN))
        .collect();
    assert!(listed.len() > 20, "{listed:?}");
    assert_eq!(listed, here, "`dem models` and the plugin check see different plugins");
}

/// A contact law with every fault the check knows, registered by hand (not through
/// `dem_core::plugin!`, which would have prevented some of them).
#[derive(Clone, Debug, Serialize, Deserialize)]
struct BrokenConfig {
    kn: f64,
    #[serde(default = "two")]
    friction: f64,
    #[serde(default)]
    hidden: f64,
}

fn two() -> f64 {
    2.0
}

dem_core::register_descriptor!(LawDescriptor {
    kind: "contact law",
    name: "zz_broken_law",
    summary: "a law with faults, for the check's own test",
    params: &[
        ParamDoc::required("kn", "", "1e5", "stiffness"),
        ParamDoc::optional("friction", "-", "0.5", "documented default differs from the real one"),
        ParamDoc::optional("phantom", "-", "{ a = ", "documented, but not a key"),
    ],
});

#[typetag::serde(name = "zz_broken_law")]
impl ContactLawConfig for BrokenConfig {
    fn build(&self, _a: &Material, _b: &Material) -> anyhow::Result<Box<dyn ContactModel>> {
        Ok(Box::new(LawAdapter(BrokenLaw)))
    }
}

/// Runtime of `zz_broken_law`, under another name.
struct BrokenLaw;

impl PairLaw for BrokenLaw {
    type History = ();
    fn name(&self) -> &str {
        "zz_broken_other_name"
    }
    fn interact(&self, _c: &Contact, _h: &mut ()) -> ContactForce {
        ContactForce::default()
    }
    fn max_time_step(&self, _r_min: f64, _m_min: f64) -> f64 {
        1.0
    }
}

/// A typetag implementation without a descriptor.
#[derive(Clone, Debug, Serialize, Deserialize)]
struct UndescribedConfig {}

#[typetag::serde(name = "zz_broken_undescribed")]
impl ContactLawConfig for UndescribedConfig {
    fn build(&self, _a: &Material, _b: &Material) -> anyhow::Result<Box<dyn ContactModel>> {
        Ok(Box::new(LawAdapter(BrokenLaw)))
    }
}

#[test]
fn the_check_finds_the_faults_of_a_broken_plugin() {
    let problems = check::check_all(|p| p.name == "zz_broken_law");
    let text = problems.join("\n");
    for expected in [
        "parameter `kn` has no unit",
        "`{ a = ` looks like TOML but is not a TOML value",
        "key `hidden` of the configuration is not documented",
        "documented default `0.5` gives 0.5, leaving it out gives 2.0",
        "documented parameter `phantom` is not a key",
        "an unknown key is accepted",
        "the runtime model is named `zz_broken_other_name`",
        "contact law `zz_broken_undescribed`: registered with typetag but has no descriptor",
    ] {
        assert!(text.contains(expected), "`{expected}` not found in:\n{text}");
    }
    assert_eq!(problems.len(), 8, "{text}");
}
