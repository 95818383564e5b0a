//! Append-only CSV files of a run (`series.csv`, `events.csv`): rows whose first column is the
//! step, appended one whole row per write.

use crate::{io_error, write_atomic};
use std::fs::{self, File, OpenOptions};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// An open row file.
pub(crate) struct Rows {
    path: PathBuf,
    w: BufWriter<File>,
}

impl Rows {
    /// Opens `path` for appending with `header` as its first line. A fresh run
    /// (`resume_at = None`) or a missing file starts over; a resume at step `s` keeps the
    /// header and the whole rows (as many fields as the header) whose step is ≤ `s`, dropping
    /// an incomplete last row a killed run may have left and the rows after the checkpoint.
    pub(crate) fn open(path: &Path, header: &str, resume_at: Option<u64>) -> anyhow::Result<Self> {
        let fields = header.split(',').count();
        match resume_at {
            Some(step) if path.exists() => {
                let old = fs::read_to_string(path).map_err(|e| io_error("read", path, e))?;
                let mut kept = String::new();
                let whole = match old.rfind('\n') {
                    Some(k) => &old[..=k],
                    None => "",
                };
                for (i, l) in whole.lines().enumerate() {
                    let keep = i == 0
                        || (l.split(',').count() == fields
                            && l.split(',').next().and_then(|s| s.parse::<u64>().ok()).is_some_and(|s| s <= step));
                    if keep {
                        kept.push_str(l);
                        kept.push('\n');
                    }
                }
                if kept.is_empty() {
                    kept = format!("{header}\n");
                }
                write_atomic(path, kept.as_bytes())?;
            }
            _ => write_atomic(path, format!("{header}\n").as_bytes())?,
        }
        let f = OpenOptions::new().append(true).open(path).map_err(|e| io_error("open", path, e))?;
        Ok(Self {
            path: path.to_path_buf(),
            w: BufWriter::new(f),
        })
    }

    /// Appends one row (`row` ends with a newline), in one write so that the buffer flushes
    /// whole rows only.
    pub(crate) fn write(&mut self, row: &str) -> anyhow::Result<()> {
        self.w
            .write_all(row.as_bytes())
            .map_err(|e| io_error("write", &self.path, e).into())
    }

    /// Flushes the buffer.
    pub(crate) fn flush(&mut self) -> anyhow::Result<()> {
        self.w.flush().map_err(|e| io_error("write", &self.path, e).into())
    }
}
