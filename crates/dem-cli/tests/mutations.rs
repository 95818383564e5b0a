//! Mutated scenarios (issue 13, "must show" 2): valid scenarios with values turned into NaN,
//! infinities, zero, negative or huge numbers, keys dropped or renamed, tables duplicated,
//! arrays shortened, never make `dem` panic, hang or exit with anything but 0, 2 or 3.
//!
//! How it works:
//! - Four small valid base scenarios ([`BASES`], in `tests/mutation_bases/`: a lattice bed on a floor, a periodic shear
//!   cell with two stages and a moving lid, a cohesive die with a cylinder, a disc platen and a
//!   rigid material, a pour from a size distribution with an outlet), each of at most a few
//!   thousand particle-steps.
//! - A seeded generator (SplitMix64, seed `DEM_MUTATIONS_SEED`, default [`SEED`]; a failure
//!   report names the seed and case number, so every case can be replayed) applies one to
//!   three mutations to the parsed TOML tree of a base (see [`Mutation`]) and writes the result
//!   back as TOML (`nan`, `inf`, `-inf` are TOML), or mutates the text itself (truncation,
//!   a duplicated table header, a deleted line).
//! - Every mutant ([`CASES`], at least 1000; `DEM_MUTATIONS_CASES` changes it for a quick try)
//!   goes through `dem check` under a [`CHECK_TIMEOUT_S`] timeout: it must exit 0, 2 or 3,
//!   within the timeout, with no `panicked` in its output.
//! - A subset also goes through a real `dem run` (`--threads 1`, [`RUN_TIMEOUT_S`]): the first
//!   [`RUN_ACCEPTED`] mutants that `dem check` accepted and the first [`RUN_REFUSED`] that it
//!   refused. The run must exit 0, 2 or 3 without a panic, leave no non-finite number in any
//!   output file (see `support/finite.rs`), and agree with `dem check`: a mutant that check
//!   refused must be refused by run with the same exit 2, and a mutant that check accepted
//!   must not be refused by run as bad input (exit 2), since check promises to validate
//!   everything a run would.
//! - **The timeout decision for runs.** A mutation can legitimately make a run long (a stage
//!   `time` times 1e6). Rather than guess which timeouts are hangs, only mutants whose
//!   `dem check` bound ("estimated cost: at most N particle-steps") is at most
//!   [`RUN_MAX_PARTICLE_STEPS`] are run; at the documented 3e6 particle-steps/s that is well
//!   under a second, so a run that reaches the 20 s timeout is a hang (or a bound that `dem
//!   check` got wrong), and it counts as a failure. Accepted mutants with a larger bound, or
//!   none printed, are counted as "not run (long)" and are not run.
//!
//! Processes run [`JOBS`] at a time (`DEM_MUTATIONS_JOBS`); the test prints the counts per
//! exit code and per mutation kind, and reports every failure with the mutated text.
#![allow(clippy::unwrap_used)]

#[path = "support/finite.rs"]
mod finite;
#[path = "support/process.rs"]
mod process;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};
use toml::{Table, Value};

/// Mutants checked by default (issue 13 asks for at least 1000; a `dem check` takes ~10 ms).
const CASES: usize = 3000;
/// The default seed of the generator.
const SEED: u64 = 13;
/// Processes run at once.
const JOBS: usize = 3;
/// Seconds before `dem check` counts as hung.
const CHECK_TIMEOUT_S: u64 = 20;
/// Seconds before `dem run` counts as hung.
const RUN_TIMEOUT_S: u64 = 20;
/// Mutants accepted by `dem check` that are also run.
const RUN_ACCEPTED: usize = 200;
/// Mutants refused by `dem check` that are also run (the run must refuse them too).
const RUN_REFUSED: usize = 50;
/// Largest `dem check` bound (particle-steps) of a mutant that is run.
const RUN_MAX_PARTICLE_STEPS: f64 = 3e5;
/// After this many timeouts the remaining processes are not started (the test fails anyway;
/// this keeps a systematic hang from costing minutes per case).
const MAX_TIMEOUTS: usize = 6;

/// Base scenarios: (name, text). Each must pass `dem check` and `dem run` (tested below).
const BASES: [(&str, &str); 4] = [
    ("lattice_bed", LATTICE_BED),
    ("periodic_shear", PERIODIC_SHEAR),
    ("cohesive_die", COHESIVE_DIE),
    ("pour_psd", POUR_PSD),
];

const LATTICE_BED: &str = include_str!("mutation_bases/lattice_bed.toml");

const PERIODIC_SHEAR: &str = include_str!("mutation_bases/periodic_shear.toml");

const COHESIVE_DIE: &str = include_str!("mutation_bases/cohesive_die.toml");

const POUR_PSD: &str = include_str!("mutation_bases/pour_psd.toml");

/// SplitMix64: small, seedable, good enough to pick mutations.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
    fn pick<'a, T>(&mut self, v: &'a [T]) -> &'a T {
        &v[self.below(v.len())]
    }
}

/// One step of a path into the TOML tree.
#[derive(Clone, Debug)]
enum Seg {
    Key(String),
    Index(usize),
}

fn show(path: &[Seg]) -> String {
    let mut s = String::new();
    for p in path {
        match p {
            Seg::Key(k) if s.is_empty() => s.push_str(k),
            Seg::Key(k) => {
                s.push('.');
                s.push_str(k);
            }
            Seg::Index(i) => s.push_str(&format!("[{i}]")),
        }
    }
    s
}

/// Every node below `v` (not `v` itself), depth first.
fn nodes(v: &Value, path: &mut Vec<Seg>, out: &mut Vec<Vec<Seg>>) {
    match v {
        Value::Table(t) => {
            for (k, c) in t {
                path.push(Seg::Key(k.clone()));
                out.push(path.clone());
                nodes(c, path, out);
                path.pop();
            }
        }
        Value::Array(a) => {
            for (i, c) in a.iter().enumerate() {
                path.push(Seg::Index(i));
                out.push(path.clone());
                nodes(c, path, out);
                path.pop();
            }
        }
        _ => {}
    }
}

fn get_mut<'a>(v: &'a mut Value, path: &[Seg]) -> Option<&'a mut Value> {
    let mut cur = v;
    for p in path {
        cur = match (p, cur) {
            (Seg::Key(k), Value::Table(t)) => t.get_mut(k)?,
            (Seg::Index(i), Value::Array(a)) => a.get_mut(*i)?,
            _ => return None,
        };
    }
    Some(cur)
}

/// Keys a renamed key may become: other real keys of the format (so a key can land where it
/// does not belong or collide with a sibling).
const KEYS: &[&str] = &[
    "time",
    "steps",
    "radius",
    "radius_range",
    "count",
    "spacing",
    "lo",
    "hi",
    "dt",
    "force_dt",
    "skin",
    "gravity",
    "velocity",
    "material",
    "materials",
    "law",
    "type",
    "name",
    "density",
    "youngs_modulus",
    "poisson_ratio",
    "periodic",
    "seed",
    "lattice",
    "random",
    "file",
    "max_overlap",
    "vtu_every",
    "vtu_interval",
    "csv_every",
    "checkpoint_interval",
    "kinetic_energy_below",
    "check_every",
    "normal",
    "point",
    "motion",
    "kind",
    "restitution",
    "friction",
    "kn",
    "min_time",
    "template",
    "region",
    "mass_rate",
    "number_rate",
    "start",
    "end",
    "every",
    "diameter",
    "psd",
    "passing",
];

/// Names a string may become.
const NAMES: &[&str] = &[
    "",
    "x",
    "glass",
    "steel",
    "sand",
    "powder",
    "hertz_mindlin",
    "linear",
    "jkr",
    "luding",
    "plane",
    "cylinder",
    "disc",
    "velocity",
    "servo",
    "none",
    "constant",
    "mass",
    "number",
    "box",
    "beads",
];

/// A replacement for a number: the interesting values of the issue plus scalings of `x`.
fn number(rng: &mut Rng, x: f64) -> Value {
    match rng.below(18) {
        0 => Value::Float(f64::NAN),
        1 => Value::Float(f64::INFINITY),
        2 => Value::Float(f64::NEG_INFINITY),
        3 => Value::Float(1e308),
        4 => Value::Float(-1e308),
        5 => Value::Float(0.0),
        6 => Value::Float(-0.0),
        7 => Value::Float(-1.0),
        8 => Value::Float(5e-324),
        9 => Value::Float(1e-300),
        10 => Value::Float(x * 1e6),
        11 => Value::Float(x * 1e-6),
        12 => Value::Float(-x),
        13 => Value::Integer(0),
        14 => Value::Integer(-1),
        15 => Value::Integer(i64::MAX),
        16 => Value::Integer(1_000_000_000),
        _ => Value::Integer(1 << 32),
    }
}

/// A replacement value for `old`.
fn replacement(rng: &mut Rng, old: &Value) -> Value {
    if rng.below(8) == 0 {
        // a value of the wrong type
        return match rng.below(5) {
            0 => Value::String("x".into()),
            1 => Value::Boolean(true),
            2 => Value::Array(vec![]),
            3 => Value::Table(Table::new()),
            _ => Value::Float(1.0),
        };
    }
    match old {
        Value::Float(x) => number(rng, *x),
        Value::Integer(i) => match rng.below(3) {
            0 => Value::Float(*i as f64), // an integer key given as a float
            _ => number(rng, *i as f64),
        },
        Value::Boolean(b) => Value::Boolean(!b),
        Value::String(s) => match rng.below(3) {
            0 if !s.is_empty() => {
                // a typo: one character dropped
                let k = rng.below(s.chars().count());
                Value::String(s.chars().enumerate().filter(|(i, _)| *i != k).map(|(_, c)| c).collect())
            }
            _ => Value::String(rng.pick(NAMES).to_string()),
        },
        Value::Array(a) => match rng.below(3) {
            0 => Value::Array(vec![]),
            1 => Value::Array(a.iter().map(|v| replacement(rng, v)).collect()),
            _ => Value::Float(f64::NAN),
        },
        _ => Value::Float(f64::NAN),
    }
}

/// What a mutation does (the report names each).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
enum Mutation {
    /// A value becomes NaN, ±inf, 0, -0, -1, huge, tiny, scaled, or of another type.
    Value,
    /// A key (a value or a whole table) is removed.
    DropKey,
    /// A key is renamed (a typo, or another real key).
    RenameKey,
    /// An element of an array (of tables) is duplicated.
    Duplicate,
    /// An array loses its last element, or all of them.
    Shorten,
    /// An unknown key is added to a table.
    AddKey,
    /// Text: the file is cut at a random point.
    Truncate,
    /// Text: a table header (`[domain]`, `[output]`) appears twice.
    DuplicateHeader,
    /// Text: a random line is deleted.
    DeleteLine,
}

/// Applies one tree mutation to `root`; returns its description, or `None` if it did not apply.
fn mutate_tree(rng: &mut Rng, root: &mut Value, kind: Mutation) -> Option<String> {
    let mut all = Vec::new();
    nodes(root, &mut Vec::new(), &mut all);
    let path = rng.pick(&all).clone();
    let (last, parent_path) = path.split_last()?;
    let last = last.clone();
    match kind {
        Mutation::Value => {
            let node = get_mut(root, &path)?;
            let new = replacement(rng, node);
            let d = format!("`{}` = {} → {}", show(&path), short(node), short(&new));
            *node = new;
            Some(d)
        }
        Mutation::DropKey => {
            let Seg::Key(k) = &last else { return None };
            let Value::Table(t) = get_mut(root, parent_path)? else {
                return None;
            };
            t.remove(k)?;
            Some(format!("dropped `{}`", show(&path)))
        }
        Mutation::RenameKey => {
            let Seg::Key(k) = &last else { return None };
            let new = match rng.below(3) {
                0 if k.len() > 1 => {
                    let mut c: Vec<char> = k.chars().collect();
                    let i = rng.below(c.len() - 1);
                    c.swap(i, i + 1);
                    c.into_iter().collect()
                }
                1 => k.to_uppercase(),
                _ => rng.pick(KEYS).to_string(),
            };
            let Value::Table(t) = get_mut(root, parent_path)? else {
                return None;
            };
            let v = t.remove(k)?;
            t.insert(new.clone(), v);
            Some(format!("renamed `{}` → `{new}`", show(&path)))
        }
        Mutation::Duplicate => {
            let Seg::Index(i) = &last else { return None };
            let Value::Array(a) = get_mut(root, parent_path)? else {
                return None;
            };
            let v = a.get(*i)?.clone();
            a.insert(*i + 1, v);
            Some(format!("duplicated `{}`", show(&path)))
        }
        Mutation::Shorten => {
            let Value::Array(a) = get_mut(root, &path)? else { return None };
            if a.is_empty() {
                return None;
            }
            if rng.below(3) == 0 {
                a.clear();
                Some(format!("emptied `{}`", show(&path)))
            } else {
                a.pop();
                Some(format!("shortened `{}`", show(&path)))
            }
        }
        Mutation::AddKey => {
            let Value::Table(t) = get_mut(root, &path)? else { return None };
            let k = rng.pick(KEYS).to_string();
            let v = number(rng, 1.0);
            let d = format!("added `{}.{k}` = {}", show(&path), short(&v));
            t.insert(k, v);
            Some(d)
        }
        _ => None,
    }
}

/// Applies one text mutation.
fn mutate_text(rng: &mut Rng, text: &mut String, kind: Mutation) -> Option<String> {
    if text.is_empty() {
        return None;
    }
    match kind {
        Mutation::Truncate => {
            let cut: Vec<usize> = text.char_indices().map(|(i, _)| i).collect();
            let at = *rng.pick(&cut);
            text.truncate(at);
            Some(format!("truncated at byte {at}"))
        }
        Mutation::DuplicateHeader => {
            let headers: Vec<&str> = text.lines().filter(|l| l.starts_with('[') && !l.starts_with("[[")).collect();
            if headers.is_empty() {
                return None;
            }
            let h = rng.pick(&headers).to_string();
            text.push_str(&format!("\n{h}\nseed = 1\n"));
            Some(format!("header `{h}` repeated"))
        }
        Mutation::DeleteLine => {
            let lines: Vec<&str> = text.lines().collect();
            let k = rng.below(lines.len());
            let d = format!("deleted line {} `{}`", k + 1, lines[k]);
            let kept: Vec<&str> = lines.iter().enumerate().filter(|(i, _)| *i != k).map(|(_, l)| *l).collect();
            *text = kept.join("\n") + "\n";
            Some(d)
        }
        _ => None,
    }
}

fn short(v: &Value) -> String {
    let s = match v {
        Value::Float(x) => format!("{x:e}"),
        Value::Array(a) => format!("[{}]", a.iter().map(short).collect::<Vec<_>>().join(", ")),
        v => v.to_string(),
    };
    if s.chars().count() > 60 {
        format!("{}…", s.chars().take(60).collect::<String>())
    } else {
        s
    }
}

/// One mutated scenario.
struct Mutant {
    base: &'static str,
    kinds: Vec<Mutation>,
    what: Vec<String>,
    text: String,
}

/// The `k`-th mutant of the run with `seed` (independent of the other cases: replayable).
fn mutant(seed: u64, k: usize) -> Mutant {
    let mut rng = Rng(seed ^ (k as u64).wrapping_mul(0xA24B_AED4_963E_E407));
    let (base, text) = BASES[rng.below(BASES.len())];
    loop {
        let n = [1, 1, 1, 2, 2, 3][rng.below(6)];
        let mut root = Value::Table(toml::from_str::<Table>(text).unwrap());
        let mut kinds = Vec::new();
        let mut what = Vec::new();
        let tree = [
            Mutation::Value,
            Mutation::Value,
            Mutation::Value,
            Mutation::Value,
            Mutation::DropKey,
            Mutation::RenameKey,
            Mutation::Duplicate,
            Mutation::Shorten,
            Mutation::AddKey,
        ];
        for _ in 0..n {
            let kind = *rng.pick(&tree);
            if let Some(d) = mutate_tree(&mut rng, &mut root, kind) {
                kinds.push(kind);
                what.push(d);
            }
        }
        let Ok(mut out) = toml::to_string(&root) else { continue };
        if rng.below(10) == 0 {
            let kind = *rng.pick(&[Mutation::Truncate, Mutation::DuplicateHeader, Mutation::DeleteLine]);
            if let Some(d) = mutate_text(&mut rng, &mut out, kind) {
                kinds.push(kind);
                what.push(d);
            }
        }
        if !kinds.is_empty() {
            return Mutant {
                base,
                kinds,
                what,
                text: out,
            };
        }
    }
}

/// The `dem check` bound "estimated cost: at most N particle-steps".
fn check_bound(stdout: &str) -> Option<f64> {
    let rest = &stdout[stdout.find("estimated cost: at most ")? + "estimated cost: at most ".len()..];
    rest.split_whitespace().next()?.parse().ok()
}

fn env() -> BTreeMap<String, String> {
    BTreeMap::from([("RAYON_NUM_THREADS".to_string(), "1".to_string())])
}

fn env_usize(name: &str) -> Option<usize> {
    std::env::var(name).ok().and_then(|v| v.parse().ok())
}

/// Runs `f` on every job, `jobs` at a time; results in job order.
fn parallel<T: Sync, R: Send>(items: &[T], jobs: usize, f: impl Fn(usize, &T) -> R + Sync) -> Vec<R> {
    let next = AtomicUsize::new(0);
    let out = Mutex::new(Vec::new());
    std::thread::scope(|s| {
        for _ in 0..jobs.max(1).min(items.len().max(1)) {
            s.spawn(|| loop {
                let k = next.fetch_add(1, Ordering::Relaxed);
                let Some(it) = items.get(k) else { break };
                let r = f(k, it);
                out.lock().unwrap().push((k, r));
            });
        }
    });
    let mut v = out.into_inner().unwrap();
    v.sort_by_key(|p| p.0);
    v.into_iter().map(|p| p.1).collect()
}

fn report(k: usize, m: &Mutant, what: &str, cmd: &str, o: &process::Outcome) -> String {
    format!(
        "mutant {k} of base `{}` ({}): {what}\n  command: {cmd}\n  {}\n--- stdout ---\n{}\n--- stderr ---\n{}\n--- mutated scenario ---\n{}",
        m.base,
        m.what.join("; "),
        o.describe(),
        process::tail(&o.stdout, 1500).trim_end(),
        process::tail(&o.stderr, 2500).trim_end(),
        m.text.trim_end()
    )
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("dem-mutations-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn s(v: &[&str]) -> Vec<String> {
    v.iter().map(|x| x.to_string()).collect()
}

#[test]
fn the_base_scenarios_check_and_run() {
    let dir = scratch("bases");
    for (name, text) in BASES {
        let p = dir.join(format!("{name}.toml"));
        std::fs::write(&p, text).unwrap();
        let ps = p.display().to_string();
        let c = process::run_dem(&s(&["check", &ps]), &env(), &dir, Duration::from_secs(60)).unwrap();
        assert_eq!(c.code, Some(0), "{name}: {}", c.stderr);
        let bound = check_bound(&c.stdout).unwrap();
        assert!(bound <= RUN_MAX_PARTICLE_STEPS / 10.0, "{name}: {bound} particle-steps");
        let out = dir.join(format!("{name}_out")).display().to_string();
        let r = process::run_dem(
            &s(&["run", &ps, "--out", &out, "--quiet", "--threads", "1"]),
            &env(),
            &dir,
            Duration::from_secs(60),
        )
        .unwrap();
        assert_eq!(r.code, Some(0), "{name}: {}", r.stderr);
        assert_eq!(finite::scan_dir(Path::new(&out)), Vec::<String>::new());
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn mutated_scenarios_never_panic_hang_or_exit_otherwise() {
    let seed = std::env::var("DEM_MUTATIONS_SEED")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(SEED);
    let cases = env_usize("DEM_MUTATIONS_CASES").unwrap_or(CASES);
    let jobs = env_usize("DEM_MUTATIONS_JOBS").unwrap_or(JOBS);
    let start = Instant::now();
    let dir = scratch("cases");
    let mutants: Vec<Mutant> = (0..cases).map(|k| mutant(seed, k)).collect();
    let paths: Vec<PathBuf> = mutants
        .iter()
        .enumerate()
        .map(|(k, m)| {
            let p = dir.join(format!("mutant_{k:04}.toml"));
            std::fs::write(&p, &m.text).unwrap();
            p
        })
        .collect();

    // 1. dem check on every mutant
    let timeouts = AtomicUsize::new(0);
    let guarded = |args: Vec<String>, limit: u64| -> Result<process::Outcome, String> {
        if timeouts.load(Ordering::Relaxed) >= MAX_TIMEOUTS {
            return Err(format!("not run: {MAX_TIMEOUTS} processes had already timed out"));
        }
        let o = process::run_dem(&args, &env(), &dir, Duration::from_secs(limit))?;
        if o.timed_out {
            timeouts.fetch_add(1, Ordering::Relaxed);
        }
        Ok(o)
    };
    let checks = parallel(&paths, jobs, |_, p| {
        guarded(s(&["check", &p.display().to_string()]), CHECK_TIMEOUT_S)
    });
    let mut failures = Vec::new();
    let mut skipped = 0;
    let mut check_codes: BTreeMap<String, usize> = BTreeMap::new();
    let mut kind_codes: BTreeMap<(Mutation, String), usize> = BTreeMap::new();
    let mut long = 0;
    let mut to_run = Vec::new();
    let (mut accepted, mut refused) = (0, 0);
    for (k, (m, c)) in mutants.iter().zip(&checks).enumerate() {
        let cmd = format!("dem check {}", paths[k].display());
        let o = match c {
            Ok(o) => o,
            Err(e) if e.starts_with("not run") => {
                skipped += 1;
                continue;
            }
            Err(e) => {
                failures.push(format!("mutant {k}: {e}"));
                continue;
            }
        };
        let code = if o.timed_out {
            "timeout".to_string()
        } else {
            o.code.map_or("signal".into(), |c| c.to_string())
        };
        *check_codes.entry(code.clone()).or_default() += 1;
        for kind in &m.kinds {
            *kind_codes.entry((*kind, code.clone())).or_default() += 1;
        }
        let mut bad = Vec::new();
        if o.timed_out {
            bad.push(format!("hang: still running after {CHECK_TIMEOUT_S} s"));
        } else if !matches!(o.code, Some(0 | 2 | 3)) {
            bad.push("exit code not 0, 2 or 3".to_string());
        }
        if o.stdout.contains("panicked") || o.stderr.contains("panicked") {
            bad.push("a Rust panic".to_string());
        }
        if !bad.is_empty() {
            failures.push(report(k, m, &bad.join("; "), &cmd, o));
            continue;
        }
        match o.code {
            Some(0) => match check_bound(&o.stdout) {
                Some(b) if b <= RUN_MAX_PARTICLE_STEPS => {
                    if accepted < RUN_ACCEPTED {
                        accepted += 1;
                        to_run.push((k, 0));
                    }
                }
                _ => long += 1,
            },
            Some(c) if refused < RUN_REFUSED => {
                refused += 1;
                to_run.push((k, c));
            }
            _ => {}
        }
    }
    let check_seconds = start.elapsed().as_secs_f64();

    // 2. dem run on a subset
    let runs = parallel(&to_run, jobs, |_, &(k, _)| {
        let out = dir.join(format!("out_{k:04}"));
        let args = s(&[
            "run",
            &paths[k].display().to_string(),
            "--out",
            &out.display().to_string(),
            "--quiet",
            "--threads",
            "1",
        ]);
        let o = guarded(args.clone(), RUN_TIMEOUT_S);
        let scan = finite::scan_dir(&out);
        (args.join(" "), o, scan)
    });
    let mut run_codes: BTreeMap<String, usize> = BTreeMap::new();
    for (&(k, check_code), (args, o, scan)) in to_run.iter().zip(&runs) {
        let m = &mutants[k];
        let cmd = format!("dem {args}");
        let o = match o {
            Ok(o) => o,
            Err(e) if e.starts_with("not run") => {
                skipped += 1;
                continue;
            }
            Err(e) => {
                failures.push(format!("mutant {k}: {e}"));
                continue;
            }
        };
        let code = if o.timed_out {
            "timeout".to_string()
        } else {
            o.code.map_or("signal".into(), |c| c.to_string())
        };
        *run_codes.entry(format!("check {check_code}, run {code}")).or_default() += 1;
        let mut bad = Vec::new();
        if o.timed_out {
            bad.push(format!(
                "hang: still running after {RUN_TIMEOUT_S} s though `dem check` bounded it by {RUN_MAX_PARTICLE_STEPS:e} particle-steps"
            ));
        } else if !matches!(o.code, Some(0 | 2 | 3)) {
            bad.push("exit code not 0, 2 or 3".to_string());
        } else if check_code == 2 && o.code != Some(2) {
            bad.push("`dem check` refused it (exit 2) but `dem run` did not".to_string());
        } else if check_code == 0 && o.code == Some(2) {
            bad.push("`dem check` accepted it but `dem run` refused it as bad input (exit 2)".to_string());
        }
        if o.stdout.contains("panicked") || o.stderr.contains("panicked") {
            bad.push("a Rust panic".to_string());
        }
        for p in scan {
            bad.push(format!("non-finite output: {p}"));
        }
        if !bad.is_empty() {
            failures.push(report(k, m, &bad.join("; "), &cmd, o));
        }
    }

    if skipped > 0 {
        failures.push(format!("{skipped} processes were not started after {MAX_TIMEOUTS} timeouts"));
    }
    println!("mutations: seed {seed}, {cases} mutants, {jobs} processes at a time");
    println!("dem check exit codes: {check_codes:?} ({check_seconds:.1} s)");
    for ((kind, code), n) in &kind_codes {
        println!("  {kind:?}: check {code}: {n}");
    }
    println!(
        "dem run on {} mutants ({} accepted by check with a bound ≤ {RUN_MAX_PARTICLE_STEPS:e} particle-steps, {} refused; {long} accepted ones not run: bound larger or none): {run_codes:?}",
        to_run.len(),
        accepted,
        refused
    );
    println!("total {:.1} s, {} failures", start.elapsed().as_secs_f64(), failures.len());
    if failures.is_empty() {
        let _ = std::fs::remove_dir_all(&dir);
    }
    let shown = 40;
    assert!(
        failures.is_empty(),
        "{} of {cases} mutants failed (seed {seed}; scratch folder {}){}:\n\n{}",
        failures.len(),
        dir.display(),
        if failures.len() > shown {
            format!(", the first {shown} shown")
        } else {
            String::new()
        },
        failures.iter().take(shown).cloned().collect::<Vec<_>>().join("\n\n")
    );
    if std::env::var("DEM_MUTATIONS_CASES").is_err() {
        assert!(cases >= 1000);
    }
}
