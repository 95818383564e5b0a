//! The particle CSV format of `[[particles]] file = "..."`: `id,x,y,z[,r]` (m), one particle a
//! line. Lines starting with `#` and a header line starting with `id` are skipped.

use crate::locate::ScenarioError;

/// One particle row of a CSV file.
pub(super) struct CsvRow {
    /// Stable particle id.
    pub id: u64,
    /// Centre (m).
    pub pos: [f64; 3],
    /// Radius (m), when the row has an `r` column.
    pub r: Option<f64>,
    /// Line in the file (1-based).
    pub line: usize,
}

/// Reads a particle CSV file `id,x,y,z[,r]` (m). Lines starting with `#` and a header line
/// starting with `id` are skipped. Errors are located at the row and column.
pub(super) fn read_csv(file_name: &str, text: &str) -> Result<Vec<CsvRow>, ScenarioError> {
    let mut rows = Vec::new();
    let fe = |line: usize, col: usize, m: String| ScenarioError {
        file: file_name.to_string(),
        line,
        column: col,
        message: m,
        snippet: None,
    };
    for (ln, raw) in text.lines().enumerate() {
        let line = ln + 1;
        let l = raw.trim();
        if l.is_empty() || l.starts_with('#') || (rows.is_empty() && l.to_ascii_lowercase().starts_with("id")) {
            continue;
        }
        let fields: Vec<&str> = l.split(',').map(str::trim).collect();
        if fields.len() != 4 && fields.len() != 5 {
            return Err(fe(
                line,
                1,
                format!("{} columns; expected 4 (id,x,y,z) or 5 (id,x,y,z,r)", fields.len()),
            ));
        }
        let id: u64 = fields[0]
            .parse()
            .map_err(|_| fe(line, 1, format!("column `id` = `{}` is not a non-negative integer", fields[0])))?;
        let mut v = [0.0; 4];
        let names = ["x", "y", "z", "r"];
        for c in 1..fields.len() {
            let x: f64 = fields[c]
                .parse()
                .map_err(|_| fe(line, c + 1, format!("column `{}` = `{}` is not a number", names[c - 1], fields[c])))?;
            if !x.is_finite() {
                return Err(fe(line, c + 1, format!("column `{}` = {x}; allowed: finite", names[c - 1])));
            }
            v[c - 1] = x;
        }
        let r = if fields.len() == 5 {
            if v[3] <= 0.0 {
                return Err(fe(line, 5, format!("column `r` = {} m; allowed: radius > 0", v[3])));
            }
            Some(v[3])
        } else {
            None
        };
        rows.push(CsvRow {
            id,
            pos: [v[0], v[1], v[2]],
            r,
            line,
        });
    }
    Ok(rows)
}
