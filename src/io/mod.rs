//! Real-world inputs and outputs.
//!
//! - [`ais`]: a source track from a CSV of AIS positions.
//! - [`mission`]: UAV missions as QGroundControl `.plan`, `QGC WPL 110` and GeoJSON.
//!
//! The NetCDF modules are pure Rust (the `netcdf-reader` and `netcdf-writer` crates;
//! no libnetcdf or HDF5 library is linked):
//!
//! - `netcdf_reader` (feature `netcdf`): currents and wind from CF-NetCDF, resampled
//!   onto a [`crate::process::GriddedFlow`] in the local frame.
//! - `current_writer` (feature `netcdf`): a CF current/wind file (tests, examples).
//! - `cf_writer` (feature `netcdf`): the estimate and its standard error, and the UAV
//!   tracks, as CF-1.8 NetCDF.
//! - `nc_out` (feature `netcdf`): the NetCDF-3 64-bit offset encoder both writers use.
//!
//! Every file is written to a temporary name in its folder and renamed into place, so
//! a failure leaves no half-written file.
pub mod ais;
mod atomic;
mod cf_time;
pub mod csv_table;
pub mod mission;
#[cfg_attr(not(feature = "netcdf"), allow(dead_code))]
mod resample;

#[cfg(feature = "netcdf")]
mod cf_vars;
#[cfg(feature = "netcdf")]
pub mod cf_writer;
#[cfg(feature = "netcdf")]
pub mod current_writer;
#[cfg(feature = "netcdf")]
mod nc_out;
#[cfg(feature = "netcdf")]
mod netcdf_axes;
#[cfg(feature = "netcdf")]
pub mod netcdf_reader;

pub use atomic::temp_path;
pub use cf_time::{calendar_supported, CfTimeUnits};
pub use resample::FillPolicy;
