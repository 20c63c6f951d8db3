//! The georeferenced workflow end to end: the shipped example `scenarios/geo/` against
//! its generator, a NetCDF current through the scenario against the analytic one, a
//! short run writing CF and mission files (re-parsed with the format rules), and bad
//! inputs that must fail by name and write nothing.
#[cfg(feature = "netcdf")]
mod support;
#[cfg(feature = "netcdf")]
mod netcdf_workflow {
    use crate::support::Nc;
    use std::path::{Path, PathBuf};

    use spillsense::app::{
        export_mission, export_run_dir, generate_geo_example, run_geo, GEO_EXAMPLE_MMSI,
        GEO_EXAMPLE_ORIGIN,
    };
    use spillsense::process::{integrate, FlowField, PaperFlow, PaperTrack, SourceTrack};
    use spillsense::scenario::{CurrentSpec, Scenario, StrategyKind};

    fn shipped() -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/geo")
    }

    fn files_in(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    /// The example generated into a fresh temporary folder.
    fn generated() -> tempfile::TempDir {
        let dir = tempfile::tempdir().unwrap();
        generate_geo_example(dir.path()).unwrap();
        dir
    }

    /// The example's TOML with `edits` (old, new) applied, written as `name` into `dir`
    /// (next to the generated inputs) and loaded.
    fn variant(dir: &Path, name: &str, edits: &[(&str, &str)]) -> Result<Scenario, String> {
        let mut text = std::fs::read_to_string(dir.join("spill.toml")).unwrap();
        for (a, b) in edits {
            assert!(text.contains(a), "`{a}` not in the example");
            text = text.replace(a, b);
        }
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        Scenario::load(&p).map_err(|e| e.to_string())
    }

    fn nc_values(path: &Path, var: &str) -> Vec<f64> {
        Nc::open(path).values(var)
    }

    /// Regenerates the shipped example in place (`cargo test … -- --ignored`).
    #[test]
    #[ignore]
    fn write_shipped_example() {
        generate_geo_example(&shipped()).unwrap();
    }

    /// The shipped example loads, reads its NetCDF current and AIS tracks, is what the
    /// generator writes (text files byte for byte, NetCDF variables value for value), is
    /// small, and its TOML round-trips from any folder (file references made absolute).
    /// The AIS tracks reproduce (45) to within 0.1 m: linear interpolation between 10 s
    /// samples misses by at most |ξ''| Δt²/8 = 500 (√5/4) (ω₁/600)² · 100/8 = 8.3 mm, and
    /// 6-decimal degrees round by at most 0.056 m (lat) and 0.027 m (lon).
    #[test]
    fn shipped_example_loads_and_matches_the_generator() {
        let s = Scenario::load(&shipped().join("spill.toml")).unwrap();
        let g = s.geo.as_ref().expect("[geo]");
        assert_eq!(g.origin, GEO_EXAMPLE_ORIGIN);
        assert!(matches!(
            s.process.current,
            CurrentSpec::Netcdf {
                wind_file: Some(_),
                ..
            }
        ));
        let m = s.process_model();
        let mut worst = 0.0f64;
        for (k, scale) in [1.0, 0.5].into_iter().enumerate() {
            for j in 0..=330 {
                let t = -30.0 + j as f64;
                let (a, b) = (m.sources[k].position(t), PaperTrack { scale }.position(t));
                worst = worst.max((a[0] - b[0]).hypot(a[1] - b[1]));
            }
        }
        eprintln!("AIS tracks vs (45): worst {worst:.3e} m");
        assert!(worst < 0.1, "{worst}");

        let fresh = generated();
        assert_eq!(
            files_in(fresh.path()),
            ["ais.csv", "current.nc", "spill.toml", "wind.nc"]
        );
        for f in ["spill.toml", "ais.csv"] {
            assert_eq!(
                std::fs::read_to_string(fresh.path().join(f)).unwrap(),
                std::fs::read_to_string(shipped().join(f)).unwrap(),
                "{f} differs from the generator's"
            );
        }
        for (f, vars) in [
            ("current.nc", ["uo", "vo", "lat", "lon", "time"]),
            ("wind.nc", ["u10", "v10", "lat", "lon", "time"]),
        ] {
            for v in vars {
                assert_eq!(
                    nc_values(&fresh.path().join(f), v),
                    nc_values(&shipped().join(f), v),
                    "{f}: {v}"
                );
            }
            let size = std::fs::metadata(shipped().join(f)).unwrap().len();
            assert!(size < 200_000, "{f} is {size} bytes");
        }
        // Round trip through to_toml, loaded from another folder.
        let again = Scenario::load(&{
            let p = fresh.path().join("elsewhere.toml");
            std::fs::write(&p, s.to_toml()).unwrap();
            p
        })
        .unwrap();
        assert_eq!(again.to_toml(), s.to_toml());
        assert!(s.to_toml().contains("[geo]") && s.to_toml().contains("[mission]"));
    }

    /// The analytic current (44) sampled onto the example's lat/lon grid, read back through
    /// the scenario (`kind = "netcdf"`, no wind), against the same scenario with
    /// `kind = "paper"`.
    ///
    /// Velocity: (44) is multilinear in (x, y, t), so the reader's bilinear/linear
    /// resampling and the model's trilinear interpolation are exact for it; what remains is
    /// the lat/lon → metres map not being affine over a 111 m × 109 m file cell, a
    /// position error e_p well under a millimetre (0.2 mm measured), times ‖∇a‖∞ =
    /// (12/3600)·2 s⁻¹ (t ≤ 300 s), plus f32 rounding (6·10⁻⁸ |a|, |a| ≤ 4 m/s):
    /// together about 1.5e-6 m/s (measured 1.48e-6). Bound used: 1e-5 m/s.
    ///
    /// Concentration: the two models differ only in A(t), by δA ~ ‖δa‖/h per entry, so
    /// ‖c₁ − c₂‖ ≲ ∫ ‖δA‖ ‖c‖ ds: with ‖δa‖ ≤ 1e-5 m/s, h = 50 m and 90 s of integration
    /// (−30 … 60 s) the relative difference is at most of order 90 · 1e-5 / 50 = 1.8e-5
    /// times a small operator-norm factor (the central difference couples two neighbours
    /// per axis); the bound is 5e-5 (measured 1.0e-6). A swapped or sign-flipped
    /// component, or a wrong frame, changes the current by O(1 m/s) and c by O(1).
    #[test]
    fn netcdf_current_drives_the_process_like_the_analytic_one() {
        let dir = generated();
        let mut nc = Scenario::load(&dir.path().join("spill.toml")).unwrap();
        nc.process.current = CurrentSpec::Netcdf {
            file: "current.nc".into(),
            wind_file: None,
            windage: None,
        };
        nc.validate().unwrap();
        let mut paper = nc.clone();
        paper.process.current = CurrentSpec::Paper;
        let (mn, mp) = (nc.process_model(), paper.process_model());
        let grid = nc.grid();
        let mut worst_v = 0.0f64;
        for &t in &[-30.0, 0.0, 17.0, 60.0, 150.0, 300.0] {
            for k in 0..=20 {
                for j in 0..=20 {
                    let p = [25.0 * k as f64, 25.0 * j as f64];
                    let (a, b) = (mn.flow.velocity(t, p), PaperFlow.velocity(t, p));
                    worst_v = worst_v.max((a[0] - b[0]).abs()).max((a[1] - b[1]).abs());
                }
            }
        }
        let theta = nc.theta();
        let run = |m: &spillsense::process::ProcessModel| {
            let mut c = vec![0.0; grid.n_states()];
            integrate(m, &mut c, &theta, -30.0, 60.0, 0.1, |_, _| {});
            c
        };
        let (cn, cp) = (run(&mn), run(&mp));
        let norm = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
        let diff: Vec<f64> = cn.iter().zip(&cp).map(|(a, b)| a - b).collect();
        let rel = norm(&diff) / norm(&cp);
        eprintln!(
            "NetCDF vs analytic current: worst velocity error {worst_v:.3e} m/s; ‖c_nc − c_paper‖/‖c_paper‖ at t = 60 s: {rel:.3e} (‖c‖ = {:.3e})",
            norm(&cp)
        );
        assert!(norm(&cp) > 1e-3, "the sources put mass into the domain");
        assert!(worst_v < 1e-5, "{worst_v}");
        assert!(rel < 5e-5, "{rel}");
    }

    /// A strict `QGC WPL 110` reader: header, 12 tab-separated numeric fields, sequential
    /// indices, line 0 home (current 1, frame 0), waypoints frame 3 command 16.
    fn parse_wpl(text: &str) -> Vec<Vec<f64>> {
        let mut lines = text.lines();
        assert_eq!(lines.next(), Some("QGC WPL 110"));
        let rows: Vec<Vec<f64>> = lines
            .enumerate()
            .map(|(k, l)| {
                let f: Vec<f64> = l.split('\t').map(|s| s.parse().unwrap()).collect();
                assert_eq!(f.len(), 12, "line {k}");
                assert_eq!(f[0], k as f64);
                assert_eq!(f[11], 1.0);
                f
            })
            .collect();
        assert_eq!((rows[0][1], rows[0][2]), (1.0, 0.0), "home line");
        for r in &rows[1..] {
            assert_eq!((r[1], r[2], r[3]), (0.0, 3.0, 16.0));
        }
        rows
    }

    /// A 25 s run of the example (exact planner) writes the usual files plus estimate.nc,
    /// tracks.nc and the missions, which follow the formats; the executed waypoints are
    /// the first planned areas' centres at t + D_t; `export_run_dir` reproduces the
    /// mission files from the run folder alone; a circular run exports its flown path.
    #[test]
    fn short_geo_run_writes_cf_and_mission_files() {
        let dir = generated();
        let s = variant(
            dir.path(),
            "short.toml",
            &[
                ("t_end = 300.0", "t_end = 25.0"),
                (
                    "snapshot_times = [0.0, 100.0, 300.0]",
                    "snapshot_times = [20.0]",
                ),
            ],
        )
        .unwrap();
        let out = dir.path().join("out");
        let files = run_geo(&s, StrategyKind::Adaptive, &out, false).unwrap();
        let a = out.join("adaptive");
        for f in [
            "estimate.nc",
            "tracks.nc",
            "uav1.plan",
            "uav2.plan",
            "uav1.waypoints",
            "uav2.waypoints",
            "paths.geojson",
            "timeseries.csv",
            "plans.csv",
        ] {
            assert!(files.contains(&a.join(f)), "{f} not reported");
            assert!(a.join(f).is_file(), "{f}");
        }
        assert!(!files_in(&a).iter().any(|f| f.contains(".tmp")));

        // CF estimate.
        let f = Nc::open(a.join("estimate.nc"));
        assert_eq!(f.gattr("Conventions"), "CF-1.8");
        assert!(f.gattr("frame").contains("azimuthal-equidistant"));
        assert_eq!(f.attr("concentration", "units"), "g");
        assert_eq!(f.attr("concentration", "coordinates"), "lat lon");
        assert_eq!(
            f.attr("concentration", "ancillary_variables"),
            "concentration_standard_error"
        );
        assert!(f.has_attr("concentration", "_FillValue"));
        let t = f.values("time");
        assert_eq!(t, [0.0, 5.0, 10.0, 15.0, 20.0, 25.0]);
        assert_eq!(f.attr("time", "units"), "seconds since 2026-06-15 08:00:00");
        let se = f.values("concentration_standard_error");
        // P₃(0) = 100 I: standard error 10 at t = 0; by 25 s it has shrunk where the UAVs
        // measured (and grown with Q = I where they did not).
        assert!(
            se[..81].iter().all(|v| (v - 10.0).abs() < 1e-9),
            "{}",
            se[0]
        );
        let last = &se[se.len() - 81..];
        let lo = last.iter().copied().fold(f64::INFINITY, f64::min);
        eprintln!(
            "standard error at 25 s: {lo:.3} … {:.3}",
            last.iter().copied().fold(0.0, f64::max)
        );
        assert!(last.iter().all(|v| v.is_finite()) && lo < 5.0, "{lo}");
        drop(f);
        // CF trajectories.
        let f = Nc::open(a.join("tracks.nc"));
        assert_eq!(f.gattr("featureType"), "trajectory");
        let ids = f.values("trajectory");
        assert_eq!(ids, [1.0, 2.0]);
        let lat = f.values("lat");
        assert!((lat[0] - 60.6).abs() < 0.01);
        drop(f);

        // Missions.
        let frame = s.geo.as_ref().unwrap().frame();
        let plans = std::fs::read_to_string(a.join("plans.csv")).unwrap();
        // UAV 1's first area of each replan (plans.csv: a row per replan and UAV).
        let first_areas: Vec<(f64, [usize; 2])> = spillsense::app::read_plans(&a.join("plans.csv"))
            .unwrap()
            .into_iter()
            .filter_map(|(t, areas)| {
                let &(m, n) = areas.first()?.first()?;
                Some((t, [m, n]))
            })
            .collect();
        assert_eq!(first_areas.len(), 5, "replans at 0, 5, …, 20 s:\n{plans}");
        let plan: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(a.join("uav1.plan")).unwrap()).unwrap();
        assert_eq!(plan["fileType"], "Plan");
        assert_eq!(plan["mission"]["cruiseSpeed"], 5.0);
        let items = plan["mission"]["items"].as_array().unwrap();
        assert_eq!(items.len(), first_areas.len());
        for (it, (_, a)) in items.iter().zip(&first_areas) {
            assert_eq!(it["type"], "SimpleItem");
            assert_eq!(it["command"], 16);
            assert_eq!(it["frame"], 3);
            let p = it["params"].as_array().unwrap();
            assert_eq!(p.len(), 7);
            assert_eq!(p[6], 50.0);
            let q = frame.to_local(p[4].as_f64().unwrap(), p[5].as_f64().unwrap());
            let want = [50.0 * a[0] as f64, 50.0 * a[1] as f64];
            assert!(
                (q[0] - want[0]).abs() < 1e-3 && (q[1] - want[1]).abs() < 1e-3,
                "{q:?} vs {want:?}"
            );
        }
        let home = plan["mission"]["plannedHomePosition"].as_array().unwrap();
        let h = frame.to_local(home[0].as_f64().unwrap(), home[1].as_f64().unwrap());
        assert!(
            (h[0] - 25.0).abs() < 1e-3 && (h[1] - 25.0).abs() < 1e-3,
            "{h:?}"
        );
        let wpl = parse_wpl(&std::fs::read_to_string(a.join("uav2.waypoints")).unwrap());
        assert_eq!(wpl.len(), 1 + first_areas.len());
        assert!(wpl[1..].iter().all(|r| r[10] == 50.0));
        let gj: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(a.join("paths.geojson")).unwrap())
                .unwrap();
        assert_eq!(gj["type"], "FeatureCollection");
        let feats = gj["features"].as_array().unwrap();
        let kinds: Vec<(u64, String, String)> = feats
            .iter()
            .map(|f| {
                let p = &f["properties"];
                (
                    p["uav"].as_u64().unwrap(),
                    p["kind"].as_str().unwrap().to_string(),
                    p["sequence"].as_str().unwrap_or("").to_string(),
                )
            })
            .collect();
        assert_eq!(
            kinds[..4],
            [
                (1, "planned".into(), "executed".into()),
                (1, "flown".into(), "".into()),
                (2, "planned".into(), "executed".into()),
                (2, "flown".into(), "".into()),
            ]
        );
        // Horizons: one per replan and UAV, N_H = 8 points each.
        assert_eq!(feats.len(), 4 + 2 * first_areas.len());
        assert_eq!(
            feats[4]["geometry"]["coordinates"]
                .as_array()
                .unwrap()
                .len(),
            8
        );
        let flown = feats[1]["geometry"]["coordinates"].as_array().unwrap();
        assert_eq!(flown.len(), 26, "flown path every 1 s over 0…25 s");
        let c0 = &flown[0];
        assert!((c0[0].as_f64().unwrap() - 4.30).abs() < 0.01, "[lon, lat]");
        assert_eq!(
            gj["features"][0]["properties"]["start_time"],
            "2026-06-15T08:00:00Z"
        );

        // The run folder alone reproduces the mission files.
        let before = std::fs::read_to_string(a.join("uav1.waypoints")).unwrap();
        std::fs::remove_file(a.join("uav1.waypoints")).unwrap();
        let again = export_run_dir(&out).unwrap();
        assert!(again.contains(&a.join("uav1.waypoints")));
        assert_eq!(
            std::fs::read_to_string(a.join("uav1.waypoints")).unwrap(),
            before
        );

        // A strategy without plans: the flown path sampled every D_t.
        run_geo(&s, StrategyKind::Circular, &out, false).unwrap();
        let wpl = parse_wpl(&std::fs::read_to_string(out.join("circular/uav1.waypoints")).unwrap());
        assert_eq!(wpl.len(), 1 + 5, "waypoints at 5, 10, …, 25 s");
        let ts = spillsense::app::read_flown(&out.join("circular/timeseries.csv")).unwrap();
        let at10 = ts[0].iter().find(|r| r.0 == 10.0).unwrap().1;
        let q = frame.to_local(wpl[2][8], wpl[2][9]);
        assert!((q[0] - at10[0]).abs() < 1e-3 && (q[1] - at10[1]).abs() < 1e-3);

        // Without [geo]: a clear error and no file written.
        let mut plain = s.clone();
        plain.geo = None;
        let listing = |d: &Path| {
            let mut v = Vec::new();
            for e in walk(d) {
                v.push((
                    e.clone(),
                    std::fs::metadata(&e).unwrap().modified().unwrap(),
                ));
            }
            v
        };
        let before = listing(&out);
        let e = export_mission(&out, &plain, &plain.mission.settings())
            .unwrap_err()
            .to_string();
        assert!(e.contains("export-mission needs a [geo] section"), "{e}");
        assert_eq!(listing(&out), before);
    }

    fn walk(d: &Path) -> Vec<PathBuf> {
        let mut v = Vec::new();
        for e in std::fs::read_dir(d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                v.extend(walk(&p));
            } else {
                v.push(p);
            }
        }
        v.sort();
        v
    }

    /// A NetCDF current without `[geo]`, a NetCDF file for another sea area, and an AIS
    /// file without rows for the MMSI: each fails at load, naming the key and carrying the
    /// reader's message; nothing is written.
    #[test]
    fn bad_geo_inputs_name_the_key() {
        let dir = generated();
        let before = files_in(dir.path());
        let geo_block = "[geo]\norigin = [60.60, 4.30]               # [lat, lon] of grid (0, 0), degrees WGS84\nrotation_deg = 0.0                   # grid x axis, degrees counter-clockwise from east\nstart_time = \"2026-06-15T08:00:00Z\"  # UTC time of t = 0\n";
        let e = variant(dir.path(), "nogeo.toml", &[(geo_block, "")]).unwrap_err();
        assert!(
            e.contains("`process.current`") && e.contains("[geo]"),
            "{e}"
        );

        // A current published for the North Sea at 56° N, 3° E.
        {
            use spillsense::geo::{Epoch, LocalFrame};
            use spillsense::io::current_writer::{write_current_netcdf, Packing, VectorGrid};
            let frame = LocalFrame::new(56.0, 3.0, 0.0);
            let g = VectorGrid::sample(
                &PaperFlow,
                &frame,
                vec![55.99, 56.0, 56.01],
                vec![2.98, 3.0, 3.02],
                &[-60.0, 400.0],
                &Epoch::parse("2026-06-15T08:00:00Z").unwrap(),
            );
            write_current_netcdf(&dir.path().join("elsewhere.nc"), &g, Packing::F32).unwrap();
        }
        let e = variant(
            dir.path(),
            "elsewhere.toml",
            &[("file = \"current.nc\"", "file = \"elsewhere.nc\"")],
        )
        .unwrap_err();
        assert!(
            e.contains("`process.current.file`") && e.contains("does not cover the scenario area"),
            "{e}"
        );
        let e = variant(
            dir.path(),
            "late.toml",
            &[("t_end = 300.0", "t_end = 400.0")],
        )
        .unwrap_err();
        assert!(
            e.contains("`process.current.file`") && e.contains("time window"),
            "{e}"
        );
        let e = variant(
            dir.path(),
            "nowind.toml",
            &[("wind_file = \"wind.nc\"", "wind_file = \"gone.nc\"")],
        )
        .unwrap_err();
        assert!(
            e.contains("`process.current.wind_file`") && e.contains("gone.nc"),
            "{e}"
        );

        let e = variant(
            dir.path(),
            "mmsi.toml",
            &[("mmsi = 257100002", "mmsi = 257100009")],
        )
        .unwrap_err();
        assert!(
            e.contains("`sources[1].track.mmsi`") && e.contains("no rows for MMSI 257100009"),
            "{e}"
        );
        assert!(
            e.contains(&GEO_EXAMPLE_MMSI[0].to_string()),
            "lists the MMSIs present: {e}"
        );
        // Only the inputs written by this test are new.
        let mut want = before.clone();
        for f in [
            "elsewhere.nc",
            "elsewhere.toml",
            "late.toml",
            "mmsi.toml",
            "nogeo.toml",
            "nowind.toml",
        ] {
            want.push(f.to_string());
        }
        want.sort();
        assert_eq!(files_in(dir.path()), want);
    }

    /// The shipped example over its full 300 s (exact planner), timed: what `spillsense
    /// run scenarios/geo/spill.toml --strategy adaptive` does (`cargo test … -- --ignored`).
    #[test]
    #[ignore]
    fn full_example_run() {
        let dir = tempfile::tempdir().unwrap();
        let mut s = Scenario::load(&shipped().join("spill.toml")).unwrap();
        s.planner.backend = spillsense::planning::Backend::Exact;
        let t0 = std::time::Instant::now();
        let files = run_geo(&s, StrategyKind::Adaptive, dir.path(), false).unwrap();
        let size = |f: &str| {
            std::fs::metadata(dir.path().join("adaptive").join(f))
                .unwrap()
                .len()
        };
        eprintln!(
            "full geo run: {:.1} s wall, {} files, estimate.nc {} B, paths.geojson {} B",
            t0.elapsed().as_secs_f64(),
            files.len(),
            size("estimate.nc"),
            size("paths.geojson")
        );
    }
}

/// Without the `netcdf` feature the schema is the same, and a NetCDF current is an
/// error that says why.
#[cfg(not(feature = "netcdf"))]
#[test]
fn netcdf_current_without_the_feature_is_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let text = spillsense::app::GEO_EXAMPLE_TOML;
    let p = dir.path().join("spill.toml");
    std::fs::write(&p, text).unwrap();
    let e = spillsense::scenario::Scenario::load(&p)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("`process.current`") && e.contains("built without NetCDF support"),
        "{e}"
    );
    let e = spillsense::app::generate_geo_example(dir.path())
        .unwrap_err()
        .to_string();
    assert!(e.contains("built without NetCDF support"), "{e}");
}
