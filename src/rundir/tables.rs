//! `timeseries.csv`'s UAV positions read back, for `export-mission`, `serve` and the
//! tests.
use std::path::Path;

use super::RunDirError;
use crate::io::csv_table::read_table;

/// A timed position in grid metres.
pub type Timed = (f64, [f64; 2]);

fn bad(path: &Path, line: usize, reason: impl std::fmt::Display) -> RunDirError {
    RunDirError::Invalid(format!("{}: line {line}: {reason}", path.display()))
}

/// Read `timeseries.csv`: the `x_i, y_i` columns per UAV against `t`.
pub fn read_flown(path: &Path) -> Result<Vec<Vec<Timed>>, RunDirError> {
    let table = read_table(path, true)?;
    if table.headers.get(0) != Some("t") {
        return Err(bad(path, 1, "the header does not start with `t`"));
    }
    let mut cols = Vec::new();
    for i in 1.. {
        let find = |n: String| table.headers.iter().position(|h| h == n);
        match (find(format!("x_{i}")), find(format!("y_{i}"))) {
            (Some(x), Some(y)) => cols.push((x, y)),
            _ => break,
        }
    }
    if cols.is_empty() {
        return Err(bad(path, 1, "no `x_1, y_1` columns"));
    }
    let mut flown = vec![Vec::new(); cols.len()];
    for (line, rec) in &table.rows {
        let num = |c: usize| -> Result<f64, RunDirError> {
            let s = rec.get(c).unwrap_or("");
            s.parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| {
                    RunDirError::Csv(table.error(*line, Some(c), format!("`{s}` is not a number")))
                })
        };
        let t = num(0)?;
        for (i, &(cx, cy)) in cols.iter().enumerate() {
            // Blank: no position known then (`live` before a UAV's first fix).
            let blank = |c: usize| rec.get(c).is_none_or(|v| v.is_empty());
            if blank(cx) && blank(cy) {
                continue;
            }
            flown[i].push((t, [num(cx)?, num(cy)?]));
        }
    }
    if flown.iter().all(|f| f.is_empty()) {
        return Err(RunDirError::Invalid(format!(
            "{}: no positions",
            path.display()
        )));
    }
    Ok(flown)
}
