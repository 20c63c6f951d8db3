//! File inputs of a scenario (a gridded current from CSV or CF-NetCDF, AIS tracks),
//! read once while validating and kept in [`LoadedInputs`] with the settings they were
//! read for; [`Scenario::process_model`] reuses them while those settings are
//! unchanged and reads the files again otherwise.
use std::path::{Path, PathBuf};
use std::sync::Arc;

use super::super::gridded_csv::read_gridded_csv;
use super::super::{CurrentSpec, FieldError, Scenario, ScenarioError, TrackSpec};
use crate::geo::{Epoch, GeoSpec, LocalFrame};
use crate::process::{
    FixedSource, FlowField, GriddedFlow, PaperFlow, PaperTrack, ProcessModel, SourceTrack,
    UniformFlow, WaypointTrack,
};

/// What a file input was read for: its spec, the folder it was resolved against, the
/// georeferencing and the grid. A cached input is reused only while all are unchanged.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct InputKey<S> {
    spec: S,
    base_dir: PathBuf,
    geo: Option<GeoSpec>,
    grid: (usize, usize, f64),
}

/// Forcing and tracks read from files (see the module docs).
#[derive(Clone, Debug, Default)]
pub(crate) struct LoadedInputs {
    pub(super) flow: Option<(InputKey<CurrentSpec>, Arc<GriddedFlow>)>,
    pub(super) tracks: Vec<Option<(InputKey<TrackSpec>, Arc<WaypointTrack>)>>,
}

impl Scenario {
    /// The true process model of this scenario. File inputs come from the cache filled
    /// at load time; after an edit that invalidates it they are read again.
    ///
    /// # Panics
    /// When a file input can no longer be read: the scenario was edited after
    /// validation into an invalid one. [`Self::try_process_model`] reports that instead.
    #[track_caller]
    pub fn process_model(&self) -> ProcessModel {
        self.try_process_model().unwrap_or_else(|e| {
            panic!("the scenario changed since it was validated and is no longer valid: {e}")
        })
    }

    /// [`Self::process_model`], with a failure to read a file input as an error.
    pub fn try_process_model(&self) -> Result<ProcessModel, ScenarioError> {
        let fail = |e: FieldError| ScenarioError::Invalid {
            file: "scenario".into(),
            key: e.path,
            reason: e.reason,
            cause: e.cause,
        };
        let flow: Arc<dyn FlowField> = match &self.process.current {
            CurrentSpec::Paper => Arc::new(PaperFlow),
            CurrentSpec::Uniform { u, v } => Arc::new(UniformFlow { u: *u, v: *v }),
            CurrentSpec::GriddedCsv { .. } | CurrentSpec::Netcdf { .. } => {
                match self.cached_flow() {
                    Some(f) => f,
                    None => Arc::new(self.read_flow().map_err(fail)?),
                }
            }
        };
        let sources = (0..self.sources.len())
            .map(|i| self.track(i).map_err(fail))
            .collect::<Result<_, _>>()?;
        Ok(ProcessModel {
            grid: self.grid(),
            diffusion: self.process.diffusion,
            flow,
            sources,
            boundary: self.process.boundary,
            scaling: self.process.source_scaling,
            advection: self.process.advection,
        })
    }

    /// The frame and epoch of `[geo]`, or why they are missing (`what` names the user).
    fn frame_and_epoch(&self, what: &str) -> Result<(LocalFrame, Epoch), String> {
        let need = || {
            format!("{what} needs a [geo] section with `origin` and `start_time` (the UTC time of t = 0)")
        };
        let g = self.geo.as_ref().ok_or_else(need)?;
        let epoch = g.epoch().ok_or_else(need)?.map_err(|e| e.to_string())?;
        Ok((g.frame(), epoch))
    }

    fn key<S: Clone>(&self, spec: &S) -> InputKey<S> {
        InputKey {
            spec: spec.clone(),
            base_dir: self.base_dir.clone(),
            geo: self.geo.clone(),
            grid: (self.grid.nx, self.grid.ny, self.grid.h),
        }
    }

    pub(super) fn flow_key(&self) -> InputKey<CurrentSpec> {
        self.key(&self.process.current)
    }

    pub(super) fn track_key(&self, i: usize) -> InputKey<TrackSpec> {
        self.key(&self.sources[i].track)
    }

    /// The cached gridded current, if it was read for the current settings and covers
    /// the run.
    pub(super) fn cached_flow(&self) -> Option<Arc<dyn FlowField>> {
        let (key, flow) = self.inputs.flow.as_ref()?;
        let covers = match key.spec {
            // The NetCDF reader cuts the file to the window it was asked for.
            CurrentSpec::Netcdf { .. } => {
                let tol = 1e-9 * (1.0 + flow.t.step.abs());
                flow.t.start <= self.process.t_start + tol
                    && flow.t.end() >= self.process.t_end - tol
            }
            _ => true,
        };
        (*key == self.flow_key() && covers).then(|| flow.clone() as Arc<dyn FlowField>)
    }

    pub(super) fn cached_track(&self, i: usize) -> Option<Arc<dyn SourceTrack>> {
        let (key, t) = self.inputs.tracks.get(i)?.as_ref()?;
        (*key == self.track_key(i)).then(|| t.clone() as Arc<dyn SourceTrack>)
    }

    /// Source `i`'s track; an AIS track from the cache or its file.
    pub(super) fn track(&self, i: usize) -> Result<Arc<dyn SourceTrack>, FieldError> {
        Ok(match &self.sources[i].track {
            TrackSpec::Ais { .. } => match self.cached_track(i) {
                Some(t) => t,
                None => Arc::new(self.read_ais(i)?),
            },
            t => build_track(t),
        })
    }

    /// Read the file of a gridded `process.current`; the error names the key.
    pub(super) fn read_flow(&self) -> Result<GriddedFlow, FieldError> {
        match &self.process.current {
            CurrentSpec::GriddedCsv { file } => read_gridded_csv(&self.base_dir.join(file))
                .map_err(|e| FieldError::new("process.current.file", e)),
            CurrentSpec::Netcdf {
                file,
                wind_file,
                windage,
            } => {
                let (frame, epoch) = self
                    .frame_and_epoch("a NetCDF current")
                    .map_err(|e| FieldError::new("process.current", e))?;
                self.read_netcdf(file, wind_file.as_deref(), *windage, &frame, epoch)
            }
            _ => Err(FieldError::new(
                "process.current",
                "is not read from a file",
            )),
        }
    }

    #[cfg(feature = "netcdf")]
    fn read_netcdf(
        &self,
        file: &Path,
        wind_file: Option<&Path>,
        windage: Option<f64>,
        frame: &LocalFrame,
        epoch: Epoch,
    ) -> Result<GriddedFlow, FieldError> {
        use crate::io::netcdf_reader::{read_forcing, ForcingRequest, WindInput, DEFAULT_WINDAGE};
        use crate::io::FillPolicy;
        let req = ForcingRequest {
            frame,
            epoch,
            grid: self.grid(),
            spacing: None,
            window: [self.process.t_start, self.process.t_end],
            fill: FillPolicy::Error,
        };
        let path = self.base_dir.join(file);
        let wind_path = wind_file.map(|w| self.base_dir.join(w));
        let wind = wind_path.as_deref().map(|path| WindInput {
            path,
            windage: windage.unwrap_or(DEFAULT_WINDAGE),
        });
        read_forcing(&path, wind, &req)
            .map(|f| f.flow)
            .map_err(|e| {
                let msg = e.to_string();
                // Name the key of the file the reader complains about.
                let key = match &wind_path {
                    Some(w)
                        if msg.starts_with(&w.display().to_string())
                            || msg.contains(&format!("open {}", w.display())) =>
                    {
                        "process.current.wind_file"
                    }
                    _ => "process.current.file",
                };
                FieldError::caused_by(key, e)
            })
    }

    #[cfg(not(feature = "netcdf"))]
    fn read_netcdf(
        &self,
        _file: &Path,
        _wind_file: Option<&Path>,
        _windage: Option<f64>,
        _frame: &LocalFrame,
        _epoch: Epoch,
    ) -> Result<GriddedFlow, FieldError> {
        Err(FieldError::new(
            "process.current",
            "kind = \"netcdf\": this spillsense was built without NetCDF support (rebuild with the `netcdf` feature)",
        ))
    }

    /// Read source `i`'s AIS track; the error names the key.
    pub(super) fn read_ais(&self, i: usize) -> Result<WaypointTrack, FieldError> {
        use crate::io::ais::{read_ais_track, AisError, AisQuery, NumericTime};
        let key = format!("sources[{i}].track");
        let TrackSpec::Ais { file, mmsi } = &self.sources[i].track else {
            return Err(FieldError::new(key, "is not an AIS track"));
        };
        let (frame, epoch) = self
            .frame_and_epoch("an AIS track")
            .map_err(|e| FieldError::new(key.clone(), e))?;
        let q = AisQuery {
            mmsi: *mmsi,
            frame: &frame,
            epoch,
            numeric_time: NumericTime::UnixSeconds,
        };
        read_ais_track(&self.base_dir.join(file), &q)
            .map(|t| t.track)
            .map_err(|e| {
                let k = match e {
                    AisError::NoRows { .. } => "mmsi",
                    _ => "file",
                };
                FieldError::caused_by(format!("{key}.{k}"), e)
            })
    }

    /// A copy whose file references are absolute (resolved against [`Self::base_dir`]),
    /// so that its TOML can be loaded from any folder (a run's `scenario.toml`).
    pub fn with_absolute_paths(&self) -> Scenario {
        let mut s = self.clone();
        if s.base_dir.as_os_str().is_empty() {
            return s;
        }
        let abs = |p: &mut PathBuf| {
            if p.is_relative() {
                let j = self.base_dir.join(&*p);
                *p = std::path::absolute(&j).unwrap_or(j);
            }
        };
        match &mut s.process.current {
            CurrentSpec::GriddedCsv { file } => abs(file),
            CurrentSpec::Netcdf {
                file, wind_file, ..
            } => {
                abs(file);
                if let Some(w) = wind_file {
                    abs(w);
                }
            }
            _ => {}
        }
        for src in &mut s.sources {
            if let TrackSpec::Ais { file, .. } = &mut src.track {
                abs(file);
            }
        }
        s
    }

    /// True leak rates `θ` (g s⁻¹).
    pub fn theta(&self) -> Vec<f64> {
        self.sources.iter().map(|s| s.leak_rate).collect()
    }
}

fn build_track(t: &TrackSpec) -> Arc<dyn SourceTrack> {
    match t {
        TrackSpec::Paper { scale } => Arc::new(PaperTrack { scale: *scale }),
        TrackSpec::Fixed { position, .. } => Arc::new(FixedSource {
            position: *position,
        }),
        TrackSpec::Waypoints { times, points, .. } => Arc::new(WaypointTrack {
            times: times.clone(),
            points: points.clone(),
        }),
        // Read from its file by `Scenario::track`.
        TrackSpec::Ais { .. } => unreachable!("AIS tracks are read by Scenario::track"),
    }
}
