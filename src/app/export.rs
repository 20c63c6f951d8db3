//! `spillsense export-mission RUN_DIR`: the missions of a finished `run`/`compare`
//! for ground-control software.
//!
//! Input: `RUN_DIR/<strategy>/timeseries.csv` (columns `t`, …, `x_i, y_i`, … in grid
//! metres; a blank pair is no position then) and `RUN_DIR/<strategy>/plans.csv` (a row
//! per replan and UAV with the areas of steps `1..N_H`, [`crate::rundir`]'s one layout
//! for `run` and `live`; older run directories' layouts are read too), and the
//! scenario (from `RUN_DIR/scenario.toml` in [`export_run_dir`]). A `live` run
//! directory exports from its `live/` folder. The grid frame is the scenario's
//! `[geo]`: WGS84 azimuthal-equidistant about `origin`, x east and y north rotated by
//! `rotation_deg` counter-clockwise ([`crate::geo::LocalFrame`]).
//!
//! Output per strategy folder:
//! - `uav<i>.plan` (QGroundControl JSON) and `uav<i>.waypoints` (`QGC WPL 110`) for
//!   UAV `i = 1, 2, …`: the *executed* waypoint sequence, i.e. at each replan time `t`
//!   the first planned area, whose centre `Q_mn = (D_xy m, D_xy n)` is commanded for
//!   `t + D_t`; home is the UAV's position at `t = 0`; altitude, speed and acceptance
//!   radius from `[mission]`. A strategy without plans (static, circular, lawnmower)
//!   exports its flown path sampled every `D_t` (repeated points dropped).
//! - `paths.geojson`: a FeatureCollection of `LineString`s per UAV: the executed
//!   sequence (`kind = planned`, `sequence = executed`), the flown path from the time
//!   series (`kind = flown`), and the full horizon of every plan (`kind = planned`,
//!   `sequence = horizon`, `planned_at = t`). Times (scenario s) are in `times`.
use std::path::{Path, PathBuf};

use serde_json::json;

use super::AppError;
use crate::io::mission::{
    paths_geojson, write_qgc_plan, write_qgc_wpl, MissionSettings, PathKind, UavMission, UavPath,
};
use crate::report::write_atomic;
pub use crate::rundir::{read_flown, read_plans, PlanAreas};
use crate::scenario::Scenario;

pub use crate::rundir::Timed;

const NEEDS_GEO: &str = "export-mission needs a [geo] section with an origin";

/// What a strategy folder holds, read back.
#[derive(Clone, Debug, Default)]
pub struct RunRecord {
    /// Flown path per UAV, from `timeseries.csv`.
    pub flown: Vec<Vec<Timed>>,
    /// Per replan: its time and the planned areas (1-based `(m, n)`) per UAV.
    pub plans: Vec<(f64, PlanAreas)>,
}

impl RunRecord {
    /// Read a strategy folder of a run.
    pub fn read(dir: &Path) -> Result<Self, AppError> {
        let flown = read_flown(&dir.join("timeseries.csv"))?;
        let pp = dir.join("plans.csv");
        let plans = if pp.exists() {
            read_plans(&pp)?
        } else {
            Vec::new()
        };
        // A plan may leave a UAV out (live: lost or waiting then); it may not name
        // more UAVs than the time series has.
        let mut plans = plans;
        for (_, p) in plans.iter_mut() {
            if !p.is_empty() && p.len() < flown.len() {
                p.resize(flown.len(), Vec::new());
            }
        }
        if let Some((t, p)) = plans
            .iter()
            .find(|(_, p)| !p.is_empty() && p.len() != flown.len())
        {
            return Err(AppError::Invalid(format!(
                "{}: the plan at t = {t} has {} UAVs, the time series {}",
                pp.display(),
                p.len(),
                flown.len()
            )));
        }
        Ok(Self { flown, plans })
    }

    /// Whether any replan produced areas.
    pub fn has_plans(&self) -> bool {
        self.plans
            .iter()
            .any(|(_, p)| p.iter().any(|a| !a.is_empty()))
    }

    /// The executed waypoints of UAV `i`: the first area of each plan at `t + D_t`,
    /// or, without plans, the flown path every `D_t`.
    pub fn executed(&self, i: usize, d_xy: f64, d_t: f64) -> Vec<Timed> {
        let centre = |a: (usize, usize)| [d_xy * a.0 as f64, d_xy * a.1 as f64];
        if self.has_plans() {
            return self
                .plans
                .iter()
                .filter_map(|(t, p)| p.get(i)?.first().map(|&a| (t + d_t, centre(a))))
                .collect();
        }
        let flown = &self.flown[i];
        let t_end = flown.last().map_or(0.0, |s| s.0);
        let mut out: Vec<Timed> = Vec::new();
        let mut k = 1usize;
        while k as f64 * d_t <= t_end + 1e-9 {
            let tk = k as f64 * d_t;
            // The row nearest to k D_t.
            let j = flown.partition_point(|s| s.0 < tk);
            let pick = match (j.checked_sub(1), flown.get(j)) {
                (Some(a), Some(b)) if (tk - flown[a].0) < (b.0 - tk) => flown[a],
                (_, Some(b)) => *b,
                (Some(a), None) => flown[a],
                (None, None) => break,
            };
            let moved = out.last().map_or(true, |l| {
                (l.1[0] - pick.1[0]).hypot(l.1[1] - pick.1[1]) > 1e-6
            });
            if moved {
                out.push((tk, pick.1));
            }
            k += 1;
        }
        if out.is_empty() {
            out.push(flown[0]);
        }
        out
    }

    /// The full horizon of every plan of UAV `i`: `(t_plan, [(t + k D_t, Q_k)])`.
    pub fn horizons(&self, i: usize, d_xy: f64, d_t: f64) -> Vec<(f64, Vec<Timed>)> {
        self.plans
            .iter()
            .filter_map(|(t, p)| {
                let a = p.get(i).filter(|a| !a.is_empty())?;
                Some((
                    *t,
                    a.iter()
                        .enumerate()
                        .map(|(k, &(m, n))| {
                            (t + d_t * (k + 1) as f64, [d_xy * m as f64, d_xy * n as f64])
                        })
                        .collect(),
                ))
            })
            .collect()
    }
}

/// Export one strategy folder `dir` (see the module docs); returns the files written.
pub(crate) fn export_strategy(
    dir: &Path,
    s: &Scenario,
    settings: &MissionSettings,
) -> Result<Vec<PathBuf>, AppError> {
    let geo = s
        .geo
        .as_ref()
        .ok_or_else(|| AppError::Invalid(NEEDS_GEO.into()))?;
    let frame = geo.frame();
    let epoch = geo.epoch().transpose()?;
    let grid = s.grid();
    let d_xy = s.costmap.gamma_xy as f64 * s.grid.h;
    let d_t = s.costmap.dt_plan;
    let rec = RunRecord::read(dir)?;
    let n = rec.flown.len();
    let executed: Vec<Vec<Timed>> = (0..n).map(|i| rec.executed(i, d_xy, d_t)).collect();
    let horizons: Vec<Vec<(f64, Vec<Timed>)>> =
        (0..n).map(|i| rec.horizons(i, d_xy, d_t)).collect();
    // Check every mission before writing any file.
    let missions: Vec<UavMission> = (0..n)
        .map(|i| UavMission {
            home: rec.flown[i][0].1,
            waypoints: &executed[i],
        })
        .collect();
    for m in &missions {
        crate::io::mission::qgc_wpl(m, &frame, settings).map_err(|source| AppError::Mission {
            dir: dir.to_path_buf(),
            source,
        })?;
    }
    let mut files = Vec::new();
    for (i, m) in missions.iter().enumerate() {
        let p = dir.join(format!("uav{}.plan", i + 1));
        write_qgc_plan(&p, m, &frame, &grid, settings).map_err(AppError::write)?;
        files.push(p);
        let p = dir.join(format!("uav{}.waypoints", i + 1));
        write_qgc_wpl(&p, m, &frame, settings).map_err(AppError::write)?;
        files.push(p);
    }
    // GeoJSON: executed, flown, then every horizon; extra properties per feature.
    let mut paths = Vec::new();
    let mut extra = Vec::new();
    for i in 0..n {
        paths.push(UavPath {
            uav: i + 1,
            kind: PathKind::Planned,
            points: &executed[i],
        });
        extra.push(json!({ "sequence": "executed" }));
        paths.push(UavPath {
            uav: i + 1,
            kind: PathKind::Flown,
            points: &rec.flown[i],
        });
        extra.push(json!({}));
    }
    for (i, hs) in horizons.iter().enumerate() {
        for (t, h) in hs {
            paths.push(UavPath {
                uav: i + 1,
                kind: PathKind::Planned,
                points: h,
            });
            extra.push(json!({ "sequence": "horizon", "planned_at": t }));
        }
    }
    let mut gj = paths_geojson(&paths, &frame, epoch.as_ref());
    if let Some(fs) = gj["features"].as_array_mut() {
        for (f, x) in fs.iter_mut().zip(&extra) {
            if let (Some(p), Some(x)) = (f["properties"].as_object_mut(), x.as_object()) {
                p.extend(x.clone());
            }
        }
    }
    gj["properties"]["strategy"] = json!(dir
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default());
    let p = dir.join("paths.geojson");
    let text = serde_json::to_string(&gj).map_err(AppError::write)?;
    write_atomic(&p, text.as_bytes()).map_err(AppError::io(&p))?;
    files.push(p);
    Ok(files)
}

/// Export the missions of every strategy folder of `run_dir` (those holding a
/// `timeseries.csv`), in name order. Nothing is written unless the scenario has
/// `[geo]`.
pub fn export_mission(
    run_dir: &Path,
    scenario: &Scenario,
    settings: &MissionSettings,
) -> Result<Vec<PathBuf>, AppError> {
    if scenario.geo.is_none() {
        return Err(AppError::Invalid(NEEDS_GEO.into()));
    }
    let mut dirs: Vec<PathBuf> = std::fs::read_dir(run_dir)
        .map_err(AppError::io(run_dir))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.join("timeseries.csv").is_file())
        .collect();
    dirs.sort();
    if dirs.is_empty() {
        return Err(AppError::Invalid(format!(
            "{}: no <strategy>/timeseries.csv: not the output folder of `run` or `compare`",
            run_dir.display()
        )));
    }
    // Read everything first, so a broken folder stops the export before any file.
    for d in &dirs {
        RunRecord::read(d)?;
    }
    let mut files = Vec::new();
    for d in &dirs {
        files.extend(export_strategy(d, scenario, settings)?);
    }
    Ok(files)
}

/// [`export_mission`] with the scenario `RUN_DIR/scenario.toml` the run wrote and its
/// `[mission]` settings: what `spillsense export-mission RUN_DIR` does.
pub fn export_run_dir(run_dir: &Path) -> Result<Vec<PathBuf>, AppError> {
    let s = Scenario::load(&run_dir.join("scenario.toml"))?;
    export_mission(run_dir, &s, &s.mission.settings())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn file(text: &str) -> (tempfile::TempDir, PathBuf) {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("f.csv");
        std::fs::write(&p, text).unwrap();
        (dir, p)
    }

    #[test]
    fn plans_with_quoted_notes_bom_and_crlf() {
        let (_d, p) = file(
            "\u{feff}t,status,cost_seconds,plan_seconds,plans,note\r\n\
             0,optimal,0.0010,0.0020,1:1 2:1 | 3:3 3:2,\"a, b\"\r\n\
             5,failed,0.0010,0.0020,,\"line one\r\nline \"\"two\"\"\"\r\n\
             10,optimal,0.0010,0.0020,2:2 | 4:4,'old' style\r\n\r\n",
        );
        let plans = read_plans(&p).unwrap();
        assert_eq!(plans.len(), 3);
        assert_eq!(
            plans[0],
            (0.0, vec![vec![(1, 1), (2, 1)], vec![(3, 3), (3, 2)]])
        );
        assert_eq!(plans[1], (5.0, vec![]));
        assert_eq!(plans[2].0, 10.0);
        let (_d, p) = file("t,status,cost_seconds,plan_seconds,plans,note\n0,x,0,0,1:1 2-1,\n");
        let e = read_plans(&p).unwrap_err().to_string();
        assert!(
            e.ends_with("line 2, column `plans`: `2-1` is not an area m:n"),
            "{e}"
        );
    }

    #[test]
    fn flown_errors_name_line_and_column() {
        let (_d, p) = file("t,x_1,y_1\r\n0,1,2\r\n1,3,4\r\n\r\n");
        assert_eq!(
            read_flown(&p).unwrap(),
            vec![vec![(0.0, [1.0, 2.0]), (1.0, [3.0, 4.0])]]
        );
        let (_d, p) = file("t,x_1,y_1\n0,1,2\n1,3,NaN\n");
        let e = read_flown(&p).unwrap_err().to_string();
        assert!(
            e.ends_with("line 3, column `y_1`: `NaN` is not a number"),
            "{e}"
        );
    }
}
