//! Running the `dem` binary under a timeout, shared by the corpus runner (`bad_inputs.rs`) and
//! the mutation test (`mutations.rs`).
#![allow(dead_code)]

use std::collections::BTreeMap;
use std::io::Read;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// What one command did.
pub struct Outcome {
    /// Exit code; `None` when killed by a signal or at the timeout.
    pub code: Option<i32>,
    /// The command was still running at the timeout and was killed.
    pub timed_out: bool,
    /// Everything it wrote to stdout (lossy UTF-8).
    pub stdout: String,
    /// Everything it wrote to stderr (lossy UTF-8).
    pub stderr: String,
    /// Wall-clock seconds until it ended or was killed.
    pub seconds: f64,
}

impl Outcome {
    /// "exit 2 after 0.1 s", "killed at the timeout after 20.0 s", ...
    pub fn describe(&self) -> String {
        if self.timed_out {
            format!("killed at the timeout after {:.1} s", self.seconds)
        } else {
            match self.code {
                Some(c) => format!("exit {c} after {:.1} s", self.seconds),
                None => format!("killed by a signal after {:.1} s", self.seconds),
            }
        }
    }
}

/// Runs `dem` with `args` in `cwd`, with `DEM_MEMORY_LIMIT` and `RUST_LOG` cleared and then
/// `env` set, and kills it (SIGKILL) once it has run for `timeout`. stdout and stderr are read
/// on their own threads, so a chatty command cannot block on a full pipe.
pub fn run_dem(args: &[String], env: &BTreeMap<String, String>, cwd: &Path, timeout: Duration) -> Result<Outcome, String> {
    let start = Instant::now();
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_dem"));
    cmd.args(args)
        .current_dir(cwd)
        .env_remove("DEM_MEMORY_LIMIT")
        .env_remove("RUST_LOG")
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    for (k, v) in env {
        cmd.env(k, v);
    }
    let mut child = cmd.spawn().map_err(|e| format!("cannot start dem in {}: {e}", cwd.display()))?;
    let drain = |r: Option<Box<dyn Read + Send>>| {
        std::thread::spawn(move || {
            let mut buf = Vec::new();
            if let Some(mut r) = r {
                let _ = r.read_to_end(&mut buf);
            }
            String::from_utf8_lossy(&buf).into_owned()
        })
    };
    let out_t = drain(child.stdout.take().map(|s| Box::new(s) as Box<dyn Read + Send>));
    let err_t = drain(child.stderr.take().map(|s| Box::new(s) as Box<dyn Read + Send>));
    let mut timed_out = false;
    let status = loop {
        match child.try_wait() {
            Ok(Some(s)) => break Some(s),
            Ok(None) if start.elapsed() >= timeout => {
                timed_out = true;
                let _ = child.kill();
                break child.wait().ok();
            }
            Ok(None) => std::thread::sleep(Duration::from_millis(5)),
            Err(e) => {
                let _ = child.kill();
                let _ = child.wait();
                return Err(format!("waiting for dem: {e}"));
            }
        }
    };
    Ok(Outcome {
        code: if timed_out { None } else { status.and_then(|s| s.code()) },
        timed_out,
        stdout: out_t.join().unwrap_or_default(),
        stderr: err_t.join().unwrap_or_default(),
        seconds: start.elapsed().as_secs_f64(),
    })
}

/// `s` with at most `n` characters: the tail, with a note of what was left out.
pub fn tail(s: &str, n: usize) -> String {
    let len = s.chars().count();
    if len > n {
        let t: String = s.chars().skip(len - n).collect();
        format!("[… {} characters left out]\n{t}", len - n)
    } else {
        s.to_string()
    }
}
