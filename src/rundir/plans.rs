//! `plans.csv`: every replan of a run, written by `run`, `compare`, the sweeps and
//! `live`, read by `serve` and `export-mission`.
//!
//! **Layout** (format 2; its header is its version): one row per replan and UAV,
//!
//! `t,uav,status,source,cost_seconds,plan_seconds,areas,note`
//!
//! - `t`: the replan's time, s; `uav`: 1-based;
//! - `status`: the planner's (`optimal`, `feasible(gap=…)`, `timed_out`, `infeasible`,
//!   `invalid`, `failed`; empty when no plan was made, e.g. a failed cost map);
//! - `source`: where this UAV's plan came from, [`PlanSource::name`] (`solver`,
//!   `previous_plan`, `fallback`, `hold`), or `none`: no plan for it (a failed replan,
//!   or in `live` a vehicle waiting or lost);
//! - `cost_seconds`, `plan_seconds`: wall s of the cost map (35)–(41) and the plan (42),
//!   the same on each UAV's row; blank where not measured;
//! - `areas`: `m:n m:n …`, the areas (1-based) of steps `1..N_H`; empty with `none`;
//! - `note`: the replan's diagnostics, on its first row only; quoted when it holds a
//!   comma, a quote or a newline.
//!
//! Format 1's two layouts (`run`'s `t,status,cost_seconds,plan_seconds,plans,note`, a
//! row per replan with `plans` = `m:n … | m:n …`, and `live`'s `t,uav,status,source,areas`)
//! are still read, so older run directories serve and export as before.
use std::path::Path;

use super::RunDirError;
use crate::io::csv_table::{read_table, record_line, CsvError, Table};
use crate::simulation::PlanEvent;

/// The file's name in a strategy's directory.
pub const PLANS_FILE: &str = "plans.csv";

/// The columns of format 2.
pub const PLANS_HEADER: [&str; 8] = [
    "t",
    "uav",
    "status",
    "source",
    "cost_seconds",
    "plan_seconds",
    "areas",
    "note",
];

/// Planned areas per UAV at one replan (1-based `(m, n)`; empty: no plan for it).
pub type PlanAreas = Vec<Vec<(usize, usize)>>;

/// One replan: what `plans.csv` holds of it, for every UAV.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PlanRow {
    pub t: f64,
    pub status: String,
    /// Where the plans came from (`solver`, …; `none`: no plan).
    pub source: String,
    pub cost_seconds: Option<f64>,
    pub plan_seconds: Option<f64>,
    /// Per UAV (index 0 is UAV 1) its areas; empty: no plan for it.
    pub areas: PlanAreas,
    pub note: String,
}

impl PlanRow {
    /// The row of a replan's event at `t`, its status written as `status`; with
    /// `timed`, the event's wall times (`run`'s rows), without, empty (`live`, whose
    /// session is a function of its events).
    pub fn of_event(t: f64, ev: &PlanEvent, status: String, timed: bool) -> Self {
        Self {
            t,
            status,
            source: ev.source.map_or("none", |s| s.name()).into(),
            cost_seconds: timed.then_some(ev.cost_seconds),
            plan_seconds: timed.then_some(ev.plan_seconds),
            areas: ev
                .plans
                .iter()
                .map(|p| p.iter().map(|a| (a.0, a.1)).collect())
                .collect(),
            note: ev.note.clone(),
        }
    }
}

/// The header line of format 2.
pub fn plans_header() -> String {
    record_line(PLANS_HEADER)
}

/// `row` as the lines of format 2: one per UAV of `0..n_uavs` (a UAV beyond
/// `row.areas` has no plan).
pub fn plan_lines(row: &PlanRow, n_uavs: usize) -> String {
    let secs = |v: Option<f64>| v.map(|x| format!("{x:.4}")).unwrap_or_default();
    let mut out = String::new();
    for u in 0..n_uavs.max(row.areas.len()) {
        let areas = row.areas.get(u).map(Vec::as_slice).unwrap_or(&[]);
        let text: Vec<String> = areas.iter().map(|a| format!("{}:{}", a.0, a.1)).collect();
        out.push_str(&record_line([
            row.t.to_string(),
            (u + 1).to_string(),
            row.status.clone(),
            if areas.is_empty() {
                "none".into()
            } else {
                row.source.clone()
            },
            secs(row.cost_seconds),
            secs(row.plan_seconds),
            text.join(" "),
            if u == 0 {
                row.note.clone()
            } else {
                String::new()
            },
        ]));
    }
    out
}

fn invalid(e: CsvError) -> RunDirError {
    RunDirError::Csv(e)
}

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

/// Read `plans.csv` (format 2, or either layout of format 1): one [`PlanRow`] per
/// replan, in the file's order; rows per UAV are grouped by their time.
pub fn read_plan_rows(path: &Path) -> Result<Vec<PlanRow>, RunDirError> {
    let table = read_table(path, true).map_err(invalid)?;
    let col = |n: &str| table.column(&[n]);
    match (col("t"), col("uav"), col("areas"), col("plans")) {
        (Some(ct), Some(cu), Some(ca), _) => per_uav_rows(&table, ct, cu, ca),
        (Some(ct), None, _, Some(cp)) => per_replan_rows(&table, ct, cp),
        _ => Err(RunDirError::Invalid(format!(
            "{}: line 1: expected {} (or format 1's t,status,cost_seconds,plan_seconds,plans,note \
             or t,uav,status,source,areas)",
            path.display(),
            PLANS_HEADER.join(",")
        ))),
    }
}

/// Read `plans.csv`: per replan its time and the areas per UAV.
pub fn read_plans(path: &Path) -> Result<Vec<(f64, PlanAreas)>, RunDirError> {
    Ok(read_plan_rows(path)?
        .into_iter()
        .map(|r| (r.t, r.areas))
        .collect())
}

fn time(table: &Table, rec: &csv::StringRecord, line: u64, ct: usize) -> Result<f64, RunDirError> {
    let ts = rec.get(ct).unwrap_or("");
    ts.parse::<f64>()
        .ok()
        .filter(|t| t.is_finite())
        .ok_or_else(|| invalid(table.error(line, Some(ct), format!("`{ts}` is not a time"))))
}

fn cell(table: &Table, rec: &csv::StringRecord, name: &str) -> String {
    table
        .column(&[name])
        .and_then(|c| rec.get(c))
        .unwrap_or("")
        .to_string()
}

fn seconds(table: &Table, rec: &csv::StringRecord, name: &str) -> Option<f64> {
    cell(table, rec, name)
        .parse::<f64>()
        .ok()
        .filter(|v| v.is_finite())
}

/// Format 2 and format 1's `live` layout: a row per replan and UAV.
fn per_uav_rows(
    table: &Table,
    ct: usize,
    cu: usize,
    ca: usize,
) -> Result<Vec<PlanRow>, RunDirError> {
    let mut out: Vec<PlanRow> = Vec::new();
    for (line, rec) in &table.rows {
        let t = time(table, rec, *line, ct)?;
        let us = rec.get(cu).unwrap_or("");
        let uav: usize = us.parse().ok().filter(|u| *u >= 1).ok_or_else(|| {
            invalid(table.error(
                *line,
                Some(cu),
                format!("`{us}` is not a UAV number (1, 2, …)"),
            ))
        })?;
        let areas = parse_areas(rec.get(ca).unwrap_or(""), |why| {
            invalid(table.error(*line, Some(ca), why))
        })?;
        if out.last().is_none_or(|r| r.t != t) {
            out.push(PlanRow {
                t,
                status: cell(table, rec, "status"),
                source: String::new(),
                cost_seconds: seconds(table, rec, "cost_seconds"),
                plan_seconds: seconds(table, rec, "plan_seconds"),
                areas: Vec::new(),
                note: cell(table, rec, "note"),
            });
        }
        let row = out.last_mut().expect("pushed above");
        let source = cell(table, rec, "source");
        if !areas.is_empty() && row.source.is_empty() {
            row.source = source;
        }
        if row.areas.len() < uav {
            row.areas.resize(uav, Vec::new());
        }
        row.areas[uav - 1] = areas;
    }
    for r in &mut out {
        if r.source.is_empty() {
            r.source = "none".into();
        }
    }
    Ok(out)
}

/// Format 1's `run` layout: a row per replan, `plans` = `m:n … | m:n …`.
fn per_replan_rows(table: &Table, ct: usize, cp: usize) -> Result<Vec<PlanRow>, RunDirError> {
    let mut out = Vec::new();
    for (line, rec) in &table.rows {
        let t = time(table, rec, *line, ct)?;
        let plans = rec.get(cp).unwrap_or("");
        let mut areas = Vec::new();
        if !plans.is_empty() {
            for uav in plans.split('|') {
                areas.push(parse_areas(uav, |why| {
                    invalid(table.error(*line, Some(cp), why))
                })?);
            }
        }
        out.push(PlanRow {
            t,
            status: cell(table, rec, "status"),
            source: if areas.is_empty() { "none" } else { "solver" }.into(),
            cost_seconds: seconds(table, rec, "cost_seconds"),
            plan_seconds: seconds(table, rec, "plan_seconds"),
            areas,
            note: cell(table, rec, "note"),
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn source_names_are_the_serde_names() {
        use crate::planning::PlanSource::*;
        for s in [Solver, PreviousPlan, Fallback, Hold, None] {
            assert_eq!(serde_json::to_value(s).unwrap(), s.name(), "{s:?}");
        }
    }

    #[test]
    fn format_2_round_trips_and_format_1_is_read() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join(PLANS_FILE);
        let rows = vec![
            PlanRow {
                t: 0.0,
                status: "optimal".into(),
                source: "solver".into(),
                cost_seconds: Some(0.25),
                plan_seconds: Some(0.0125),
                areas: vec![vec![(1, 1), (2, 1)], vec![(5, 5), (5, 4)]],
                note: "sigma_min in [1e-3, 2], \"quoted\"".into(),
            },
            PlanRow {
                t: 5.0,
                status: "failed".into(),
                source: "none".into(),
                cost_seconds: Some(0.5),
                plan_seconds: Some(0.0),
                areas: vec![Vec::new(), Vec::new()],
                note: String::new(),
            },
        ];
        let mut text = plans_header();
        for r in &rows {
            text.push_str(&plan_lines(r, 2));
        }
        std::fs::write(&p, &text).unwrap();
        assert_eq!(text.lines().count(), 1 + 2 * 2, "{text}");
        assert_eq!(read_plan_rows(&p).unwrap(), rows);
        assert_eq!(
            read_plans(&p).unwrap(),
            rows.iter()
                .map(|r| (r.t, r.areas.clone()))
                .collect::<Vec<_>>()
        );

        // Format 1, run's layout.
        std::fs::write(
            &p,
            "t,status,cost_seconds,plan_seconds,plans,note\n0,optimal,0.1,0.2,1:1 2:1 | 5:5,\n5,failed,0.1,0,,x\n",
        )
        .unwrap();
        let r = read_plan_rows(&p).unwrap();
        assert_eq!(r[0].areas, vec![vec![(1, 1), (2, 1)], vec![(5, 5)]]);
        assert_eq!(
            (r[0].cost_seconds, r[1].source.as_str()),
            (Some(0.1), "none")
        );
        // Format 1, live's layout, grouped by time; UAV 1 without a row has no plan.
        std::fs::write(
            &p,
            "t,uav,status,source,areas\n0,1,optimal,new,1:1 2:1\n0,2,optimal,new,5:5\n5,2,optimal,kept,4:5\n",
        )
        .unwrap();
        let r = read_plan_rows(&p).unwrap();
        assert_eq!(r.len(), 2);
        assert_eq!(r[1].areas, vec![Vec::new(), vec![(4, 5)]]);
        // A bad UAV number names its line and column.
        std::fs::write(&p, "t,uav,status,source,areas\n0,0,optimal,new,1:1\n").unwrap();
        let e = read_plan_rows(&p).unwrap_err().to_string();
        assert!(e.contains("line 2") && e.contains("uav"), "{e}");
        // Neither layout: the expected header is named.
        std::fs::write(&p, "a,b\n1,2\n").unwrap();
        let e = read_plan_rows(&p).unwrap_err().to_string();
        assert!(
            e.contains("line 1") && e.contains("t,uav,status,source"),
            "{e}"
        );
    }
}
