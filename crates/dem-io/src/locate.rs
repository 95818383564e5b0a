//! Source locations for scenario errors: every error names the file, the line and column, and
//! the key.
//!
//! `toml`'s own errors carry a byte span; semantic errors found after deserialisation carry a
//! key path (`material[1].poisson_ratio`), which is resolved to a span through a second,
//! span-preserving parse of the same text with `toml_edit`.

use std::fmt;
use std::ops::Range;
use toml_edit::{ImDocument, Item, Table, TableLike, Value};

/// One step of a key path: a table key or an array index.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Seg {
    /// A key of a table or inline table.
    Key(String),
    /// An index into an array or array of tables (0-based).
    Index(usize),
}

impl From<&str> for Seg {
    fn from(s: &str) -> Self {
        Seg::Key(s.to_string())
    }
}
impl From<String> for Seg {
    fn from(s: String) -> Self {
        Seg::Key(s)
    }
}
impl From<usize> for Seg {
    fn from(i: usize) -> Self {
        Seg::Index(i)
    }
}

/// Builds a key path: `at!["material", 1, "poisson_ratio"]`.
#[macro_export]
macro_rules! at {
    ($($s:expr),* $(,)?) => { vec![$($crate::locate::Seg::from($s)),*] };
}

/// Writes a key path as users see it: `material[1].poisson_ratio`.
pub fn path_string(path: &[Seg]) -> String {
    let mut s = String::new();
    for seg in path {
        match seg {
            Seg::Key(k) => {
                if !s.is_empty() {
                    s.push('.');
                }
                s.push_str(k);
            }
            Seg::Index(i) => s.push_str(&format!("[{i}]")),
        }
    }
    s
}

/// An error in an input file, located at a line and column (1-based).
#[derive(Debug, Clone)]
pub struct ScenarioError {
    /// The file as given by the user.
    pub file: String,
    /// Line (1-based); 0 when the error concerns the whole file.
    pub line: usize,
    /// Column (1-based, in characters).
    pub column: usize,
    /// What is wrong, naming the key and the allowed range.
    pub message: String,
    /// The offending source line with a caret under the column, when known.
    pub snippet: Option<String>,
}

impl ScenarioError {
    /// An error about a whole file (no line).
    pub fn file_level(file: &str, message: impl Into<String>) -> Self {
        Self {
            file: file.to_string(),
            line: 0,
            column: 0,
            message: message.into(),
            snippet: None,
        }
    }
}

impl fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.line == 0 {
            write!(f, "{}: {}", self.file, self.message)?;
        } else {
            write!(f, "{}:{}:{}: {}", self.file, self.line, self.column, self.message)?;
        }
        if let Some(s) = &self.snippet {
            write!(f, "\n{s}")?;
        }
        Ok(())
    }
}

impl std::error::Error for ScenarioError {}

/// A scenario's text with its span-preserving parse, to turn key paths and byte offsets into
/// `file:line:column`.
pub struct Source {
    /// The file name as the user gave it.
    pub name: String,
    /// The full text.
    pub text: String,
    doc: Option<ImDocument<String>>,
}

#[derive(Clone, Copy)]
enum Node<'a> {
    I(&'a Item),
    V(&'a Value),
    T(&'a Table),
}

impl<'a> Node<'a> {
    fn norm(self) -> Node<'a> {
        match self {
            Node::I(Item::Value(v)) => Node::V(v),
            Node::I(Item::Table(t)) => Node::T(t),
            n => n,
        }
    }
    fn span(self) -> Option<Range<usize>> {
        match self {
            Node::I(i) => i.span(),
            Node::V(v) => v.span(),
            Node::T(t) => t.span(),
        }
    }
    fn table_like(self) -> Option<&'a dyn TableLike> {
        match self.norm() {
            Node::T(t) => Some(t as &dyn TableLike),
            Node::V(Value::InlineTable(t)) => Some(t as &dyn TableLike),
            _ => None,
        }
    }
    /// Child by key: (key span, child).
    fn key(self, k: &str) -> Option<(Option<Range<usize>>, Node<'a>)> {
        let t = self.table_like()?;
        let (key, item) = t.get_key_value(k)?;
        Some((key.span(), Node::I(item)))
    }
    fn index(self, i: usize) -> Option<Node<'a>> {
        match self.norm() {
            Node::I(Item::ArrayOfTables(a)) => a.get(i).map(Node::T),
            Node::V(Value::Array(a)) => a.get(i).map(Node::V),
            _ => None,
        }
    }
    /// Every child: (key span if keyed, path segment, node).
    fn children(self) -> Vec<(Option<Range<usize>>, Seg, Node<'a>)> {
        let mut out = Vec::new();
        if let Some(t) = self.table_like() {
            for (k, _) in t.iter() {
                if let Some((ks, n)) = self.key(k) {
                    out.push((ks, Seg::Key(k.to_string()), n));
                }
            }
            return out;
        }
        match self.norm() {
            Node::I(Item::ArrayOfTables(a)) => {
                for (i, t) in a.iter().enumerate() {
                    out.push((None, Seg::Index(i), Node::T(t)));
                }
            }
            Node::V(Value::Array(a)) => {
                for (i, v) in a.iter().enumerate() {
                    out.push((None, Seg::Index(i), Node::V(v)));
                }
            }
            _ => {}
        }
        out
    }
}

impl Source {
    /// Wraps `text`, read from the file `name`.
    pub fn new(name: &str, text: &str) -> Self {
        Self {
            name: name.to_string(),
            text: text.to_string(),
            doc: ImDocument::parse(text.to_string()).ok(),
        }
    }

    /// 1-based line and column (in characters) of a byte offset.
    pub fn line_col(&self, offset: usize) -> (usize, usize) {
        let off = offset.min(self.text.len());
        let before = &self.text[..floor_char(&self.text, off)];
        let line = before.matches('\n').count() + 1;
        let start = before.rfind('\n').map(|p| p + 1).unwrap_or(0);
        (line, before[start..].chars().count() + 1)
    }

    /// An error at a byte offset.
    pub fn error_at_offset(&self, offset: usize, message: impl Into<String>) -> ScenarioError {
        let (line, column) = self.line_col(offset);
        let src_line = self.text.lines().nth(line - 1).unwrap_or("");
        let pad = " ".repeat(format!("{line}").len());
        let snippet = format!("{line} | {src_line}\n{pad} | {}^", " ".repeat(column.saturating_sub(1)));
        ScenarioError {
            file: self.name.clone(),
            line,
            column,
            message: message.into(),
            snippet: Some(snippet),
        }
    }

    fn root(&self) -> Option<Node<'_>> {
        self.doc.as_ref().map(|d| Node::T(d.as_table()))
    }

    fn node(&self, path: &[Seg]) -> Option<(Option<Range<usize>>, Node<'_>)> {
        let mut n = self.root()?;
        let mut ks = None;
        for seg in path {
            match seg {
                Seg::Key(k) => {
                    let (s, c) = n.key(k)?;
                    ks = s;
                    n = c;
                }
                Seg::Index(i) => {
                    n = n.index(*i)?;
                    ks = None;
                }
            }
        }
        Some((ks, n))
    }

    /// Span of a key path: the key itself when the path ends in a key, else the value.
    pub fn span_of(&self, path: &[Seg]) -> Option<Range<usize>> {
        let (ks, n) = self.node(path)?;
        ks.or_else(|| n.span())
    }

    /// The first key named `key` anywhere under `path` (depth first), with its full path.
    pub fn find_key_under(&self, path: &[Seg], key: &str) -> Option<(Vec<Seg>, Range<usize>)> {
        fn walk(n: Node<'_>, path: &mut Vec<Seg>, key: &str) -> Option<(Vec<Seg>, Range<usize>)> {
            for (ks, seg, c) in n.children() {
                path.push(seg.clone());
                if let (Seg::Key(k), Some(s)) = (&seg, &ks) {
                    if k == key {
                        return Some((path.clone(), s.clone()));
                    }
                }
                if let Some(r) = walk(c, path, key) {
                    return Some(r);
                }
                path.pop();
            }
            None
        }
        let (_, n) = self.node(path)?;
        let mut p = path.to_vec();
        walk(n, &mut p, key)
    }

    /// The key named `key` whose position lies inside `within` (a span from a `toml` error that
    /// points at the enclosing table), with its full path.
    pub fn find_key_in_span(&self, key: &str, within: &Range<usize>) -> Option<(Vec<Seg>, Range<usize>)> {
        fn walk(n: Node<'_>, path: &mut Vec<Seg>, key: &str, within: &Range<usize>, best: &mut Option<(Vec<Seg>, Range<usize>)>) {
            for (ks, seg, c) in n.children() {
                path.push(seg.clone());
                if let (Seg::Key(k), Some(s)) = (&seg, &ks) {
                    if k == key && s.start >= within.start && s.end <= within.end && best.is_none() {
                        *best = Some((path.clone(), s.clone()));
                    }
                }
                walk(c, path, key, within, best);
                path.pop();
            }
        }
        let mut best = None;
        walk(self.root()?, &mut Vec::new(), key, within, &mut best);
        best
    }

    /// The first key inside `within` whose value is written exactly as `literal` (e.g. `"high"`
    /// or `1.5`), with its full path: locates type errors inside tables that `toml` reports as
    /// a whole.
    pub fn find_value_in_span(&self, literal: &str, within: &Range<usize>) -> Option<(Vec<Seg>, Range<usize>)> {
        fn walk(
            src: &str,
            n: Node<'_>,
            path: &mut Vec<Seg>,
            lit: &str,
            within: &Range<usize>,
            best: &mut Option<(Vec<Seg>, Range<usize>)>,
        ) {
            for (ks, seg, c) in n.children() {
                path.push(seg.clone());
                if let (Some(k), Some(v)) = (&ks, c.span()) {
                    if best.is_none() && k.start >= within.start && v.end <= within.end && src.get(v.clone()).map(str::trim) == Some(lit) {
                        *best = Some((path.clone(), k.clone()));
                    }
                }
                walk(src, c, path, lit, within, best);
                path.pop();
            }
        }
        let mut best = None;
        walk(&self.text, self.root()?, &mut Vec::new(), literal, within, &mut best);
        best
    }

    /// The innermost key whose `key = value` text contains the byte `offset`, as a path.
    pub fn key_at(&self, offset: usize) -> Option<Vec<Seg>> {
        fn walk(n: Node<'_>, path: &mut Vec<Seg>, offset: usize, best: &mut Option<(usize, Vec<Seg>)>) {
            for (ks, seg, c) in n.children() {
                path.push(seg.clone());
                let vs = c.span();
                let range = match (&ks, &vs) {
                    (Some(k), Some(v)) => Some(k.start..v.end.max(k.end)),
                    (None, Some(v)) => Some(v.clone()),
                    (Some(k), None) => Some(k.clone()),
                    _ => None,
                };
                if let Some(r) = range {
                    if r.start <= offset && offset < r.end.max(r.start + 1) {
                        let len = r.end - r.start;
                        if best.as_ref().is_none_or(|(l, _)| len <= *l) {
                            *best = Some((len, path.clone()));
                        }
                    }
                }
                walk(c, path, offset, best);
                path.pop();
            }
        }
        let mut best = None;
        walk(self.root()?, &mut Vec::new(), offset, &mut best);
        best.map(|(_, p)| p)
    }

    /// An error located at a key path; falls back to the nearest enclosing key that exists, then
    /// to the start of the file.
    pub fn error_at(&self, path: &[Seg], message: impl Into<String>) -> ScenarioError {
        for k in (0..=path.len()).rev() {
            if let Some(s) = self.span_of(&path[..k]) {
                if k > 0 || !path.is_empty() {
                    return self.error_at_offset(s.start, message);
                }
            }
        }
        self.error_at_offset(0, message)
    }
}

fn floor_char(s: &str, mut i: usize) -> usize {
    while i > 0 && !s.is_char_boundary(i) {
        i -= 1;
    }
    i
}

/// The closest of `candidates` to `word`, if close enough to be a likely misspelling.
pub fn suggest<'a>(word: &str, candidates: impl IntoIterator<Item = &'a str>) -> Option<&'a str> {
    let mut best: Option<(f64, &str)> = None;
    for c in candidates {
        let s = strsim::jaro_winkler(word, c);
        if s > 0.8 && best.is_none_or(|(b, _)| s > b) {
            best = Some((s, c));
        }
    }
    best.map(|(_, c)| c)
}

/// Words in backticks in a message, in order: "unknown variant `eepaa`, expected one of `a`"
/// gives `["eepaa", "a"]`.
pub fn backticked(msg: &str) -> Vec<&str> {
    msg.split('`').skip(1).step_by(2).collect()
}
