//! Errors of the material file located at `file:line:column` (through
//! [`dem_io::locate::Source`], as scenario errors are), and the `particles.count` reader.

use dem_io::locate::{backticked, path_string, suggest, Seg, Source};
use dem_io::ScenarioError;
use serde::de::{Deserializer, Visitor};

/// A key path and what is wrong with its value (the message names the key and the range).
#[derive(Debug, Clone)]
pub(crate) struct KeyError {
    /// Where: `["test", "hold_time"]`.
    pub path: Vec<Seg>,
    /// What is wrong.
    pub message: String,
}

/// A key path from table keys.
pub(crate) fn at_key(keys: &[&str]) -> Vec<Seg> {
    keys.iter().map(|k| Seg::from(*k)).collect()
}

impl KeyError {
    pub(crate) fn new(path: Vec<Seg>, message: String) -> Self {
        Self { path, message }
    }

    /// An error at element `i` of the array at `keys`.
    pub(crate) fn at_index(keys: &[&str], i: usize, message: String) -> Self {
        let mut path = at_key(keys);
        path.push(Seg::Index(i));
        Self { path, message }
    }

    /// Located in `src`: at the key path, refined to a key named in backticks in the message
    /// when one exists under it (a law's or a distribution's own key).
    pub(crate) fn locate(&self, src: &Source) -> ScenarioError {
        for w in backticked(&self.message) {
            let last = w.rsplit('.').next().unwrap_or(w);
            if let Some((p, _)) = src.find_key_under(&self.path, last) {
                return src.error_at(&p, self.message.clone());
            }
        }
        src.error_at(&self.path, self.message.clone())
    }
}

/// A `toml` error located in `src`, naming the key (with a suggestion for a misspelt key or
/// law type).
pub(crate) fn toml_error(src: &Source, e: &toml::de::Error) -> ScenarioError {
    let msg = e.message().trim().to_string();
    let span = e.span().unwrap_or(0..0);
    let mut offset = span.start;
    let mut out = msg.clone();
    let words = backticked(&msg);
    let mut path: Option<Vec<Seg>> = None;
    if (msg.starts_with("unknown field") || msg.starts_with("unknown variant")) && !words.is_empty() {
        let bad = words[0];
        if let Some(s) = suggest(bad, words[1..].iter().copied()) {
            out.push_str(&format!("; did you mean `{s}`?"));
        }
        let found = if msg.starts_with("unknown field") {
            src.find_key_in_span(bad, &span)
        } else {
            src.find_key_in_span("type", &span).or_else(|| src.find_key_in_span("kind", &span))
        };
        if let Some((p, s)) = found {
            offset = s.start;
            path = Some(p);
        }
    }
    if path.is_none() && msg.starts_with("missing field") && !words.is_empty() {
        out = format!("{out} (a required key)");
    }
    match path.or_else(|| src.key_at(offset)).filter(|p| !p.is_empty()) {
        Some(p) => out = format!("key `{}`: {out}", path_string(&p)),
        None => {
            let (line, _) = src.line_col(offset);
            if let Some((k, _)) = src.text.lines().nth(line.saturating_sub(1)).and_then(|l| l.split_once('=')) {
                let k = k.trim();
                if !k.is_empty() && !k.starts_with('[') {
                    out = format!("key `{k}`: {out}");
                }
            }
        }
    }
    src.error_at_offset(offset, out)
}

/// Reads `particles.count`: an integer, or a float holding a whole number (`1e6`). A float
/// count is checked against the memory limit here, before it is turned into an integer, so
/// `count = 1e30` is refused with the memory estimate rather than wrapped.
pub(crate) fn de_count<'de, D: Deserializer<'de>>(d: D) -> Result<usize, D::Error> {
    struct V;
    impl Visitor<'_> for V {
        type Value = usize;
        fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
            f.write_str("a whole number of particles ≥ 10")
        }
        fn visit_u64<E: serde::de::Error>(self, v: u64) -> Result<usize, E> {
            usize::try_from(v).map_err(|_| E::custom(format!("`particles.count` = {v}; allowed: a whole number ≥ 10 that fits memory")))
        }
        fn visit_i64<E: serde::de::Error>(self, v: i64) -> Result<usize, E> {
            if v < 0 {
                return Err(E::custom(format!("`particles.count` = {v}; allowed: a whole number ≥ 10")));
            }
            self.visit_u64(v as u64)
        }
        fn visit_f64<E: serde::de::Error>(self, v: f64) -> Result<usize, E> {
            if !(v.is_finite() && v >= 0.0 && v.fract() == 0.0) {
                return Err(E::custom(format!("`particles.count` = {v}; allowed: a whole number ≥ 10")));
            }
            dem_core::guard::check_particle_count(v, "ept: `particles.count`").map_err(|e| E::custom(e.to_string()))?;
            Ok(v as usize)
        }
    }
    d.deserialize_any(V)
}
