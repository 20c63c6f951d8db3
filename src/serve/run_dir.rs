//! Reading a run directory: the output of `run`, `compare` (one sub-folder per
//! strategy) or any process that writes the same files atomically.
//!
//! Per strategy folder: `timeseries.csv` (required), `fields.json` and `frames.jsonl`
//! ([`crate::rundir::FieldsDoc`], required for the map), `plans.csv` and, from `live`,
//! `counters.json` (optional). A reload reads only the frames appended since the last
//! ([`load_since`]). A
//! folder that holds `timeseries.csv` itself is served as one strategy. Every file
//! is canonicalised and must lie inside the canonical run directory: a symlink that
//! leaves it is an error, never followed. Nothing here takes a path from a request.
use std::path::{Path, PathBuf};
use std::time::SystemTime;

use crate::io::csv_table::read_table;
pub use crate::rundir::PlanRow;
use crate::rundir::{read_new_frames, FieldsDoc};

/// The files of a strategy folder, by name.
pub const TIMESERIES: &str = "timeseries.csv";
pub const FIELDS: &str = crate::rundir::FIELDS_FILE;
pub const FRAMES: &str = crate::rundir::FRAMES_FILE;
pub const PLANS: &str = crate::rundir::PLANS_FILE;
/// Written by `live`: each vehicle's state now (lost, waiting, its mode).
pub const COUNTERS: &str = "counters.json";

/// Each vehicle's state at the newest write of a live run (`counters.json`): what the
/// map shows beside the UAVs. Not a time series: it is "now".
#[derive(Clone, Debug, Default, PartialEq, serde::Deserialize)]
pub struct FleetNow {
    #[serde(default)]
    pub lost_now: Vec<bool>,
    /// Heard, but not armed in a mode that follows its commands (`live::modes`).
    #[serde(default)]
    pub waiting_now: Vec<bool>,
    #[serde(default)]
    pub mode_now: Vec<Option<String>>,
}

impl FleetNow {
    /// `"lost"`, `"waiting"` or `"flying"` for vehicle `i` (0-based), with its mode.
    pub fn status(&self, i: usize) -> (Option<&'static str>, Option<&str>) {
        let mode = self.mode_now.get(i).and_then(|m| m.as_deref());
        let st = if self.lost_now.get(i).copied().unwrap_or(false) {
            Some("lost")
        } else if self.waiting_now.get(i).copied().unwrap_or(false) {
            Some("waiting")
        } else if i < self.lost_now.len() {
            Some("flying")
        } else {
            None
        };
        (st, mode)
    }
}

/// A run directory read whole.
#[derive(Clone, Debug, Default)]
pub struct RunData {
    /// The canonical run directory.
    pub dir: PathBuf,
    /// In name order.
    pub strategies: Vec<StrategyData>,
}

/// One strategy's records.
#[derive(Clone, Debug, Default)]
pub struct StrategyData {
    pub name: String,
    pub fields: FieldsDoc,
    /// Bytes of `frames.jsonl` read into `fields.frames`.
    pub frames_offset: u64,
    pub series: Series,
    pub plans: Vec<PlanRow>,
    /// A live run's fleet now (`counters.json`); `None` for `run` and `compare`.
    pub fleet_now: Option<FleetNow>,
}

/// `timeseries.csv`, by column.
#[derive(Clone, Debug, Default)]
pub struct Series {
    pub t: Vec<f64>,
    /// `θ̂_i(t)` per source, g s⁻¹.
    pub theta_hat: Vec<Vec<f64>>,
    /// `‖θ − θ̂‖₂`, `‖c − ĉ‖₂`, `‖χ₃‖₂` where the truth is known (else `None`).
    pub theta_error_norm: Vec<Option<f64>>,
    pub c_error_norm: Vec<Option<f64>>,
    pub chi3_norm: Vec<Option<f64>>,
    /// `q_i(t)` per UAV, m.
    pub positions: Vec<Vec<[f64; 2]>>,
    pub planner_status: Vec<String>,
    /// Wall time of the latest cost map and plan, s.
    pub plan_seconds: Vec<Option<f64>>,
}

/// What changes when a writer replaces a file: `(path, modified, length)`.
pub type Fingerprint = Vec<(PathBuf, Option<SystemTime>, u64)>;

/// `path` canonicalised, if it lies inside `root` (itself canonical).
pub fn inside(root: &Path, path: &Path) -> Result<PathBuf, String> {
    let c = path
        .canonicalize()
        .map_err(|e| format!("{}: {e}", path.display()))?;
    if c.starts_with(root) {
        Ok(c)
    } else {
        Err(format!(
            "{} leads outside the run directory {} (to {}); not served",
            path.display(),
            root.display(),
            c.display()
        ))
    }
}

/// The canonical run directory, or why it is not one.
pub fn canonical_dir(dir: &Path) -> Result<PathBuf, String> {
    let c = dir
        .canonicalize()
        .map_err(|e| format!("run directory {}: {e}", dir.display()))?;
    if !c.is_dir() {
        return Err(format!("{} is not a directory", dir.display()));
    }
    Ok(c)
}

/// The strategy folders of `root` (canonical): `root` itself when it holds
/// `timeseries.csv`, else its sub-folders that do, in name order.
pub fn strategy_dirs(root: &Path) -> Result<Vec<(String, PathBuf)>, String> {
    if root.join(TIMESERIES).exists() {
        let name = root
            .file_name()
            .map_or("run".into(), |n| n.to_string_lossy().into_owned());
        return Ok(vec![(name, root.to_path_buf())]);
    }
    let rd = std::fs::read_dir(root).map_err(|e| format!("{}: {e}", root.display()))?;
    let mut out = Vec::new();
    for e in rd.flatten() {
        let p = e.path();
        if !p.join(TIMESERIES).exists() {
            continue;
        }
        let c = inside(root, &p)?;
        let name = e.file_name().to_string_lossy().into_owned();
        out.push((name, c));
    }
    out.sort();
    Ok(out)
}

/// Modification time and length of every file the server reads, to notice writers.
pub fn fingerprint(root: &Path) -> Fingerprint {
    let mut out = Fingerprint::new();
    let dirs = strategy_dirs(root).unwrap_or_default();
    for (_, d) in &dirs {
        for f in [TIMESERIES, FIELDS, FRAMES, PLANS, COUNTERS] {
            let p = d.join(f);
            if let Ok(m) = std::fs::metadata(&p) {
                out.push((p, m.modified().ok(), m.len()));
            }
        }
    }
    out
}

/// Read every strategy of `root` (canonical).
pub fn load(root: &Path) -> Result<RunData, String> {
    load_since(root, None)
}

/// Read every strategy of `root` (canonical), each strategy's frames from where `prev`
/// (the data read before) left off: a live run's reload reads the new frames only.
pub fn load_since(root: &Path, prev: Option<&RunData>) -> Result<RunData, String> {
    let mut strategies = Vec::new();
    for (name, dir) in strategy_dirs(root)? {
        let before = prev.and_then(|p| p.strategies.iter().find(|s| s.name == name));
        strategies.push(load_strategy(root, name, &dir, before)?);
    }
    Ok(RunData {
        dir: root.to_path_buf(),
        strategies,
    })
}

fn load_strategy(
    root: &Path,
    name: String,
    dir: &Path,
    prev: Option<&StrategyData>,
) -> Result<StrategyData, String> {
    let ts = inside(root, &dir.join(TIMESERIES))?;
    let fp = dir.join(FIELDS);
    if !fp.exists() {
        return Err(format!(
            "{}: no {FIELDS} (written by `run` and `compare` since `serve` exists; re-run to get the map)",
            dir.display()
        ));
    }
    let fp = inside(root, &fp)?;
    let text = std::fs::read_to_string(&fp).map_err(|e| format!("{}: {e}", fp.display()))?;
    let mut fields: FieldsDoc =
        serde_json::from_str(&text).map_err(|e| format!("{}: {e}", fp.display()))?;
    // The frames: only what was appended since the last read (`rundir::fields`).
    let mut frames_offset = 0;
    if fields.format != "spillsense-fields/1" {
        if let Some(p) = prev {
            fields.frames = p.fields.frames.clone();
            frames_offset = p.frames_offset;
        }
        let ff = dir.join(FRAMES);
        if ff.exists() {
            let ff = inside(root, &ff)?;
            read_new_frames(&ff, &mut frames_offset, &mut fields.frames)
                .map_err(|e| e.to_string())?;
        } else {
            (fields.frames, frames_offset) = (Vec::new(), 0);
        }
    }
    let n_cells = fields.grid.nx * fields.grid.ny;
    for f in &fields.frames {
        let bad = [Some(&f.estimate), Some(&f.std_error)]
            .into_iter()
            .chain([f.concentration.as_ref(), f.chi3.as_ref()])
            .flatten()
            .any(|v| v.len() != n_cells);
        if bad {
            return Err(format!(
                "{}: the frame at t = {} s does not have {n_cells} values per field ({} × {} grid)",
                fp.display(),
                f.t,
                fields.grid.nx,
                fields.grid.ny
            ));
        }
    }
    let st = &fields.steps;
    if st.theta_std.len() != st.t.len() || st.sources.len() != st.t.len() {
        return Err(format!(
            "{}: `steps` has {} times, {} theta_std and {} sources rows",
            fp.display(),
            st.t.len(),
            st.theta_std.len(),
            st.sources.len()
        ));
    }
    let series = read_series(&ts)?;
    let pp = dir.join(PLANS);
    let plans = if pp.exists() {
        read_plan_rows(&inside(root, &pp)?)?
    } else {
        Vec::new()
    };
    let cp = dir.join(COUNTERS);
    let fleet_now = if cp.exists() {
        let cp = inside(root, &cp)?;
        let text = std::fs::read_to_string(&cp).map_err(|e| format!("{}: {e}", cp.display()))?;
        Some(serde_json::from_str(&text).map_err(|e| format!("{}: {e}", cp.display()))?)
    } else {
        None
    };
    Ok(StrategyData {
        name,
        fields,
        frames_offset,
        series,
        plans,
        fleet_now,
    })
}

fn read_series(path: &Path) -> Result<Series, String> {
    let table = read_table(path, true).map_err(|e| e.to_string())?;
    let col = |n: &str| table.headers.iter().position(|h| h == n);
    let indexed = |prefix: &str| -> Vec<usize> {
        (1..).map_while(|i| col(&format!("{prefix}{i}"))).collect()
    };
    let ct = col("t").ok_or_else(|| format!("{}: no column `t`", path.display()))?;
    let th = indexed("theta_hat_");
    let xs = indexed("x_");
    let ys = indexed("y_");
    let mut s = Series {
        theta_hat: vec![Vec::new(); th.len()],
        positions: vec![Vec::new(); xs.len().min(ys.len())],
        ..Series::default()
    };
    let (ce, cc, cx) = (
        col("theta_error_norm"),
        col("c_error_norm"),
        col("chi3_norm"),
    );
    let (cs, cp) = (col("planner_status"), col("plan_seconds"));
    for (line, rec) in &table.rows {
        let opt = |c: Option<usize>| -> Option<f64> {
            c.and_then(|c| rec.get(c))
                .and_then(|v| v.parse::<f64>().ok())
                .filter(|v| v.is_finite())
        };
        let num = |c: usize| -> Result<f64, String> {
            opt(Some(c)).ok_or_else(|| {
                table
                    .error(*line, Some(c), "not a finite number".to_string())
                    .to_string()
            })
        };
        let t = num(ct)?;
        if s.t.last().is_some_and(|&prev| t <= prev) {
            return Err(table
                .error(*line, Some(ct), format!("t = {t} does not increase"))
                .to_string());
        }
        s.t.push(t);
        for (k, &c) in th.iter().enumerate() {
            s.theta_hat[k].push(num(c)?);
        }
        for (k, p) in s.positions.iter_mut().enumerate() {
            // `live` leaves a UAV's cells empty while its position is unknown (before
            // its first fix); it is drawn where it is first or last known.
            let blank = |c: usize| rec.get(c).is_some_and(|v| v.trim().is_empty());
            if blank(xs[k]) && blank(ys[k]) {
                p.push([f64::NAN; 2]);
            } else {
                p.push([num(xs[k])?, num(ys[k])?]);
            }
        }
        s.theta_error_norm.push(opt(ce));
        s.c_error_norm.push(opt(cc));
        s.chi3_norm.push(opt(cx));
        s.planner_status
            .push(cs.and_then(|c| rec.get(c)).unwrap_or("").to_string());
        s.plan_seconds.push(opt(cp));
    }
    for p in &mut s.positions {
        fill_unknown(p);
    }
    Ok(s)
}

/// Unknown positions (NaN) take the last known one, or the first known before it;
/// a UAV never heard from stays NaN (`null` in the JSON; the page draws no marker).
fn fill_unknown(p: &mut [[f64; 2]]) {
    let mut last = p.iter().find(|q| q[0].is_finite()).copied();
    for q in p.iter_mut() {
        if q[0].is_finite() {
            last = Some(*q);
        } else if let Some(l) = last {
            *q = l;
        }
    }
}

fn read_plan_rows(path: &Path) -> Result<Vec<PlanRow>, String> {
    crate::rundir::read_plan_rows(path).map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_symlink_out_of_the_run_directory_is_refused() {
        let outside = tempfile::tempdir().unwrap();
        let run = tempfile::tempdir().unwrap();
        std::fs::write(outside.path().join(TIMESERIES), "t\n0\n").unwrap();
        let root = canonical_dir(run.path()).unwrap();
        #[cfg(unix)]
        {
            std::os::unix::fs::symlink(outside.path(), root.join("adaptive")).unwrap();
            let e = strategy_dirs(&root).unwrap_err();
            assert!(e.contains("outside the run directory"), "{e}");
        }
        let e = inside(&root, &root.join("..")).unwrap_err();
        assert!(e.contains("outside the run directory"), "{e}");
    }

    #[test]
    fn series_must_increase_and_be_numbers() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join(TIMESERIES);
        std::fs::write(&p, "t,theta_hat_1,x_1,y_1\n0,1,2,3\n1,2,3,4\n").unwrap();
        let s = read_series(&p).unwrap();
        assert_eq!(s.t, [0.0, 1.0]);
        assert_eq!(s.theta_hat, [[1.0, 2.0]]);
        assert_eq!(s.positions, [[[2.0, 3.0], [3.0, 4.0]]]);
        assert_eq!(s.theta_error_norm, [None, None]);
        std::fs::write(&p, "t,x_1,y_1\n0,2,3\n0,3,4\n").unwrap();
        let e = read_series(&p).unwrap_err();
        assert!(e.contains("does not increase"), "{e}");
        std::fs::write(&p, "t,x_1,y_1\n0,2,abc\n").unwrap();
        let e = read_series(&p).unwrap_err();
        assert!(e.contains("line 2, column `y_1`"), "{e}");
    }

    #[test]
    fn the_fleet_now_reads_lost_and_waiting_vehicles() {
        let f: FleetNow = serde_json::from_str(
            r#"{"counters": {}, "lost_now": [false, true, false], "waiting_now": [true, false, false],
                "mode_now": ["STABILIZE", null, "AUTO"], "finished": false}"#,
        )
        .unwrap();
        assert_eq!(f.status(0), (Some("waiting"), Some("STABILIZE")));
        assert_eq!(f.status(1), (Some("lost"), None));
        assert_eq!(f.status(2), (Some("flying"), Some("AUTO")));
        assert_eq!(f.status(3), (None, None));
    }

    #[test]
    fn live_plans_group_by_time_and_live_positions_may_be_blank() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join(PLANS);
        std::fs::write(
            &p,
            "t,uav,status,source,areas\n0,1,optimal,new,1:1 2:1\n0,2,optimal,new,5:5\n5,2,optimal,kept,4:5\n",
        )
        .unwrap();
        let rows = read_plan_rows(&p).unwrap();
        assert_eq!(rows.len(), 2);
        assert_eq!(rows[0].areas, vec![vec![(1, 1), (2, 1)], vec![(5, 5)]]);
        assert_eq!(rows[1].t, 5.0);
        assert_eq!(rows[1].areas, vec![vec![], vec![(4, 5)]]);
        std::fs::write(&p, "t,uav,status,source,areas\n0,0,optimal,new,1:1\n").unwrap();
        let e = read_plan_rows(&p).unwrap_err();
        assert!(e.contains("column `uav`"), "{e}");

        let ts = d.path().join(TIMESERIES);
        std::fs::write(
            &ts,
            "t,theta_hat_1,x_1,y_1,lost_1\n0,0,,,0\n1,0,5,6,0\n2,0,,,1\n",
        )
        .unwrap();
        let s = read_series(&ts).unwrap();
        assert_eq!(s.positions, [[[5.0, 6.0], [5.0, 6.0], [5.0, 6.0]]]);
    }
}
