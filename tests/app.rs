//! The commands' library functions: what they write.
use spillsense::app;
use spillsense::planning::Backend;
use spillsense::scenario::{Scenario, StrategyKind};

#[test]
fn simulate_runs_the_paper_scenario_to_the_end_and_writes_its_snapshots() {
    let dir = tempfile::tempdir().unwrap();
    let s = Scenario::load(std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/scenarios/paper.toml"
    )))
    .unwrap();
    let r = app::simulate(&s, dir.path(), false).unwrap();
    assert_eq!(r.snapshot_times, vec![0.0, 100.0, 300.0]);
    let csv = std::fs::read_to_string(dir.path().join("concentration.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(lines.next(), Some("t,m,n,x,y,c"));
    let rows: Vec<&str> = lines.collect();
    assert_eq!(rows.len(), 3 * 81);
    // Node (m, n) = (3, 2) is at (150, 100) m.
    assert!(rows.iter().any(|r| r.starts_with("300,3,2,150,100,")));
    for t in ["0", "100", "300"] {
        let png = dir.path().join(format!("concentration_t{t}.png"));
        assert!(std::fs::metadata(&png).unwrap().len() > 1000, "{png:?}");
    }
    // Mass injected: both sources leak 0.05 g/s for 330 s; with Dirichlet 0 walls some
    // leaves, none is created: 0 < Σc ≤ 33.
    assert!(
        r.final_total > 1.0 && r.final_total <= 33.0 + 1e-9,
        "{}",
        r.final_total
    );
    // No partial files are left behind.
    assert!(std::fs::read_dir(dir.path()).unwrap().all(|e| !e
        .unwrap()
        .file_name()
        .to_string_lossy()
        .contains("partial")));
}

#[test]
fn run_writes_summary_series_figures_and_cost_maps() {
    let dir = tempfile::tempdir().unwrap();
    let mut s = Scenario::paper();
    s.process.t_end = 12.0;
    s.process.snapshot_times = vec![0.0, 10.0];
    s.planner.backend = Backend::Exact;
    s.strategies.write_cost_maps = true;
    let runs = app::compare(
        &s,
        dir.path(),
        &[StrategyKind::Adaptive, StrategyKind::Static],
        false,
    )
    .unwrap();
    assert_eq!(runs.len(), 2);
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("summary.json")).unwrap())
            .unwrap();
    for key in [
        "theta_error_integral",
        "concentration_error_integral",
        "chi3_error_integral",
        "theta_error_t100",
        "theta_error_t300",
        "concentration_error_t100",
        "concentration_error_t300",
        "wall_seconds",
    ] {
        assert!(
            summary["strategies"]["adaptive"].get(key).is_some(),
            "summary lacks {key}"
        );
    }
    assert_eq!(summary["scenario"], "paper");
    assert!(summary["scenario_toml"]
        .as_str()
        .unwrap()
        .contains("[grid]"));
    for f in [
        "fig2_parameter_errors.png",
        "fig2_parameter_errors.svg",
        "fig3_state_errors.png",
        "adaptive/timeseries.csv",
        "adaptive/fig4_chi3_t0.png",
        "adaptive/fig5_chi3_t10.svg",
    ] {
        assert!(dir.path().join(f).exists(), "{f} missing");
    }
    // Plans at t = 0, 5, 10: three cost maps, each a CSV of 8 × 81 rows and 8 PNGs.
    let cm = std::fs::read_to_string(dir.path().join("adaptive/costmaps/costmap_t5.csv")).unwrap();
    assert_eq!(cm.lines().next(), Some("k,m,n,x,y,U"));
    assert_eq!(cm.lines().count(), 1 + 8 * 81);
    let pngs = std::fs::read_dir(dir.path().join("adaptive/costmaps"))
        .unwrap()
        .filter(|e| {
            e.as_ref()
                .unwrap()
                .path()
                .extension()
                .is_some_and(|x| x == "png")
        })
        .count();
    assert_eq!(pngs, 3 * 8);
    // The cost map written out is what the planner read: the plan CLI accepts it.
    let json = spillsense::planning::run_plan_cli(
        &dir.path().join("adaptive/costmaps/costmap_t5.csv"),
        &[(1, 1), (3, 3)],
        &[],
        &s.planner,
    )
    .unwrap();
    assert_eq!(json["plans"].as_array().unwrap().len(), 2);
}

#[test]
fn geographic_inputs_become_local_metres_and_outputs_carry_lat_lon() {
    use spillsense::geo::LocalFrame;
    let text =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/paper.toml"))
            .unwrap();
    let frame = LocalFrame::new(60.6, 4.3, 0.0);
    // Points given in lat/lon, computed from known local positions with the frame.
    let (la, lo) = frame.to_geodetic([25.0, 25.0]);
    let (sa, so) = frame.to_geodetic([150.0, 300.0]);
    let (ta, to) = frame.to_geodetic([450.0, 300.0]);
    let text =
        text.replace(
            "q0 = [25.0, 25.0]    # m",
            &format!("q0_lat_lon = [{la}, {lo}]"),
        )
        .replace(
            "positions = [[150.0, 300.0], [450.0, 300.0]]",
            &format!("positions_lat_lon = [[{sa}, {so}], [{ta}, {to}]]"),
        ) + "\n[geo]\norigin = [60.6, 4.3]\n";
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("geo_paper.toml");
    std::fs::write(&p, &text).unwrap();
    let mut s = Scenario::load(&p).unwrap();
    // Round trip through the geodesic frame: millimetres at most (the frame's own tests
    // show nanometres; 1 mm catches any axis or sign error).
    let close = |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).abs() < 1e-3 && (a[1] - b[1]).abs() < 1e-3;
    assert!(close(s.uavs[0].q0, [25.0, 25.0]), "{:?}", s.uavs[0].q0);
    assert!(close(s.strategies.fixed.positions[1], [450.0, 300.0]));
    // Without a [geo] section a latitude is an error that names the key.
    let bad = text.replace("[geo]\norigin = [60.6, 4.3]\n", "");
    std::fs::write(&p, &bad).unwrap();
    let e = Scenario::load(&p).unwrap_err().to_string();
    assert!(
        e.contains("uavs[0].q0_lat_lon") && e.contains("[geo]"),
        "{e}"
    );
    // The time series of a geo run carries lat/lon per UAV, consistent with x, y.
    s.process.t_end = 3.0;
    s.process.snapshot_times.clear();
    let r = app::run_one(&s, StrategyKind::Circular, &Default::default(), None).unwrap();
    let mut lines = r.collected.csv.lines();
    let h: Vec<&str> = lines.next().unwrap().split(',').collect();
    let (ix, ilat) = (
        h.iter().position(|c| *c == "x_1").unwrap(),
        h.iter().position(|c| *c == "lat_1").unwrap(),
    );
    let last: Vec<f64> = lines
        .last()
        .unwrap()
        .split(',')
        .map(|v| v.parse().unwrap_or(f64::NAN))
        .collect();
    let back = frame.to_local(last[ilat], last[ilat + 1]);
    // x, y are written with 3 decimals and lat/lon with 8 (≈ 1 mm): agree to 5 mm.
    assert!(
        (back[0] - last[ix]).abs() < 5e-3 && (back[1] - last[ix + 1]).abs() < 5e-3,
        "{back:?} vs {:?}",
        &last[ix..ix + 2]
    );
}

#[test]
fn a_fixed_source_may_be_given_in_lat_lon() {
    use spillsense::geo::LocalFrame;
    let text =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/paper.toml"))
            .unwrap();
    let (lat, lon) = LocalFrame::new(60.6, 4.3, 0.0).to_geodetic([200.0, 150.0]);
    let text = text.replace(
        "track = { kind = \"paper\", scale = 0.5 }",
        &format!("track = {{ kind = \"fixed\", position = [{lat}, {lon}], lat_lon = true }}"),
    ) + "\n[geo]\norigin = [60.6, 4.3]\n";
    let s = Scenario::from_toml_str(&text, "geo.toml").unwrap();
    match &s.sources[1].track {
        spillsense::scenario::TrackSpec::Fixed { position, lat_lon } => {
            assert!(!lat_lon);
            assert!(
                (position[0] - 200.0).abs() < 1e-3 && (position[1] - 150.0).abs() < 1e-3,
                "{position:?}"
            );
        }
        other => panic!("{other:?}"),
    }
}

/// `main` prints an error and then each `source()` under it as `caused by:`, leaving
/// out a cause its parent's message already quotes (`app::report_lines`). An input
/// file a scenario cannot read keeps the reader's own error under the one naming the
/// scenario's key, down to the operating system's, and the printed lines show every
/// cause's text exactly once.
#[cfg(feature = "netcdf")]
#[test]
fn an_unreadable_input_of_a_scenario_keeps_its_cause_chain() {
    use std::error::Error;
    use std::path::Path;

    use spillsense::io::ais::AisError;
    use spillsense::io::netcdf_reader::ForcingError;

    /// The lines `main` prints for `e`, checked: every cause's text is in them, and
    /// no line repeats the one before it.
    fn printed(e: &app::AppError) -> Vec<String> {
        let lines = app::report_lines(e);
        let text = lines.join("\n");
        for s in std::iter::successors(e.source(), |&s| s.source()) {
            assert!(text.contains(&s.to_string()), "{s} is not printed:\n{text}");
        }
        for pair in lines.windows(2) {
            let below = pair[1].trim_start_matches("  caused by: ");
            assert!(!pair[0].contains(below), "repeated:\n{text}");
        }
        lines
    }
    /// The innermost cause of `e`.
    fn root<'a>(e: &'a (dyn Error + 'static)) -> &'a (dyn Error + 'static) {
        e.source().map_or(e, root)
    }

    let shipped = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/geo"));
    let dir = tempfile::tempdir().unwrap();
    let toml = dir.path().join("spill.toml");
    std::fs::copy(shipped.join("spill.toml"), &toml).unwrap();
    std::fs::copy(shipped.join("wind.nc"), dir.path().join("wind.nc")).unwrap();
    std::fs::copy(shipped.join("ais.csv"), dir.path().join("ais.csv")).unwrap();

    // No current.nc beside the scenario.
    let e = app::AppError::from(Scenario::load(&toml).unwrap_err());
    let lines = printed(&e);
    let text = lines.join("\n");
    assert!(
        lines[0].contains("spill.toml")
            && lines[0].contains("`process.current.file`")
            && lines[0].contains("current.nc"),
        "{text}"
    );
    let forcing = std::iter::successors(e.source(), |&s| s.source())
        .find_map(|s| s.downcast_ref::<ForcingError>())
        .unwrap_or_else(|| panic!("no ForcingError in\n{text}"));
    assert!(matches!(forcing, ForcingError::Open { .. }), "{forcing:?}");
    assert!(text.contains(&forcing.to_string()), "{text}");
    let io = root(&e)
        .downcast_ref::<std::io::Error>()
        .unwrap_or_else(|| panic!("the chain does not end in the I/O error:\n{text}"));
    assert_eq!(io.kind(), std::io::ErrorKind::NotFound, "{text}");
    assert!(lines.last().unwrap().contains(&io.to_string()), "{text}");

    // The current there, the AIS file gone: its reader's error is the cause.
    std::fs::copy(shipped.join("current.nc"), dir.path().join("current.nc")).unwrap();
    std::fs::remove_file(dir.path().join("ais.csv")).unwrap();
    let e = app::AppError::from(Scenario::load(&toml).unwrap_err());
    let text = printed(&e).join("\n");
    assert!(text.contains("`sources[0].track.file`"), "{text}");
    let ais = e
        .source()
        .and_then(|s| s.downcast_ref::<AisError>())
        .unwrap_or_else(|| panic!("no AisError under\n{text}"));
    assert!(matches!(ais, AisError::Io { .. }), "{ais:?}");
    assert!(
        root(&e).downcast_ref::<std::io::Error>().is_some(),
        "{text}"
    );
}
