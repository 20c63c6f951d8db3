//! A leaking ship's track `ξ(t)` from a CSV of AIS positions.
//!
//! Format: comma-separated, a header line, double quotes around fields allowed (`""`
//! inside quotes is a quote). Column names are matched case-insensitively:
//!
//! | column    | accepted names                                        |
//! |-----------|-------------------------------------------------------|
//! | time      | `time`, `timestamp`, `basedatetime`, `datetime`, `t`  |
//! | MMSI      | `mmsi`                                                |
//! | latitude  | `lat`, `latitude`                                     |
//! | longitude | `lon`, `lng`, `long`, `longitude`                     |
//!
//! Times are ISO 8601 UTC (`2026-12-14T10:00:00Z`, `2026-12-14 10:00:00`, see
//! [`crate::geo::Epoch`]) or numbers of seconds, read as [`NumericTime`] says. Rows of
//! other MMSIs are ignored; rows with the AIS "not available" position (lat 91 or
//! lon 181) are skipped and counted. The rows are sorted by time; of several rows with
//! the same time the first in the file is kept. Positions become grid metres through
//! the [`LocalFrame`], times scenario seconds through the epoch.
use crate::geo::{parse_datetime, Epoch, LocalFrame};
use crate::process::WaypointTrack;
use std::path::{Path, PathBuf};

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

/// Split one CSV line into fields (quotes allowed).
fn split_csv(line: &str) -> Result<Vec<String>, String> {
    let mut out = Vec::new();
    let mut cur = String::new();
    let mut quoted = false;
    let mut chars = line.chars().peekable();
    while let Some(c) = chars.next() {
        match (quoted, c) {
            (true, '"') if chars.peek() == Some(&'"') => {
                cur.push('"');
                chars.next();
            }
            (true, '"') => quoted = false,
            (false, '"') if cur.trim().is_empty() => {
                cur.clear();
                quoted = true
            }
            (false, ',') => out.push(std::mem::take(&mut cur)),
            (_, c) => cur.push(c),
        }
    }
    if quoted {
        return Err("unterminated quote".into());
    }
    out.push(cur);
    Ok(out.into_iter().map(|s| s.trim().to_string()).collect())
}

fn column(
    header: &[String],
    names: &[&str],
    what: &'static str,
    path: &Path,
) -> Result<usize, AisError> {
    names
        .iter()
        .find_map(|n| header.iter().position(|h| h.eq_ignore_ascii_case(n)))
        .ok_or_else(|| AisError::MissingColumn {
            path: path.into(),
            what,
            accepted: names.join(", "),
        })
}

/// Read the track of one MMSI from an AIS CSV file.
pub fn read_ais_track(path: &Path, q: &AisQuery) -> Result<AisTrack, AisError> {
    let text = std::fs::read_to_string(path).map_err(|source| AisError::Io {
        path: path.into(),
        source,
    })?;
    parse_ais_track(&text, path, q)
}

/// [`read_ais_track`] on text already read (`path` names it in errors).
pub fn parse_ais_track(text: &str, path: &Path, q: &AisQuery) -> Result<AisTrack, AisError> {
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim_start_matches('\u{feff}')))
        .filter(|(_, l)| !l.trim().is_empty());
    let bad = |line, column: &str, reason: String| AisError::BadValue {
        path: path.into(),
        line,
        column: column.to_string(),
        reason,
    };
    let Some((hline, hdr)) = lines.next() else {
        return Err(AisError::MissingColumn {
            path: path.into(),
            what: "header",
            accepted: "a header line naming time, mmsi, lat, lon".into(),
        });
    };
    let header = split_csv(hdr).map_err(|e| bad(hline, "header", e))?;
    let ct = column(&header, TIME_NAMES, "time", path)?;
    let cm = column(&header, MMSI_NAMES, "MMSI", path)?;
    let cla = column(&header, LAT_NAMES, "latitude", path)?;
    let clo = column(&header, LON_NAMES, "longitude", path)?;
    let (mut rows, mut unavailable) = (0usize, 0usize);
    let mut present: Vec<u64> = Vec::new();
    let mut samples: Vec<(f64, usize, [f64; 2])> = Vec::new();
    for (line, l) in lines {
        rows += 1;
        let f = split_csv(l).map_err(|e| bad(line, "(row)", e))?;
        let get = |c: usize| -> Result<&str, AisError> {
            f.get(c).map(String::as_str).ok_or_else(|| {
                bad(
                    line,
                    &header[c],
                    format!(
                        "the row has {} fields, the header {}",
                        f.len(),
                        header.len()
                    ),
                )
            })
        };
        let ms = get(cm)?;
        let mmsi: u64 = ms
            .parse()
            .map_err(|_| bad(line, &header[cm], format!("`{ms}` is not an MMSI number")))?;
        if !present.contains(&mmsi) {
            present.push(mmsi);
        }
        if mmsi != q.mmsi {
            continue;
        }
        let num = |c: usize| -> Result<f64, AisError> {
            let s = get(c)?;
            s.parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| bad(line, &header[c], format!("`{s}` is not a number")))
        };
        let (lat, lon) = (num(cla)?, num(clo)?);
        if lat == 91.0 || lon == 181.0 {
            unavailable += 1;
            continue;
        }
        if !(-90.0..=90.0).contains(&lat) {
            return Err(bad(
                line,
                &header[cla],
                format!("latitude {lat} out of range"),
            ));
        }
        if !(-180.0..360.0).contains(&lon) {
            return Err(bad(
                line,
                &header[clo],
                format!("longitude {lon} out of range"),
            ));
        }
        let ts = get(ct)?;
        let t = match ts.parse::<f64>() {
            Ok(v) if v.is_finite() => match q.numeric_time {
                NumericTime::UnixSeconds => q.epoch.scenario_seconds(v),
                NumericTime::ScenarioSeconds => v,
            },
            _ => q
                .epoch
                .scenario_seconds(parse_datetime(ts).map_err(|e| bad(line, &header[ct], e))?),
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
    use super::split_csv;

    #[test]
    fn csv_quotes() {
        assert_eq!(
            split_csv(r#"a, "b,c" ,"d""e",,"#).unwrap(),
            vec!["a", "b,c", "d\"e", "", ""]
        );
        assert!(split_csv(r#"a,"b"#).is_err());
    }
}
