//! Cross-check against the NetCDF C library (feature `netcdf-c`, which links the
//! system libnetcdf; not part of the default build):
//!
//! - files written by the pure-Rust writer, read by libnetcdf: every value and the
//!   CF attributes;
//! - a NetCDF-4 current written by libnetcdf with chunking, deflate and shuffle, read
//!   by the pure-Rust reader: the resampled current equals the one resampled from
//!   the same file written by the pure-Rust writer (identical f32 values in, so the
//!   outputs must agree exactly).
//!
//! Run with `cargo test --features netcdf-c --test netcdf_c_crosscheck` (needs
//! libnetcdf, e.g. `apt-get install libnetcdf-dev`).
#![cfg(feature = "netcdf-c")]

use spillsense::geo::{Epoch, LocalFrame};
use spillsense::grid::Grid;
use spillsense::io::cf_writer::{write_estimate_netcdf, CfMetadata, EstimateSeries};
use spillsense::io::current_writer::{write_current_netcdf, Packing, VectorGrid};
use spillsense::io::netcdf_reader::{read_current, ForcingRequest};
use spillsense::io::FillPolicy;

fn epoch() -> Epoch {
    Epoch::parse("2026-12-14T10:00:00Z").unwrap()
}

fn text(v: &netcdf::Variable, name: &str) -> String {
    String::try_from(v.attribute_value(name).unwrap().unwrap()).unwrap()
}

#[test]
fn libnetcdf_reads_the_pure_rust_estimate() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("estimate.nc");
    let frame = LocalFrame::new(60.0, 5.0, 0.0);
    let grid = Grid::new(3, 2, 50.0);
    let est: Vec<Vec<f64>> = (0..2)
        .map(|k| (0..6).map(|i| (i as f64 * 0.7 + k as f64).sin()).collect())
        .collect();
    let var: Vec<Vec<f64>> = vec![vec![4.0; 6], vec![9.0; 6]];
    let series = EstimateSeries {
        grid,
        times: &[0.0, 5.0],
        estimate: &est,
        variance: &var,
        units: "g",
    };
    let meta = CfMetadata {
        title: "cross-check",
        command: "spillsense run x.toml",
        source: "spillsense",
        scenario_toml: "[geo]\n",
        created_unix_s: None,
    };
    write_estimate_netcdf(&path, &series, &frame, &epoch(), &meta).unwrap();
    let f = netcdf::open(&path).unwrap();
    let g = String::try_from(f.attribute("Conventions").unwrap().value().unwrap()).unwrap();
    assert_eq!(g, "CF-1.8");
    let c = f.variable("concentration").unwrap();
    assert_eq!(text(&c, "coordinates"), "lat lon");
    let vals: Vec<f64> = c.get_values(..).unwrap();
    let want: Vec<f64> = est.iter().flatten().copied().collect();
    assert_eq!(vals, want);
    let se: Vec<f64> = f
        .variable("concentration_standard_error")
        .unwrap()
        .get_values(..)
        .unwrap();
    assert_eq!(&se[..6], &[2.0; 6]);
    assert_eq!(
        text(&f.variable("time").unwrap(), "units"),
        "seconds since 2026-12-14 10:00:00"
    );
}

#[test]
fn pure_rust_reader_reads_a_libnetcdf_compressed_current() {
    let dir = tempfile::tempdir().unwrap();
    let (nt, ny, nx) = (3, 7, 9);
    let lat: Vec<f64> = (0..ny).map(|j| 59.99 + 0.005 * j as f64).collect();
    let lon: Vec<f64> = (0..nx).map(|i| 4.98 + 0.005 * i as f64).collect();
    let hours = [9.5, 10.0, 10.5];
    let u: Vec<f32> = (0..nt * ny * nx)
        .map(|k| (0.1 * k as f32).sin() * 0.4)
        .collect();
    let v: Vec<f32> = (0..nt * ny * nx)
        .map(|k| (0.07 * k as f32).cos() * 0.3)
        .collect();
    let c_path = dir.path().join("c.nc");
    {
        let mut f = netcdf::create(&c_path).unwrap();
        f.add_unlimited_dimension("time").unwrap();
        f.add_dimension("latitude", ny).unwrap();
        f.add_dimension("longitude", nx).unwrap();
        f.add_attribute("Conventions", "CF-1.8").unwrap();
        let mut t = f.add_variable::<f64>("time", &["time"]).unwrap();
        t.put_attribute("units", "hours since 2026-12-14 00:00:00")
            .unwrap();
        t.put_values(&hours, ..).unwrap();
        for (name, vals) in [("latitude", &lat), ("longitude", &lon)] {
            let mut c = f.add_variable::<f64>(name, &[name]).unwrap();
            c.put_values(vals, ..).unwrap();
        }
        for (name, sn, vals) in [
            ("uo", "eastward_sea_water_velocity", &u),
            ("vo", "northward_sea_water_velocity", &v),
        ] {
            let mut var = f
                .add_variable::<f32>(name, &["time", "latitude", "longitude"])
                .unwrap();
            var.set_chunking(&[1, 4, 4]).unwrap();
            var.set_compression(6, true).unwrap();
            var.put_attribute("standard_name", sn).unwrap();
            var.put_values(vals, ..).unwrap();
        }
        f.close().unwrap();
    }
    let rust_path = dir.path().join("rust.nc");
    let g = VectorGrid {
        lat: lat.clone(),
        lon: lon.clone(),
        time: hours.to_vec(),
        time_units: "hours since 2026-12-14 00:00:00".into(),
        depth: None,
        u: u.iter().map(|&x| x as f64).collect(),
        v: v.iter().map(|&x| x as f64).collect(),
    };
    write_current_netcdf(&rust_path, &g, Packing::F32).unwrap();
    let frame = LocalFrame::new(60.0, 5.0, 0.0);
    let req = ForcingRequest {
        frame: &frame,
        epoch: epoch(),
        grid: Grid::new(9, 9, 50.0),
        spacing: None,
        window: [-1800.0, 1800.0],
        fill: FillPolicy::Error,
    };
    let a = read_current(&c_path, &req).unwrap();
    let b = read_current(&rust_path, &req).unwrap();
    assert_eq!(a.flow.t.len, 3);
    assert_eq!(a.flow.u, b.flow.u);
    assert_eq!(a.flow.v, b.flow.v);
}
