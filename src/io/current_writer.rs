//! Writing a CF-1.8 current (or wind) file as ocean services publish them: dimensions
//! `time, [depth,] lat, lon`; `time` (`units = "seconds since …"`, `standard_name =
//! time`, `calendar = standard`), `lat`/`lon` (`degrees_north`/`degrees_east`);
//! `uo`/`vo` (`eastward_/northward_sea_water_velocity`, `m s-1`) or `u10`/`v10`
//! (`eastward_/northward_wind`), packed as `i16` with `scale_factor`, `add_offset` and
//! `_FillValue = −32767` ([`Packing::I16`]) or plain `f32` ([`Packing::F32`]).
//! NaN in the input is written as the fill value. The file is NetCDF-3 64-bit offset,
//! written in pure Rust ([`super::nc_out`]). Used by the tests and by the example
//! generator; [`super::netcdf_reader`] reads it back.
use super::nc_out::write_netcdf_atomic;
pub use super::nc_out::CfWriteError;
use crate::geo::{Epoch, LocalFrame};
use crate::process::FlowField;
use std::path::Path;

/// Fill value of packed `i16` data (the NetCDF default short fill).
pub const I16_FILL: i16 = -32767;
/// Largest packed magnitude used (leaves room below the fill value).
const I16_RANGE: f64 = 32000.0;
/// Fill value of `f32`/`f64` data (the NetCDF default).
pub const FLOAT_FILL: f64 = 9.969_209_968_386_869e36;

/// A vector field on a lat/lon/time grid, east/north components, `[k][j][i]`.
#[derive(Clone, Debug)]
pub struct VectorGrid {
    /// Latitudes (degrees north), strictly monotonic.
    pub lat: Vec<f64>,
    /// Longitudes (degrees east), −180…180 or 0…360, strictly monotonic.
    pub lon: Vec<f64>,
    /// Time values in `time_units`.
    pub time: Vec<f64>,
    /// CF time units, e.g. `seconds since 2026-12-14 10:00:00`.
    pub time_units: String,
    /// A depth (m) for a length-1 `depth` dimension, as 3-D ocean products have.
    pub depth: Option<f64>,
    /// Eastward component (m s⁻¹), NaN = missing.
    pub u: Vec<f64>,
    /// Northward component (m s⁻¹), NaN = missing.
    pub v: Vec<f64>,
}

/// Current (`uo`, `vo`) or wind (`u10`, `v10`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum VectorKind {
    Current,
    Wind,
}

/// How the components are stored.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Packing {
    /// `i16` with `scale_factor`/`add_offset` chosen from the data range.
    I16,
    /// Plain `f32`.
    F32,
}

/// Packing parameters of one component.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pack {
    pub scale_factor: f64,
    pub add_offset: f64,
}

/// Packing that maps the finite range of `data` into ±32000.
pub fn pack_for(data: &[f64]) -> Pack {
    let (lo, hi) = data
        .iter()
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        });
    if !lo.is_finite() {
        return Pack {
            scale_factor: 1.0,
            add_offset: 0.0,
        };
    }
    let half = 0.5 * (hi - lo);
    Pack {
        scale_factor: if half > 0.0 { half / I16_RANGE } else { 1e-6 },
        add_offset: 0.5 * (hi + lo),
    }
}

impl VectorGrid {
    /// Sample a field given in grid metres/components at the lat/lon nodes, as a data
    /// provider would publish it: `u, v` east/north at `(lat_j, lon_i)`, at scenario
    /// times `times` (s), with time units `seconds since <epoch>`.
    pub fn sample(
        field: &dyn FlowField,
        frame: &LocalFrame,
        lat: Vec<f64>,
        lon: Vec<f64>,
        times: &[f64],
        epoch: &Epoch,
    ) -> Self {
        let mut u = Vec::with_capacity(times.len() * lat.len() * lon.len());
        let mut v = Vec::with_capacity(u.capacity());
        for &t in times {
            for &la in &lat {
                for &lo in &lon {
                    let a = field.velocity(t, frame.to_local(la, lo));
                    let en = frame.velocity_to_east_north(la, lo, a);
                    u.push(en[0]);
                    v.push(en[1]);
                }
            }
        }
        Self {
            lat,
            lon,
            time: times.to_vec(),
            time_units: format!("seconds since {}", epoch.to_cf_string()),
            depth: None,
            u,
            v,
        }
    }
}

/// Write a current file (`uo`, `vo`); returns the packing of `u` and `v` (`None` for
/// [`Packing::F32`]).
pub fn write_current_netcdf(
    path: &Path,
    grid: &VectorGrid,
    packing: Packing,
) -> Result<Option<[Pack; 2]>, CfWriteError> {
    write_vector_netcdf(path, grid, VectorKind::Current, packing)
}

/// Write a current or wind file.
pub fn write_vector_netcdf(
    path: &Path,
    g: &VectorGrid,
    kind: VectorKind,
    packing: Packing,
) -> Result<Option<[Pack; 2]>, CfWriteError> {
    let n = g.time.len() * g.lat.len() * g.lon.len();
    if g.u.len() != n || g.v.len() != n {
        return Err(CfWriteError::Invalid {
            path: path.into(),
            reason: format!(
                "u has {} and v {} values; time × lat × lon = {n}",
                g.u.len(),
                g.v.len()
            ),
        });
    }
    let (names, standard, long) = match kind {
        VectorKind::Current => (
            ["uo", "vo"],
            [
                "eastward_sea_water_velocity",
                "northward_sea_water_velocity",
            ],
            ["Eastward current velocity", "Northward current velocity"],
        ),
        VectorKind::Wind => (
            ["u10", "v10"],
            ["eastward_wind", "northward_wind"],
            ["Eastward wind at 10 m", "Northward wind at 10 m"],
        ),
    };
    let packs = [pack_for(&g.u), pack_for(&g.v)];
    write_netcdf_atomic(path, |f| {
        f.add_dimension("time", g.time.len())?;
        f.add_dimension("lat", g.lat.len())?;
        f.add_dimension("lon", g.lon.len())?;
        let mut dims = vec!["time"];
        if let Some(d) = g.depth {
            f.add_dimension("depth", 1)?;
            let mut dv = f.add_variable::<f64>("depth", &["depth"])?;
            dv.put_attribute("standard_name", "depth")?;
            dv.put_attribute("units", "m")?;
            dv.put_attribute("positive", "down")?;
            dv.put_values(&[d])?;
            dims.push("depth");
        }
        dims.extend(["lat", "lon"]);
        f.add_attribute("Conventions", "CF-1.8")?;
        f.add_attribute("title", "spillsense forcing file")?;
        f.add_attribute("source", "spillsense (synthetic)")?;
        let mut t = f.add_variable::<f64>("time", &["time"])?;
        t.put_attribute("standard_name", "time")?;
        t.put_attribute("units", g.time_units.as_str())?;
        t.put_attribute("calendar", "standard")?;
        t.put_attribute("axis", "T")?;
        t.put_values(&g.time)?;
        for (name, sn, units, axis, vals) in [
            ("lat", "latitude", "degrees_north", "Y", &g.lat),
            ("lon", "longitude", "degrees_east", "X", &g.lon),
        ] {
            let mut c = f.add_variable::<f64>(name, &[name])?;
            c.put_attribute("standard_name", sn)?;
            c.put_attribute("units", units)?;
            c.put_attribute("axis", axis)?;
            c.put_values(vals)?;
        }
        for k in 0..2 {
            let data = if k == 0 { &g.u } else { &g.v };
            match packing {
                Packing::I16 => {
                    let p = packs[k];
                    let mut var = f.add_variable::<i16>(names[k], &dims)?;
                    var.set_fill_value(I16_FILL)?;
                    var.put_attribute("standard_name", standard[k])?;
                    var.put_attribute("long_name", long[k])?;
                    var.put_attribute("units", "m s-1")?;
                    var.put_attribute("scale_factor", p.scale_factor)?;
                    var.put_attribute("add_offset", p.add_offset)?;
                    let raw: Vec<i16> = data
                        .iter()
                        .map(|&x| {
                            if x.is_finite() {
                                ((x - p.add_offset) / p.scale_factor)
                                    .round()
                                    .clamp(-I16_RANGE, I16_RANGE)
                                    as i16
                            } else {
                                I16_FILL
                            }
                        })
                        .collect();
                    var.put_values(&raw)?;
                }
                Packing::F32 => {
                    let mut var = f.add_variable::<f32>(names[k], &dims)?;
                    var.set_fill_value(FLOAT_FILL as f32)?;
                    var.put_attribute("standard_name", standard[k])?;
                    var.put_attribute("long_name", long[k])?;
                    var.put_attribute("units", "m s-1")?;
                    let raw: Vec<f32> = data
                        .iter()
                        .map(|&x| {
                            if x.is_finite() {
                                x as f32
                            } else {
                                FLOAT_FILL as f32
                            }
                        })
                        .collect();
                    var.put_values(&raw)?;
                }
            }
        }
        Ok(())
    })?;
    Ok((packing == Packing::I16).then_some(packs))
}
