//! Reading and writing CSV tables with the `csv` crate, with errors that name the file,
//! the line and the column.
//!
//! Reading: a header line, then records; fields may be quoted (`"a,b"`, `"say ""hi"""`,
//! a newline inside quotes), a UTF-8 byte-order mark at the start is dropped, lines may
//! end in LF or CRLF, and empty lines (also trailing ones) are skipped. A record whose
//! field count differs from the header's is an error naming its line.
//!
//! Writing: LF line ends, quotes only where a field needs them; numbers formatted by the
//! caller (see [`Shortest`]), so an output is byte-for-byte what the format promises.
use std::fmt;
use std::path::{Path, PathBuf};

use csv::{StringRecord, Trim};
use serde::de::DeserializeOwned;
use serde::{Serialize, Serializer};

/// A CSV error: file, line (1-based, where the record starts) and column when known.
#[derive(Debug, Clone, PartialEq)]
pub struct CsvError {
    pub path: PathBuf,
    pub line: Option<u64>,
    pub column: Option<String>,
    pub reason: String,
}

impl fmt::Display for CsvError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.path.display())?;
        if let Some(l) = self.line {
            write!(f, ": line {l}")?;
        }
        if let Some(c) = &self.column {
            write!(f, ", column `{c}`")?;
        }
        write!(f, ": {}", self.reason)
    }
}

impl std::error::Error for CsvError {}

/// A parsed table: the header and the non-empty records with their line numbers.
#[derive(Debug, Clone)]
pub struct Table {
    pub path: PathBuf,
    pub headers: StringRecord,
    pub rows: Vec<(u64, StringRecord)>,
}

impl Table {
    /// Parse `text` (read from `path`, which names it in errors). With `trim`, spaces
    /// around fields and header names are removed. A file without a header line is an
    /// error.
    pub fn parse(text: &str, path: &Path, trim: bool) -> Result<Self, CsvError> {
        let mut rd = csv::ReaderBuilder::new()
            .trim(if trim { Trim::All } else { Trim::None })
            .from_reader(text.as_bytes());
        let headers = rd
            .headers()
            .map_err(|e| from_csv(text, path, None, e))?
            .clone();
        let mut rows = Vec::new();
        let mut rec = StringRecord::new();
        loop {
            match rd.read_record(&mut rec) {
                Ok(false) => break,
                Ok(true) => {
                    // A line of blanks only (with `trim`) counts as empty.
                    if rec.iter().all(str::is_empty) && (trim || rec.len() == 1) {
                        continue;
                    }
                    let line = rec.position().map_or(0, |p| line_at(text, p));
                    rows.push((line, rec.clone()));
                }
                Err(e) => return Err(from_csv(text, path, Some(&headers), e)),
            }
        }
        if headers.iter().all(str::is_empty) {
            return Err(CsvError {
                path: path.into(),
                line: Some(1),
                column: None,
                reason: "no header line".into(),
            });
        }
        Ok(Self {
            path: path.into(),
            headers,
            rows,
        })
    }

    /// Index of the first of `names` (any case) among the header's columns.
    pub fn column(&self, names: &[&str]) -> Option<usize> {
        names
            .iter()
            .find_map(|n| self.headers.iter().position(|h| h.eq_ignore_ascii_case(n)))
    }

    /// An error at `line`, in column `col` (an index of the header).
    pub fn error(&self, line: u64, col: Option<usize>, reason: impl Into<String>) -> CsvError {
        CsvError {
            path: self.path.clone(),
            line: Some(line),
            column: col.map(|c| self.headers.get(c).unwrap_or("?").to_string()),
            reason: reason.into(),
        }
    }

    /// Every record as a `T`, matched to the header by field name (serde); a field that
    /// does not parse is an error naming its line, its column and its text.
    pub fn deserialize<T: DeserializeOwned>(&self) -> Result<Vec<(u64, T)>, CsvError> {
        self.deserialize_with(&self.headers)
    }

    /// [`Table::deserialize`] with other header names (e.g. normalised aliases).
    pub fn deserialize_with<T: DeserializeOwned>(
        &self,
        headers: &StringRecord,
    ) -> Result<Vec<(u64, T)>, CsvError> {
        self.rows
            .iter()
            .map(|(line, rec)| {
                rec.deserialize::<T>(Some(headers))
                    .map(|v| (*line, v))
                    .map_err(|e| self.row_error(*line, rec, e))
            })
            .collect()
    }

    fn row_error(&self, line: u64, rec: &StringRecord, e: csv::Error) -> CsvError {
        match e.kind() {
            csv::ErrorKind::Deserialize { err, .. } => {
                let col = err.field().map(|f| f as usize);
                let text = col.and_then(|c| rec.get(c)).unwrap_or("");
                let why = match err.kind() {
                    csv::DeserializeErrorKind::ParseFloat(_) => {
                        format!("`{text}` is not a number")
                    }
                    csv::DeserializeErrorKind::ParseInt(_) => {
                        format!("`{text}` is not a whole number (or out of range)")
                    }
                    k => format!("`{text}`: {k}"),
                };
                self.error(line, col, why)
            }
            _ => CsvError {
                path: self.path.clone(),
                line: Some(line),
                column: None,
                reason: e.to_string(),
            },
        }
    }
}

/// Read `path` and [`Table::parse`] it.
pub fn read_table(path: &Path, trim: bool) -> Result<Table, CsvError> {
    let text = std::fs::read_to_string(path).map_err(|e| CsvError {
        path: path.into(),
        line: None,
        column: None,
        reason: format!("cannot read: {e}"),
    })?;
    Table::parse(&text, path, trim)
}

/// The line (1-based) of the record that starts at `p`. The `csv` crate's own line count
/// lags by one after a CRLF (it places the record before the `\n`), so count here: skip
/// the line ends before the record, then count the `\n` before it.
fn line_at(text: &str, p: &csv::Position) -> u64 {
    let b = text.as_bytes();
    let mut at = (p.byte() as usize).min(b.len());
    while at < b.len() && (b[at] == b'\n' || b[at] == b'\r') {
        at += 1;
    }
    1 + b[..at].iter().filter(|&&c| c == b'\n').count() as u64
}

fn from_csv(text: &str, path: &Path, headers: Option<&StringRecord>, e: csv::Error) -> CsvError {
    let mut out = CsvError {
        path: path.into(),
        line: e.position().map(|p| line_at(text, p)),
        column: None,
        reason: e.to_string(),
    };
    match e.kind() {
        csv::ErrorKind::UnequalLengths {
            pos,
            expected_len,
            len,
        } => {
            out.line = pos.as_ref().map(|p| line_at(text, p));
            out.reason = format!("the row has {len} fields, the header {expected_len}");
        }
        csv::ErrorKind::Utf8 { pos, err } => {
            out.line = pos.as_ref().map(|p| line_at(text, p));
            out.column = headers.and_then(|h| h.get(err.field())).map(str::to_string);
            out.reason = "not valid UTF-8".into();
        }
        _ => {}
    }
    out
}

/// An `f64` written as Rust's `Display` writes it: the shortest decimal that reads back
/// to the same value (`0.1`, `1`, `1e-7` is `0.0000001`), so parse-and-print is the
/// identity. (The `csv` crate's own float format differs, e.g. `1.0`.)
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Shortest(pub f64);

impl Serialize for Shortest {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(&self.0)
    }
}

/// An `f64` in Rust's `{:e}` format (`1.5e0`, `-2e-3`), shortest round-trip mantissa.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sci(pub f64);

impl Serialize for Sci {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(&format_args!("{:e}", self.0))
    }
}

/// A CSV writer into memory: `header` first (also for no rows), then one record per
/// [`CsvText::row`] (serde, in field order) or [`CsvText::record`].
pub struct CsvText {
    w: csv::Writer<Vec<u8>>,
}

impl CsvText {
    pub fn new<I, S>(header: I) -> Self
    where
        I: IntoIterator<Item = S>,
        S: AsRef<[u8]>,
    {
        let mut w = csv::WriterBuilder::new()
            .has_headers(false)
            .from_writer(Vec::new());
        // Writing into memory cannot fail.
        let _ = w.write_record(header);
        Self { w }
    }

    /// Append a serialisable record (a struct or tuple of scalars).
    pub fn row<T: Serialize>(&mut self, r: &T) -> Result<(), String> {
        self.w.serialize(r).map_err(|e| e.to_string())
    }

    /// Append a record of fields.
    pub fn record<I, S>(&mut self, fields: I)
    where
        I: IntoIterator<Item = S>,
        S: AsRef<[u8]>,
    {
        let _ = self.w.write_record(fields);
    }

    pub fn finish(self) -> String {
        let bytes = self
            .w
            .into_inner()
            .map_err(|e| e.into_error())
            .unwrap_or_default();
        String::from_utf8(bytes).unwrap_or_default()
    }
}

/// One CSV record as a line (with its `\n`), fields quoted where they need it: for
/// writers that build a table row by row.
pub fn record_line<I, S>(fields: I) -> String
where
    I: IntoIterator<Item = S>,
    S: AsRef<[u8]>,
{
    let mut w = CsvText {
        w: csv::WriterBuilder::new()
            .has_headers(false)
            .flexible(true)
            .from_writer(Vec::new()),
    };
    w.record(fields);
    w.finish()
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde::Deserialize;

    #[derive(Deserialize, Debug, PartialEq)]
    struct Row {
        name: String,
        v: f64,
    }

    fn parse(text: &str) -> Result<Vec<(u64, Row)>, CsvError> {
        Table::parse(text, Path::new("t.csv"), true)?.deserialize()
    }

    #[test]
    fn quoted_fields_bom_crlf_and_empty_lines() {
        let text = "\u{feff}name,v\r\n\"a, b\",1\r\n\"two\r\nlines\",2\r\n\"say \"\"hi\"\"\",3\r\n\r\n\r\n";
        let rows = parse(text).unwrap();
        let names: Vec<&str> = rows.iter().map(|(_, r)| r.name.as_str()).collect();
        assert_eq!(names, ["a, b", "two\r\nlines", "say \"hi\""]);
        // Line numbers are where the record starts: the quoted newline moves the next.
        let lines: Vec<u64> = rows.iter().map(|(l, _)| *l).collect();
        assert_eq!(lines, [2, 3, 5]);
        assert_eq!(rows[2].1.v, 3.0);
    }

    #[test]
    fn errors_name_file_line_and_column() {
        let e = parse("name,v\na,1\nb,x1\n").unwrap_err();
        assert_eq!(
            e.to_string(),
            "t.csv: line 3, column `v`: `x1` is not a number"
        );
        let e = parse("name,v\na,1\nb,2,3\n").unwrap_err();
        assert_eq!(e.line, Some(3));
        assert!(e.reason.contains("3 fields"), "{e}");
        let e = parse("name,v\r\na,1\r\n\r\nb,2,3\r\n").unwrap_err();
        assert_eq!(e.line, Some(4), "{e}");
        let e = parse("name,v\r\na,1\r\nb,y\r\n").unwrap_err();
        assert_eq!(
            e.to_string(),
            "t.csv: line 3, column `v`: `y` is not a number"
        );
        let e = parse("name,v\n\"a,1\n").unwrap_err();
        assert!(e.to_string().starts_with("t.csv"), "{e}");
        let e = parse("").unwrap_err();
        assert!(e.reason.contains("header"), "{e}");
    }

    #[test]
    fn writer_quotes_only_where_needed_and_keeps_number_format() {
        let mut w = CsvText::new(["a", "b", "c"]);
        w.row(&("x,y", Shortest(1.0), Sci(0.0025))).unwrap();
        w.row(&("plain", Shortest(1e-7), Sci(-3.0))).unwrap();
        w.row(&("", Option::<Shortest>::None, Sci(f64::NAN)))
            .unwrap();
        assert_eq!(
            w.finish(),
            "a,b,c\n\"x,y\",1,2.5e-3\nplain,0.0000001,-3e0\n,,NaN\n"
        );
        assert_eq!(CsvText::new(["h"]).finish(), "h\n");
        assert_eq!(
            record_line(["1", "a \"b\", c", "two\nlines", ""]),
            "1,\"a \"\"b\"\", c\",\"two\nlines\",\n"
        );
    }
}
