//! The run directory's tables read back: `timeseries.csv`'s UAV positions and
//! `plans.csv` in both its layouts (`run`'s and `live`'s), for `export-mission`,
//! `serve` and the tests.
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

/// Planned areas per UAV at one replan (1-based `(m, n)`; empty: no plan for it).
pub type PlanAreas = Vec<Vec<(usize, usize)>>;

/// `m:n m:n …` as areas; `err` names the cell.
fn parse_areas(
    text: &str,
    err: impl Fn(String) -> RunDirError,
) -> Result<Vec<(usize, usize)>, RunDirError> {
    text.split_whitespace()
        .map(|a| {
            a.split_once(':')
                .and_then(|(m, n)| Some((m.parse().ok()?, n.parse().ok()?)))
                .ok_or_else(|| err(format!("`{a}` is not an area m:n")))
        })
        .collect()
}

/// Read `plans.csv`: per replan its time and the areas per UAV (empty for a failed
/// plan). Two layouts: `run`'s (`t,status,cost_seconds,plan_seconds,plans,note`, one
/// row per replan, `plans` = `m:n … | m:n …`) and `live`'s (`t,uav,status,source,areas`,
/// one row per replan and UAV, UAV 1-based), grouped by time.
pub fn read_plans(path: &Path) -> Result<Vec<(f64, PlanAreas)>, RunDirError> {
    let table = read_table(path, true)?;
    let time = |rec: &csv::StringRecord, line: u64, ct: usize| {
        let ts = rec.get(ct).unwrap_or("");
        ts.parse::<f64>()
            .ok()
            .filter(|t| t.is_finite())
            .ok_or_else(|| {
                RunDirError::Csv(table.error(line, Some(ct), format!("`{ts}` is not a time")))
            })
    };
    let ct = table.column(&["t"]);
    if let (Some(ct), Some(cu), Some(ca)) = (ct, table.column(&["uav"]), table.column(&["areas"])) {
        let mut out: Vec<(f64, PlanAreas)> = Vec::new();
        for (line, rec) in &table.rows {
            let t = time(rec, *line, ct)?;
            let us = rec.get(cu).unwrap_or("");
            let uav: usize = us.parse().ok().filter(|u| *u >= 1).ok_or_else(|| {
                RunDirError::Csv(table.error(
                    *line,
                    Some(cu),
                    format!("`{us}` is not a UAV number (1, 2, …)"),
                ))
            })?;
            let areas = parse_areas(rec.get(ca).unwrap_or(""), |why| {
                RunDirError::Csv(table.error(*line, Some(ca), why))
            })?;
            if out.last().is_none_or(|r| r.0 != t) {
                out.push((t, Vec::new()));
            }
            let row = &mut out.last_mut().expect("pushed above").1;
            if row.len() < uav {
                row.resize(uav, Vec::new());
            }
            row[uav - 1] = areas;
        }
        return Ok(out);
    }
    let (Some(ct), Some(cp)) = (ct, table.column(&["plans"])) else {
        return Err(bad(
            path,
            1,
            "expected t,status,cost_seconds,plan_seconds,plans,note (run) or t,uav,status,source,areas (live)",
        ));
    };
    let mut out = Vec::new();
    for (line, rec) in &table.rows {
        let t = time(rec, *line, ct)?;
        let plans = rec.get(cp).unwrap_or("");
        let mut per_uav = Vec::new();
        if !plans.is_empty() {
            for uav in plans.split('|') {
                per_uav.push(parse_areas(uav, |why| {
                    RunDirError::Csv(table.error(*line, Some(cp), why))
                })?);
            }
        }
        out.push((t, per_uav));
    }
    Ok(out)
}
