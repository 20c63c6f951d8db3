//! Results as CF-1.8 NetCDF (NetCDF-3 64-bit offset, written in pure Rust by
//! [`super::nc_out`]).
//!
//! **Estimate** ([`write_estimate_netcdf`]): dimensions `time, y, x` over the interior
//! nodes (`x_m = m h`, `y_n = n h`); coordinate variables `time` (`seconds since
//! <epoch>`), `y`, `x` (m, `projection_y/x_coordinate`); auxiliary `lat(y, x)`,
//! `lon(y, x)`; `concentration(time, y, x)` = `ĉ` (natural ordering unpacked onto
//! `[n][m]`) with `units`, `_FillValue`, `coordinates = "lat lon"`,
//! `ancillary_variables = "concentration_standard_error"`; and
//! `concentration_standard_error(time, y, x)` = `sqrt(max(0, diag P₃))`. With no grid
//! rotation a `crs` variable (`grid_mapping_name = azimuthal_equidistant`, WGS84) is
//! added and referenced by `grid_mapping`. Global attributes: `Conventions = CF-1.8`,
//! `title`, `history` (UTC creation time and command), `source`, `references`,
//! `scenario` (the scenario TOML) and `frame` ([`LocalFrame::frame_description`]).
//!
//! **Tracks** ([`write_tracks_netcdf`]): a CF trajectory file (`featureType =
//! trajectory`, incomplete multidimensional representation): dimensions `trajectory,
//! obs`; `trajectory(trajectory)` (`cf_role = trajectory_id`, the UAV index),
//! `time(trajectory, obs)`, `lat`, `lon`, `x`, `y`, padded with `_FillValue`.
//!
//! Both are written to a temporary name and renamed, so a failure leaves no file.
pub use super::current_writer::CfWriteError;
use super::current_writer::FLOAT_FILL;
use super::nc_out::{write_netcdf_atomic, NcError, NcOut};
use crate::geo::{Epoch, LocalFrame};
use crate::grid::Grid;
use std::path::Path;

/// Descriptive metadata of an output file.
#[derive(Clone, Copy, Debug)]
pub struct CfMetadata<'a> {
    pub title: &'a str,
    /// The command line that produced the file (for `history`).
    pub command: &'a str,
    pub source: &'a str,
    /// The scenario file's text, embedded as the global attribute `scenario`.
    pub scenario_toml: &'a str,
    /// Creation time for `history`, Unix s; `None`: now. A replayed run passes the
    /// original's, so that its files are byte-identical.
    pub created_unix_s: Option<u64>,
}

/// Estimated concentration and the diagonal of `P₃` at a sequence of times.
#[derive(Clone, Copy, Debug)]
pub struct EstimateSeries<'a, S: AsRef<[f64]>> {
    pub grid: Grid,
    /// Scenario times (s).
    pub times: &'a [f64],
    /// `ĉ` per time, natural ordering, length `N_x N_y`.
    pub estimate: &'a [S],
    /// `diag P₃` per time, natural ordering.
    pub variance: &'a [S],
    /// Units of `c` (`"g"` for literal source scaling, `"g m-2"` for per-area).
    pub units: &'a str,
}

/// One UAV's flown track: `(t, [x, y])`.
#[derive(Clone, Copy, Debug)]
pub struct TrackSeries<'a> {
    pub uav: usize,
    pub samples: &'a [(f64, [f64; 2])],
}

fn created_iso(at: Option<u64>) -> String {
    let s = at.map(|s| s as f64).unwrap_or_else(|| {
        std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_secs() as f64)
            .unwrap_or(0.0)
    });
    Epoch { unix_seconds: s }.to_iso8601()
}

fn globals(f: &mut NcOut, meta: &CfMetadata, frame: &LocalFrame) -> Result<(), NcError> {
    f.add_attribute("Conventions", "CF-1.8")?;
    f.add_attribute("title", meta.title)?;
    f.add_attribute(
        "history",
        format!(
            "{} created by: {}",
            created_iso(meta.created_unix_s),
            meta.command
        ),
    )?;
    f.add_attribute("source", meta.source)?;
    f.add_attribute(
        "references",
        "Grøtli, Haugen, Johansen, Imsland: Adaptive sampling for UAV sensor network in oil spill management",
    )?;
    f.add_attribute("scenario", meta.scenario_toml)?;
    f.add_attribute("frame", frame.frame_description())?;
    Ok(())
}

fn time_var(f: &mut NcOut, dims: &[&str], epoch: &Epoch, times: &[f64]) -> Result<(), NcError> {
    let mut t = f.add_variable::<f64>("time", dims)?;
    if dims.len() > 1 {
        t.set_fill_value(FLOAT_FILL)?;
    }
    t.put_attribute("standard_name", "time")?;
    t.put_attribute("long_name", "scenario time")?;
    t.put_attribute("units", format!("seconds since {}", epoch.to_cf_string()))?;
    t.put_attribute("calendar", "standard")?;
    t.put_attribute("axis", "T")?;
    t.put_values(times)?;
    Ok(())
}

/// Write the estimate and its standard error (see the module docs).
pub fn write_estimate_netcdf<S: AsRef<[f64]>>(
    path: &Path,
    series: &EstimateSeries<S>,
    frame: &LocalFrame,
    epoch: &Epoch,
    meta: &CfMetadata,
) -> Result<(), CfWriteError> {
    let g = series.grid;
    let ns = g.n_states();
    let nt = series.times.len();
    let invalid = |reason: String| CfWriteError::Invalid {
        path: path.into(),
        reason,
    };
    if series.estimate.len() != nt || series.variance.len() != nt {
        return Err(invalid(format!(
            "{nt} times but {} estimates and {} variances",
            series.estimate.len(),
            series.variance.len()
        )));
    }
    if let Some(k) = (0..nt).find(|&k| {
        series.estimate[k].as_ref().len() != ns || series.variance[k].as_ref().len() != ns
    }) {
        return Err(invalid(format!(
            "time {k}: estimate/variance lengths {}/{} differ from N_x N_y = {ns}",
            series.estimate[k].as_ref().len(),
            series.variance[k].as_ref().len()
        )));
    }
    // Natural ordering (n−1) N_x + (m−1) is already [y][x] with x fastest.
    let fin = |v: f64| if v.is_finite() { v } else { FLOAT_FILL };
    let conc: Vec<f64> = series
        .estimate
        .iter()
        .flat_map(|s| s.as_ref().iter().map(|&v| fin(v)))
        .collect();
    let stderr: Vec<f64> = series
        .variance
        .iter()
        .flat_map(|s| s.as_ref().iter().map(|&v| fin(v.max(0.0).sqrt())))
        .collect();
    let xs: Vec<f64> = (1..=g.nx).map(|m| m as f64 * g.h).collect();
    let ys: Vec<f64> = (1..=g.ny).map(|n| n as f64 * g.h).collect();
    let (mut lat, mut lon) = (Vec::with_capacity(ns), Vec::with_capacity(ns));
    for &y in &ys {
        for &x in &xs {
            let (la, lo) = frame.to_geodetic([x, y]);
            lat.push(la);
            lon.push(lo);
        }
    }
    let with_crs = frame.rotation_deg == 0.0;
    write_netcdf_atomic(path, |f| {
        f.add_dimension("time", nt)?;
        f.add_dimension("y", g.ny)?;
        f.add_dimension("x", g.nx)?;
        globals(f, meta, frame)?;
        time_var(f, &["time"], epoch, series.times)?;
        for (name, sn, axis, vals) in [
            ("y", "projection_y_coordinate", "Y", &ys),
            ("x", "projection_x_coordinate", "X", &xs),
        ] {
            let mut c = f.add_variable::<f64>(name, &[name])?;
            c.put_attribute("standard_name", sn)?;
            c.put_attribute(
                "long_name",
                format!("{name} in the local frame (see `frame`)"),
            )?;
            c.put_attribute("units", "m")?;
            c.put_attribute("axis", axis)?;
            c.put_values(vals)?;
        }
        for (name, sn, units, vals) in [
            ("lat", "latitude", "degrees_north", &lat),
            ("lon", "longitude", "degrees_east", &lon),
        ] {
            let mut c = f.add_variable::<f64>(name, &["y", "x"])?;
            c.put_attribute("standard_name", sn)?;
            c.put_attribute("units", units)?;
            c.put_values(vals)?;
        }
        if with_crs {
            let mut c = f.add_variable::<i32>("crs", &[])?;
            c.put_attribute("grid_mapping_name", "azimuthal_equidistant")?;
            c.put_attribute("latitude_of_projection_origin", frame.origin_lat)?;
            c.put_attribute("longitude_of_projection_origin", frame.origin_lon)?;
            c.put_attribute("false_easting", 0.0)?;
            c.put_attribute("false_northing", 0.0)?;
            c.put_attribute("semi_major_axis", 6_378_137.0)?;
            c.put_attribute("inverse_flattening", 298.257_223_563)?;
            c.put_values(&[0i32])?;
        }
        let vars = [
            (
                "concentration",
                "estimated oil concentration c_hat = z_hat + Psi theta_hat",
                &conc,
            ),
            (
                "concentration_standard_error",
                "standard error of the estimated concentration, sqrt(diag P3)",
                &stderr,
            ),
        ];
        for (k, (name, long, vals)) in vars.into_iter().enumerate() {
            let mut v = f.add_variable::<f64>(name, &["time", "y", "x"])?;
            v.set_fill_value(FLOAT_FILL)?;
            v.put_attribute("long_name", long)?;
            v.put_attribute("units", series.units)?;
            v.put_attribute("coordinates", "lat lon")?;
            if k == 0 {
                v.put_attribute("ancillary_variables", "concentration_standard_error")?;
            }
            if with_crs {
                v.put_attribute("grid_mapping", "crs")?;
            }
            v.put_values(vals)?;
        }
        Ok(())
    })
}

/// Write the UAV tracks as a CF trajectory file (see the module docs).
pub fn write_tracks_netcdf(
    path: &Path,
    tracks: &[TrackSeries],
    frame: &LocalFrame,
    epoch: &Epoch,
    meta: &CfMetadata,
) -> Result<(), CfWriteError> {
    if tracks.is_empty() {
        return Err(CfWriteError::Invalid {
            path: path.into(),
            reason: "no tracks".into(),
        });
    }
    let nobs = tracks
        .iter()
        .map(|t| t.samples.len())
        .max()
        .unwrap_or(0)
        .max(1);
    let nt = tracks.len();
    let mut cols = [(); 5].map(|_| vec![FLOAT_FILL; nt * nobs]);
    for (r, tr) in tracks.iter().enumerate() {
        for (k, (t, p)) in tr.samples.iter().enumerate() {
            let (la, lo) = frame.to_geodetic(*p);
            for (c, v) in [*t, la, lo, p[0], p[1]].into_iter().enumerate() {
                cols[c][r * nobs + k] = if v.is_finite() { v } else { FLOAT_FILL };
            }
        }
    }
    let ids: Vec<i32> = tracks.iter().map(|t| t.uav as i32).collect();
    let [time, lat, lon, xs, ys] = cols;
    write_netcdf_atomic(path, |f| {
        f.add_dimension("trajectory", nt)?;
        f.add_dimension("obs", nobs)?;
        globals(f, meta, frame)?;
        f.add_attribute("featureType", "trajectory")?;
        let mut id = f.add_variable::<i32>("trajectory", &["trajectory"])?;
        id.put_attribute("cf_role", "trajectory_id")?;
        id.put_attribute("long_name", "UAV index")?;
        id.put_values(&ids)?;
        time_var(f, &["trajectory", "obs"], epoch, &time)?;
        for (name, sn, units, vals) in [
            ("lat", "latitude", "degrees_north", &lat),
            ("lon", "longitude", "degrees_east", &lon),
        ] {
            let mut c = f.add_variable::<f64>(name, &["trajectory", "obs"])?;
            c.set_fill_value(FLOAT_FILL)?;
            c.put_attribute("standard_name", sn)?;
            c.put_attribute("units", units)?;
            c.put_values(vals)?;
        }
        for (name, vals) in [("x", &xs), ("y", &ys)] {
            let mut c = f.add_variable::<f64>(name, &["trajectory", "obs"])?;
            c.set_fill_value(FLOAT_FILL)?;
            c.put_attribute(
                "long_name",
                format!("{name} in the local frame (see `frame`)"),
            )?;
            c.put_attribute("units", "m")?;
            c.put_attribute("coordinates", "time lat lon")?;
            c.put_values(vals)?;
        }
        Ok(())
    })
}
