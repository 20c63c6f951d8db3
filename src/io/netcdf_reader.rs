//! Currents (and optionally wind) from CF-NetCDF files as ocean and weather services
//! publish them (NetCDF-3/4, a regular or at least monotonic lat/lon grid, a time axis),
//! resampled onto a [`GriddedFlow`] in grid metres and scenario seconds.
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
use super::cf_time::{calendar_supported, CfTimeUnits};
use super::resample::{Block, FillPolicy, MonoAxis, NodeWeights};
use crate::geo::{wrap180, Epoch, LocalFrame};
use crate::grid::Grid;
use crate::process::{Axis, GriddedFlow};
use netcdf::{AttributeValue, File, Variable};
use std::path::{Path, PathBuf};

/// The usual wind drift factor of surface oil (3 % of the 10 m wind).
pub const DEFAULT_WINDAGE: f64 = 0.03;

const CURRENT_U: Names = Names {
    what: "eastward current",
    standard: &[
        "eastward_sea_water_velocity",
        "surface_eastward_sea_water_velocity",
    ],
    names: &["uo", "water_u", "u", "ucur", "east_vel", "uz"],
};
const CURRENT_V: Names = Names {
    what: "northward current",
    standard: &[
        "northward_sea_water_velocity",
        "surface_northward_sea_water_velocity",
    ],
    names: &["vo", "water_v", "v", "vcur", "north_vel", "vz"],
};
const WIND_U: Names = Names {
    what: "eastward wind",
    standard: &["eastward_wind", "x_wind"],
    names: &["u10", "uwnd", "u_wind"],
};
const WIND_V: Names = Names {
    what: "northward wind",
    standard: &["northward_wind", "y_wind"],
    names: &["v10", "vwnd", "v_wind"],
};
const LAT: Names = Names {
    what: "latitude",
    standard: &["latitude"],
    names: &["lat", "latitude", "nav_lat"],
};
const LON: Names = Names {
    what: "longitude",
    standard: &["longitude"],
    names: &["lon", "longitude", "nav_lon"],
};
const TIME: Names = Names {
    what: "time",
    standard: &["time"],
    names: &["time", "valid_time", "ocean_time"],
};

struct Names {
    what: &'static str,
    standard: &'static [&'static str],
    names: &'static [&'static str],
}

impl Names {
    fn tried(&self) -> String {
        format!(
            "standard_name {}; names {}",
            self.standard.join(", "),
            self.names.join(", ")
        )
    }
}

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
        source: netcdf::Error,
    },
    #[error("{path}: cannot read `{variable}`: {source}")]
    Read {
        path: PathBuf,
        variable: String,
        source: netcdf::Error,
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

fn attr_string(var: &Variable, name: &str) -> Option<String> {
    match var.attribute_value(name)?.ok()? {
        AttributeValue::Str(s) => Some(s),
        AttributeValue::Strs(v) => Some(v.join("")),
        _ => None,
    }
}

fn attr_f64(var: &Variable, name: &str) -> Option<f64> {
    f64::try_from(var.attribute_value(name)?.ok()?).ok()
}

fn attr_f64s(var: &Variable, name: &str) -> Vec<f64> {
    match var.attribute_value(name).and_then(Result::ok) {
        None => vec![],
        Some(AttributeValue::Shorts(v)) => v.into_iter().map(f64::from).collect(),
        Some(AttributeValue::Ints(v)) => v.into_iter().map(f64::from).collect(),
        Some(AttributeValue::Floats(v)) => v.into_iter().map(f64::from).collect(),
        Some(AttributeValue::Doubles(v)) => v,
        Some(AttributeValue::Schars(v)) => v.into_iter().map(f64::from).collect(),
        Some(AttributeValue::Uchars(v)) => v.into_iter().map(f64::from).collect(),
        Some(a) => f64::try_from(a).ok().into_iter().collect(),
    }
}

fn find<'f>(file: &'f File, n: &Names) -> Option<Variable<'f>> {
    for sn in n.standard {
        if let Some(v) = file
            .variables()
            .find(|v| attr_string(v, "standard_name").as_deref() == Some(sn))
        {
            return Some(v);
        }
    }
    n.names.iter().find_map(|name| {
        file.variables()
            .find(|v| v.name().eq_ignore_ascii_case(name))
    })
}

fn require<'f>(file: &'f File, n: &Names, path: &Path) -> Result<Variable<'f>, ForcingError> {
    find(file, n).ok_or_else(|| ForcingError::MissingVariable {
        path: path.into(),
        what: n.what,
        tried: n.tried(),
        present: file
            .variables()
            .map(|v| v.name())
            .collect::<Vec<_>>()
            .join(", "),
    })
}

fn read_all(var: &Variable, path: &Path) -> Result<Vec<f64>, ForcingError> {
    var.get_values::<f64, _>(..)
        .map_err(|source| ForcingError::Read {
            path: path.into(),
            variable: var.name(),
            source,
        })
}

/// A 1-D coordinate and the dimension it runs along. `along` is 0 for latitude of a
/// 2-D `(y, x)` coordinate and 1 for longitude.
fn coordinate(
    var: &Variable,
    along: usize,
    path: &Path,
    what: &str,
) -> Result<(String, Vec<f64>), ForcingError> {
    let dims = var.dimensions();
    let err = |reason: String| ForcingError::Coordinate {
        path: path.into(),
        what: format!("{what} `{}`", var.name()),
        reason,
    };
    let all = read_all(var, path)?;
    match dims.len() {
        1 => Ok((dims[0].name(), all)),
        2 => {
            let (ny, nx) = (dims[0].len(), dims[1].len());
            let line: Vec<f64> = if along == 0 {
                (0..ny).map(|j| all[j * nx]).collect()
            } else {
                all[..nx].to_vec()
            };
            for j in 0..ny {
                for i in 0..nx {
                    let want = if along == 0 { line[j] } else { line[i] };
                    if (all[j * nx + i] - want).abs() > 1e-9 {
                        return Err(err(
                            "a curvilinear grid (2-D coordinates that are not a regular lat/lon grid) is not supported".into(),
                        ));
                    }
                }
            }
            Ok((dims[along].name(), line))
        }
        n => Err(err(format!("has {n} dimensions; expected 1 or 2"))),
    }
}

/// Scenario seconds of the time coordinate.
fn time_axis(var: &Variable, path: &Path, epoch: &Epoch) -> Result<Vec<f64>, ForcingError> {
    let err = |reason: String| ForcingError::TimeAxis {
        path: path.into(),
        variable: var.name(),
        reason,
    };
    let units = attr_string(var, "units").ok_or_else(|| err("no `units` attribute".into()))?;
    let u = CfTimeUnits::parse(&units).map_err(err)?;
    if let Some(cal) = attr_string(var, "calendar") {
        if !calendar_supported(&cal) {
            return Err(err(format!(
                "calendar `{cal}` is not supported (standard, gregorian, proleptic_gregorian)"
            )));
        }
    }
    if var.dimensions().len() != 1 {
        return Err(err("is not one-dimensional".into()));
    }
    let raw = read_all(var, path)?;
    if raw.is_empty() {
        return Err(err("is empty".into()));
    }
    if let Some(k) = raw.iter().position(|v| !v.is_finite()) {
        return Err(err(format!("value {k} is not finite")));
    }
    if let Some(k) = raw.windows(2).position(|w| w[1] <= w[0]) {
        return Err(err(format!(
            "not strictly increasing: value {} ({}) follows {} ({})",
            k + 1,
            raw[k + 1],
            k,
            raw[k]
        )));
    }
    Ok(raw
        .iter()
        .map(|&v| epoch.scenario_seconds(u.to_unix(v)))
        .collect())
}

/// Make longitudes monotonic across a 360° seam (0…360 files that start east of 180).
fn unwrap_lon(mut lon: Vec<f64>) -> Vec<f64> {
    for k in 1..lon.len() {
        let d = lon[k] - lon[k - 1];
        if d < -180.0 {
            lon[k] += 360.0 * ((-d) / 360.0).round();
        } else if d > 180.0 {
            lon[k] -= 360.0 * (d / 360.0).round();
        }
    }
    lon
}

fn span(v: &[f64]) -> (f64, f64) {
    v.iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        })
}

fn fmt_deg(v: f64) -> String {
    let s = format!("{v:.6}");
    let s = s.trim_end_matches('0');
    s.strip_suffix('.').unwrap_or(s).to_string()
}

fn coverage(
    axis: &MonoAxis,
    need: (f64, f64),
    what: &str,
    low: &str,
    high: &str,
) -> Option<String> {
    let (fmin, fmax) = (axis.min(), axis.max());
    let mut short = vec![];
    if need.0 < fmin {
        short.push(format!("{}° short in the {low}", fmt_deg(fmin - need.0)));
    }
    if need.1 > fmax {
        short.push(format!("{}° short in the {high}", fmt_deg(need.1 - fmax)));
    }
    (!short.is_empty()).then(|| {
        format!(
            "the file's {what} range {}..{} does not cover the scenario's {}..{}: {}",
            fmt_deg(fmin),
            fmt_deg(fmax),
            fmt_deg(need.0),
            fmt_deg(need.1),
            short.join(", ")
        )
    })
}

/// The output x or y axis: `0, s, …` up to and including `extent`.
fn output_axis(extent: f64, s: f64) -> Axis {
    let len = ((extent / s) - 1e-9).ceil().max(0.0) as usize + 1;
    Axis {
        start: 0.0,
        step: s,
        len,
    }
}

/// The output nodes in `[iy][ix]` order with their lat/lon and Jacobians.
fn output_nodes(frame: &LocalFrame, x: &Axis, y: &Axis) -> Vec<NodeWeights> {
    let mut out = Vec::with_capacity(x.len * y.len);
    for iy in 0..y.len {
        for ix in 0..x.len {
            let p = [x.start + ix as f64 * x.step, y.start + iy as f64 * y.step];
            let (lat, lon) = frame.to_geodetic(p);
            out.push(NodeWeights {
                lat,
                lon,
                cell: (0, 0.0, 0, 0.0),
            });
        }
    }
    out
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
    let file = netcdf::open(path).map_err(|source| ForcingError::Open {
        path: path.into(),
        source,
    })?;
    let uvar = require(&file, pair[0], path)?;
    let vvar = require(&file, pair[1], path)?;
    let latv = require(&file, &LAT, path)?;
    let lonv = require(&file, &LON, path)?;
    let timev = require(&file, &TIME, path)?;
    let (lat_dim, lat) = coordinate(&latv, 0, path, "latitude")?;
    let (lon_dim, lon) = coordinate(&lonv, 1, path, "longitude")?;
    let time_dim = timev.dimensions()[0].name();
    let bad_coord = |what: &str, reason: &str| ForcingError::Coordinate {
        path: path.into(),
        what: what.into(),
        reason: reason.into(),
    };
    let lat = MonoAxis::new(lat)
        .ok_or_else(|| bad_coord("latitude", "not strictly monotonic or not finite"))?;
    let lon = MonoAxis::new(unwrap_lon(lon))
        .ok_or_else(|| bad_coord("longitude", "not strictly monotonic or not finite"))?;
    let times = time_axis(&timev, path, &req.epoch)?;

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
    for (slot, var) in data.iter_mut().zip([&uvar, &vvar]) {
        *slot = read_block(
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
        names: [uvar.name(), vvar.name()],
    })
}

/// Read `var` over time `k0..k0+n_t`, lat `j0..=j1`, lon `i0..=i1`, first level of any
/// other dimension; unpack; NaN for missing. Output `[k][j][i]` padded to
/// `(j1 − j0 + 2) × (i1 − i0 + 2)` (the padding, never weighted, is NaN).
fn read_block(
    var: &Variable,
    path: &Path,
    time: (&str, usize, usize),
    lat: (&str, usize, usize),
    lon: (&str, usize, usize),
    notes: &mut Vec<String>,
) -> Result<Vec<f64>, ForcingError> {
    let dims = var.dimensions();
    let names: Vec<String> = dims.iter().map(|d| d.name()).collect();
    let pos = |d: &str| names.iter().position(|n| n == d);
    let (Some(pt), Some(pj), Some(pi)) = (pos(time.0), pos(lat.0), pos(lon.0)) else {
        return Err(ForcingError::Coordinate {
            path: path.into(),
            what: format!("`{}`", var.name()),
            reason: format!(
                "dimensions ({}) do not include time `{}`, latitude `{}` and longitude `{}`",
                names.join(", "),
                time.0,
                lat.0,
                lon.0
            ),
        });
    };
    let mut start = vec![0usize; dims.len()];
    let mut count = vec![1usize; dims.len()];
    (start[pt], count[pt]) = (time.1, time.2);
    (start[pj], count[pj]) = (lat.1, lat.2 - lat.1 + 1);
    (start[pi], count[pi]) = (lon.1, lon.2 - lon.1 + 1);
    for (k, d) in dims.iter().enumerate() {
        if k != pt && k != pj && k != pi {
            if d.len() == 0 {
                return Err(ForcingError::Coordinate {
                    path: path.into(),
                    what: format!("`{}`", var.name()),
                    reason: format!("dimension `{}` is empty", d.name()),
                });
            }
            notes.push(format!(
                "{}: `{}` has dimension `{}` of length {}; the first level is taken",
                path.display(),
                var.name(),
                d.name(),
                d.len()
            ));
        }
    }
    let raw = var
        .get_values::<f64, _>((start.clone(), count.clone()))
        .map_err(|source| ForcingError::Read {
            path: path.into(),
            variable: var.name(),
            source,
        })?;
    let scale = attr_f64(var, "scale_factor").unwrap_or(1.0);
    let offset = attr_f64(var, "add_offset").unwrap_or(0.0);
    let mut fills = attr_f64s(var, "_FillValue");
    let no_fill_attr = fills.is_empty();
    fills.extend(attr_f64s(var, "missing_value"));
    let default_fill = no_fill_attr.then(|| default_fill(var)).flatten();
    // Strides of the returned block in the variable's dimension order.
    let mut stride = vec![1usize; dims.len()];
    for k in (0..dims.len().saturating_sub(1)).rev() {
        stride[k] = stride[k + 1] * count[k + 1];
    }
    let (n_lat, n_lon) = (count[pj] + 1, count[pi] + 1);
    let mut out = vec![f64::NAN; count[pt] * n_lat * n_lon];
    for k in 0..count[pt] {
        for j in 0..count[pj] {
            for i in 0..count[pi] {
                let r = raw[k * stride[pt] + j * stride[pj] + i * stride[pi]];
                let missing = r.is_nan()
                    || fills.contains(&r)
                    || default_fill.is_some_and(|f: f64| (r - f).abs() <= f.abs() * 1e-6);
                if !missing {
                    out[(k * n_lat + j) * n_lon + i] = r * scale + offset;
                }
            }
        }
    }
    Ok(out)
}

/// The NetCDF default fill of the variable's type (used when it has no `_FillValue`).
fn default_fill(var: &Variable) -> Option<f64> {
    use netcdf::types::{FloatType, IntType, NcVariableType as T};
    Some(match var.vartype() {
        T::Float(FloatType::F32) => 9.969_209_968_386_869e36,
        T::Float(FloatType::F64) => 9.969_209_968_386_869e36,
        T::Int(IntType::I16) => -32767.0,
        T::Int(IntType::I32) => -2_147_483_647.0,
        T::Int(IntType::I8) => -127.0,
        _ => return None,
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

/// The output time axis: the block's steps if regular, else the smallest step.
fn output_times(times: &[f64]) -> Axis {
    if times.len() == 1 {
        return Axis {
            start: times[0],
            step: 1.0,
            len: 1,
        };
    }
    let steps: Vec<f64> = times.windows(2).map(|w| w[1] - w[0]).collect();
    let (smin, smax) = span(&steps);
    let total = times[times.len() - 1] - times[0];
    if smax - smin <= 1e-6 * smax {
        Axis {
            start: times[0],
            step: total / steps.len() as f64,
            len: times.len(),
        }
    } else {
        let n = (total / smin - 1e-9).ceil() as usize;
        Axis {
            start: times[0],
            step: total / n as f64,
            len: n + 1,
        }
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
