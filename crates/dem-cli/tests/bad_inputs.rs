//! The bad-input corpus: every `case.toml` below `tests/bad_inputs/` is one broken or hostile
//! input to the `dem` command, run here with its expected exit code and message fragments (the
//! format is in `tests/bad_inputs/README.md`).
//!
//! For each case the runner
//! 1. makes a fresh empty folder `{tmp}`, runs the `setup` commands (each must exit with its
//!    code), and records the `keep` files;
//! 2. runs the command with the case's environment (`DEM_MEMORY_LIMIT` and `RUST_LOG` are
//!    cleared first, so the host's settings cannot change a result) in its `cwd`, under its
//!    timeout: a command still running at the timeout is killed and the case fails as a hang;
//! 3. checks the exit code (a death by signal, e.g. an abort, never matches), that every message
//!    fragment appears in stdout or stderr, that no Rust panic was reported (`panicked`), that
//!    the `keep` files are byte for byte unchanged, and (unless `finite_output = false`) that no
//!    file under `{tmp}` holds a non-finite number (see `support/finite.rs` for what is scanned).
//!
//! Cases run in parallel on a few threads (`DEM_BAD_INPUTS_JOBS`, default 3); every failing case
//! is reported in one panic message with its command and output, and the folder `{tmp}` of a
//! failed case is left in place for inspection. `DEM_BAD_INPUTS_FILTER=blowup/` runs only the
//! cases whose path contains the string (the minimum-count check is then skipped).
#![allow(clippy::unwrap_used)]

#[path = "support/finite.rs"]
mod finite;
#[path = "support/process.rs"]
mod process;

use process::run_dem;
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// The corpus must hold at least this many cases (issue 13, "must show" 1).
const MIN_CASES: usize = 80;

/// Seconds before a command counts as hung, when the case does not say.
const DEFAULT_TIMEOUT_S: f64 = 60.0;

/// Most characters of stdout and of stderr quoted in a failure report.
const QUOTE_CHARS: usize = 3000;

/// Expected exit code: one code, or any of a list.
#[derive(Deserialize, Debug)]
#[serde(untagged)]
enum ExitSpec {
    One(i32),
    Any(Vec<i32>),
}

impl ExitSpec {
    fn allows(&self, code: i32) -> bool {
        match self {
            Self::One(c) => *c == code,
            Self::Any(cs) => cs.contains(&code),
        }
    }
}

impl std::fmt::Display for ExitSpec {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::One(c) => write!(f, "{c}"),
            Self::Any(cs) => write!(f, "one of {cs:?}"),
        }
    }
}

/// Message fragments: one string or a list.
#[derive(Deserialize, Debug, Default)]
#[serde(untagged)]
enum Fragments {
    #[default]
    None,
    One(String),
    Many(Vec<String>),
}

impl Fragments {
    fn list(&self) -> &[String] {
        match self {
            Self::None => &[],
            Self::One(s) => std::slice::from_ref(s),
            Self::Many(v) => v,
        }
    }
}

fn exit_zero() -> ExitSpec {
    ExitSpec::One(0)
}

fn yes() -> bool {
    true
}

/// A command run before the case's own.
#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct Setup {
    args: Vec<String>,
    #[serde(default = "exit_zero")]
    exit: ExitSpec,
}

/// One `case.toml`.
#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct CaseSpec {
    about: String,
    args: Vec<String>,
    exit: ExitSpec,
    #[serde(default)]
    message: Fragments,
    #[serde(default)]
    timeout: Option<f64>,
    #[serde(default)]
    env: BTreeMap<String, String>,
    #[serde(default)]
    setup: Vec<Setup>,
    #[serde(default)]
    keep: Vec<String>,
    #[serde(default = "yes")]
    finite_output: bool,
    #[serde(default)]
    cwd: Option<String>,
}

fn corpus_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests").join("bad_inputs")
}

fn find_cases(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(rd) = std::fs::read_dir(dir) else { return };
    for e in rd.flatten() {
        let p = e.path();
        if p.is_dir() {
            find_cases(&p, out);
        } else if p.file_name().is_some_and(|n| n == "case.toml") {
            out.push(p);
        }
    }
}

fn fill(s: &str, case: &Path, tmp: &Path) -> String {
    s.replace("{case}", &case.display().to_string())
        .replace("{tmp}", &tmp.display().to_string())
}

/// The inverse of [`fill`]: the scratch folder, then the case folder, back to placeholders.
fn unfill(s: &str, case: &Path, tmp: &Path) -> String {
    s.replace(&tmp.display().to_string(), "{tmp}")
        .replace(&case.display().to_string(), "{case}")
}

fn quote(label: &str, s: &str) -> String {
    format!("--- {label} ---\n{}", process::tail(s, QUOTE_CHARS).trim_end())
}

/// Runs one case; `Err` holds the failure report.
fn run_case(file: &Path, scratch: &Path) -> Result<(), String> {
    let case_dir = file.parent().unwrap().to_path_buf();
    let text = std::fs::read_to_string(file).map_err(|e| format!("cannot read: {e}"))?;
    let spec: CaseSpec = toml::from_str(&text).map_err(|e| format!("bad case.toml: {e}"))?;
    let rel = case_dir.strip_prefix(corpus_root()).unwrap_or(&case_dir).display().to_string();
    let tmp = scratch.join(rel.replace(['/', '\\'], "__"));
    let _ = std::fs::remove_dir_all(&tmp);
    std::fs::create_dir_all(&tmp).map_err(|e| format!("cannot make {}: {e}", tmp.display()))?;
    let env: BTreeMap<String, String> = spec.env.iter().map(|(k, v)| (k.clone(), fill(v, &case_dir, &tmp))).collect();
    let cwd = PathBuf::from(fill(spec.cwd.as_deref().unwrap_or("{tmp}"), &case_dir, &tmp));
    let timeout = Duration::from_secs_f64(spec.timeout.unwrap_or(DEFAULT_TIMEOUT_S).max(0.1));
    let header = |what: &str| format!("{}\n  about: {}\n  {what}\n  scratch folder: {}", rel, spec.about, tmp.display());

    for (k, s) in spec.setup.iter().enumerate() {
        let args: Vec<String> = s.args.iter().map(|a| fill(a, &case_dir, &tmp)).collect();
        let o = run_dem(&args, &env, &cwd, timeout).map_err(|e| header(&e))?;
        if !o.code.is_some_and(|c| s.exit.allows(c)) {
            return Err(format!(
                "{}\n{}\n{}",
                header(&format!(
                    "setup {} `dem {}`: {}, expected exit {}",
                    k + 1,
                    args.join(" "),
                    o.describe(),
                    s.exit
                )),
                quote("stdout", &o.stdout),
                quote("stderr", &o.stderr)
            ));
        }
    }
    let mut kept = Vec::new();
    for k in &spec.keep {
        let p = tmp.join(fill(k, &case_dir, &tmp));
        match std::fs::read(&p) {
            Ok(b) => kept.push((p, b)),
            Err(e) => return Err(header(&format!("keep file {} missing after the setup: {e}", p.display()))),
        }
    }

    let args: Vec<String> = spec.args.iter().map(|a| fill(a, &case_dir, &tmp)).collect();
    let o = run_dem(&args, &env, &cwd, timeout).map_err(|e| header(&e))?;
    let mut bad = Vec::new();
    if o.timed_out {
        bad.push(format!(
            "hang: still running at the timeout of {:.0} s (killed)",
            timeout.as_secs_f64()
        ));
    } else if !o.code.is_some_and(|c| spec.exit.allows(c)) {
        bad.push(format!("{}, expected exit {}", o.describe(), spec.exit));
    }
    let all = format!("{}\n{}", o.stdout, o.stderr);
    if all.contains("panicked") {
        bad.push("a Rust panic was reported".into());
    }
    // The fragments are matched against the output with the two folders written back as
    // `{tmp}` and `{case}`, so that a word of the case's own name (which is in every path)
    // cannot satisfy a fragment.
    let plain = unfill(&all, &case_dir, &tmp);
    for m in spec.message.list() {
        if !plain.contains(&unfill(m, &case_dir, &tmp)) {
            bad.push(format!("the output lacks `{m}`"));
        }
    }
    for (p, before) in &kept {
        match std::fs::read(p) {
            Ok(now) if &now == before => {}
            Ok(_) => bad.push(format!("keep file {} was changed", p.display())),
            Err(e) => bad.push(format!("keep file {} is gone: {e}", p.display())),
        }
    }
    if spec.finite_output {
        for p in finite::scan_dir(&tmp) {
            bad.push(format!("non-finite output: {p}"));
        }
    }
    if bad.is_empty() {
        let _ = std::fs::remove_dir_all(&tmp);
        return Ok(());
    }
    Err(format!(
        "{}\n  - {}\n{}\n{}",
        header(&format!("`dem {}` ({})", args.join(" "), o.describe())),
        bad.join("\n  - "),
        quote("stdout", &o.stdout),
        quote("stderr", &o.stderr)
    ))
}

#[test]
fn every_bad_input_is_refused_clearly() {
    let root = corpus_root();
    let mut cases = Vec::new();
    find_cases(&root, &mut cases);
    cases.sort();
    let filter = std::env::var("DEM_BAD_INPUTS_FILTER").ok().filter(|f| !f.is_empty());
    if let Some(f) = &filter {
        cases.retain(|c| c.display().to_string().contains(f.as_str()));
    }
    let jobs: usize = std::env::var("DEM_BAD_INPUTS_JOBS")
        .ok()
        .and_then(|j| j.parse().ok())
        .unwrap_or(3)
        .max(1);
    let scratch = std::env::temp_dir().join(format!("dem-bad-inputs-{}", std::process::id()));
    let next = AtomicUsize::new(0);
    let failures = Mutex::new(Vec::new());
    let start = Instant::now();
    std::thread::scope(|s| {
        for _ in 0..jobs.min(cases.len()) {
            s.spawn(|| loop {
                let k = next.fetch_add(1, Ordering::Relaxed);
                let Some(file) = cases.get(k) else { break };
                let t = Instant::now();
                let r = run_case(file, &scratch);
                let rel = file
                    .parent()
                    .unwrap_or(file)
                    .strip_prefix(&root)
                    .unwrap_or(file)
                    .display()
                    .to_string();
                println!(
                    "{} {rel} ({:.1} s)",
                    if r.is_ok() { "ok  " } else { "FAIL" },
                    t.elapsed().as_secs_f64()
                );
                if let Err(e) = r {
                    failures.lock().unwrap().push((k, e));
                }
            });
        }
    });
    let mut failures = failures.into_inner().unwrap();
    failures.sort_by_key(|f| f.0);
    println!(
        "bad-input corpus: {} cases run in {:.1} s on {jobs} threads, {} failed",
        cases.len(),
        start.elapsed().as_secs_f64(),
        failures.len()
    );
    let mut report = Vec::new();
    if !failures.is_empty() {
        report.push(format!(
            "{} of {} bad-input cases failed:\n\n{}",
            failures.len(),
            cases.len(),
            failures.into_iter().map(|f| f.1).collect::<Vec<_>>().join("\n\n")
        ));
    } else {
        let _ = std::fs::remove_dir_all(&scratch);
    }
    if filter.is_none() && cases.len() < MIN_CASES {
        report.push(format!(
            "the corpus holds {} cases, fewer than the required {MIN_CASES}",
            cases.len()
        ));
    }
    assert!(report.is_empty(), "{}", report.join("\n\n"));
}

/// The non-finite scan on real `dem` output: a finished run passes; a VTU with one NaN in its
/// appended data, a checkpoint with one NaN position and a CSV with `NaN` are each caught.
#[test]
fn the_finite_scan_catches_nan_in_real_output() {
    let dir = std::env::temp_dir().join(format!("dem-bad-inputs-scan-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let scenario = corpus_root().join("blowup").join("initial_velocity_1e4").join("scenario.toml");
    let text = std::fs::read_to_string(&scenario)
        .unwrap()
        .replace("velocity = [0.0, 0.0, -1e4]", "velocity = [0.0, 0.0, 0.0]");
    std::fs::write(dir.join("good.toml"), text).unwrap();
    let args: Vec<String> = ["run", "good.toml", "--out", "out", "--quiet"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    let o = run_dem(&args, &BTreeMap::new(), &dir, Duration::from_secs(60)).unwrap();
    assert_eq!(o.code, Some(0), "{}", o.stderr);
    let out = dir.join("out");
    assert_eq!(finite::scan_dir(&out), Vec::<String>::new());

    // a VTU: the first appended array is TimeValue (Float64): after the `_` marker, an
    // 8-byte length, then the value, overwritten here with NaN
    let vtu = out.join("particles_000000000.vtu");
    let mut b = std::fs::read(&vtu).unwrap();
    let us = b
        .windows(b"encoding=\"raw\">".len())
        .position(|w| w == b"encoding=\"raw\">")
        .unwrap();
    let data = us + b[us..].iter().position(|&c| c == b'_').unwrap() + 1 + 8;
    b[data..data + 8].copy_from_slice(&f64::NAN.to_le_bytes());
    std::fs::write(&vtu, &b).unwrap();
    let p = finite::scan_file(&vtu);
    assert!(p.as_deref().is_some_and(|p| p.contains("TimeValue")), "{p:?}");

    let ckpt = out.join("checkpoint.ckpt");
    let mut ck = dem_io::checkpoint::read(&ckpt).unwrap();
    ck.particles.pos[3].y = f64::NAN;
    std::fs::write(&ckpt, dem_io::checkpoint::to_bytes(&ck).unwrap()).unwrap();
    let p = finite::scan_file(&ckpt);
    assert!(p.as_deref().is_some_and(|p| p.contains("position")), "{p:?}");

    let csv = out.join("series.csv");
    let t = std::fs::read_to_string(&csv).unwrap();
    std::fs::write(&csv, format!("{t}99,NaN,0,0\n")).unwrap();
    assert!(finite::scan_file(&csv).is_some());
    // a truncated checkpoint cannot be read back
    let b = std::fs::read(&ckpt).unwrap();
    std::fs::write(&ckpt, &b[..b.len() / 2]).unwrap();
    assert!(finite::scan_file(&ckpt).is_some_and(|p| p.contains("cannot be read back")));
    let _ = std::fs::remove_dir_all(&dir);
}
