//! The pure-Rust writers (`estimate.nc`, `tracks.nc`, current files) read back with
//! the pure-Rust reader value for value, and opened by the NetCDF C library through
//! netCDF4-python (and by xarray, when installed): the test that needs them prints a
//! notice and passes when `python3 -c "import netCDF4"` fails.
#![cfg(feature = "netcdf")]
mod support;

use netcdf_reader::NcAttrValue;
use serde_json::Value;
use spillsense::geo::LocalFrame;
use spillsense::grid::Grid;
use spillsense::io::cf_writer::{
    write_estimate_netcdf, write_tracks_netcdf, CfMetadata, EstimateSeries, TrackSeries,
};
use spillsense::io::current_writer::{
    write_current_netcdf, Packing, VectorGrid, FLOAT_FILL, I16_FILL,
};
use std::path::{Path, PathBuf};
use std::process::Command;
use support::{epoch, Nc, LAT0, LON0};

fn meta() -> CfMetadata<'static> {
    CfMetadata {
        title: "spillsense writer test",
        command: "spillsense run test.toml",
        source: "spillsense test",
        scenario_toml: "[geo]\norigin = [60.0, 5.0]\n# Grøtli et al.\n",
        created_unix_s: None,
    }
}

/// A deterministic, irregular test signal (no two neighbours alike).
fn signal(k: usize) -> f64 {
    let x = k as f64;
    (0.37 * x).sin() * 3.0 + (1.3 * x).cos() * 1e-3 + 1e-9 * x * x
}

/// Estimate and variance for a 4 × 3 grid at 3 times, with a NaN and a negative
/// round-off variance.
struct Estimate {
    grid: Grid,
    times: Vec<f64>,
    est: Vec<Vec<f64>>,
    var: Vec<Vec<f64>>,
}

fn estimate() -> Estimate {
    let grid = Grid::new(4, 3, 50.0);
    let ns = grid.n_states();
    let times = vec![0.0, 5.0, 12.5];
    let mut est: Vec<Vec<f64>> = (0..3)
        .map(|k| (0..ns).map(|i| signal(k * ns + i)).collect())
        .collect();
    est[1][7] = f64::NAN;
    let mut var: Vec<Vec<f64>> = (0..3)
        .map(|k| (0..ns).map(|i| signal(k * ns + i + 100).abs()).collect())
        .collect();
    var[2][0] = -1e-18;
    Estimate {
        grid,
        times,
        est,
        var,
    }
}

fn write_estimate(dir: &Path, e: &Estimate, frame: &LocalFrame) -> PathBuf {
    let path = dir.join("estimate.nc");
    let series = EstimateSeries {
        grid: e.grid,
        times: &e.times,
        estimate: &e.est,
        variance: &e.var,
        units: "g m-2",
    };
    write_estimate_netcdf(&path, &series, frame, &epoch(), &meta()).unwrap();
    path
}

fn track_samples() -> [Vec<(f64, [f64; 2])>; 2] {
    [
        (0..5)
            .map(|k| (k as f64 * 2.5, [25.0 + signal(k), 30.0 + signal(k + 9)]))
            .collect(),
        vec![(1.0, [100.0, 120.0]), (3.5, [101.5, 119.0])],
    ]
}

fn write_tracks(dir: &Path, frame: &LocalFrame) -> PathBuf {
    let path = dir.join("tracks.nc");
    let s = track_samples();
    let tracks = [
        TrackSeries {
            uav: 3,
            samples: &s[0],
        },
        TrackSeries {
            uav: 7,
            samples: &s[1],
        },
    ];
    write_tracks_netcdf(&path, &tracks, frame, &epoch(), &meta()).unwrap();
    path
}

/// A 3 × 4 × 5 current with one NaN (the fill value in the file).
fn current() -> VectorGrid {
    let n = 3 * 4 * 5;
    let mut u: Vec<f64> = (0..n).map(|k| 0.3 * signal(k)).collect();
    u[17] = f64::NAN;
    VectorGrid {
        lat: vec![59.99, 60.0, 60.01, 60.02],
        lon: vec![4.98, 4.99, 5.0, 5.01, 5.02],
        time: vec![9.0, 10.0, 11.0],
        time_units: "hours since 2026-12-14 00:00:00".into(),
        depth: None,
        u,
        v: (0..n).map(|k| -0.2 * signal(k + 50)).collect(),
    }
}

fn magic(path: &Path) -> Vec<u8> {
    std::fs::read(path).unwrap()[..4].to_vec()
}

/// Every value of `estimate.nc` comes back exactly (f64 stored as f64), NaN as the
/// fill value, the standard error as `sqrt(max(0, variance))`, lat/lon as the frame
/// gives them; the file is NetCDF-3 64-bit offset.
#[test]
fn estimate_round_trips_value_for_value() {
    let dir = tempfile::tempdir().unwrap();
    let frame = LocalFrame::new(LAT0, LON0, 0.0);
    let e = estimate();
    let path = write_estimate(dir.path(), &e, &frame);
    assert_eq!(magic(&path), b"CDF\x02");
    let f = Nc::open(&path);
    assert_eq!(f.values("time"), e.times);
    let fill = f.attr_f64("concentration", "_FillValue");
    assert_eq!(fill, FLOAT_FILL);
    let want: Vec<f64> = e.est.iter().flatten().copied().collect();
    let got = f.values("concentration");
    assert_eq!(got.len(), want.len());
    for (k, (g, w)) in got.iter().zip(&want).enumerate() {
        let w = if w.is_finite() { *w } else { fill };
        assert_eq!(*g, w, "concentration[{k}]");
    }
    let want: Vec<f64> = e.var.iter().flatten().map(|v| v.max(0.0).sqrt()).collect();
    assert_eq!(f.values("concentration_standard_error"), want);
    let (lat, lon) = (f.values("lat"), f.values("lon"));
    let (x, y) = (f.values("x"), f.values("y"));
    assert_eq!(x, [50.0, 100.0, 150.0, 200.0]);
    assert_eq!(y, [50.0, 100.0, 150.0]);
    for (k, (la, lo)) in lat.iter().zip(&lon).enumerate() {
        let (wla, wlo) = frame.to_geodetic([x[k % 4], y[k / 4]]);
        assert_eq!((*la, *lo), (wla, wlo), "node {k}");
    }
    assert_eq!(f.gattr("scenario"), meta().scenario_toml);
    assert_eq!(f.attr("crs", "grid_mapping_name"), "azimuthal_equidistant");
    assert_eq!(f.attr("concentration", "grid_mapping"), "crs");
}

/// `tracks.nc`: every sample back, the ragged rest padded with the fill value.
#[test]
fn tracks_round_trip_value_for_value() {
    let dir = tempfile::tempdir().unwrap();
    let frame = LocalFrame::new(LAT0, LON0, 15.0);
    let path = write_tracks(dir.path(), &frame);
    assert_eq!(magic(&path), b"CDF\x02");
    let f = Nc::open(&path);
    assert_eq!(f.values("trajectory"), [3.0, 7.0]);
    let s = track_samples();
    let nobs = 5;
    let cols = ["time", "lat", "lon", "x", "y"].map(|v| f.values(v));
    for (r, tr) in s.iter().enumerate() {
        for k in 0..nobs {
            let o = r * nobs + k;
            let want = match tr.get(k) {
                Some(&(t, p)) => {
                    let (la, lo) = frame.to_geodetic(p);
                    [t, la, lo, p[0], p[1]]
                }
                None => [FLOAT_FILL; 5],
            };
            for c in 0..5 {
                assert_eq!(cols[c][o], want[c], "track {r} obs {k} column {c}");
            }
        }
    }
    assert!(!f.has_var("crs"), "a trajectory file has no grid mapping");
}

/// Current files: f32 values are the input rounded to f32; i16 values are
/// `round((x − add_offset) / scale_factor)` with the attributes the writer reports,
/// NaN as `_FillValue = −32767` of type short (CF: the fill has the variable's type).
#[test]
fn current_files_round_trip_raw_values() {
    let dir = tempfile::tempdir().unwrap();
    let g = current();
    let p32 = dir.path().join("f32.nc");
    assert!(write_current_netcdf(&p32, &g, Packing::F32)
        .unwrap()
        .is_none());
    let f = Nc::open(&p32);
    for (name, data) in [("uo", &g.u), ("vo", &g.v)] {
        let fill = f.attr_f64(name, "_FillValue");
        for (k, (got, x)) in f.values(name).iter().zip(data.iter()).enumerate() {
            let want = if x.is_finite() {
                *x as f32 as f64
            } else {
                fill
            };
            assert_eq!(*got, want, "{name}[{k}]");
        }
    }
    let p16 = dir.path().join("i16.nc");
    let packs = write_current_netcdf(&p16, &g, Packing::I16)
        .unwrap()
        .unwrap();
    let f = Nc::open(&p16);
    for (c, (name, data)) in [("uo", &g.u), ("vo", &g.v)].into_iter().enumerate() {
        assert_eq!(f.attr_f64(name, "scale_factor"), packs[c].scale_factor);
        assert_eq!(f.attr_f64(name, "add_offset"), packs[c].add_offset);
        assert_eq!(
            f.var(name).attribute("_FillValue").unwrap().value,
            NcAttrValue::Shorts(vec![I16_FILL])
        );
        for (k, (got, x)) in f.values(name).iter().zip(data.iter()).enumerate() {
            let want = if x.is_finite() {
                ((x - packs[c].add_offset) / packs[c].scale_factor).round()
            } else {
                I16_FILL as f64
            };
            assert_eq!(*got, want, "{name}[{k}]");
        }
    }
    assert_eq!(f.values("time"), g.time);
    assert_eq!(f.attr("time", "units"), g.time_units);
}

fn python_has(module: &str) -> bool {
    Command::new("python3")
        .args(["-c", &format!("import {module}")])
        .output()
        .is_ok_and(|o| o.status.success())
}

/// Opens the three files with netCDF4-python (the C library) and, if importable,
/// xarray; prints what they see as JSON.
const CHECK_PY: &str = r#"
import json, sys
import netCDF4, numpy as np

def py(x):
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, np.generic):
        return x.item()
    return x

def masked(a):
    a = np.ma.asarray(a)
    m = np.ma.getmaskarray(a).ravel()
    return [None if k else float(v) for v, k in zip(a.filled(0).ravel(), m)]

out = {}
for key, path in zip(["estimate", "tracks", "current"], sys.argv[1:4]):
    with netCDF4.Dataset(path) as nc:
        d = {"data_model": nc.data_model,
             "global": {k: py(nc.getncattr(k)) for k in nc.ncattrs()},
             "vars": {}}
        for name, v in nc.variables.items():
            d["vars"][name] = {
                "dims": list(v.dimensions),
                "dtype": str(v.dtype),
                "attrs": {k: py(v.getncattr(k)) for k in v.ncattrs()},
                "fill_dtype": str(np.asarray(v.getncattr("_FillValue")).dtype)
                    if "_FillValue" in v.ncattrs() else None,
                "values": masked(v[:]),
            }
        t = nc["time"]
        tv = np.ma.asarray(t[:]).ravel()
        d["time_iso"] = [None if m else netCDF4.num2date(float(x), t.units, t.calendar).isoformat()
                         for x, m in zip(tv.filled(0), np.ma.getmaskarray(tv))]
        out[key] = d
try:
    import xarray as xr
except ImportError:
    out["xarray"] = None
else:
    x = {}
    with xr.open_dataset(sys.argv[1]) as ds:
        x["estimate_time"] = [str(v) for v in ds["time"].values]
        x["estimate_nan"] = int(np.isnan(ds["concentration"].values).sum())
        x["estimate_conventions"] = ds.attrs["Conventions"]
        x["lat_units"] = ds["lat"].attrs["units"]
    with xr.open_dataset(sys.argv[3]) as ds:
        x["current_uo"] = [None if np.isnan(v) else float(v) for v in ds["uo"].values.ravel()]
    with xr.open_dataset(sys.argv[2]) as ds:
        x["tracks_feature"] = ds.attrs["featureType"]
        x["tracks_nat"] = int(np.isnat(ds["time"].values).sum())
    out["xarray"] = x
print(json.dumps(out))
"#;

fn attr<'a>(v: &'a Value, file: &str, var: &str, name: &str) -> &'a Value {
    &v[file]["vars"][var]["attrs"][name]
}

/// The C library (through netCDF4-python) opens what the pure-Rust writer wrote, sees
/// the CF attributes, fill values of the variables' own types, the values (unpacked
/// by the C library side within half a packing quantum of the input), and decodes
/// the CF times; xarray, when present, decodes the times and masks the fills.
#[test]
fn written_files_open_with_the_c_library() {
    if !python_has("netCDF4") {
        println!(
            "NOTICE: skipped: `python3 -c \"import netCDF4\"` fails (pip install netCDF4 xarray)"
        );
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let frame = LocalFrame::new(LAT0, LON0, 0.0);
    let e = estimate();
    let est = write_estimate(dir.path(), &e, &frame);
    let trk = write_tracks(dir.path(), &frame);
    let cur = dir.path().join("current.nc");
    let g = current();
    let packs = write_current_netcdf(&cur, &g, Packing::I16)
        .unwrap()
        .unwrap();
    let out = Command::new("python3")
        .args(["-c", CHECK_PY])
        .args([&est, &trk, &cur])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    for file in ["estimate", "tracks", "current"] {
        assert_eq!(v[file]["data_model"], "NETCDF3_64BIT_OFFSET", "{file}");
        assert_eq!(v[file]["global"]["Conventions"], "CF-1.8", "{file}");
        for (name, var) in v[file]["vars"].as_object().unwrap() {
            if !var["fill_dtype"].is_null() {
                assert_eq!(var["fill_dtype"], var["dtype"], "{file}: {name}");
            }
        }
    }
    assert_eq!(
        v["estimate"]["global"]["scenario"],
        meta().scenario_toml,
        "UTF-8 text attribute"
    );
    assert_eq!(v["tracks"]["global"]["featureType"], "trajectory");
    assert_eq!(attr(&v, "tracks", "trajectory", "cf_role"), "trajectory_id");
    assert_eq!(attr(&v, "estimate", "concentration", "units"), "g m-2");
    assert_eq!(
        attr(&v, "estimate", "concentration", "coordinates"),
        "lat lon"
    );
    assert_eq!(
        attr(&v, "estimate", "concentration", "ancillary_variables"),
        "concentration_standard_error"
    );
    assert_eq!(attr(&v, "estimate", "lat", "standard_name"), "latitude");
    assert_eq!(attr(&v, "estimate", "time", "calendar"), "standard");
    assert_eq!(
        v["estimate"]["vars"]["concentration"]["dims"],
        serde_json::json!(["time", "y", "x"])
    );
    assert_eq!(
        attr(&v, "current", "uo", "standard_name"),
        "eastward_sea_water_velocity"
    );
    // Values as the C library returns them (masked where the fill value is).
    let conc = v["estimate"]["vars"]["concentration"]["values"]
        .as_array()
        .unwrap();
    for (k, (c, w)) in conc.iter().zip(e.est.iter().flatten()).enumerate() {
        match c.as_f64() {
            Some(c) => assert_eq!(c, *w, "concentration[{k}]"),
            None => assert!(w.is_nan(), "concentration[{k}] masked"),
        }
    }
    assert_eq!(
        v["estimate"]["time_iso"],
        serde_json::json!([
            "2026-12-14T10:00:00",
            "2026-12-14T10:00:05",
            "2026-12-14T10:00:12.500000"
        ])
    );
    // netCDF4-python unpacks i16 itself: within half a quantum of what was packed.
    let uo = v["current"]["vars"]["uo"]["values"].as_array().unwrap();
    for (k, (c, x)) in uo.iter().zip(&g.u).enumerate() {
        match c.as_f64() {
            Some(c) => assert!(
                (c - x).abs() <= packs[0].scale_factor / 2.0 * (1.0 + 1e-9),
                "uo[{k}]: {c} vs {x}"
            ),
            None => assert!(x.is_nan(), "uo[{k}] masked"),
        }
    }
    let x = &v["xarray"];
    if x.is_null() {
        println!("NOTICE: xarray not importable; its checks skipped");
        return;
    }
    assert_eq!(x["estimate_conventions"], "CF-1.8");
    assert_eq!(x["lat_units"], "degrees_north");
    assert_eq!(
        x["estimate_time"][2], "2026-12-14T10:00:12.500000000",
        "{x}"
    );
    assert_eq!(
        x["estimate_nan"], 1,
        "the one NaN estimate, masked by xarray"
    );
    let xu = x["current_uo"].as_array().unwrap();
    assert_eq!(xu.len(), g.u.len());
    assert_eq!(xu.iter().filter(|v| v.is_null()).count(), 1);
    assert_eq!(x["tracks_feature"], "trajectory");
    assert_eq!(x["tracks_nat"], 3, "5 + 5 slots, 5 + 2 samples: 3 fills");
}
