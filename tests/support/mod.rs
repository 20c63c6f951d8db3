//! Shared test fixtures: the test frames' origin and epoch, a forcing request, and
//! reading NetCDF files with the pure-Rust reader the crate uses (text and numeric
//! attributes, dimension names, values promoted to `f64`). Every accessor
//! panics with the file and the name when something is absent (a test failure).
#![allow(dead_code)]
use netcdf_reader::{NcAttrValue, NcFile, NcVariable};
use spillsense::geo::{Epoch, LocalFrame};
use spillsense::grid::Grid;
use spillsense::io::netcdf_reader::ForcingRequest;
use spillsense::io::FillPolicy;
use std::path::{Path, PathBuf};

/// The geodetic origin of the test frames, degrees (a point off western Norway).
pub const LAT0: f64 = 60.0;
pub const LON0: f64 = 5.0;

/// Scenario `t = 0` of every test file (the C-written fixtures count hours since
/// 2026-12-14 00:00).
pub fn epoch() -> Epoch {
    Epoch::parse("2026-12-14T10:00:00Z").unwrap()
}

/// A forcing request on the paper grid (9×9 nodes at 50 m) over `window` seconds.
pub fn forcing_request(
    frame: &LocalFrame,
    window: [f64; 2],
    fill: FillPolicy,
) -> ForcingRequest<'_> {
    ForcingRequest {
        frame,
        epoch: epoch(),
        grid: Grid::new(9, 9, 50.0),
        spacing: None,
        window,
        fill,
    }
}

pub struct Nc {
    pub path: PathBuf,
    pub file: NcFile,
}

impl Nc {
    pub fn open(path: impl AsRef<Path>) -> Self {
        let path = path.as_ref().to_path_buf();
        let file = NcFile::open(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        Self { path, file }
    }

    pub fn var(&self, name: &str) -> &NcVariable {
        self.file
            .variable(name)
            .unwrap_or_else(|e| panic!("{}: {name}: {e}", self.path.display()))
    }

    pub fn has_var(&self, name: &str) -> bool {
        self.file.variable(name).is_ok()
    }

    /// A global text attribute.
    pub fn gattr(&self, name: &str) -> String {
        let a = self
            .file
            .global_attribute(name)
            .unwrap_or_else(|e| panic!("{}: global {name}: {e}", self.path.display()));
        text(&a.value)
            .unwrap_or_else(|| panic!("{}: global {name} is not text", self.path.display()))
    }

    /// A text attribute of `var`.
    pub fn attr(&self, var: &str, name: &str) -> String {
        let a = self
            .var(var)
            .attribute(name)
            .unwrap_or_else(|| panic!("{}: {var}: no {name}", self.path.display()));
        text(&a.value)
            .unwrap_or_else(|| panic!("{}: {var}:{name} is not text", self.path.display()))
    }

    /// A numeric attribute of `var` (its first value).
    pub fn attr_f64(&self, var: &str, name: &str) -> f64 {
        self.var(var)
            .attribute(name)
            .and_then(|a| a.value.as_f64())
            .unwrap_or_else(|| panic!("{}: {var}: no numeric {name}", self.path.display()))
    }

    pub fn has_attr(&self, var: &str, name: &str) -> bool {
        self.var(var).attribute(name).is_some()
    }

    pub fn dims(&self, var: &str) -> Vec<String> {
        self.var(var)
            .dimensions()
            .iter()
            .map(|d| d.name.clone())
            .collect()
    }

    /// All values of `var`, row-major, as stored (no unpacking, no masking).
    pub fn values(&self, var: &str) -> Vec<f64> {
        self.file
            .read_variable_as_f64(var)
            .unwrap_or_else(|e| panic!("{}: {var}: {e}", self.path.display()))
            .iter()
            .copied()
            .collect()
    }
}

fn text(v: &NcAttrValue) -> Option<String> {
    match v {
        NcAttrValue::Chars(s) => Some(s.clone()),
        NcAttrValue::Strings(v) => Some(v.join("")),
        _ => None,
    }
}
