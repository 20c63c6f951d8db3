//! The run directory of `live` (and `replay`), in `run`'s layout under `DIR/live/`:
//! `timeseries.csv` (`t`, `θ̂_i`, per UAV position and whether it is lost),
//! `plans.csv` (every plan), `uploads.csv` (every upload and its outcome),
//! `estimate.csv` (`ĉ` every `strategies.record_dt`), `estimate.nc` and `tracks.nc`
//! (CF-1.8: `ĉ` and its standard error `sqrt(diag P₃)` every `D_t`, with
//! `geo.start_time`), per UAV `uav<i>.last.plan` (the last delivered mission, QGC;
//! `export-mission` writes the executed sequence as `uav<i>.plan`, as for `run`) and
//! `counters.json` (refused input by kind, uploads, lost/rejoined), `fields.json` and `frames.jsonl` (the map's fields, [`crate::rundir`],
//! without truth); `DIR/scenario.toml`.
//!
//! A write costs what changed, not the run, so that a 10⁴-node area can be flown:
//! - the small files (time series, plans, uploads, counters, `fields.json` without its
//!   frames) are replaced atomically (temporary name, then rename), so a reader such as
//!   `spillsense serve` never sees half a file;
//! - `estimate.csv` (a row of `n` values every record step, about 120 kB a row on 10⁴
//!   nodes) and `frames.jsonl` (`ĉ` and its standard error every `D_t`, about 400 kB a
//!   frame on 10⁴ nodes) are written whole once and then only appended to, whole rows
//!   and frames at a time (a reader leaves a last line without its newline);
//! - `estimate.nc` and `tracks.nc`, whose every write would hold every frame, are
//!   written when the run ends (`run` writes them at the end too); during the flight
//!   `estimate.csv` and the map carry the same estimate.
//!
//! Nothing depends on the wall clock except through logged event times, so `replay`
//! writes the same bytes.
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use super::mission::UploadOutcome;
use super::registry::UploadKind;
use super::session::Session;
use crate::io::mission::{write_qgc_plan, UavMission};
use crate::report::write_atomic;
use crate::rundir::{EstimateRecorder, FieldLog, FieldsWriter};
use crate::scenario::Scenario;
use crate::simulation::{Observe, PlanEvent, RunInfo, StepRecord};

/// The outputs in memory. They record through [`Observe`], as `run`'s do: the session
/// hands them a [`StepRecord`] (without truth) every `strategies.record_dt` and a
/// [`PlanEvent`] every replan.
pub struct Outputs {
    pub timeseries: String,
    pub plans: String,
    pub uploads: String,
    pub estimate_csv: String,
    pub estimates: EstimateRecorder,
    /// `fields.json` for `spillsense serve`: `ĉ` and `sqrt(diag P₃)` every `D_t`, θ̂'s
    /// standard deviation and the sources' positions every record step; no truth.
    pub fields: FieldLog,
    /// What is on disk already (module docs).
    pub written: Written,
}

/// What [`Session::write_outputs`] has written so far.
#[derive(Clone, Debug, Default)]
pub struct Written {
    /// `estimate.csv` exists with its header; `estimate_csv` holds only newer rows.
    pub estimate_csv: bool,
    /// `fields.json` and the frames in `frames.jsonl`.
    pub fields: FieldsWriter,
    /// The largest single write while the mission flies, bytes, and its file's name.
    pub largest: (usize, String),
    /// The largest of the files written once at the end (`estimate.nc`, `tracks.nc`,
    /// which hold the whole run).
    pub largest_at_end: (usize, String),
}

impl Written {
    fn note(&mut self, bytes: usize, path: &Path) {
        if bytes > self.largest.0 {
            let name = path.file_name().map(|n| n.to_string_lossy().into_owned());
            self.largest = (bytes, name.unwrap_or_default());
        }
    }
}

impl Outputs {
    pub fn new(s: &Scenario, n_uavs: usize) -> Self {
        let mut ts = String::from("t");
        for i in 0..s.sources.len() {
            let _ = write!(ts, ",theta_hat_{}", i + 1);
        }
        for i in 0..n_uavs {
            let _ = write!(ts, ",x_{0},y_{0},lost_{0}", i + 1);
        }
        ts.push_str(",readings\n");
        let mut est = String::from("t");
        for i in 0..s.grid().n_states() {
            let _ = write!(est, ",c_hat_{i}");
        }
        est.push('\n');
        let mut fields = FieldLog::for_scenario(s);
        fields.doc.theta = None; // unknown in a live run
        let mut out = Self {
            timeseries: ts,
            plans: crate::rundir::plans_header(),
            uploads: "plan,uav,kind,outcome,wall_ms\n".into(),
            estimate_csv: est,
            written: Written::default(),
            estimates: EstimateRecorder::new(s.costmap.dt_plan),
            fields,
        };
        out.observe_init(&RunInfo {
            strategy: "live".into(),
            n_uavs,
            n_theta: s.sources.len(),
            t_end: s.process.t_end,
            scenario_toml: String::new(),
        });
        out
    }

    pub fn upload_row(
        &mut self,
        k: usize,
        uav: usize,
        kind: UploadKind,
        o: &UploadOutcome,
        wall_ms: u64,
    ) {
        let kind = serde_json::to_value(kind)
            .ok()
            .and_then(|v| v.as_str().map(String::from))
            .unwrap_or_default();
        let o = match o {
            UploadOutcome::Accepted => "accepted".to_string(),
            UploadOutcome::Rejected { result } => format!("rejected {result}"),
            UploadOutcome::TimedOut {
                retries,
                items_sent,
            } => {
                format!("timed out after {retries} retries, {items_sent} items sent")
            }
        };
        let _ = writeln!(self.uploads, "{k},{},{kind},{o},{wall_ms}", uav + 1);
    }
}

impl Observe for Outputs {
    fn observe_init(&mut self, info: &RunInfo) {
        self.estimates.observe_init(info);
        self.fields.init(info);
    }

    /// A row of `timeseries.csv` and of `estimate.csv`; `ĉ` and its standard error
    /// every `D_t` for `estimate.nc` and the map.
    fn observe_step(&mut self, r: &StepRecord<'_>) {
        let mut row = format!("{}", r.t);
        for th in r.theta_hat {
            let _ = write!(row, ",{th:e}");
        }
        for (q, lost) in r.positions.iter().zip(r.lost) {
            match q {
                Some(q) => {
                    let _ = write!(row, ",{:.3},{:.3}", q[0], q[1]);
                }
                None => row.push_str(",,"),
            }
            let _ = write!(row, ",{}", u8::from(*lost));
        }
        let _ = writeln!(row, ",{}", r.readings.unwrap_or(0));
        self.timeseries.push_str(&row);
        let mut e = format!("{}", r.t);
        for c in r.estimate {
            let _ = write!(e, ",{c:e}");
        }
        e.push('\n');
        self.estimate_csv.push_str(&e);
        self.estimates.observe_step(r);
        self.fields.step(r);
    }

    /// One replan's rows of `plans.csv`, a row per UAV ([`crate::rundir::plan_lines`]).
    /// Live measures no wall times here (the session is a function of its events; the
    /// log's wall stamps and the latency summary say how long it took), so the time
    /// columns stay empty.
    fn observe_plan(&mut self, t: f64, ev: &PlanEvent) {
        let status = ev.status.as_ref().map_or("none", |s| s.name()).into();
        let row = crate::rundir::PlanRow::of_event(t, ev, status, false);
        self.plans
            .push_str(&crate::rundir::plan_lines(&row, self.fields.doc.n_uavs));
    }
}

impl Session {
    /// The largest single write while the mission flew: bytes and the file's name.
    pub fn largest_write(&self) -> (usize, &str) {
        (self.out.written.largest.0, &self.out.written.largest.1)
    }

    /// The largest file written once at the end (the CF-NetCDF outputs): bytes, name.
    pub fn largest_write_at_end(&self) -> (usize, &str) {
        let w = &self.out.written.largest_at_end;
        (w.0, &w.1)
    }

    /// The record at `t` ([`Observe::observe_step`] of the outputs).
    pub(super) fn record_row(&mut self, t: f64) {
        let t = (t * 1e9).round() / 1e9;
        let positions: Vec<Option<[f64; 2]>> =
            self.vehicles.iter().map(|v| v.position_at(t)).collect();
        let lost: Vec<bool> = self.vehicles.iter().map(|v| v.lost).collect();
        let readings = self
            .vehicles
            .iter()
            .filter(|v| v.last_reading.is_some())
            .count();
        let obs = self.asm.observer();
        let (mut chat, mut var) = (vec![0.0; obs.n()], vec![0.0; obs.n()]);
        obs.c_hat(&mut chat);
        obs.variance(&mut var);
        let bars = self.asm.theta_bars();
        let sources: Vec<[f64; 2]> = self
            .asm
            .model()
            .sources
            .iter()
            .map(|x| x.position(t))
            .collect();
        self.out.observe_step(&StepRecord {
            t,
            theta_hat: self.asm.theta_hat(),
            positions: &positions,
            references: &[],
            lost: &lost,
            readings: Some(readings),
            plan_status: None,
            plan_seconds: 0.0,
            limit_hit: false,
            estimate: &chat,
            variance: &var,
            theta_std: &bars.std,
            theta_variance_factor: &bars.lambda,
            theta_variance_dof: &bars.dof,
            theta_model_std: &bars.model_std,
            sources: &sources,
            truth: None,
        });
        // New rows: the driver writes them (at most every `write_every_s`), so a
        // map of the running mission moves between replans.
        self.dirty = true;
    }

    /// The last write of a run (or `replay`'s only one): the appended files catch up,
    /// the others are replaced, and the NetCDF files are written.
    pub fn write_final_outputs(&mut self, dir: &Path) -> Result<Vec<PathBuf>, String> {
        let mut files = self.write_outputs(dir)?;
        let sub = dir.join("live");
        if self.s.geo.as_ref().is_some_and(|g| g.start_time.is_some())
            && cfg!(feature = "netcdf")
            && !self.out.estimates.times.is_empty()
        {
            let f = crate::rundir::write_estimates_created(
                &sub,
                &self.s,
                &self.out.estimates,
                "spillsense live",
                Some(self.started_unix_s),
            )
            .map_err(|e| e.to_string())?;
            for p in &f {
                let bytes = std::fs::metadata(p).map_or(0, |m| m.len() as usize);
                let w = &mut self.out.written.largest_at_end;
                if bytes > w.0 {
                    let name = p.file_name().map(|n| n.to_string_lossy().into_owned());
                    *w = (bytes, name.unwrap_or_default());
                }
            }
            files.extend(f);
        }
        Ok(files)
    }

    /// Write the run directory `dir` (atomically, file by file; module docs).
    pub fn write_outputs(&mut self, dir: &Path) -> Result<Vec<PathBuf>, String> {
        let io = |p: &Path| {
            let p = p.to_path_buf();
            move |e: std::io::Error| format!("{}: {e}", p.display())
        };
        let sub = dir.join("live");
        std::fs::create_dir_all(&sub).map_err(io(&sub))?;
        let mut files = Vec::new();
        let p = dir.join("scenario.toml");
        let text = self.s.to_toml();
        write_atomic(&p, text.as_bytes()).map_err(io(&p))?;
        self.out.written.note(text.len(), &p);
        files.push(p);
        for (name, text) in [
            ("timeseries.csv", &self.out.timeseries),
            ("plans.csv", &self.out.plans),
            ("uploads.csv", &self.out.uploads),
        ] {
            let p = sub.join(name);
            write_atomic(&p, text.as_bytes()).map_err(io(&p))?;
            self.out.written.note(text.len(), &p);
            files.push(p);
        }
        let p = sub.join("estimate.csv");
        if !self.out.written.estimate_csv {
            write_atomic(&p, self.out.estimate_csv.as_bytes()).map_err(io(&p))?;
            self.out.written.estimate_csv = true;
        } else if !self.out.estimate_csv.is_empty() {
            use std::io::Write as _;
            // Whole rows in one write, appended to the rows already there.
            std::fs::OpenOptions::new()
                .append(true)
                .open(&p)
                .and_then(|mut f| f.write_all(self.out.estimate_csv.as_bytes()))
                .map_err(io(&p))?;
        }
        self.out.written.note(self.out.estimate_csv.len(), &p);
        self.out.estimate_csv.clear();
        files.push(p);
        let bytes = self
            .out
            .written
            .fields
            .write(&sub, &self.out.fields.doc)
            .map_err(|e| e.to_string())?;
        self.out
            .written
            .note(bytes, &sub.join(crate::rundir::FRAMES_FILE));
        files.push(sub.join(crate::rundir::FRAMES_FILE));
        files.push(sub.join(crate::rundir::FIELDS_FILE));
        files.push(self.write_counters(&sub)?);
        for (i, v) in self.vehicles.iter().enumerate() {
            if let Some(g) = v.good.as_ref().filter(|g| !g.waypoints.is_empty()) {
                let home = v.fixes.front().map_or(g.waypoints[0].1, |f| f.q);
                let p = sub.join(format!("uav{}.last.plan", i + 1));
                write_qgc_plan(
                    &p,
                    &UavMission {
                        home,
                        waypoints: &g.waypoints,
                    },
                    &self.frame,
                    &self.grid,
                    &self.s.mission.settings(),
                )
                .map_err(|e| e.to_string())?;
                files.push(p);
            }
        }
        Ok(files)
    }

    /// `counters.json`: the counters and each vehicle's state now.
    fn write_counters(&mut self, sub: &Path) -> Result<PathBuf, String> {
        let lost: Vec<bool> = self.vehicles.iter().map(|v| v.lost).collect();
        let delivered: Vec<Option<usize>> = self
            .vehicles
            .iter()
            .map(|v| v.good.as_ref().map(|g| g.k))
            .collect();
        let doc = serde_json::json!({
            "counters": self.counters,
            "lost_now": lost,
            // Heard but not armed in a mode that follows our commands (`modes.rs`).
            "waiting_now": self.vehicles.iter().map(|v| v.present() && !v.ready())
                .collect::<Vec<bool>>(),
            "mode_now": self.vehicles.iter().map(|v| v.readiness.as_ref().map(|r| r.mode.clone()))
                .collect::<Vec<Option<String>>>(),
            "last_delivered_plan": delivered,
            "observer_t": self.asm.t(),
            "observer_error": self.observer_error.as_ref().map(|e| e.to_string()),
            "finished": self.finished,
        });
        let p = sub.join("counters.json");
        let text = serde_json::to_string_pretty(&doc).map_err(|e| e.to_string())?;
        write_atomic(&p, text.as_bytes()).map_err(|e| format!("{}: {e}", p.display()))?;
        Ok(p)
    }
}
