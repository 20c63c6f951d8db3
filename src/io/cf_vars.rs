//! CF variable discovery and unpacking for [`super::netcdf_reader`]: the names and
//! `standard_name`s tried for each quantity, coordinates (1-D, or 2-D that are a
//! regular grid), the time axis (units, calendar, monotonicity) and reading a
//! sub-block with CF packing (`scale_factor`, `add_offset`, `_FillValue`,
//! `missing_value`, default fills) applied, missing values as NaN.
//!
//! Files are read with the pure-Rust `netcdf-reader` crate: NetCDF-3 classic (CDF-1),
//! 64-bit offset (CDF-2) and CDF-5, and NetCDF-4/HDF5 (contiguous or chunked, deflate,
//! shuffle and fletcher32 filters). Only the root group is searched. Values are read
//! in their stored type and promoted to `f64`; packing is applied here, not by the
//! crate, so that the rules below are the ones used for every format.
use super::cf_time::{calendar_supported, CfTimeUnits};
use super::netcdf_reader::ForcingError;
use crate::geo::Epoch;
use netcdf_reader::{NcAttrValue, NcFile, NcSliceInfo, NcSliceInfoElem, NcType, NcVariable};
use std::path::Path;

pub(super) const CURRENT_U: Names = Names {
    what: "eastward current",
    standard: &[
        "eastward_sea_water_velocity",
        "surface_eastward_sea_water_velocity",
    ],
    names: &["uo", "water_u", "u", "ucur", "east_vel", "uz"],
};
pub(super) const CURRENT_V: Names = Names {
    what: "northward current",
    standard: &[
        "northward_sea_water_velocity",
        "surface_northward_sea_water_velocity",
    ],
    names: &["vo", "water_v", "v", "vcur", "north_vel", "vz"],
};
pub(super) const WIND_U: Names = Names {
    what: "eastward wind",
    standard: &["eastward_wind", "x_wind"],
    names: &["u10", "uwnd", "u_wind"],
};
pub(super) const WIND_V: Names = Names {
    what: "northward wind",
    standard: &["northward_wind", "y_wind"],
    names: &["v10", "vwnd", "v_wind"],
};
pub(super) const LAT: Names = Names {
    what: "latitude",
    standard: &["latitude"],
    names: &["lat", "latitude", "nav_lat"],
};
pub(super) const LON: Names = Names {
    what: "longitude",
    standard: &["longitude"],
    names: &["lon", "longitude", "nav_lon"],
};
pub(super) const TIME: Names = Names {
    what: "time",
    standard: &["time"],
    names: &["time", "valid_time", "ocean_time"],
};

pub(super) struct Names {
    pub what: &'static str,
    pub standard: &'static [&'static str],
    pub names: &'static [&'static str],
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

pub(super) fn attr_string(var: &NcVariable, name: &str) -> Option<String> {
    match &var.attribute(name)?.value {
        NcAttrValue::Chars(s) => Some(s.trim_end_matches('\0').to_string()),
        NcAttrValue::Strings(v) => Some(v.join("")),
        _ => None,
    }
}

pub(super) fn attr_f64(var: &NcVariable, name: &str) -> Option<f64> {
    var.attribute(name)?.value.as_f64()
}

pub(super) fn attr_f64s(var: &NcVariable, name: &str) -> Vec<f64> {
    var.attribute(name)
        .and_then(|a| a.value.as_f64_vec())
        .unwrap_or_default()
}

fn dim_names(var: &NcVariable) -> Vec<String> {
    var.dimensions().iter().map(|d| d.name.clone()).collect()
}

/// The root group's variables; a file whose variable list cannot be decoded has none
/// (the caller then reports the quantity as missing, naming what the file has).
fn variables(file: &NcFile) -> &[NcVariable] {
    file.variables().unwrap_or(&[])
}

pub(super) fn find<'f>(file: &'f NcFile, n: &Names) -> Option<&'f NcVariable> {
    let vars = variables(file);
    for sn in n.standard {
        if let Some(v) = vars
            .iter()
            .find(|v| attr_string(v, "standard_name").as_deref() == Some(sn))
        {
            return Some(v);
        }
    }
    n.names
        .iter()
        .find_map(|name| vars.iter().find(|v| v.name().eq_ignore_ascii_case(name)))
}

pub(super) fn require<'f>(
    file: &'f NcFile,
    n: &Names,
    path: &Path,
) -> Result<&'f NcVariable, ForcingError> {
    if let Err(source) = file.variables() {
        return Err(ForcingError::Read {
            path: path.into(),
            variable: n.what.into(),
            source,
        });
    }
    find(file, n).ok_or_else(|| ForcingError::MissingVariable {
        path: path.into(),
        what: n.what,
        tried: n.tried(),
        present: variables(file)
            .iter()
            .map(|v| v.name())
            .collect::<Vec<_>>()
            .join(", "),
    })
}

fn read_error(var: &NcVariable, path: &Path, source: netcdf_reader::Error) -> ForcingError {
    ForcingError::Read {
        path: path.into(),
        variable: var.name().into(),
        source,
    }
}

/// Values of a numeric variable as `f64`, row-major; `expect` is the element count
/// the caller indexes (a mismatch is reported, never indexed out of bounds).
fn checked(
    var: &NcVariable,
    path: &Path,
    got: netcdf_reader::Result<Vec<f64>>,
    expect: usize,
) -> Result<Vec<f64>, ForcingError> {
    let v = got.map_err(|e| read_error(var, path, e))?;
    if v.len() != expect {
        return Err(read_error(
            var,
            path,
            netcdf_reader::Error::InvalidData(format!(
                "{} values read where the dimensions give {expect}",
                v.len()
            )),
        ));
    }
    Ok(v)
}

pub(super) fn read_all(
    file: &NcFile,
    var: &NcVariable,
    path: &Path,
) -> Result<Vec<f64>, ForcingError> {
    let n: usize = var.dimensions().iter().map(|d| d.size as usize).product();
    let got = file
        .read_variable_as_f64(var.name())
        .map(|a| a.iter().copied().collect());
    checked(var, path, got, n)
}

/// A 1-D coordinate and the dimension it runs along. `along` is 0 for latitude of a
/// 2-D `(y, x)` coordinate and 1 for longitude.
pub(super) fn coordinate(
    file: &NcFile,
    var: &NcVariable,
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
    if dims.is_empty() || dims.len() > 2 {
        return Err(err(format!(
            "has {} dimensions; expected 1 or 2",
            dims.len()
        )));
    }
    if dims.iter().any(|d| d.size == 0) {
        return Err(err("is empty".into()));
    }
    let all = read_all(file, var, path)?;
    match dims.len() {
        1 => Ok((dims[0].name.clone(), all)),
        _ => {
            let (ny, nx) = (dims[0].size as usize, dims[1].size as usize);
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
            Ok((dims[along].name.clone(), line))
        }
    }
}

/// Scenario seconds of the time coordinate, and its dimension's name.
pub(super) fn time_axis(
    file: &NcFile,
    var: &NcVariable,
    path: &Path,
    epoch: &Epoch,
) -> Result<(String, Vec<f64>), ForcingError> {
    let err = |reason: String| ForcingError::TimeAxis {
        path: path.into(),
        variable: var.name().into(),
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
    let raw = read_all(file, var, path)?;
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
    let secs = raw
        .iter()
        .map(|&v| epoch.scenario_seconds(u.to_unix(v)))
        .collect();
    Ok((var.dimensions()[0].name.clone(), secs))
}

/// Read `var` over time `k0..k0+n_t`, lat `j0..=j1`, lon `i0..=i1`, first level of any
/// other dimension; unpack; NaN for missing. Output `[k][j][i]` padded to
/// `(j1 − j0 + 2) × (i1 − i0 + 2)` (the padding, never weighted, is NaN).
pub(super) fn read_block(
    file: &NcFile,
    var: &NcVariable,
    path: &Path,
    time: (&str, usize, usize),
    lat: (&str, usize, usize),
    lon: (&str, usize, usize),
    notes: &mut Vec<String>,
) -> Result<Vec<f64>, ForcingError> {
    let dims = var.dimensions();
    let names = dim_names(var);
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
        if (start[k] + count[k]) as u64 > d.size {
            return Err(ForcingError::Coordinate {
                path: path.into(),
                what: format!("`{}`", var.name()),
                reason: format!(
                    "dimension `{}` has length {}, shorter than its coordinate variable",
                    d.name, d.size
                ),
            });
        }
        if k != pt && k != pj && k != pi {
            notes.push(format!(
                "{}: `{}` has dimension `{}` of length {}; the first level is taken",
                path.display(),
                var.name(),
                d.name,
                d.size
            ));
        }
    }
    let selection = NcSliceInfo {
        selections: start
            .iter()
            .zip(&count)
            .map(|(&s, &c)| NcSliceInfoElem::Slice {
                start: s as u64,
                end: (s + c) as u64,
                step: 1,
            })
            .collect(),
    };
    let got = file
        .read_variable_slice_as_f64(var.name(), &selection)
        .map(|a| a.iter().copied().collect());
    let raw = checked(var, path, got, count.iter().product())?;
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
pub(super) fn default_fill(var: &NcVariable) -> Option<f64> {
    Some(match var.dtype() {
        NcType::Float | NcType::Double => 9.969_209_968_386_869e36,
        NcType::Short => -32767.0,
        NcType::Int => -2_147_483_647.0,
        NcType::Byte => -127.0,
        _ => return None,
    })
}
