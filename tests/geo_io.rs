//! Georeferencing and file formats: the local frame against geodesics, NetCDF forcing
//! round trips (packed and analytic), mission/CF outputs re-parsed, and bad inputs.
//! Every input file is made here, in a temporary folder.
#[cfg(feature = "netcdf")]
mod support;
use geographiclib_rs::{DirectGeodesic, Geodesic, InverseGeodesic};
use spillsense::geo::{Epoch, GeoSpec, LocalFrame};
use spillsense::grid::Grid;
use spillsense::io::ais::{parse_ais_track, AisQuery, NumericTime};
use spillsense::io::mission::{
    paths_geojson, qgc_plan, write_paths_geojson, write_qgc_plan, write_qgc_wpl, MissionSettings,
    PathKind, UavMission, UavPath,
};
use std::path::Path;

fn files_in(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

// ---------------------------------------------------------------- the local frame

/// lat/lon → local → lat/lon and local → lat/lon → local within 1 mm up to 50 km, at
/// 0°, 60°, −45° and 80°, with and without rotation; |local| equals the geodesic
/// distance within 1 µm. GeographicLib is accurate to ~15 nm, so 1 mm leaves a margin
/// of 10⁵ and still catches any sign or axis mistake (those are metres to kilometres).
#[test]
fn frame_round_trips_and_is_equidistant() {
    let g = Geodesic::wgs84();
    let (mut worst_rt, mut worst_eq) = (0.0f64, 0.0f64);
    for &lat0 in &[0.0, 60.0, -45.0, 80.0] {
        for &rot in &[0.0, 30.0, -123.4] {
            let f = LocalFrame::new(lat0, 5.0, rot);
            for &s in &[0.0, 1.0, 500.0, 5_000.0, 50_000.0] {
                for k in 0..12 {
                    let azi = k as f64 * 30.0 + 7.0;
                    let (lat, lon): (f64, f64) = g.direct(lat0, 5.0, azi, s);
                    let p = f.to_local(lat, lon);
                    let (la2, lo2) = f.to_geodetic(p);
                    let back: f64 = g.inverse(lat, lon, la2, lo2);
                    let q = f.to_local(la2, lo2);
                    let d_local = (q[0] - p[0]).hypot(q[1] - p[1]);
                    worst_rt = worst_rt.max(back).max(d_local);
                    worst_eq = worst_eq.max((p[0].hypot(p[1]) - s).abs());
                }
            }
        }
    }
    eprintln!("frame: worst round trip {worst_rt:.3e} m, worst |local| − s {worst_eq:.3e} m");
    assert!(worst_rt < 1e-3, "round trip {worst_rt} m");
    assert!(worst_eq < 1e-6, "equidistance {worst_eq} m");
}

/// The rotation convention: x at `rotation_deg` counter-clockwise from east.
#[test]
fn frame_rotation_convention() {
    let g = Geodesic::wgs84();
    let (lat_n, lon_n): (f64, f64) = g.direct(60.0, 5.0, 0.0, 1000.0);
    let (lat_e, lon_e): (f64, f64) = g.direct(60.0, 5.0, 90.0, 1000.0);
    let f0 = LocalFrame::new(60.0, 5.0, 0.0);
    let n0 = f0.to_local(lat_n, lon_n);
    let e0 = f0.to_local(lat_e, lon_e);
    assert!(
        n0[0].abs() < 1e-6 && (n0[1] - 1000.0).abs() < 1e-6,
        "{n0:?}"
    );
    assert!(
        (e0[0] - 1000.0).abs() < 1e-6 && e0[1].abs() < 1e-6,
        "{e0:?}"
    );
    // Rotated by +90°: x points north, y west.
    let f90 = LocalFrame::new(60.0, 5.0, 90.0);
    let n = f90.to_local(lat_n, lon_n);
    let e = f90.to_local(lat_e, lon_e);
    assert!((n[0] - 1000.0).abs() < 1e-6 && n[1].abs() < 1e-6, "{n:?}");
    assert!(e[0].abs() < 1e-6 && (e[1] + 1000.0).abs() < 1e-6, "{e:?}");
    // Velocity rotation at the origin follows the same convention.
    let v = f90.velocity_to_local(60.0, 5.0, [0.0, 1.0]);
    assert!((v[0] - 1.0).abs() < 1e-9 && v[1].abs() < 1e-9, "{v:?}");
    let back = f90.velocity_to_east_north(60.0, 5.0, v);
    assert!((back[0]).abs() < 1e-12 && (back[1] - 1.0).abs() < 1e-12);
    // Meridian convergence 500 m east of 60° N: true north leans west (towards −x) by
    // about d tan φ / N = 500 · √3 / 6.394e6 = 1.354e-4 rad.
    let (la, lo) = f0.to_geodetic([500.0, 0.0]);
    let w = f0.velocity_to_local(la, lo, [0.0, 1.0]);
    let angle = w[0].atan2(w[1]);
    eprintln!("frame: convergence 500 m east of 60N = {angle:.4e} rad");
    assert!(
        (angle + 500.0 * 3f64.sqrt() / 6.394e6).abs() < 1e-7,
        "{angle}"
    );
    assert!(f0.frame_description().contains("azimuthal-equidistant"));
}

#[test]
fn geo_spec_parses_and_names_bad_fields() {
    let s: GeoSpec = toml::from_str(
        "origin = [60.0, 5.0]\nrotation_deg = 15.0\nstart_time = \"2026-12-14T10:00:00Z\"",
    )
    .unwrap();
    s.validate().unwrap();
    assert_eq!(s.frame(), LocalFrame::new(60.0, 5.0, 15.0));
    assert_eq!(
        s.epoch().unwrap().unwrap(),
        Epoch::parse("2026-12-14 10:00:00").unwrap()
    );
    assert!(toml::from_str::<GeoSpec>("origin = [60.0, 5.0]\nrotaton_deg = 1.0").is_err());
    // The key relative to `[geo]`, as every settings type reports it; the scenario
    // puts it inside its section (`geo.origin[0]`, tests/scenario.rs).
    let bad = |t: &str| {
        let e = toml::from_str::<GeoSpec>(t)
            .unwrap()
            .validate()
            .unwrap_err();
        assert!(e.to_string().starts_with(&format!("`{}`: ", e.path)), "{e}");
        e.path
    };
    assert_eq!(bad("origin = [91.0, 5.0]"), "origin[0]");
    assert_eq!(bad("origin = [60.0, 360.0]"), "origin[1]");
    assert_eq!(bad("origin = [60.0, -180.5]"), "origin[1]");
    assert_eq!(
        bad("origin = [60.0, 5.0]\nrotation_deg = nan"),
        "rotation_deg"
    );
    assert_eq!(
        bad("origin = [60.0, 5.0]\nstart_time = \"soon\""),
        "start_time"
    );
    // In a scenario the key is whole.
    let text = format!(
        "{}\n[geo]\norigin = [91.0, 5.0]\n",
        spillsense::scenario::Scenario::paper().to_toml()
    );
    let e = spillsense::scenario::Scenario::from_toml_str(&text, "s.toml").unwrap_err();
    assert!(
        e.to_string().contains("`geo.origin[0]`: latitude 91"),
        "{e}"
    );
}

// ---------------------------------------------------------------- AIS

const AIS: &str = "\
BaseDateTime,MMSI,LAT,LON,SOG
2026-12-14T10:02:00Z,257000001,60.0010,5.0020,3.1
2026-12-14 10:00:00,257000001,60.0000,5.0000,3.0
2026-12-14T10:01:00Z,257000002,59.9,4.9,0.0
2026-12-14T10:01:00Z,257000001,60.0005,5.0010,3.0
2026-12-14T10:03:00Z,257000001,91,181,0
";

#[test]
fn ais_track_is_filtered_sorted_and_local() {
    let frame = LocalFrame::new(60.0, 5.0, 0.0);
    let epoch = Epoch::parse("2026-12-14T10:00:30Z").unwrap();
    let q = AisQuery {
        mmsi: 257000001,
        frame: &frame,
        epoch,
        numeric_time: NumericTime::UnixSeconds,
    };
    let t = parse_ais_track(AIS, Path::new("ais.csv"), &q).unwrap();
    assert_eq!(t.track.times, vec![-30.0, 30.0, 90.0]);
    assert_eq!(t.unavailable, 1);
    let p = t.track.points[2];
    let want = frame.to_local(60.001, 5.002);
    assert!((p[0] - want[0]).abs() < 1e-9 && (p[1] - want[1]).abs() < 1e-9);
    assert!(t.track.points[0][0].abs() < 1e-9 && t.track.points[0][1].abs() < 1e-9);
    // Numeric scenario seconds and lower-case names.
    let csv = "t,mmsi,latitude,lng\n10,7,60,5\n0,7,60.001,5\n";
    let q2 = AisQuery {
        mmsi: 7,
        numeric_time: NumericTime::ScenarioSeconds,
        ..q
    };
    let t2 = parse_ais_track(csv, Path::new("x.csv"), &q2).unwrap();
    assert_eq!(t2.track.times, vec![0.0, 10.0]);
    assert!((t2.track.points[0][1] - 111.4).abs() < 1.0);
}

#[test]
fn ais_errors_are_specific() {
    let frame = LocalFrame::new(60.0, 5.0, 0.0);
    let q = AisQuery {
        mmsi: 257000009,
        frame: &frame,
        epoch: Epoch::parse("2026-12-14T10:00:00Z").unwrap(),
        numeric_time: NumericTime::UnixSeconds,
    };
    let e = parse_ais_track(AIS, Path::new("ais.csv"), &q)
        .unwrap_err()
        .to_string();
    assert!(e.contains("no rows for MMSI 257000009"), "{e}");
    assert!(e.contains("among 5 data rows"), "{e}");
    assert!(e.contains("257000001, 257000002"), "{e}");
    let e = parse_ais_track("when,mmsi,lat,lon\n", Path::new("a.csv"), &q)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("no time column") && e.contains("basedatetime"),
        "{e}"
    );
    let bad = "time,mmsi,lat,lon\n2026-12-14T10:00:00Z,257000009,60,5\n2026-13-14T10:00:00Z,257000009,60,5\n";
    let e = parse_ais_track(bad, Path::new("a.csv"), &q)
        .unwrap_err()
        .to_string();
    assert!(e.contains("line 3") && e.contains("`time`"), "{e}");
    let bad = "time,mmsi,lat,lon\n0,257000009,north,5\n";
    let e = parse_ais_track(bad, Path::new("a.csv"), &q)
        .unwrap_err()
        .to_string();
    assert!(e.contains("line 2") && e.contains("`lat`"), "{e}");
}

// ---------------------------------------------------------------- missions

/// A strict `QGC WPL 110` parser: header, 12 tab-separated fields, sequential
/// indices, line 0 home.
fn parse_wpl(text: &str) -> Result<Vec<Vec<f64>>, String> {
    let mut lines = text.lines();
    if lines.next() != Some("QGC WPL 110") {
        return Err("header".into());
    }
    let mut rows = Vec::new();
    for (k, l) in lines.enumerate() {
        let f: Vec<&str> = l.split('\t').collect();
        if f.len() != 12 {
            return Err(format!("line {k}: {} fields", f.len()));
        }
        let v: Vec<f64> = f
            .iter()
            .map(|s| s.parse::<f64>().map_err(|_| format!("line {k}: `{s}`")))
            .collect::<Result<_, _>>()?;
        if v[0] != k as f64 {
            return Err(format!("line {k}: index {}", v[0]));
        }
        if v[11] != 1.0 {
            return Err(format!("line {k}: autocontinue"));
        }
        rows.push(v);
    }
    let home = rows.first().ok_or("no home")?;
    if home[1] != 1.0 || home[2] != 0.0 {
        return Err("home line is not current=1 frame=0".into());
    }
    if rows[1..]
        .iter()
        .any(|r| r[1] != 0.0 || r[2] != 3.0 || r[3] != 16.0)
    {
        return Err("waypoint not frame 3 command 16".into());
    }
    Ok(rows)
}

#[test]
fn mission_files_follow_the_formats() {
    let dir = tempfile::tempdir().unwrap();
    let frame = LocalFrame::new(60.0, 5.0, 20.0);
    let grid = Grid::new(9, 9, 50.0);
    let wps = [
        (0.0, [50.0, 50.0]),
        (5.0, [100.0, 100.0]),
        (10.0, [150.0, 50.0]),
    ];
    let m = UavMission {
        home: [25.0, 25.0],
        waypoints: &wps,
    };
    let set = MissionSettings {
        altitude_m: 40.0,
        speed_mps: 8.0,
        ..Default::default()
    };
    let plan_path = dir.path().join("uav0.plan");
    write_qgc_plan(&plan_path, &m, &frame, &grid, &set).unwrap();
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&plan_path).unwrap()).unwrap();
    assert_eq!(v["fileType"], "Plan");
    assert_eq!(v["version"], 1);
    assert!(v["groundStation"].is_string());
    let mission = &v["mission"];
    assert_eq!(mission["version"], 2);
    for k in [
        "plannedHomePosition",
        "cruiseSpeed",
        "hoverSpeed",
        "firmwareType",
        "vehicleType",
    ] {
        assert!(!mission[k].is_null(), "mission.{k}");
    }
    assert_eq!(mission["cruiseSpeed"], 8.0);
    let items = mission["items"].as_array().unwrap();
    assert_eq!(items.len(), 3);
    for (i, it) in items.iter().enumerate() {
        assert_eq!(it["type"], "SimpleItem");
        assert_eq!(it["command"], 16);
        assert_eq!(it["frame"], 3);
        assert_eq!(it["autoContinue"], true);
        assert_eq!(it["doJumpId"], i as u64 + 1);
        let p = it["params"].as_array().unwrap();
        assert_eq!(p.len(), 7);
        assert!(p[3].is_null(), "yaw NaN is null");
        let (la, lo) = (p[4].as_f64().unwrap(), p[5].as_f64().unwrap());
        let back = frame.to_local(la, lo);
        let want = wps[i].1;
        assert!((back[0] - want[0]).abs() < 1e-3 && (back[1] - want[1]).abs() < 1e-3);
        assert_eq!(p[6], 40.0);
    }
    let fence = &v["geoFence"];
    assert_eq!(fence["version"], 2);
    assert_eq!(fence["circles"].as_array().unwrap().len(), 0);
    let poly = fence["polygons"][0]["polygon"].as_array().unwrap();
    assert_eq!(poly.len(), 4);
    let ne = frame.to_local(poly[2][0].as_f64().unwrap(), poly[2][1].as_f64().unwrap());
    assert!(
        (ne[0] - 500.0).abs() < 1e-3 && (ne[1] - 500.0).abs() < 1e-3,
        "{ne:?}"
    );
    assert_eq!(v["rallyPoints"]["version"], 2);
    assert_eq!(v["rallyPoints"]["points"].as_array().unwrap().len(), 0);

    let wpl_path = dir.path().join("uav0.waypoints");
    write_qgc_wpl(&wpl_path, &m, &frame, &set).unwrap();
    let rows = parse_wpl(&std::fs::read_to_string(&wpl_path).unwrap()).unwrap();
    assert_eq!(rows.len(), 4);
    let h = frame.to_local(rows[0][8], rows[0][9]);
    assert!((h[0] - 25.0).abs() < 1e-3 && (h[1] - 25.0).abs() < 1e-3);
    assert_eq!(rows[2][10], 40.0);

    let flown = [(0.0, [25.0, 25.0]), (1.0, [30.0, 28.0])];
    let paths = [
        UavPath {
            uav: 0,
            kind: PathKind::Planned,
            points: &wps,
        },
        UavPath {
            uav: 0,
            kind: PathKind::Flown,
            points: &flown,
        },
    ];
    let gj_path = dir.path().join("paths.geojson");
    write_paths_geojson(&gj_path, &paths, &frame, None).unwrap();
    let g: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&gj_path).unwrap()).unwrap();
    assert_eq!(g, paths_geojson(&paths, &frame, None));
    assert_eq!(g["type"], "FeatureCollection");
    let f = g["features"].as_array().unwrap();
    assert_eq!(f.len(), 2);
    assert_eq!(f[1]["properties"]["kind"], "flown");
    assert_eq!(f[0]["geometry"]["type"], "LineString");
    let c0 = &f[0]["geometry"]["coordinates"][0];
    // [lon, lat]: near (5, 60), not (60, 5).
    assert!((c0[0].as_f64().unwrap() - 5.0).abs() < 0.01);
    assert!((c0[1].as_f64().unwrap() - 60.0).abs() < 0.01);
    assert_eq!(f[0]["properties"]["times"][2], 10.0);
    // Only the finished files, no temporaries.
    assert_eq!(
        files_in(dir.path()),
        vec!["paths.geojson", "uav0.plan", "uav0.waypoints"]
    );
    // A rejected mission writes nothing.
    let empty = UavMission {
        home: [0.0, 0.0],
        waypoints: &[],
    };
    assert!(qgc_plan(&empty, &frame, &grid, &set).is_err());
    assert!(write_qgc_plan(&dir.path().join("bad.plan"), &empty, &frame, &grid, &set).is_err());
    assert_eq!(files_in(dir.path()).len(), 3);
}

#[cfg(feature = "netcdf")]
mod netcdf_files {
    use super::*;
    use crate::support::{epoch, forcing_request, Nc, LAT0, LON0};
    use netcdf_writer::{NcAttrValue, NcFileBuilder, NcWriteOptions};
    use spillsense::io::cf_writer::{
        write_estimate_netcdf, write_tracks_netcdf, CfMetadata, EstimateSeries, TrackSeries,
    };
    use spillsense::io::current_writer::{
        write_current_netcdf, write_vector_netcdf, Packing, VectorGrid, VectorKind,
    };
    use spillsense::io::netcdf_reader::{read_current, read_forcing, ForcingRequest, WindInput};
    use spillsense::io::FillPolicy;
    use spillsense::process::{FlowField, PaperFlow};

    fn axis(a: f64, step: f64, n: usize) -> Vec<f64> {
        (0..n).map(|k| a + k as f64 * step).collect()
    }

    fn request(frame: &LocalFrame, window: [f64; 2]) -> ForcingRequest<'_> {
        forcing_request(frame, window, FillPolicy::Error)
    }

    /// A field linear in lat, lon (0…360, about 359° E) and t (grid components, m/s).
    fn linear(lat: f64, lon: f64, t: f64) -> [f64; 2] {
        [
            0.3 + 40.0 * (lat - LAT0) - 25.0 * (lon - 359.0) + 2e-4 * t,
            -0.2 + 10.0 * (lat - LAT0) + 30.0 * (lon - 359.0) - 1e-4 * t,
        ]
    }

    /// `linear` published as a provider would: east/north components at each node.
    fn linear_grid(frame: &LocalFrame, lat: Vec<f64>, lon: Vec<f64>, times: &[f64]) -> VectorGrid {
        let (mut u, mut v) = (vec![], vec![]);
        for &t in times {
            for &la in &lat {
                for &lo in &lon {
                    let en = frame.velocity_to_east_north(la, lo, linear(la, lo, t));
                    u.push(en[0]);
                    v.push(en[1]);
                }
            }
        }
        VectorGrid {
            lat,
            lon,
            time: times.iter().map(|t| t / 60.0).collect(),
            time_units: "minutes since 2026-12-14 10:00:00".into(),
            depth: Some(0.494),
            u,
            v,
        }
    }

    /// Packed i16, read back and resampled: a field linear in lat/lon/t is reproduced
    /// by the (convex) bilinear-in-space, linear-in-time weights exactly, so the only
    /// error is packing: at most scale_factor/2 per east/north value; turned into grid
    /// components by the frame Jacobian (a rotation to 1e-8) it is at most
    /// |J00| q_u/2 + |J01| q_v/2, and a convex combination of such errors is no larger
    /// (1e-6 relative slack for the Jacobian's variation over the block). Also tests a
    /// depth dimension, a descending latitude axis, 0…360 longitudes and minutes.
    #[test]
    fn packed_current_round_trip_within_half_a_quantum() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("cur.nc");
        let frame = LocalFrame::new(LAT0, LON0 - 6.0, 10.0); // lon −1°: file in 0…360
        let times = axis(-120.0, 120.0, 5); // −120 … 360 s
        let lat: Vec<f64> = axis(LAT0 + 0.02, -0.004, 11); // descending
        let lon: Vec<f64> = axis(359.0 - 0.01, 0.004, 11);
        let g = linear_grid(&frame, lat, lon, &times);
        let packs = write_current_netcdf(&path, &g, Packing::I16)
            .unwrap()
            .unwrap();
        let f = read_current(&path, &request(&frame, [-30.0, 300.0])).unwrap();
        assert!(f.notes.iter().any(|n| n.contains("depth")), "{:?}", f.notes);
        assert_eq!(f.flow.t.start, -120.0);
        assert_eq!(f.flow.t.len, 5);
        assert_eq!((f.flow.x.len, f.flow.y.len), (11, 11));
        let mut worst = 0.0f64;
        for it in 0..f.flow.t.len {
            let t = f.flow.t.start + it as f64 * f.flow.t.step;
            for iy in 0..11 {
                for ix in 0..11 {
                    let p = [ix as f64 * 50.0, iy as f64 * 50.0];
                    let (la, lo) = frame.to_geodetic(p);
                    let lo360 = lo.rem_euclid(360.0);
                    let want = linear(la, lo360, t);
                    let j = frame.jacobian(la, lo);
                    let got = f.flow.velocity(t, p);
                    for c in 0..2 {
                        let bound = 0.5
                            * (j[c][0].abs() * packs[0].scale_factor
                                + j[c][1].abs() * packs[1].scale_factor)
                            * (1.0 + 1e-6)
                            + 1e-12;
                        let e = (got[c] - want[c]).abs();
                        worst = worst.max(e / bound);
                        assert!(e <= bound, "node {ix},{iy} t {t}: {e} > {bound}");
                    }
                }
            }
        }
        eprintln!(
            "packed round trip: q_u = {:.3e}, worst error = {worst:.3} of the bound",
            packs[0].scale_factor
        );
    }

    /// The paper's field (44) around a georeferenced origin, published on a lat/lon grid
    /// of ~280 m cells (0.0025° × 0.005° at 60° N), read back and resampled. (44) is
    /// affine in x, y for fixed t and bilinear in (x, t), so interpolation in x, y, t
    /// would be exact; what remains is that lat/lon → metres is not affine over a
    /// cell: bilinear interpolation of the mapping itself misses by e_p (measured here,
    /// about 2.6 mm, from the λ² term (N/2) sin φ cos φ Δλ² of the northing), so the
    /// velocity error is bounded by ‖∇a‖∞ max|e_p| with ‖∇a‖∞ = (12/3600) max(2, 1 + 2t/600)
    /// (row sums), plus f32 rounding (≤ 6e-8 |a|, allowed 1e-7 |a|); the reader turns
    /// east/north into grid components at the file nodes, so the axes' turn across a
    /// cell adds nothing. With i16 packing add scale_factor/2 (× 1.001 for the turn).
    #[test]
    fn paper_field_through_a_lat_lon_grid() {
        let dir = tempfile::tempdir().unwrap();
        let frame = LocalFrame::new(LAT0, LON0, 0.0);
        let times = axis(-60.0, 60.0, 8); // −60 … 360 s
        let lat = axis(LAT0 - 0.0025, 0.0025, 5);
        let lon = axis(LON0 - 0.005, 0.005, 5);
        let g = VectorGrid::sample(
            &PaperFlow,
            &frame,
            lat.clone(),
            lon.clone(),
            &times,
            &epoch(),
        );
        // e_p: bilinear interpolation of the map (lat, lon) → p at the output nodes.
        let mut ep = 0.0f64;
        for iy in 0..11 {
            for ix in 0..11 {
                let p = [ix as f64 * 50.0, iy as f64 * 50.0];
                let (la, lo) = frame.to_geodetic(p);
                let j = ((la - lat[0]) / 0.0025).floor().min(3.0) as usize;
                let i = ((lo - lon[0]) / 0.005).floor().min(3.0) as usize;
                let (fj, fi) = ((la - lat[j]) / 0.0025, (lo - lon[i]) / 0.005);
                let mut q = [0.0; 2];
                for (dj, wj) in [(0, 1.0 - fj), (1, fj)] {
                    for (di, wi) in [(0, 1.0 - fi), (1, fi)] {
                        let c = frame.to_local(lat[j + dj], lon[i + di]);
                        q[0] += wj * wi * c[0];
                        q[1] += wj * wi * c[1];
                    }
                }
                ep = ep.max((q[0] - p[0]).hypot(q[1] - p[1]));
            }
        }
        let s = 12.0 / 3600.0;
        for packing in [Packing::F32, Packing::I16] {
            let path = dir.path().join(format!("paper-{packing:?}.nc"));
            let packs = write_current_netcdf(&path, &g, packing).unwrap();
            let f = read_current(&path, &request(&frame, [0.0, 300.0])).unwrap();
            let q = packs.map_or(0.0, |p| 0.5 * p[0].scale_factor.max(p[1].scale_factor));
            let mut worst = 0.0f64;
            for &t in &[0.0, 60.0, 123.0, 240.0, 300.0] {
                let grad = s * (2.0f64).max(1.0 + 2.0 * t / 600.0);
                for iy in 0..11 {
                    for ix in 0..11 {
                        let p = [ix as f64 * 50.0, iy as f64 * 50.0];
                        let want = PaperFlow.velocity(t, p);
                        let got = f.flow.velocity(t, p);
                        let mag = want[0].abs().max(want[1].abs());
                        let bound = grad * ep + 1e-7 * mag + 1.001 * q + 1e-9;
                        for c in 0..2 {
                            let e = (got[c] - want[c]).abs();
                            worst = worst.max(e);
                            assert!(
                                e <= bound,
                                "{packing:?} t {t} node {ix},{iy}: {e} > {bound}"
                            );
                        }
                    }
                }
            }
            eprintln!(
                "paper field (44), {packing:?}: max|e_p| = {ep:.3e} m, worst velocity error = {worst:.3e} m/s, half quantum = {q:.3e}"
            );
        }
        assert!(ep > 1e-4 && ep < 1e-2, "e_p = {ep}");
    }

    /// Wind adds windage × wind; the default is 3 %.
    #[test]
    fn wind_drift_adds_windage() {
        let dir = tempfile::tempdir().unwrap();
        let frame = LocalFrame::new(LAT0, LON0, 0.0);
        let times = axis(0.0, 600.0, 2);
        let (lat, lon) = (axis(59.99, 0.01, 3), axis(4.98, 0.02, 3));
        let n = 2 * 9;
        let cur = VectorGrid {
            lat: lat.clone(),
            lon: lon.clone(),
            time: times.clone(),
            time_units: "seconds since 2026-12-14T10:00:00Z".into(),
            depth: None,
            u: vec![0.1; n],
            v: vec![0.0; n],
        };
        let wind = VectorGrid {
            u: vec![0.0; n],
            v: vec![10.0; n],
            ..cur.clone()
        };
        let (cp, wp) = (dir.path().join("c.nc"), dir.path().join("w.nc"));
        write_current_netcdf(&cp, &cur, Packing::F32).unwrap();
        write_vector_netcdf(&wp, &wind, VectorKind::Wind, Packing::F32).unwrap();
        let w = WindInput {
            path: &wp,
            windage: spillsense::io::netcdf_reader::DEFAULT_WINDAGE,
        };
        let f = read_forcing(&cp, Some(w), &request(&frame, [0.0, 300.0])).unwrap();
        let a = f.flow.velocity(100.0, [250.0, 250.0]);
        assert!(
            (a[0] - 0.1).abs() < 1e-4 && (a[1] - 0.3).abs() < 1e-4,
            "{a:?}"
        );
        assert_eq!(f.variables.len(), 2);
        assert!(f.variables[1].contains("u10"));
    }

    fn small_current(path: &Path, lat: Vec<f64>, lon: Vec<f64>, times: Vec<f64>) -> VectorGrid {
        let n = times.len() * lat.len() * lon.len();
        let g = VectorGrid {
            lat,
            lon,
            time: times,
            time_units: "seconds since 2026-12-14 10:00:00".into(),
            depth: None,
            u: vec![0.2; n],
            v: vec![-0.1; n],
        };
        write_current_netcdf(path, &g, Packing::I16).unwrap();
        g
    }

    /// A fill value inside the needed region: an error naming the variable and place by
    /// default; with ValidNeighbours it is bridged and the notes say so. A fill value
    /// outside the region is harmless.
    #[test]
    fn fill_values_in_and_outside_the_region() {
        let dir = tempfile::tempdir().unwrap();
        let frame = LocalFrame::new(LAT0, LON0, 0.0);
        let (lat, lon) = (axis(59.99, 0.005, 5), axis(4.98, 0.01, 5));
        let times = vec![0.0, 600.0];
        let mut g = small_current(&dir.path().join("tmp.nc"), lat, lon, times);
        // (lat 60.0, lon 5.0) = index (2, 2) at time 0: inside.
        g.u[2 * 5 + 2] = f64::NAN;
        let inside = dir.path().join("inside.nc");
        write_current_netcdf(&inside, &g, Packing::I16).unwrap();
        let e = read_current(&inside, &request(&frame, [0.0, 300.0]))
            .unwrap_err()
            .to_string();
        assert!(e.contains("`uo` has a missing value"), "{e}");
        assert!(e.contains("ValidNeighbours"), "{e}");
        let mut req = request(&frame, [0.0, 300.0]);
        req.fill = FillPolicy::ValidNeighbours;
        let f = read_current(&inside, &req).unwrap();
        assert!(
            f.notes.iter().any(|n| n.contains("missing corners")),
            "{:?}",
            f.notes
        );
        let a = f.flow.velocity(0.0, [0.0, 0.0]);
        assert!((a[0] - 0.2).abs() < 1e-3, "{a:?}");
        // Far corner (lat 60.01, lon 5.02) is outside the 500 m domain.
        g.u[2 * 5 + 2] = 0.2;
        g.u[4 * 5 + 4] = f64::NAN;
        let outside = dir.path().join("outside.nc");
        write_current_netcdf(&outside, &g, Packing::I16).unwrap();
        read_current(&outside, &request(&frame, [0.0, 300.0])).unwrap();
    }

    fn text(s: &str) -> NcAttrValue {
        NcAttrValue::Chars(s.into())
    }

    /// Write `b` to `path` (NetCDF-3 64-bit offset, pure Rust).
    fn save(b: &NcFileBuilder, path: &Path) {
        std::fs::write(path, b.to_vec(NcWriteOptions::offset64()).unwrap().1).unwrap();
    }

    fn raw_file(path: &Path, var: &str, time_units: Option<&str>, times: &[f64]) {
        let mut f = NcFileBuilder::new();
        let td = f.add_dimension("time", times.len() as u64).unwrap();
        let la = f.add_dimension("lat", 3).unwrap();
        let lo = f.add_dimension("lon", 3).unwrap();
        let t = f.add_variable::<f64>("time", &[td]).unwrap();
        if let Some(u) = time_units {
            f.add_variable_attribute(t, "units", text(u)).unwrap();
        }
        f.write_variable(t, times).unwrap();
        let v = f.add_variable::<f64>("lat", &[la]).unwrap();
        f.write_variable(v, &[59.99, 60.0, 60.01]).unwrap();
        let v = f.add_variable::<f64>("lon", &[lo]).unwrap();
        f.write_variable(v, &[4.98, 5.0, 5.02]).unwrap();
        for name in [var, "vo"] {
            let v = f.add_variable::<f32>(name, &[td, la, lo]).unwrap();
            f.write_variable(v, &vec![0.1f32; 9 * times.len()]).unwrap();
        }
        save(&f, path);
    }

    /// Reading fails clearly, and nothing is written when it does (the importer below
    /// writes its output only after a successful read).
    #[test]
    fn bad_forcing_files_give_clear_errors_and_no_output() {
        let dir = tempfile::tempdir().unwrap();
        let out = tempfile::tempdir().unwrap();
        let frame = LocalFrame::new(LAT0, LON0, 0.0);
        let import = |input: &Path, window: [f64; 2]| -> String {
            match read_current(input, &request(&frame, window)) {
                Ok(f) => {
                    let g = VectorGrid {
                        lat: vec![0.0],
                        lon: vec![0.0],
                        time: vec![0.0],
                        time_units: "seconds since 2026-12-14".into(),
                        depth: None,
                        u: vec![f.flow.u[0]],
                        v: vec![f.flow.v[0]],
                    };
                    write_current_netcdf(&out.path().join("imported.nc"), &g, Packing::F32)
                        .unwrap();
                    String::new()
                }
                Err(e) => e.to_string(),
            }
        };
        let secs = "seconds since 2026-12-14 10:00:00";
        // No currents.
        let p = dir.path().join("nocur.nc");
        raw_file(&p, "temperature", Some(secs), &[0.0, 600.0]);
        let e = import(&p, [0.0, 300.0]);
        assert!(e.contains("no eastward current variable"), "{e}");
        assert!(
            e.contains("eastward_sea_water_velocity") && e.contains("water_u"),
            "{e}"
        );
        assert!(e.contains("temperature"), "{e}");
        // Outside the area: the file ends at 60.001 N; the domain reaches 60.0045 N.
        let p = dir.path().join("south.nc");
        small_current(
            &p,
            axis(59.99, 0.0055, 3),
            axis(4.98, 0.02, 3),
            vec![0.0, 600.0],
        );
        let e = import(&p, [0.0, 300.0]);
        assert!(e.contains("does not cover the scenario area"), "{e}");
        assert!(e.contains("latitude range 59.99..60.001"), "{e}");
        assert!(
            e.contains("short in the north") && !e.contains("longitude"),
            "{e}"
        );
        let p = dir.path().join("far.nc");
        small_current(&p, axis(61.0, 0.1, 3), axis(6.0, 0.1, 3), vec![0.0, 600.0]);
        let e = import(&p, [0.0, 300.0]);
        assert!(
            e.contains("1° short in the south") && e.contains("short in the west"),
            "{e}"
        );
        // Time window not covered.
        let p = dir.path().join("early.nc");
        small_current(
            &p,
            axis(59.99, 0.01, 3),
            axis(4.98, 0.02, 3),
            vec![-3600.0, -1500.0],
        );
        let e = import(&p, [-30.0, 300.0]);
        assert!(
            e.contains("time axis ends 1800 s before the scenario's end"),
            "{e}"
        );
        assert!(e.contains("2026-12-14T09:35:00Z"), "{e}");
        // Broken time axes.
        let p = dir.path().join("backwards.nc");
        raw_file(&p, "uo", Some(secs), &[0.0, 600.0, 300.0]);
        let e = import(&p, [0.0, 300.0]);
        assert!(
            e.contains("broken time axis") && e.contains("not strictly increasing"),
            "{e}"
        );
        let p = dir.path().join("nounits.nc");
        raw_file(&p, "uo", None, &[0.0, 600.0]);
        let e = import(&p, [0.0, 300.0]);
        assert!(
            e.contains("broken time axis") && e.contains("no `units`"),
            "{e}"
        );
        let p = dir.path().join("badunits.nc");
        raw_file(&p, "uo", Some("fortnights since 2026-12-14"), &[0.0, 600.0]);
        let e = import(&p, [0.0, 300.0]);
        assert!(
            e.contains("broken time axis") && e.contains("fortnights"),
            "{e}"
        );
        assert!(files_in(out.path()).is_empty());
        // The good case does write, so the check above can fail.
        let p = dir.path().join("good.nc");
        raw_file(&p, "uo", Some(secs), &[0.0, 600.0]);
        assert_eq!(import(&p, [0.0, 300.0]), "");
        assert_eq!(files_in(out.path()), vec!["imported.nc"]);
    }

    /// Found by standard_name under an unusual name, 2-D `nav_lat(y, x)`/`nav_lon(y, x)`
    /// that form a regular grid, `hours since` with irregular steps (resampled onto the
    /// smallest step; a field linear in time is kept exactly up to f32 rounding).
    #[test]
    fn standard_names_2d_coordinates_and_irregular_time() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("nemo.nc");
        let hours = [9.5, 10.0, 10.25, 11.0];
        let (ny, nx) = (3, 4);
        {
            let mut f = NcFileBuilder::new();
            let td = f.add_dimension("time_counter", 4).unwrap();
            let yd = f.add_dimension("y", ny as u64).unwrap();
            let xd = f.add_dimension("x", nx as u64).unwrap();
            let t = f.add_variable::<f64>("time_counter", &[td]).unwrap();
            f.add_variable_attribute(t, "standard_name", text("time"))
                .unwrap();
            f.add_variable_attribute(t, "units", text("hours since 2026-12-14"))
                .unwrap();
            f.write_variable(t, &hours).unwrap();
            let lat: Vec<f64> = (0..ny * nx)
                .map(|k| 59.99 + 0.01 * (k / nx) as f64)
                .collect();
            let lon: Vec<f64> = (0..ny * nx)
                .map(|k| 4.98 + 0.01 * (k % nx) as f64)
                .collect();
            for (name, vals) in [("nav_lat", &lat), ("nav_lon", &lon)] {
                let c = f.add_variable::<f64>(name, &[yd, xd]).unwrap();
                f.write_variable(c, vals).unwrap();
            }
            for (name, sn, val) in [
                ("U_surf", "surface_eastward_sea_water_velocity", 0.1f32),
                ("V_surf", "surface_northward_sea_water_velocity", 0.0f32),
            ] {
                let v = f.add_variable::<f32>(name, &[td, yd, xd]).unwrap();
                f.add_variable_attribute(v, "standard_name", text(sn))
                    .unwrap();
                let data: Vec<f32> = (0..4 * ny * nx)
                    .map(|k| {
                        val + if val > 0.0 {
                            1e-5 * ((hours[k / 12] - 10.0) * 3600.0) as f32
                        } else {
                            0.0
                        }
                    })
                    .collect();
                f.write_variable(v, &data).unwrap();
            }
            save(&f, &path);
        }
        let frame = LocalFrame::new(LAT0, LON0, 0.0);
        let f = read_current(&path, &request(&frame, [-1800.0, 300.0])).unwrap();
        assert!(
            f.variables[0].contains("U_surf, V_surf"),
            "{:?}",
            f.variables
        );
        assert_eq!(
            (f.flow.t.start, f.flow.t.step, f.flow.t.len),
            (-1800.0, 900.0, 4)
        );
        for &t in &[-1800.0, -450.0, 0.0, 300.0, 900.0] {
            let a = f.flow.velocity(t, [250.0, 250.0]);
            assert!((a[0] - (0.1 + 1e-5 * t)).abs() < 1e-6, "t {t}: {a:?}");
        }
    }

    fn meta() -> CfMetadata<'static> {
        CfMetadata {
            title: "spillsense test",
            command: "spillsense run paper.toml",
            source: "spillsense 0.1.0",
            scenario_toml: "[geo]\norigin = [60.0, 5.0]\n",
            created_unix_s: None,
        }
    }

    #[test]
    fn estimate_file_is_cf() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("estimate.nc");
        let frame = LocalFrame::new(LAT0, LON0, 0.0);
        let grid = Grid::new(3, 2, 50.0);
        let times = [0.0, 5.0];
        let est: Vec<Vec<f64>> = (0..2)
            .map(|k| (0..6).map(|i| i as f64 + 10.0 * k as f64).collect())
            .collect();
        let mut var: Vec<Vec<f64>> = vec![vec![4.0; 6], vec![9.0; 6]];
        var[1][5] = -1e-18; // round-off below zero → 0
        let series = EstimateSeries {
            grid,
            times: &times,
            estimate: &est,
            variance: &var,
            units: "g",
        };
        write_estimate_netcdf(&path, &series, &frame, &epoch(), &meta()).unwrap();
        let f = Nc::open(&path);
        assert_eq!(f.gattr("Conventions"), "CF-1.8");
        assert!(f.gattr("history").contains("spillsense run paper.toml"));
        assert!(f.gattr("scenario").contains("origin = [60.0, 5.0]"));
        assert!(f.gattr("frame").contains("azimuthal-equidistant"));
        assert_eq!(f.attr("time", "units"), "seconds since 2026-12-14 10:00:00");
        assert_eq!(f.attr("time", "standard_name"), "time");
        assert_eq!(f.dims("concentration"), ["time", "y", "x"]);
        assert_eq!(f.attr("concentration", "units"), "g");
        assert_eq!(f.attr("concentration", "coordinates"), "lat lon");
        assert_eq!(
            f.attr("concentration", "ancillary_variables"),
            "concentration_standard_error"
        );
        assert!(f.has_attr("concentration", "_FillValue"));
        // State (m, n) = (3, 2) is index (2−1)·3 + (3−1) = 5 → [y=1][x=2].
        let vals = f.values("concentration");
        assert_eq!(vals[6 + 5], 15.0);
        assert!(f
            .attr("concentration_standard_error", "long_name")
            .contains("standard error"));
        let s = f.values("concentration_standard_error");
        assert_eq!((s[0], s[6], s[11]), (2.0, 3.0, 0.0));
        assert_eq!(f.values("x"), vec![50.0, 100.0, 150.0]);
        assert_eq!(f.attr("x", "units"), "m");
        assert_eq!(f.attr("lat", "standard_name"), "latitude");
        assert_eq!(f.attr("lat", "units"), "degrees_north");
        assert_eq!(f.attr("lon", "units"), "degrees_east");
        let (la, lo) = (f.values("lat"), f.values("lon"));
        assert!((frame.to_local(la[5], lo[5])[1] - 100.0).abs() < 1e-6);
        assert_eq!(f.attr("crs", "grid_mapping_name"), "azimuthal_equidistant");
        assert_eq!(files_in(dir.path()), vec!["estimate.nc"]);
    }

    #[test]
    fn trajectory_file_is_cf() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("tracks.nc");
        let frame = LocalFrame::new(LAT0, LON0, 0.0);
        let a = [
            (0.0, [25.0, 25.0]),
            (1.0, [26.0, 25.5]),
            (2.0, [27.0, 26.0]),
        ];
        let b = [(0.0, [100.0, 100.0])];
        let tracks = [
            TrackSeries {
                uav: 0,
                samples: &a,
            },
            TrackSeries {
                uav: 1,
                samples: &b,
            },
        ];
        write_tracks_netcdf(&path, &tracks, &frame, &epoch(), &meta()).unwrap();
        let f = Nc::open(&path);
        assert_eq!(f.gattr("featureType"), "trajectory");
        assert_eq!(f.gattr("Conventions"), "CF-1.8");
        assert_eq!(f.attr("trajectory", "cf_role"), "trajectory_id");
        assert_eq!(f.dims("time"), ["trajectory", "obs"]);
        assert!(f
            .attr("time", "units")
            .starts_with("seconds since 2026-12-14"));
        let tv = f.values("time");
        let fill = f.attr_f64("time", "_FillValue");
        assert_eq!(&tv[..4], &[0.0, 1.0, 2.0, 0.0]);
        assert_eq!(tv[4], fill);
        for v in ["lat", "lon", "x", "y"] {
            assert!(f.has_var(v), "{v}");
        }
        assert_eq!(f.attr("lat", "standard_name"), "latitude");
        assert_eq!(f.attr("x", "coordinates"), "time lat lon");
    }

    /// A writer failure (bad input, or a NetCDF error midway) leaves neither the file
    /// nor a temporary.
    #[test]
    fn failed_writes_leave_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let frame = LocalFrame::new(LAT0, LON0, 0.0);
        let est = vec![vec![0.0; 5]];
        let series = EstimateSeries {
            grid: Grid::new(3, 2, 50.0),
            times: &[0.0],
            estimate: &est,
            variance: &est,
            units: "g",
        };
        let e = write_estimate_netcdf(&dir.path().join("a.nc"), &series, &frame, &epoch(), &meta())
            .unwrap_err();
        assert!(e.to_string().contains("N_x N_y = 6"), "{e}");
        let ok = vec![vec![0.0; 6]];
        let series = EstimateSeries {
            estimate: &ok,
            variance: &ok,
            ..series
        };
        // A complete file whose rename fails (the destination is a folder): the
        // temporary is removed.
        let folder = dir.path().join("b.nc");
        std::fs::create_dir(&folder).unwrap();
        let e = write_estimate_netcdf(&folder, &series, &frame, &epoch(), &meta());
        assert!(e.unwrap_err().to_string().contains("cannot move"));
        std::fs::remove_dir(&folder).unwrap();
        assert!(
            files_in(dir.path()).is_empty(),
            "{:?}",
            files_in(dir.path())
        );
    }
}
