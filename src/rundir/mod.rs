//! The run directory: the files `run`, `compare`, `live` and `replay` write and
//! `serve`, `export-mission` and the sweeps read, in one place below every writer and
//! reader (so `live` and `serve` need nothing from `app`).
//!
//! - `fields.rs`: `fields.json` and `frames.jsonl`, the map's fields, their recorder,
//!   writer and (incremental) reader.
//! - `estimates.rs`: `estimate.nc` and `tracks.nc` (CF-1.8) and their recorder.
//! - `plans.rs`: `plans.csv`, one schema for every writer, and its reader (which still
//!   reads the older layouts).
//! - `tables.rs`: `timeseries.csv` positions read back.
mod estimates;
mod fields;
mod plans;
mod tables;

pub use estimates::{write_estimates, write_estimates_created, EstimateRecorder};
pub use fields::{
    read_fields, read_new_frames, AreasDoc, FieldFrame, FieldLog, FieldsDoc, FieldsWriter, GeoDoc,
    GridDoc, StepSeries, Units, FIELDS_FILE, FIELDS_FORMAT, FRAMES_FILE,
};
pub use plans::{
    plan_lines, plans_header, read_plan_rows, read_plans, PlanAreas, PlanRow, PLANS_FILE,
    PLANS_HEADER,
};
pub use tables::{read_flown, Timed};

/// What reading or writing a run directory's file can fail with.
#[derive(Debug, thiserror::Error)]
pub enum RunDirError {
    /// A file or a setting that does not hold what it must (names the file, line and
    /// column, or the key).
    #[error("{0}")]
    Invalid(String),
    /// The folder of the outputs that could not be made.
    #[error("writing {path}: {source}")]
    Dir {
        path: std::path::PathBuf,
        source: std::io::Error,
    },
    /// An output file that could not be written.
    #[error("writing {path}: {source}")]
    Write {
        path: std::path::PathBuf,
        source: std::io::Error,
    },
    /// A CF-NetCDF output that could not be written.
    #[cfg(feature = "netcdf")]
    #[error("writing {0}")]
    Netcdf(#[source] crate::io::cf_writer::CfWriteError),
    /// A table that does not parse (names the file, line and column).
    #[error(transparent)]
    Csv(#[from] crate::io::csv_table::CsvError),
    /// A `[geo]` value out of range (names the key).
    #[error(transparent)]
    Geo(#[from] crate::field_error::FieldError),
}
