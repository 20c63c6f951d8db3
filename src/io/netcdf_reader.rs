//! Currents (and optionally wind) from CF-NetCDF files as ocean and weather services
//! publish them (NetCDF-3/4, a regular or at least monotonic lat/lon grid, a time axis),
//! resampled onto a [`GriddedFlow`] in grid metres and scenario seconds.
//!
//! **Formats**, read in pure Rust (no libnetcdf, no HDF5 library): NetCDF-3 classic
//! (magic `CDF\x01`), 64-bit offset (`CDF\x02`) and CDF-5 (`CDF\x05`), and NetCDF-4
//! (an HDF5 file, magic `\x89HDF\r\n\x1a\n`) with contiguous or chunked storage and
//! the deflate (zlib), shuffle and fletcher32 filters that NetCDF-4 writers use.
//!
//! **Variables** are found by `standard_name` first, then by name (case-insensitive):
//!
//! | what           | standard_name                                                      | names                                        |
//! |----------------|--------------------------------------------------------------------|----------------------------------------------|
//! | eastward current  | `eastward_sea_water_velocity`, `surface_eastward_sea_water_velocity` | `uo`, `water_u`, `u`, `ucur`, `east_vel`, `uz` |
//! | northward current | `northward_sea_water_velocity`, `surface_northward_sea_water_velocity` | `vo`, `water_v`, `v`, `vcur`, `north_vel`, `vz` |
//! | eastward wind  | `eastward_wind`, `x_wind`                                          | `u10`, `uwnd`, `u_wind`                       |
//! | northward wind | `northward_wind`, `y_wind`                                         | `v10`, `vwnd`, `v_wind`                       |
//! | latitude       | `latitude`                                                         | `lat`, `latitude`, `nav_lat`                  |
//! | longitude      | `longitude`                                                        | `lon`, `longitude`, `nav_lon`                 |
//! | time           | `time`                                                             | `time`, `valid_time`, `ocean_time`            |
//!
//! Coordinates are 1-D, or 2-D `nav_lat(y, x)` / `nav_lon(y, x)` that are in fact a
//! regular grid (latitude constant along x, longitude along y). Any further dimension
//! of the data (depth, height) has its first level taken (the surface, or 10 m for
//! wind), and a note says so.
//!
//! **Packing** (CF §8.1): `value = raw · scale_factor + add_offset`; a raw value equal
//! to `_FillValue` or any `missing_value`, a NaN, or (when no `_FillValue` is given)
//! the NetCDF default fill, is missing. Missing values in the needed region are an
//! error unless [`FillPolicy::ValidNeighbours`] is chosen.
//!
//! **Longitudes** may be −180…180 or 0…360; each needed longitude is taken modulo 360
//! to the representative nearest the file's longitude range. A region across the
//! seam of a global file is not supported (it is reported as not covered).
//!
//! **Time**: `units = "<seconds|minutes|hours|days> since <date>"` ([`CfTimeUnits`]),
//! calendar standard/gregorian/proleptic_gregorian; strictly increasing. File times
//! become scenario seconds relative to the epoch (scenario `t = 0`).
//!
//! **Resampling** ([`super::resample`]): output axes `x, y = 0, s, 2s, …` up to and
//! including the domain edge `(N + 1) h` (boundary nodes included), `s` = the grid
//! spacing by default; output times are the file's steps from the last at or before
//! the window's start to the first at or after its end (resampled to the smallest
//! step if the file's steps are irregular). East/north components are turned into grid
//! components with the frame's Jacobian at each file node, then interpolated bilinearly
//! in lat/lon and linearly in time. Wind is
//! sampled at the current's output times (held at its own ends) and added as
//! `u = u_current + windage · u_wind` (default windage 3 %, [`DEFAULT_WINDAGE`]).
use super::cf_vars::{
    coordinate, read_block, require, time_axis, Names, CURRENT_U, CURRENT_V, LAT, LON, TIME,
    WIND_U, WIND_V,
};
use super::netcdf_axes::{coverage, output_axis, output_nodes, output_times, span, unwrap_lon};
use super::resample::{Block, FillPolicy, MonoAxis, NodeWeights};
use crate::geo::{wrap180, Epoch, LocalFrame};
use crate::grid::Grid;
use crate::process::GriddedFlow;
use std::path::{Path, PathBuf};

/// The usual wind drift factor of surface oil (3 % of the 10 m wind).
pub const DEFAULT_WINDAGE: f64 = 0.03;

/// What to cover and how.
#[derive(Clone, Copy, Debug)]
pub struct ForcingRequest<'a> {
    pub frame: &'a LocalFrame,
    /// UTC time of scenario `t = 0`.
    pub epoch: Epoch,
    pub grid: Grid,
    /// Spacing (m) of the output x/y axes; `None` = the grid spacing `h`.
    pub spacing: Option<f64>,
    /// Scenario time window `[start, end]` (s) the file must cover.
    pub window: [f64; 2],
    pub fill: FillPolicy,
}

/// An optional wind file and its drift factor.
#[derive(Clone, Copy, Debug)]
pub struct WindInput<'a> {
    pub path: &'a Path,
    /// Fraction of the wind added to the current (default [`DEFAULT_WINDAGE`]).
    pub windage: f64,
}

/// The resampled field and what was done to get it.
#[derive(Clone, Debug)]
pub struct Forcing {
    pub flow: GriddedFlow,
    /// Variables used, as `file: u-name, v-name`.
    pub variables: Vec<String>,
    /// Things a user should know (levels taken, missing values bridged, …).
    pub notes: Vec<String>,
}

#[derive(Debug, thiserror::Error)]
pub enum ForcingError {
    #[error("cannot open {path}: {source}")]
    Open {
        path: PathBuf,
        source: netcdf_reader::Error,
    },
    #[error("{path}: cannot read `{variable}`: {source}")]
    Read {
        path: PathBuf,
        variable: String,
        source: netcdf_reader::Error,
    },
    #[error("{path}: no {what} variable (tried {tried}); the file has: {present}")]
    MissingVariable {
        path: PathBuf,
        what: &'static str,
        tried: String,
        present: String,
    },
    #[error("{path}: {what}: {reason}")]
    Coordinate {
        path: PathBuf,
        what: String,
        reason: String,
    },
    #[error("{path}: broken time axis `{variable}`: {reason}")]
    TimeAxis {
        path: PathBuf,
        variable: String,
        reason: String,
    },
    #[error("{path}: the file does not cover the scenario area: {detail}")]
    AreaNotCovered { path: PathBuf, detail: String },
    #[error("{path}: the file does not cover the scenario time window: {detail}")]
    TimeNotCovered { path: PathBuf, detail: String },
    #[error("{path}: `{variable}` has a missing value (fill value) inside the needed region at lat {lat:.6}, lon {lon:.6}, scenario t = {t} s; choose FillPolicy::ValidNeighbours to interpolate around it")]
    MissingValue {
        path: PathBuf,
        variable: String,
        lat: f64,
        lon: f64,
        t: f64,
    },
    #[error("forcing request: {0}")]
    Request(String),
}

/// Make longitudes monotonic across a 360° seam (0…360 files that start east of 180).
/// What a current file covers: its latitude and longitude ranges (degrees) and its
/// first and last time (s since 1970-01-01T00:00:00Z). `spillsense init` sizes a
/// scenario's clock from it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Extent {
    pub lat: (f64, f64),
    pub lon: (f64, f64),
    pub time_unix: (f64, f64),
}

/// The [`Extent`] of a current file (the variables found as for [`read_current`]).
pub fn current_extent(path: &Path) -> Result<Extent, ForcingError> {
    let file = netcdf_reader::NcFile::open(path).map_err(|source| ForcingError::Open {
        path: path.into(),
        source,
    })?;
    let latv = require(&file, &LAT, path)?;
    let lonv = require(&file, &LON, path)?;
    let timev = require(&file, &TIME, path)?;
    let (_, lat) = coordinate(&file, latv, 0, path, "latitude")?;
    let (_, lon) = coordinate(&file, lonv, 1, path, "longitude")?;
    let (_, times) = time_axis(&file, timev, path, &Epoch { unix_seconds: 0.0 })?;
    let t = span(&times);
    Ok(Extent {
        lat: span(&lat),
        lon: span(&unwrap_lon(lon)),
        time_unix: t,
    })
}

/// One vector variable pair, read over the region and window that are needed.
struct Loaded {
    block: Block,
    label: String,
    names: [String; 2],
}

fn load(
    path: &Path,
    pair: [&Names; 2],
    req: &ForcingRequest,
    nodes: &mut [NodeWeights],
    notes: &mut Vec<String>,
) -> Result<Loaded, ForcingError> {
    let file = netcdf_reader::NcFile::open(path).map_err(|source| ForcingError::Open {
        path: path.into(),
        source,
    })?;
    let uvar = require(&file, pair[0], path)?;
    let vvar = require(&file, pair[1], path)?;
    let latv = require(&file, &LAT, path)?;
    let lonv = require(&file, &LON, path)?;
    let timev = require(&file, &TIME, path)?;
    let (lat_dim, lat) = coordinate(&file, latv, 0, path, "latitude")?;
    let (lon_dim, lon) = coordinate(&file, lonv, 1, path, "longitude")?;
    let bad_coord = |what: &str, reason: &str| ForcingError::Coordinate {
        path: path.into(),
        what: what.into(),
        reason: reason.into(),
    };
    let lat = MonoAxis::new(lat)
        .ok_or_else(|| bad_coord("latitude", "not strictly monotonic or not finite"))?;
    let lon = MonoAxis::new(unwrap_lon(lon))
        .ok_or_else(|| bad_coord("longitude", "not strictly monotonic or not finite"))?;
    let (time_dim, times) = time_axis(&file, timev, path, &req.epoch)?;

    // Area: each node's longitude is taken to the representative nearest the file's.
    let (lo0, lo1) = (lon.min(), lon.max());
    let centre = 0.5 * (lo0 + lo1);
    for n in nodes.iter_mut() {
        n.lon = centre + wrap180(n.lon - centre);
    }
    let need_lat = span(&nodes.iter().map(|n| n.lat).collect::<Vec<_>>());
    let need_lon = span(&nodes.iter().map(|n| n.lon).collect::<Vec<_>>());
    let gaps: Vec<String> = [
        coverage(&lat, need_lat, "latitude", "south", "north"),
        coverage(&lon, need_lon, "longitude", "west", "east"),
    ]
    .into_iter()
    .flatten()
    .collect();
    if !gaps.is_empty() {
        return Err(ForcingError::AreaNotCovered {
            path: path.into(),
            detail: gaps.join("; "),
        });
    }

    // Time window.
    let [t0, t1] = req.window;
    let (f0, f1) = (times[0], times[times.len() - 1]);
    let mut tgaps = vec![];
    if f0 > t0 {
        tgaps.push(format!(
            "time axis starts {} s after the scenario's start (t = {t0} s)",
            f0 - t0
        ));
    }
    if f1 < t1 {
        tgaps.push(format!(
            "time axis ends {} s before the scenario's end (t = {t1} s)",
            t1 - f1
        ));
    }
    if !tgaps.is_empty() {
        let at = |t: f64| Epoch {
            unix_seconds: req.epoch.unix_seconds + t,
        };
        return Err(ForcingError::TimeNotCovered {
            path: path.into(),
            detail: format!(
                "{} (the file runs {} to {}, the scenario {} to {})",
                tgaps.join("; "),
                at(f0).to_iso8601(),
                at(f1).to_iso8601(),
                at(t0).to_iso8601(),
                at(t1).to_iso8601()
            ),
        });
    }
    let k0 = times.partition_point(|&t| t <= t0).max(1) - 1;
    let k1 = times.partition_point(|&t| t < t1).min(times.len() - 1);

    // Sub-block of the file that holds every node's cell.
    let cells: Vec<(usize, f64, usize, f64)> = nodes
        .iter()
        .map(|n| {
            let (j, fj) = lat.locate(n.lat).expect("inside after the coverage check");
            let (i, fi) = lon.locate(n.lon).expect("inside after the coverage check");
            (j, fj, i, fi)
        })
        .collect();
    let j0 = cells.iter().map(|c| c.0).min().unwrap_or(0);
    let j1 = cells
        .iter()
        .map(|c| (c.0 + 1).min(lat.values.len() - 1))
        .max()
        .unwrap_or(0);
    let i0 = cells.iter().map(|c| c.2).min().unwrap_or(0);
    let i1 = cells
        .iter()
        .map(|c| (c.2 + 1).min(lon.values.len() - 1))
        .max()
        .unwrap_or(0);
    let (n_lat, n_lon, n_t) = (j1 - j0 + 2, i1 - i0 + 2, k1 - k0 + 1);
    for (n, c) in nodes.iter_mut().zip(&cells) {
        n.cell = (c.0 - j0, c.1, c.2 - i0, c.3);
    }

    let mut data = [Vec::new(), Vec::new()];
    for (slot, var) in data.iter_mut().zip([uvar, vvar]) {
        *slot = read_block(
            &file,
            var,
            path,
            (&time_dim, k0, n_t),
            (&lat_dim, j0, j1),
            (&lon_dim, i0, i1),
            notes,
        )?;
    }
    let [mut u, mut v] = data;
    // East/north → grid components at each file node (see `super::resample`).
    for j in 0..=(j1 - j0) {
        for i in 0..=(i1 - i0) {
            let jac = req.frame.jacobian(lat.values[j0 + j], lon.values[i0 + i]);
            for k in 0..n_t {
                let o = (k * n_lat + j) * n_lon + i;
                let (e, n) = (u[o], v[o]);
                u[o] = jac[0][0] * e + jac[0][1] * n;
                v[o] = jac[1][0] * e + jac[1][1] * n;
            }
        }
    }
    Ok(Loaded {
        block: Block {
            n_lat,
            n_lon,
            times: times[k0..=k1].to_vec(),
            u,
            v,
        },
        label: path.display().to_string(),
        names: [uvar.name().to_string(), vvar.name().to_string()],
    })
}

fn missing_error(loaded: &Loaded, m: super::resample::MissingAt) -> ForcingError {
    ForcingError::MissingValue {
        path: PathBuf::from(&loaded.label),
        variable: loaded.names[m.component].clone(),
        lat: m.lat,
        lon: m.lon,
        t: m.t,
    }
}

/// Read a current from a CF-NetCDF file onto the scenario grid.
pub fn read_current(path: &Path, req: &ForcingRequest) -> Result<Forcing, ForcingError> {
    read_forcing(path, None, req)
}

/// Read a current, and optionally a wind whose `windage` fraction is added to it.
pub fn read_forcing(
    current: &Path,
    wind: Option<WindInput>,
    req: &ForcingRequest,
) -> Result<Forcing, ForcingError> {
    let [t0, t1] = req.window;
    if !(t0.is_finite() && t1.is_finite() && t1 >= t0) {
        return Err(ForcingError::Request(format!(
            "time window [{t0}, {t1}] is not an interval"
        )));
    }
    let s = req.spacing.unwrap_or(req.grid.h);
    if !(s.is_finite() && s > 0.0) {
        return Err(ForcingError::Request(format!(
            "spacing {s} m is not positive"
        )));
    }
    if let Some(w) = wind {
        if !w.windage.is_finite() {
            return Err(ForcingError::Request(format!(
                "windage {} is not finite",
                w.windage
            )));
        }
    }
    let [lx, ly] = req.grid.extent();
    let (x, y) = (output_axis(lx, s), output_axis(ly, s));
    let base_nodes = output_nodes(req.frame, &x, &y);
    let mut notes = Vec::new();

    let mut nodes = base_nodes.clone();
    let cur = load(
        current,
        [&CURRENT_U, &CURRENT_V],
        req,
        &mut nodes,
        &mut notes,
    )?;
    let t = output_times(&cur.block.times);
    let mut bridged = 0usize;
    let mut u = Vec::with_capacity(t.len * nodes.len());
    let mut v = Vec::with_capacity(u.capacity());
    let mut wind_nodes = base_nodes;
    let windy = match wind {
        Some(w) => Some((
            load(w.path, [&WIND_U, &WIND_V], req, &mut wind_nodes, &mut notes)?,
            w.windage,
        )),
        None => None,
    };
    for it in 0..t.len {
        let tt = t.start + it as f64 * t.step;
        for (k, n) in nodes.iter().enumerate() {
            let (mut a, skipped) = cur
                .block
                .sample(n, tt, req.fill)
                .map_err(|m| missing_error(&cur, m))?;
            bridged += usize::from(skipped);
            if let Some((wl, windage)) = &windy {
                let (we, ws) = wl
                    .block
                    .sample(&wind_nodes[k], tt, req.fill)
                    .map_err(|m| missing_error(wl, m))?;
                bridged += usize::from(ws);
                a = [a[0] + windage * we[0], a[1] + windage * we[1]];
            }
            u.push(a[0]);
            v.push(a[1]);
        }
    }
    if bridged > 0 {
        notes.push(format!(
            "{bridged} node-time samples had missing corners and were interpolated from the valid ones"
        ));
    }
    let mut variables = vec![format!("{}: {}, {}", cur.label, cur.names[0], cur.names[1])];
    if let Some((wl, windage)) = &windy {
        variables.push(format!(
            "{}: {}, {} (windage {windage})",
            wl.label, wl.names[0], wl.names[1]
        ));
    }
    Ok(Forcing {
        flow: GriddedFlow { x, y, t, u, v },
        variables,
        notes,
    })
}
