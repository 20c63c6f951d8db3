//! A leaking ship's track `ξ(t)` from a CSV of AIS positions.
//!
//! Format: comma-separated with a header line, read with the `csv` crate: fields may be
//! quoted (`""` inside quotes is a quote; commas and newlines may be quoted), a UTF-8
//! byte-order mark, CRLF line ends and empty lines are allowed, spaces around fields
//! are dropped. Column names are matched case-insensitively:
//!
//! | column    | accepted names                                        |
//! |-----------|-------------------------------------------------------|
//! | time      | `time`, `timestamp`, `basedatetime`, `datetime`, `t`  |
//! | MMSI      | `mmsi`                                                |
//! | latitude  | `lat`, `latitude`                                     |
//! | longitude | `lon`, `lng`, `long`, `longitude`                     |
//!
//! Times are ISO 8601, UTC unless an offset is given (`2026-12-14T10:00:00Z`,
//! `2026-12-14 10:00:00`, `2026-12-14T12:00:00+02:00`, see [`crate::geo::Epoch`]) or
//! numbers of seconds, read as [`NumericTime`] says. Rows of
//! other MMSIs are ignored; rows with the AIS "not available" position (lat 91 or
//! lon 181) are skipped and counted. The rows are sorted by time; of several rows with
//! the same time the first in the file is kept. Positions become grid metres through
//! the [`LocalFrame`], times scenario seconds through the epoch.
use std::path::{Path, PathBuf};

use csv::StringRecord;
use serde::Deserialize;

use super::csv_table::{CsvError, Table};
use crate::geo::{parse_datetime, Epoch, LocalFrame};
use crate::process::WaypointTrack;

const TIME_NAMES: &[&str] = &["time", "timestamp", "basedatetime", "datetime", "t"];
const MMSI_NAMES: &[&str] = &["mmsi"];
const LAT_NAMES: &[&str] = &["lat", "latitude"];
const LON_NAMES: &[&str] = &["lon", "lng", "long", "longitude"];

/// How a numeric time value is read.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum NumericTime {
    /// Seconds since 1970-01-01T00:00:00Z (the usual AIS `timestamp`).
    #[default]
    UnixSeconds,
    /// Already scenario seconds.
    ScenarioSeconds,
}

/// What to read.
#[derive(Clone, Copy, Debug)]
pub struct AisQuery<'a> {
    pub mmsi: u64,
    pub frame: &'a LocalFrame,
    pub epoch: Epoch,
    pub numeric_time: NumericTime,
}

/// The track and what was done to get it.
#[derive(Clone, Debug)]
pub struct AisTrack {
    pub track: WaypointTrack,
    /// Rows of this MMSI used.
    pub rows: usize,
    /// Rows dropped because another row had the same time.
    pub duplicate_times: usize,
    /// Rows skipped for the AIS "not available" position.
    pub unavailable: usize,
}

#[derive(Debug, thiserror::Error)]
pub enum AisError {
    #[error("cannot read AIS file {path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path}: no {what} column (accepted names, any case: {accepted})")]
    MissingColumn {
        path: PathBuf,
        what: &'static str,
        accepted: String,
    },
    #[error("{path}: line {line}, column `{column}`: {reason}")]
    BadValue {
        path: PathBuf,
        line: usize,
        column: String,
        reason: String,
    },
    #[error(
        "{path}: no rows for MMSI {mmsi} among {rows} data rows; MMSIs in the file: {present}"
    )]
    NoRows {
        path: PathBuf,
        mmsi: u64,
        rows: usize,
        present: String,
    },
}

fn column(
    table: &Table,
    names: &[&str],
    what: &'static str,
    path: &Path,
) -> Result<usize, AisError> {
    table.column(names).ok_or_else(|| AisError::MissingColumn {
        path: path.into(),
        what,
        accepted: names.join(", "),
    })
}

impl From<CsvError> for AisError {
    fn from(e: CsvError) -> Self {
        AisError::BadValue {
            path: e.path,
            line: e.line.unwrap_or(0) as usize,
            column: e.column.unwrap_or_else(|| "(row)".into()),
            reason: e.reason,
        }
    }
}

/// One record, its columns renamed to these names (any accepted name, any case).
#[derive(Deserialize)]
struct Record {
    time: String,
    mmsi: String,
    lat: String,
    lon: String,
}

/// Read the track of one MMSI from an AIS CSV file.
pub fn read_ais_track(path: &Path, q: &AisQuery) -> Result<AisTrack, AisError> {
    let text = std::fs::read_to_string(path).map_err(|source| AisError::Io {
        path: path.into(),
        source,
    })?;
    parse_ais_track(&text, path, q)
}

/// The MMSIs of an AIS CSV file, in the order they first appear (`spillsense init`
/// takes one source per ship that crosses the area).
pub fn list_mmsis(path: &Path) -> Result<Vec<u64>, AisError> {
    let text = std::fs::read_to_string(path).map_err(|source| AisError::Io {
        path: path.into(),
        source,
    })?;
    let table = Table::parse(&text, path, true)?;
    let cm = column(&table, MMSI_NAMES, "MMSI", path)?;
    let mut out = Vec::new();
    for (line, rec) in &table.rows {
        let v = rec.get(cm).unwrap_or("");
        let mmsi: u64 = v.parse().map_err(|_| {
            AisError::from(table.error(*line, Some(cm), format!("`{v}` is not an MMSI number")))
        })?;
        if !out.contains(&mmsi) {
            out.push(mmsi);
        }
    }
    Ok(out)
}

/// [`read_ais_track`] on text already read (`path` names it in errors).
pub fn parse_ais_track(text: &str, path: &Path, q: &AisQuery) -> Result<AisTrack, AisError> {
    let table = Table::parse(text, path, true).map_err(|e| {
        if e.reason == "no header line" {
            AisError::MissingColumn {
                path: path.into(),
                what: "header",
                accepted: "a header line naming time, mmsi, lat, lon".into(),
            }
        } else {
            e.into()
        }
    })?;
    let ct = column(&table, TIME_NAMES, "time", path)?;
    let cm = column(&table, MMSI_NAMES, "MMSI", path)?;
    let cla = column(&table, LAT_NAMES, "latitude", path)?;
    let clo = column(&table, LON_NAMES, "longitude", path)?;
    // Deserialise by canonical names; other columns keep theirs and are ignored.
    let canonical: StringRecord = table
        .headers
        .iter()
        .enumerate()
        .map(|(i, h)| match i {
            _ if i == ct => "time",
            _ if i == cm => "mmsi",
            _ if i == cla => "lat",
            _ if i == clo => "lon",
            _ => h,
        })
        .collect();
    let records = table.deserialize_with::<Record>(&canonical)?;
    let bad = |line: u64, c: usize, reason: String| -> AisError {
        table.error(line, Some(c), reason).into()
    };
    let rows = records.len();
    let mut unavailable = 0usize;
    let mut present: Vec<u64> = Vec::new();
    let mut samples: Vec<(f64, u64, [f64; 2])> = Vec::new();
    for (line, r) in records {
        let mmsi: u64 = r
            .mmsi
            .parse()
            .map_err(|_| bad(line, cm, format!("`{}` is not an MMSI number", r.mmsi)))?;
        if !present.contains(&mmsi) {
            present.push(mmsi);
        }
        if mmsi != q.mmsi {
            continue;
        }
        let num = |c: usize, s: &str| -> Result<f64, AisError> {
            s.parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| bad(line, c, format!("`{s}` is not a number")))
        };
        let (lat, lon) = (num(cla, &r.lat)?, num(clo, &r.lon)?);
        if lat == 91.0 || lon == 181.0 {
            unavailable += 1;
            continue;
        }
        if !(-90.0..=90.0).contains(&lat) {
            return Err(bad(line, cla, format!("latitude {lat} out of range")));
        }
        if !(-180.0..360.0).contains(&lon) {
            return Err(bad(line, clo, format!("longitude {lon} out of range")));
        }
        let ts = r.time.as_str();
        let t = match ts.parse::<f64>() {
            Ok(v) if v.is_finite() => match q.numeric_time {
                NumericTime::UnixSeconds => q.epoch.scenario_seconds(v),
                NumericTime::ScenarioSeconds => v,
            },
            _ => q
                .epoch
                .scenario_seconds(parse_datetime(ts).map_err(|e| bad(line, ct, e))?),
        };
        samples.push((t, line, q.frame.to_local(lat, lon)));
    }
    if samples.is_empty() {
        present.sort_unstable();
        let list = if present.is_empty() {
            "none".to_string()
        } else {
            present
                .iter()
                .map(u64::to_string)
                .collect::<Vec<_>>()
                .join(", ")
        };
        let extra = if unavailable > 0 {
            format!(" ({unavailable} of its rows had no position)")
        } else {
            String::new()
        };
        return Err(AisError::NoRows {
            path: path.into(),
            mmsi: q.mmsi,
            rows,
            present: format!("{list}{extra}"),
        });
    }
    samples.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    let used = samples.len();
    samples.dedup_by(|b, a| b.0 == a.0);
    let track = WaypointTrack {
        times: samples.iter().map(|s| s.0).collect(),
        points: samples.iter().map(|s| s.2).collect(),
    };
    Ok(AisTrack {
        track,
        rows: used,
        duplicate_times: used - samples.len(),
        unavailable,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn query(frame: &LocalFrame) -> AisQuery<'_> {
        AisQuery {
            mmsi: 257100001,
            frame,
            epoch: Epoch::parse("2026-12-14T10:00:00Z").unwrap(),
            numeric_time: NumericTime::UnixSeconds,
        }
    }

    fn frame() -> LocalFrame {
        LocalFrame::new(63.0, 8.0, 0.0)
    }

    #[test]
    fn quotes_bom_crlf_zones_and_trailing_lines() {
        let f = frame();
        let text = "\u{feff}MMSI,BaseDateTime,LAT,LON,VesselName\r\n\
            257100001,2026-12-14T10:00:00Z,63.0,8.0,\"Ship, with comma\"\r\n\
            257100002,2026-12-14T10:00:30Z,63.1,8.1,\"two\r\nlines\"\r\n\
            \"257100001\",\"2026-12-14T12:01:00+02:00\",63.001,8.0,x\r\n\
            257100001,2026-12-14T04:32:00.5-0530,63.002,8.0,\"say \"\"hi\"\"\"\r\n\
            \r\n\r\n";
        let r = parse_ais_track(text, Path::new("ais.csv"), &query(&f)).unwrap();
        assert_eq!(r.rows, 3);
        assert_eq!(r.track.times, [0.0, 60.0, 120.5]);
        let p = f.to_local(63.002, 8.0);
        assert_eq!(r.track.points[2], p);
    }

    #[test]
    fn errors_name_file_line_and_column() {
        let f = frame();
        let q = query(&f);
        let run = |t: &str| {
            parse_ais_track(t, Path::new("a.csv"), &q)
                .unwrap_err()
                .to_string()
        };
        let e = run(
            "mmsi,time,lat,lon\r\n257100001,2026-12-14T10:00:00Z,63,8\r\n\
             257100001,2026-12-14T10:00:00+2,6x,8\r\n",
        );
        assert_eq!(e, "a.csv: line 3, column `lat`: `6x` is not a number");
        let e = run("mmsi,time,lat,lon\n257100001,2026-12-14T25:00:00Z,63,8\n");
        assert!(
            e.starts_with("a.csv: line 2, column `time`: `2026-12-14T25:00:00Z`"),
            "{e}"
        );
        let e = run("mmsi,time,lat,lon\n257100001,2026-12-14T10:00:00 CET,63,8\n");
        assert!(e.contains("unknown time zone `CET`"), "{e}");
        let e = run("mmsi,time,lat,lon\n257100001,2026-12-14,63\n");
        assert!(
            e.starts_with("a.csv: line 2") && e.contains("3 fields"),
            "{e}"
        );
        let e = run("mmsi,time,lat\n257100001,2026-12-14,63\n");
        assert!(e.contains("no longitude column"), "{e}");
        let e = run("");
        assert!(e.contains("no header"), "{e}");
        let e = run("mmsi,time,lat,lon\n257100001,\"2026-12-14,63,8\n");
        assert!(e.starts_with("a.csv: line 2"), "{e}");
    }
}
