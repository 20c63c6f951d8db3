//! Value checks of a parsed scenario, and the construction of the process model from it.
//!
//! File inputs (a gridded current from CSV or CF-NetCDF, AIS tracks) are read once,
//! while validating at load time, and kept in [`LoadedInputs`] with the settings they
//! were read for; [`Scenario::process_model`] reuses them while those settings are
//! unchanged and reads the files again otherwise.
use std::path::{Path, PathBuf};
use std::sync::Arc;

use super::gridded_csv::read_gridded_csv;
use super::{CurrentSpec, Scenario, ScenarioError, TrackSpec};
use crate::geo::{Epoch, GeoSpec, LocalFrame};
use crate::grid::Grid;
use crate::process::{
    cfl_dt_max_over, BoundaryCondition, FixedSource, FlowField, GriddedFlow, PaperFlow, PaperTrack,
    ProcessModel, SourceTrack, UniformFlow, WaypointTrack,
};

/// What a file input was read for: its spec, the folder it was resolved against, the
/// georeferencing and the grid. A cached input is reused only while all are unchanged.
#[derive(Clone, Debug, PartialEq)]
struct InputKey<S> {
    spec: S,
    base_dir: PathBuf,
    geo: Option<GeoSpec>,
    grid: (usize, usize, f64),
}

/// Forcing and tracks read from files (see the module docs).
#[derive(Clone, Debug, Default)]
pub(crate) struct LoadedInputs {
    flow: Option<(InputKey<CurrentSpec>, Arc<GriddedFlow>)>,
    tracks: Vec<Option<(InputKey<TrackSpec>, Arc<WaypointTrack>)>>,
}

/// Collects the first failed check as an `Invalid` error.
struct Check<'a> {
    file: &'a str,
}

impl Check<'_> {
    fn fail(&self, key: impl Into<String>, reason: impl Into<String>) -> ScenarioError {
        ScenarioError::Invalid {
            file: self.file.into(),
            key: key.into(),
            reason: reason.into(),
        }
    }

    fn finite(&self, key: &str, v: f64) -> Result<(), ScenarioError> {
        if v.is_finite() {
            Ok(())
        } else {
            Err(self.fail(key, format!("must be a finite number, got {v}")))
        }
    }

    fn positive(&self, key: &str, v: f64) -> Result<(), ScenarioError> {
        if v.is_finite() && v > 0.0 {
            Ok(())
        } else {
            Err(self.fail(key, format!("must be positive and finite, got {v}")))
        }
    }

    fn non_negative(&self, key: &str, v: f64) -> Result<(), ScenarioError> {
        if v.is_finite() && v >= 0.0 {
            Ok(())
        } else {
            Err(self.fail(key, format!("must be non-negative and finite, got {v}")))
        }
    }
}

impl Scenario {
    pub fn grid(&self) -> Grid {
        Grid::new(self.grid.nx, self.grid.ny, self.grid.h)
    }

    /// Validate values and relations (called by the loaders).
    pub fn validate(&self) -> Result<(), ScenarioError> {
        self.validate_named("scenario")
    }

    pub(crate) fn validate_named(&self, file: &str) -> Result<(), ScenarioError> {
        self.validate_inner(file, &mut LoadedInputs::default())
    }

    /// Validate, and keep the file inputs read on the way (the loaders call this).
    pub(crate) fn validate_and_load(&mut self, file: &str) -> Result<(), ScenarioError> {
        self.resolve_geographic(file)?;
        let mut fresh = LoadedInputs::default();
        self.validate_inner(file, &mut fresh)?;
        if fresh.flow.is_some() {
            self.inputs.flow = fresh.flow;
        }
        self.inputs.tracks.resize(self.sources.len(), None);
        for (i, t) in fresh.tracks.into_iter().enumerate() {
            if t.is_some() && i < self.inputs.tracks.len() {
                self.inputs.tracks[i] = t;
            }
        }
        Ok(())
    }

    /// Positions given as latitude/longitude become local metres through the `[geo]`
    /// frame (azimuthal equidistant about the origin, exact in 2-D).
    fn resolve_geographic(&mut self, file: &str) -> Result<(), ScenarioError> {
        let c = Check { file };
        for i in 0..self.uavs.len() {
            let Some([lat, lon]) = self.uavs[i].q0_lat_lon else {
                continue;
            };
            let key = format!("uavs[{i}].q0_lat_lon");
            let geo = self.geo.as_ref().ok_or_else(|| {
                c.fail(
                    &key,
                    "a latitude/longitude needs a [geo] section with an origin",
                )
            })?;
            if !((-90.0..=90.0).contains(&lat) && lon.is_finite()) {
                return Err(c.fail(
                    &key,
                    format!("({lat}, {lon}) is not a latitude in [-90, 90] and a finite longitude"),
                ));
            }
            self.uavs[i].q0 = geo.frame().to_local(lat, lon);
        }
        for i in 0..self.sources.len() {
            let key = format!("sources[{i}].track");
            let needs = matches!(
                self.sources[i].track,
                TrackSpec::Fixed { lat_lon: true, .. } | TrackSpec::Waypoints { lat_lon: true, .. }
            );
            if !needs {
                continue;
            }
            let geo = self.geo.as_ref().ok_or_else(|| {
                c.fail(
                    &key,
                    "`lat_lon = true` needs a [geo] section with an origin",
                )
            })?;
            let frame = geo.frame();
            let conv = |j: usize, p: [f64; 2]| -> Result<[f64; 2], ScenarioError> {
                if (-90.0..=90.0).contains(&p[0]) && p[1].is_finite() {
                    Ok(frame.to_local(p[0], p[1]))
                } else {
                    Err(c.fail(
                        format!("{key}[{j}]"),
                        format!(
                            "({}, {}) is not a latitude in [-90, 90] and a finite longitude",
                            p[0], p[1]
                        ),
                    ))
                }
            };
            match &mut self.sources[i].track {
                TrackSpec::Fixed { position, lat_lon } => {
                    *position = conv(0, *position)?;
                    *lat_lon = false;
                }
                TrackSpec::Waypoints {
                    points, lat_lon, ..
                } => {
                    for (j, p) in points.iter_mut().enumerate() {
                        *p = conv(j, *p)?;
                    }
                    *lat_lon = false;
                }
                _ => {}
            }
        }
        let lists = [
            (
                "strategies.static.positions_lat_lon",
                self.strategies.fixed.positions_lat_lon.clone(),
            ),
            (
                "strategies.circular.centres_lat_lon",
                self.strategies.circular.centres_lat_lon.clone(),
            ),
        ];
        for (which, (key, list)) in lists.into_iter().enumerate() {
            if list.is_empty() {
                continue;
            }
            let geo = self.geo.as_ref().ok_or_else(|| {
                c.fail(
                    key,
                    "latitudes/longitudes need a [geo] section with an origin",
                )
            })?;
            let frame = geo.frame();
            let mut local = Vec::with_capacity(list.len());
            for (j, [lat, lon]) in list.into_iter().enumerate() {
                if !((-90.0..=90.0).contains(&lat) && lon.is_finite()) {
                    return Err(c.fail(
                        format!("{key}[{j}]"),
                        format!(
                            "({lat}, {lon}) is not a latitude in [-90, 90] and a finite longitude"
                        ),
                    ));
                }
                local.push(frame.to_local(lat, lon));
            }
            if which == 0 {
                self.strategies.fixed.positions = local;
            } else {
                self.strategies.circular.centres = local;
            }
        }
        Ok(())
    }

    fn validate_inner(&self, file: &str, fresh: &mut LoadedInputs) -> Result<(), ScenarioError> {
        let c = Check { file };
        if self.grid.nx < 2 || self.grid.ny < 2 {
            return Err(c.fail(
                if self.grid.nx < 2 {
                    "grid.nx"
                } else {
                    "grid.ny"
                },
                format!(
                    "the grid is too small: need at least 2×2 interior nodes, got {}×{}",
                    self.grid.nx, self.grid.ny
                ),
            ));
        }
        if self.grid.nx * self.grid.ny > 40_000 {
            return Err(c.fail(
                "grid.nx",
                "more than 40 000 states: the dense observer would not fit in memory",
            ));
        }
        c.positive("grid.h", self.grid.h)?;
        let p = &self.process;
        c.non_negative("process.diffusion", p.diffusion)?;
        c.finite("process.t_start", p.t_start)?;
        c.finite("process.t_end", p.t_end)?;
        if p.t_start > 0.0 {
            return Err(c.fail(
                "process.t_start",
                format!(
                    "estimation starts at t = 0, so the process must start at or before 0, got {}",
                    p.t_start
                ),
            ));
        }
        if p.t_end <= 0.0 {
            return Err(c.fail(
                "process.t_end",
                format!(
                    "must be after t = 0 (the start of estimation), got {}",
                    p.t_end
                ),
            ));
        }
        c.positive("process.dt", p.dt)?;
        if p.dt > (p.t_end - p.t_start) {
            return Err(c.fail("process.dt", "is longer than the whole run"));
        }
        for (i, &t) in p.snapshot_times.iter().enumerate() {
            if !(t.is_finite() && t >= p.t_start && t <= p.t_end) {
                return Err(c.fail(
                    format!("process.snapshot_times[{i}]"),
                    format!("{t} is outside [{}, {}]", p.t_start, p.t_end),
                ));
            }
        }
        for (side, bc) in [
            ("west", p.boundary.west),
            ("east", p.boundary.east),
            ("south", p.boundary.south),
            ("north", p.boundary.north),
        ] {
            let v = match bc {
                BoundaryCondition::Dirichlet { value } => value,
                BoundaryCondition::Neumann { flux } => flux,
            };
            c.finite(&format!("process.boundary.{side}"), v)?;
        }
        if let Some(g) = &self.geo {
            g.validate()
                .map_err(|e| c.fail(format!("geo.{}", e.key), e.reason))?;
        }
        if let Some(l) = &self.live {
            l.validate(self.uavs.len())
                .map_err(|e| ScenarioError::Invalid {
                    file: file.to_string(),
                    key: "live".into(),
                    reason: e,
                })?;
        }
        let m = &self.mission;
        c.finite("mission.altitude_m", m.altitude_m)?;
        c.positive("mission.speed_m_s", m.speed_m_s)?;
        c.non_negative("mission.acceptance_radius_m", m.acceptance_radius_m)?;
        match &p.current {
            CurrentSpec::Paper => {}
            CurrentSpec::Uniform { u, v } => {
                c.finite("process.current.u", *u)?;
                c.finite("process.current.v", *v)?;
            }
            CurrentSpec::GriddedCsv { .. } | CurrentSpec::Netcdf { .. } => {
                if let CurrentSpec::Netcdf {
                    windage: Some(w),
                    wind_file,
                    ..
                } = &p.current
                {
                    c.non_negative("process.current.windage", *w)?;
                    if wind_file.is_none() {
                        return Err(c.fail(
                            "process.current.windage",
                            "is given without a `wind_file` to apply it to",
                        ));
                    }
                }
                if self.cached_flow().is_none() {
                    let flow = self.read_flow().map_err(|(k, r)| c.fail(k, r))?;
                    fresh.flow = Some((self.flow_key(), Arc::new(flow)));
                }
            }
        }
        if self.sources.is_empty() {
            return Err(c.fail(
                "sources",
                "at least one source is needed: the observer estimates its leak rate",
            ));
        }
        let grid = self.grid();
        for (i, s) in self.sources.iter().enumerate() {
            c.finite(&format!("sources[{i}].leak_rate"), s.leak_rate)?;
            let key = format!("sources[{i}].track");
            match &s.track {
                TrackSpec::Paper { scale } => c.positive(&format!("{key}.scale"), *scale)?,
                TrackSpec::Fixed { position, .. } => {
                    c.finite(&format!("{key}.position"), position[0])?;
                    c.finite(&format!("{key}.position"), position[1])?;
                }
                TrackSpec::Ais { .. } => {
                    if self.cached_track(i).is_none() {
                        let t = self.read_ais(i).map_err(|(k, r)| c.fail(k, r))?;
                        fresh.tracks.resize(i + 1, None);
                        fresh.tracks[i] = Some((self.track_key(i), Arc::new(t)));
                    }
                }
                TrackSpec::Waypoints { times, points, .. } => {
                    if times.is_empty() || times.len() != points.len() {
                        return Err(c.fail(&key, format!("needs as many times as points and at least one ({} times, {} points)", times.len(), points.len())));
                    }
                    for (j, w) in times.windows(2).enumerate() {
                        if !(w[1] > w[0]) {
                            return Err(c.fail(
                                format!("{key}.times[{}]", j + 1),
                                format!("times must increase strictly: {} then {}", w[0], w[1]),
                            ));
                        }
                    }
                    for (j, pt) in points.iter().enumerate() {
                        if !(pt[0].is_finite() && pt[1].is_finite()) {
                            return Err(c.fail(format!("{key}.points[{j}]"), "must be finite"));
                        }
                    }
                }
            }
            // The source must stay inside the domain for the whole run.
            let track = match fresh.tracks.get(i).and_then(|t| t.as_ref()) {
                Some((_, t)) => t.clone() as Arc<dyn SourceTrack>,
                None => self.track(i).map_err(|(k, r)| c.fail(k, r))?,
            };
            let n = ((p.t_end - p.t_start) / 1.0).ceil() as usize;
            for k in 0..=n {
                let t = (p.t_start + k as f64).min(p.t_end);
                let x = track.position(t);
                if !grid.contains(x) {
                    let [lx, ly] = grid.extent();
                    return Err(c.fail(&key, format!("the source leaves the domain [0, {lx}]×[0, {ly}] m: at t = {t} s it is at ({:.1}, {:.1}) m", x[0], x[1])));
                }
            }
        }
        let s = &self.sensing;
        c.non_negative("sensing.noise_std", s.noise_std)?;
        if !(0.0..1.0).contains(&s.dropout) {
            return Err(c.fail(
                "sensing.dropout",
                format!("is a probability in [0, 1), got {}", s.dropout),
            ));
        }
        self.observer
            .validate()
            .map_err(|(k, r)| c.fail(format!("observer.{k}"), r))?;
        self.costmap
            .validate(&grid)
            .map_err(|(k, r)| c.fail(format!("costmap.{k}"), r))?;
        self.check_cfl(&c, fresh)
    }

    /// `process.dt` and `observer.dt` against the positivity (CFL) bound of the
    /// `upwind`/`tvd` scheme (`process::advection`), `dt_max = 1 / max_i(k Σ_f (a_f·ν_f)⁺/h
    /// + 4d/h²)`, minimised over the run at about one sample per second (at most 2000).
    fn check_cfl(&self, c: &Check<'_>, fresh: &LoadedInputs) -> Result<(), ScenarioError> {
        let p = &self.process;
        let Some(k) = p.advection.cfl_factor() else {
            return Ok(());
        };
        let flow: Arc<dyn FlowField> = match &p.current {
            CurrentSpec::Paper => Arc::new(PaperFlow),
            CurrentSpec::Uniform { u, v } => Arc::new(UniformFlow { u: *u, v: *v }),
            _ => match fresh.flow.as_ref() {
                Some((_, f)) => f.clone() as Arc<dyn FlowField>,
                None => match self.cached_flow() {
                    Some(f) => f,
                    None => return Ok(()),
                },
            },
        };
        let samples = ((p.t_end - p.t_start).ceil() as usize).clamp(1, 2000);
        let (dt_max, at) = cfl_dt_max_over(
            p.advection,
            &self.grid(),
            &*flow,
            p.diffusion,
            (p.t_start, p.t_end),
            samples,
        );
        for (key, dt) in [("process.dt", p.dt), ("observer.dt", self.observer.dt)] {
            if dt > dt_max {
                return Err(c.fail(
                    key,
                    format!(
                        "{dt} s is above the CFL bound of process.advection = \"{}\": \
                         dt ≤ 1/max_i({k}·Σ_faces (a·ν)⁺/h + 4d/h²) = {dt_max:.4} s \
                         (smallest at t = {at:.1} s); above it the scheme is not \
                         positivity preserving",
                        p.advection.name()
                    ),
                ));
            }
        }
        Ok(())
    }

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
        let fail = |(key, reason): (String, String)| ScenarioError::Invalid {
            file: "scenario".into(),
            key,
            reason,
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
        let epoch = g
            .epoch()
            .ok_or_else(need)?
            .map_err(|e| format!("geo.{}: {}", e.key, e.reason))?;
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

    fn flow_key(&self) -> InputKey<CurrentSpec> {
        self.key(&self.process.current)
    }

    fn track_key(&self, i: usize) -> InputKey<TrackSpec> {
        self.key(&self.sources[i].track)
    }

    /// The cached gridded current, if it was read for the current settings and covers
    /// the run.
    fn cached_flow(&self) -> Option<Arc<dyn FlowField>> {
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

    fn cached_track(&self, i: usize) -> Option<Arc<dyn SourceTrack>> {
        let (key, t) = self.inputs.tracks.get(i)?.as_ref()?;
        (*key == self.track_key(i)).then(|| t.clone() as Arc<dyn SourceTrack>)
    }

    /// Source `i`'s track; an AIS track from the cache or its file.
    fn track(&self, i: usize) -> Result<Arc<dyn SourceTrack>, (String, String)> {
        Ok(match &self.sources[i].track {
            TrackSpec::Ais { .. } => match self.cached_track(i) {
                Some(t) => t,
                None => Arc::new(self.read_ais(i)?),
            },
            t => build_track(t),
        })
    }

    /// Read the file of a gridded `process.current`; `Err((key, reason))`.
    fn read_flow(&self) -> Result<GriddedFlow, (String, String)> {
        match &self.process.current {
            CurrentSpec::GriddedCsv { file } => read_gridded_csv(&self.base_dir.join(file))
                .map_err(|e| ("process.current.file".into(), e)),
            CurrentSpec::Netcdf {
                file,
                wind_file,
                windage,
            } => {
                let (frame, epoch) = self
                    .frame_and_epoch("a NetCDF current")
                    .map_err(|e| ("process.current".to_string(), e))?;
                self.read_netcdf(file, wind_file.as_deref(), *windage, &frame, epoch)
            }
            _ => Err(("process.current".into(), "is not read from a file".into())),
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
    ) -> Result<GriddedFlow, (String, String)> {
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
                (key.to_string(), msg)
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
    ) -> Result<GriddedFlow, (String, String)> {
        Err((
            "process.current".into(),
            "kind = \"netcdf\": this spillsense was built without NetCDF support (rebuild with the `netcdf` feature)".into(),
        ))
    }

    /// Read source `i`'s AIS track; `Err((key, reason))`.
    fn read_ais(&self, i: usize) -> Result<WaypointTrack, (String, String)> {
        use crate::io::ais::{read_ais_track, AisError, AisQuery, NumericTime};
        let key = format!("sources[{i}].track");
        let TrackSpec::Ais { file, mmsi } = &self.sources[i].track else {
            return Err((key, "is not an AIS track".into()));
        };
        let (frame, epoch) = self
            .frame_and_epoch("an AIS track")
            .map_err(|e| (key.clone(), e))?;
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
                (format!("{key}.{k}"), e.to_string())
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
