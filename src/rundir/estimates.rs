//! `estimate.nc` and `tracks.nc` of a run directory: the estimate `ĉ` and its
//! standard error `sqrt(diag P₃)` on the grid over time, and the UAV tracks, both
//! CF-1.8 NetCDF ([`crate::io::cf_writer`]), written by `run`, `compare` and `live`.
//!
//! Positions are grid metres in the scenario's `[geo]` frame: WGS84
//! azimuthal-equidistant about `origin`, x east and y north rotated by `rotation_deg`
//! counter-clockwise; the files carry lat/lon besides. Times are seconds since
//! `geo.start_time`.
use std::path::{Path, PathBuf};

use super::RunDirError;
use crate::scenario::Scenario;
use crate::simulation::{Observe, RunInfo, StepRecord};

/// Keeps `ĉ` and `diag P₃` every `every_s` seconds, and every UAV position at each
/// step record (`strategies.record_dt`).
#[derive(Clone, Debug, Default)]
pub struct EstimateRecorder {
    /// Interval of the stored estimates, s.
    pub every_s: f64,
    /// Times of the stored estimates, s.
    pub times: Vec<f64>,
    /// `ĉ` per stored time (natural ordering).
    pub estimate: Vec<Vec<f64>>,
    /// `diag P₃` per stored time.
    pub variance: Vec<Vec<f64>>,
    /// `(t, q_i)` per UAV.
    pub tracks: Vec<Vec<(f64, [f64; 2])>>,
    next: usize,
}

impl EstimateRecorder {
    pub fn new(every_s: f64) -> Self {
        assert!(every_s > 0.0, "the recording interval must be positive");
        Self {
            every_s,
            ..Default::default()
        }
    }
}

impl Observe for EstimateRecorder {
    fn observe_init(&mut self, info: &RunInfo) {
        self.tracks = vec![Vec::new(); info.n_uavs];
        self.next = 0;
    }

    fn observe_step(&mut self, r: &StepRecord<'_>) {
        if self.tracks.len() != r.positions.len() {
            self.tracks.resize(r.positions.len(), Vec::new());
        }
        // The loop's clock accumulates steps (20.000000000000004 s); keep whole ns.
        let t = (r.t * 1e9).round() / 1e9;
        for (tr, p) in self.tracks.iter_mut().zip(r.positions) {
            if let Some(p) = p {
                tr.push((t, *p));
            }
        }
        if r.t >= self.next as f64 * self.every_s - 1e-9 {
            self.times.push(t);
            self.estimate.push(r.estimate.to_vec());
            self.variance.push(r.variance.to_vec());
            while self.next as f64 * self.every_s <= r.t + 1e-9 {
                self.next += 1;
            }
        }
    }
}

/// Write `estimate.nc` and `tracks.nc` into `out_dir` from a recorder; `command` goes
/// into the files' `history`. Needs `[geo]` with `start_time` and the `netcdf` feature.
pub fn write_estimates(
    out_dir: &Path,
    s: &Scenario,
    rec: &EstimateRecorder,
    command: &str,
) -> Result<Vec<PathBuf>, RunDirError> {
    write_estimates_created(out_dir, s, rec, command, None)
}

/// [`write_estimates`] with a fixed creation time (Unix s) in `history`.
pub fn write_estimates_created(
    out_dir: &Path,
    s: &Scenario,
    rec: &EstimateRecorder,
    command: &str,
    created_unix_s: Option<u64>,
) -> Result<Vec<PathBuf>, RunDirError> {
    let geo = s.geo.as_ref().ok_or_else(|| {
        RunDirError::Invalid("the CF outputs need a [geo] section with an origin".into())
    })?;
    let epoch = geo.epoch().ok_or_else(|| {
        RunDirError::Invalid("the CF outputs need `geo.start_time` (the UTC time of t = 0)".into())
    })??;
    write_cf(
        out_dir,
        s,
        rec,
        command,
        &geo.frame(),
        &epoch,
        created_unix_s,
    )
}

#[cfg(feature = "netcdf")]
fn write_cf(
    out_dir: &Path,
    s: &Scenario,
    rec: &EstimateRecorder,
    command: &str,
    frame: &crate::geo::LocalFrame,
    epoch: &crate::geo::Epoch,
    created_unix_s: Option<u64>,
) -> Result<Vec<PathBuf>, RunDirError> {
    use crate::io::cf_writer::{
        write_estimate_netcdf, write_tracks_netcdf, CfMetadata, EstimateSeries, TrackSeries,
    };
    use crate::process::SourceScaling;
    std::fs::create_dir_all(out_dir).map_err(|source| RunDirError::Dir {
        path: out_dir.to_path_buf(),
        source,
    })?;
    let toml = s.to_toml();
    let source = format!("spillsense {}", env!("CARGO_PKG_VERSION"));
    let title = format!("{}: estimated concentration", s.name);
    let meta = CfMetadata {
        title: &title,
        command,
        source: &source,
        scenario_toml: &toml,
        created_unix_s,
    };
    let series = EstimateSeries {
        grid: s.grid(),
        times: &rec.times,
        estimate: &rec.estimate,
        variance: &rec.variance,
        units: match s.process.source_scaling {
            SourceScaling::Literal => "g",
            SourceScaling::PerArea => "g m-2",
        },
    };
    let pe = out_dir.join("estimate.nc");
    write_estimate_netcdf(&pe, &series, frame, epoch, &meta).map_err(RunDirError::Netcdf)?;
    let tracks: Vec<TrackSeries> = rec
        .tracks
        .iter()
        .enumerate()
        .map(|(i, t)| TrackSeries {
            uav: i + 1,
            samples: t,
        })
        .collect();
    let title = format!("{}: UAV tracks", s.name);
    let meta = CfMetadata {
        title: &title,
        ..meta
    };
    let pt = out_dir.join("tracks.nc");
    write_tracks_netcdf(&pt, &tracks, frame, epoch, &meta).map_err(RunDirError::Netcdf)?;
    Ok(vec![pe, pt])
}

#[cfg(not(feature = "netcdf"))]
fn write_cf(
    _out_dir: &Path,
    _s: &Scenario,
    _rec: &EstimateRecorder,
    _command: &str,
    _frame: &crate::geo::LocalFrame,
    _epoch: &crate::geo::Epoch,
    _created_unix_s: Option<u64>,
) -> Result<Vec<PathBuf>, RunDirError> {
    Err(RunDirError::Invalid(
        "estimate.nc and tracks.nc: this spillsense was built without NetCDF support (rebuild with the `netcdf` feature)".into(),
    ))
}
