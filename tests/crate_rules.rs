//! The workspace's dependency rules, checked from the manifests: dem-core depends on no other
//! workspace crate; dem-contact, dem-geometry and dem-bond do not depend on each other; nothing
//! depends on dem-cli but the downstream example (examples/custom-law); and every declared dependency is used somewhere in its crate's sources
//! (an `extern` name search over src/, tests/, examples/ and benches/, like `cargo machete`).
#![allow(clippy::unwrap_used)]

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// (crate name, manifest folder) of every workspace member.
fn members() -> Vec<(String, PathBuf)> {
    let text = std::fs::read_to_string(root().join("Cargo.toml")).unwrap();
    let v: toml::Value = toml::from_str(&text).unwrap();
    let mut out = vec![("dem".to_string(), root())];
    for m in v["workspace"]["members"].as_array().unwrap() {
        let dir = root().join(m.as_str().unwrap());
        let t: toml::Value = toml::from_str(&std::fs::read_to_string(dir.join("Cargo.toml")).unwrap()).unwrap();
        out.push((t["package"]["name"].as_str().unwrap().to_string(), dir));
    }
    out
}

/// Dependencies of one table kind ("dependencies", "dev-dependencies").
fn deps(dir: &Path, table: &str) -> Vec<String> {
    let t: toml::Value = toml::from_str(&std::fs::read_to_string(dir.join("Cargo.toml")).unwrap()).unwrap();
    t.get(table)
        .and_then(|d| d.as_table())
        .map(|d| d.keys().cloned().collect())
        .unwrap_or_default()
}

fn rust_sources(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(rd) = std::fs::read_dir(dir) else { return };
    for e in rd.flatten() {
        let p = e.path();
        let name = p.file_name().and_then(|n| n.to_str()).unwrap_or("");
        if p.is_dir() {
            if name != "target" && !name.starts_with('.') && !(dir == root() && name == "crates") {
                rust_sources(&p, out);
            }
        } else if name.ends_with(".rs") {
            out.push(p);
        }
    }
}

#[test]
fn crate_graph_follows_the_layout_rules() {
    let ms = members();
    let names: Vec<&str> = ms.iter().map(|(n, _)| n.as_str()).collect();
    let mut graph: BTreeMap<String, Vec<String>> = BTreeMap::new();
    for (n, dir) in &ms {
        let ws: Vec<String> = deps(dir, "dependencies")
            .into_iter()
            .filter(|d| names.contains(&d.as_str()))
            .collect();
        graph.insert(n.clone(), ws);
    }
    println!("workspace graph: {graph:#?}");
    assert!(graph["dem-core"].is_empty(), "dem-core depends on {:?}", graph["dem-core"]);
    for a in ["dem-contact", "dem-geometry", "dem-bond"] {
        for b in ["dem-contact", "dem-geometry", "dem-bond"] {
            assert!(!graph[a].contains(&b.to_string()), "{a} depends on {b}");
        }
    }
    for (n, ds) in &graph {
        // the downstream example builds its own `dem` binary on the CLI library, as a user's
        // crate would; no crate of the framework itself does
        if n != "dem-custom-law" {
            assert!(!ds.contains(&"dem-cli".to_string()), "{n} depends on dem-cli");
        }
    }
}

#[test]
fn every_declared_dependency_is_used() {
    let mut unused = Vec::new();
    for (name, dir) in members() {
        let mut files = Vec::new();
        for sub in ["src", "tests", "examples", "benches", "build.rs"] {
            let p = dir.join(sub);
            if p.is_file() {
                files.push(p);
            } else {
                rust_sources(&p, &mut files);
            }
        }
        let text: String = files
            .iter()
            .map(|f| std::fs::read_to_string(f).unwrap_or_default())
            .collect::<Vec<_>>()
            .join("\n");
        for table in ["dependencies", "dev-dependencies"] {
            for d in deps(&dir, table) {
                let ident = d.replace('-', "_");
                // the root package is used as `dem::` by the CLI and the examples
                let used = [
                    format!("{ident}::"),
                    format!("use {ident}"),
                    format!("extern crate {ident}"),
                    format!("{ident} as "),
                ]
                .iter()
                .any(|pat| text.contains(pat.as_str()));
                if !used {
                    unused.push(format!("{name}: [{table}] {d}"));
                }
            }
        }
    }
    assert!(
        unused.is_empty(),
        "declared but never named in the crate's sources:\n{}",
        unused.join("\n")
    );
}
