//! Files written by the NetCDF C library, read with the pure-Rust reader.
//!
//! `tests/data/make_netcdf_fixtures.py` (netCDF4-python, which bundles libnetcdf and
//! HDF5) wrote three small currents and `expected.json`, the values as numpy and the
//! C library make of them:
//!
//! - `classic_current.nc`: NetCDF-3 classic, `float32` `uo`/`vo`, one `_FillValue`;
//! - `packed_current.nc`: NetCDF-4, `int16` with `scale_factor`/`add_offset`, a
//!   `_FillValue` and a `missing_value` node;
//! - `forecast_current.nc`: NetCDF-4 shaped like an ocean forecast product: unlimited
//!   `time` in `hours since`, `depth(1)`, `latitude`/`longitude` (float32), `uo`/`vo`
//!   chunked (1, 1, 8, 8) over 13 × 13 (partial edge chunks), zlib deflate + shuffle,
//!   two land nodes at `_FillValue`.
//!
//! Each is checked twice: the stored values as the crate's reader decodes them, and
//! the current resampled by `read_current` against the same resampling done here from
//! the JSON values (bilinear in lat/lon between the four file nodes around each output
//! node, each node's east/north turned into grid components by the frame Jacobian).
#![cfg(feature = "netcdf")]
mod support;

use serde_json::Value;
use spillsense::geo::LocalFrame;
use spillsense::io::netcdf_reader::{read_current, Forcing};
use spillsense::io::FillPolicy;
use std::path::{Path, PathBuf};
use support::{forcing_request, Nc};

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

fn expected(file: &str) -> Value {
    let text = std::fs::read_to_string(data("expected.json")).unwrap();
    let all: Value = serde_json::from_str(&text).unwrap();
    all[file].clone()
}

fn floats(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

/// Values with `None` where numpy masked them.
fn masked(v: &Value) -> Vec<Option<f64>> {
    v.as_array().unwrap().iter().map(|x| x.as_f64()).collect()
}

/// Lower index and fraction of `v` on an ascending axis.
fn cell(axis: &[f64], v: f64) -> (usize, f64) {
    let i = axis.partition_point(|&a| a <= v).clamp(1, axis.len() - 1) - 1;
    (i, (v - axis[i]) / (axis[i + 1] - axis[i]))
}

/// The file as numpy gave it: axes, hours, and east/north values `[k][j][i]`.
struct Field {
    lat: Vec<f64>,
    lon: Vec<f64>,
    hours: Vec<f64>,
    u: Vec<f64>,
    v: Vec<f64>,
}

impl Field {
    fn from_json(e: &Value, u: &str, v: &str) -> Self {
        let nan = |x: Option<f64>| x.unwrap_or(f64::NAN);
        Self {
            lat: floats(&e["lat"]),
            lon: floats(&e["lon"]),
            hours: floats(&e["time"]),
            u: masked(&e[u]).into_iter().map(nan).collect(),
            v: masked(&e[v]).into_iter().map(nan).collect(),
        }
    }

    /// Grid components at `p`, file time `k`, and the four corners' weights and
    /// Jacobians (for error bounds).
    fn resample(&self, frame: &LocalFrame, p: [f64; 2], k: usize) -> ([f64; 2], Vec<Corner>) {
        let (lat, lon) = frame.to_geodetic(p);
        let (j, fj) = cell(&self.lat, lat);
        let (i, fi) = cell(&self.lon, lon);
        let (nj, ni) = (self.lat.len(), self.lon.len());
        let mut g = [0.0; 2];
        let mut corners = vec![];
        for (dj, wj) in [(0, 1.0 - fj), (1, fj)] {
            for (di, wi) in [(0, 1.0 - fi), (1, fi)] {
                let (la, lo) = (self.lat[j + dj], self.lon[i + di]);
                let o = (k * nj + j + dj) * ni + i + di;
                let jac = frame.jacobian(la, lo);
                let (e, n) = (self.u[o], self.v[o]);
                let w = wj * wi;
                g[0] += w * (jac[0][0] * e + jac[0][1] * n);
                g[1] += w * (jac[1][0] * e + jac[1][1] * n);
                corners.push(Corner { w, jac });
            }
        }
        (g, corners)
    }
}

struct Corner {
    w: f64,
    jac: [[f64; 2]; 2],
}

/// Every output node and time of `f` against `field`: `check(ours, expected, corners)`
/// is called per component. Returns the number of values compared.
fn compare_all(
    f: &Forcing,
    field: &Field,
    frame: &LocalFrame,
    mut check: impl FnMut(usize, f64, f64, &[Corner]),
) -> usize {
    let fl = &f.flow;
    let mut n = 0;
    for it in 0..fl.t.len {
        let t = fl.t.start + it as f64 * fl.t.step;
        let hour = 10.0 + t / 3600.0;
        let k = field
            .hours
            .iter()
            .position(|&h| (h - hour).abs() < 1e-9)
            .unwrap_or_else(|| panic!("output time {t} s is not a file step"));
        for iy in 0..fl.y.len {
            for ix in 0..fl.x.len {
                let p = [ix as f64 * fl.x.step, iy as f64 * fl.y.step];
                let (want, corners) = field.resample(frame, p, k);
                let o = (it * fl.y.len + iy) * fl.x.len + ix;
                check(0, fl.u[o], want[0], &corners);
                check(1, fl.v[o], want[1], &corners);
                n += 2;
            }
        }
    }
    n
}

fn max_abs(v: &[f64]) -> f64 {
    v.iter()
        .filter(|x| x.is_finite())
        .fold(0.0, |a, &x| a.max(x.abs()))
}

/// Stored values as the pure-Rust reader decodes them, against the C library's
/// reading of the same file (float32 and int16 promoted to f64 are exact, so the
/// comparison is exact), with the masked nodes holding the `_FillValue` (or
/// `missing_value`) the script wrote.
#[test]
fn stored_values_decode_as_the_c_library_reads_them() {
    for (file, format, var, dims) in [
        ("classic_current.nc", "NETCDF3_CLASSIC", "uo", 3),
        ("classic_current.nc", "NETCDF3_CLASSIC", "vo", 3),
        ("forecast_current.nc", "NETCDF4", "uo", 4),
        ("forecast_current.nc", "NETCDF4", "vo", 4),
    ] {
        let e = expected(file);
        assert_eq!(e["format"], format);
        let nc = Nc::open(data(file));
        assert_eq!(nc.dims(var).len(), dims, "{file}: {var}");
        let got = nc.values(var);
        let want = masked(&e[var]);
        assert_eq!(got.len(), want.len(), "{file}: {var}");
        let fill = nc.attr_f64(var, "_FillValue");
        let mut n_masked = 0;
        for (k, (g, w)) in got.iter().zip(&want).enumerate() {
            match w {
                Some(w) => assert_eq!(g, w, "{file}: {var}[{k}]"),
                None => {
                    assert_eq!(*g, fill, "{file}: {var}[{k}] should be the fill value");
                    n_masked += 1;
                }
            }
        }
        let want_masked = match (file, var) {
            ("classic_current.nc", "uo") => 1,
            ("classic_current.nc", _) => 0,
            _ => 2 * e["time"].as_array().unwrap().len(),
        };
        assert_eq!(n_masked, want_masked, "{file}: {var}");
    }
    // Packed: numpy's unpacked value x = raw · scale + offset gives back the stored
    // int16 as round((x − offset) / scale) (exact: the error is ~1e-12 of a step).
    let e = expected("packed_current.nc");
    assert_eq!(e["format"], "NETCDF4");
    let nc = Nc::open(data("packed_current.nc"));
    for var in ["uo", "vo"] {
        let (scale, offset) = (
            nc.attr_f64(var, "scale_factor"),
            nc.attr_f64(var, "add_offset"),
        );
        assert_eq!(scale, e[format!("{var}_scale_factor")].as_f64().unwrap());
        let raw = nc.values(var);
        let want = masked(&e[var]);
        assert_eq!(raw.len(), want.len());
        let masked_raw = [
            nc.attr_f64(var, "_FillValue"),
            nc.attr_f64(var, "missing_value"),
        ];
        for (k, (r, w)) in raw.iter().zip(&want).enumerate() {
            match w {
                Some(x) => assert_eq!(*r, ((x - offset) / scale).round(), "{var}[{k}]"),
                None => assert!(masked_raw.contains(r), "{var}[{k}] = {r}"),
            }
        }
    }
}

/// NetCDF-3 classic float32 through `read_current`, against the resampling of the
/// numpy values done here. Tolerance 1e-6 of the field's largest magnitude: both sides
/// start from the same float32 values (spacing 2⁻²⁴ ≈ 6e-8 relative) and differ only
/// in f64 rounding (~1e-16), so the margin is wide, yet a node or weight taken wrongly
/// shifts values by ~1e-3 (the field varies by that much between nodes).
#[test]
fn classic_float32_current_resamples_as_computed_from_numpy() {
    let e = expected("classic_current.nc");
    let field = Field::from_json(&e, "uo", "vo");
    // South-west corner of the domain at (60.015 N, 4.91 E): away from the filled node.
    let frame = LocalFrame::new(60.015, 4.91, 0.0);
    let f = read_current(
        &data("classic_current.nc"),
        &forcing_request(&frame, [-3600.0, 7200.0], FillPolicy::Error),
    )
    .unwrap();
    assert_eq!(
        (f.flow.t.start, f.flow.t.step, f.flow.t.len),
        (-3600.0, 3600.0, 4)
    );
    let scale = max_abs(&field.u).max(max_abs(&field.v));
    let n = compare_all(&f, &field, &frame, |c, got, want, _| {
        assert!(
            (got - want).abs() <= 1e-6 * scale,
            "component {c}: {got} vs {want}"
        );
    });
    assert_eq!(n, 2 * 4 * 11 * 11);
}

/// The filled node of the classic file (11:00, 59.99 N, 5.0333 E) is a corner of cells
/// the domain at (60 N, 5 E) needs: an error naming the file, the variable, the place
/// and the time, unless neighbours may bridge it.
#[test]
fn classic_fill_value_in_the_region_is_named() {
    let frame = LocalFrame::new(60.0, 5.0, 0.0);
    let path = data("classic_current.nc");
    let e = read_current(
        &path,
        &forcing_request(&frame, [0.0, 3600.0], FillPolicy::Error),
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("classic_current.nc"), "{e}");
    assert!(e.contains("`uo` has a missing value"), "{e}");
    // The place reported is the output node whose cell holds the filled file node.
    assert!(e.contains("inside the needed region at lat 60.0"), "{e}");
    assert!(e.contains("scenario t = 3600 s"), "{e}");
    let f = read_current(
        &path,
        &forcing_request(&frame, [0.0, 3600.0], FillPolicy::ValidNeighbours),
    )
    .unwrap();
    assert!(
        f.notes.iter().any(|n| n.contains("interpolated")),
        "{:?}",
        f.notes
    );
    assert!(f.flow.u.iter().all(|v| v.is_finite()));
}

/// NetCDF-4 int16 packed data unpacked by spillsense: against numpy's unpacking of the
/// same int16 (f64 arithmetic on both sides: 1e-9 m/s), and against the values before
/// packing within the packing quantum: each east/north value is off by at most
/// scale_factor/2, so a grid component by at most Σ w (|J₀₀| q_u + |J₀₁| q_v)/2.
#[test]
fn packed_int16_current_unpacks_within_half_a_quantum() {
    let e = expected("packed_current.nc");
    let unpacked = Field::from_json(&e, "uo", "vo");
    let truth = Field::from_json(&e, "uo_true", "vo_true");
    let c_library = Field::from_json(&e, "uo_c_library", "vo_c_library");
    let q = [
        e["uo_scale_factor"].as_f64().unwrap(),
        e["vo_scale_factor"].as_f64().unwrap(),
    ];
    let frame = LocalFrame::new(59.981, 4.961, 0.0);
    let f = read_current(
        &data("packed_current.nc"),
        &forcing_request(&frame, [0.0, 7200.0], FillPolicy::Error),
    )
    .unwrap();
    assert_eq!(f.flow.t.len, 3);
    compare_all(&f, &unpacked, &frame, |c, got, want, _| {
        assert!((got - want).abs() < 1e-9, "component {c}: {got} vs {want}");
    });
    // netCDF4-python's own unpacking agrees too (in f64: the attributes are f64).
    compare_all(&f, &c_library, &frame, |c, got, want, _| {
        assert!((got - want).abs() < 1e-9, "component {c}: {got} vs {want}");
    });
    let mut worst = 0.0f64;
    compare_all(&f, &truth, &frame, |c, got, want, corners| {
        let bound: f64 = corners
            .iter()
            .map(|k| k.w * (k.jac[c][0].abs() * q[0] + k.jac[c][1].abs() * q[1]) / 2.0)
            .sum();
        worst = worst.max((got - want).abs() / bound);
        assert!(
            (got - want).abs() <= bound * (1.0 + 1e-9),
            "component {c}: {got} vs {want} (bound {bound})"
        );
    });
    eprintln!("packed: worst error {worst:.3} of the half-quantum bound");
}

/// The packed file's `_FillValue` node (11:00, 59.99 N, 5.008 E) is a corner of cells
/// the domain at (60 N, 5 E) needs: named in the error.
#[test]
fn packed_fill_value_in_the_region_is_named() {
    let frame = LocalFrame::new(60.0, 5.0, 0.0);
    let e = read_current(
        &data("packed_current.nc"),
        &forcing_request(&frame, [0.0, 3600.0], FillPolicy::Error),
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("packed_current.nc"), "{e}");
    assert!(e.contains("`uo` has a missing value"), "{e}");
    assert!(e.contains("inside the needed region at lat 60.0"), "{e}");
    assert!(e.contains("scenario t = 3600 s"), "{e}");
}

/// The deflate + shuffle, chunked NetCDF-4 forecast-style file: found by standard
/// name with `latitude`/`longitude` axes, depth level taken (and said), values as the
/// C library read them resampled here (1e-6 of the field, as for the classic file).
#[test]
fn compressed_chunked_forecast_current_reads() {
    let e = expected("forecast_current.nc");
    assert_eq!(e["chunking"], serde_json::json!([1, 1, 8, 8]));
    assert_eq!(e["time_units"], "hours since 2026-12-14 00:00:00");
    let field = Field::from_json(&e, "uo", "vo");
    let frame = LocalFrame::new(60.0, 5.0, 0.0);
    let f = read_current(
        &data("forecast_current.nc"),
        &forcing_request(&frame, [-3600.0, 10800.0], FillPolicy::Error),
    )
    .unwrap();
    assert_eq!(
        (f.flow.t.start, f.flow.t.step, f.flow.t.len),
        (-3600.0, 3600.0, 5)
    );
    assert!(f.variables[0].ends_with(": uo, vo"), "{:?}", f.variables);
    assert!(
        f.notes.iter().any(|n| n.contains("dimension `depth`")),
        "{:?}",
        f.notes
    );
    let scale = max_abs(&field.u).max(max_abs(&field.v));
    let n = compare_all(&f, &field, &frame, |c, got, want, _| {
        assert!(
            (got - want).abs() <= 1e-6 * scale,
            "component {c}: {got} vs {want}"
        );
    });
    assert_eq!(n, 2 * 5 * 11 * 11);
}

/// A damaged file (truncated inside the compressed data, or not NetCDF at all) is an
/// error naming the file, never a panic.
#[test]
fn damaged_files_are_errors_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let frame = LocalFrame::new(60.0, 5.0, 0.0);
    let bytes = std::fs::read(data("forecast_current.nc")).unwrap();
    let cut = dir.path().join("cut.nc");
    std::fs::write(&cut, &bytes[..bytes.len() * 2 / 3]).unwrap();
    let junk = dir.path().join("junk.nc");
    std::fs::write(&junk, b"this is not a NetCDF file at all, just text\n").unwrap();
    let empty = dir.path().join("empty.nc");
    std::fs::write(&empty, b"").unwrap();
    for p in [&cut, &junk, &empty] {
        let r = read_current(
            p,
            &forcing_request(&frame, [0.0, 3600.0], FillPolicy::Error),
        );
        let e = r.expect_err("a damaged file must not read").to_string();
        assert!(e.contains(&*p.to_string_lossy()), "{e}");
    }
}
