//! `spillsense init` on the NetCDF-4 forecast fixture (`tests/data/forecast_current.nc`:
//! 59.9–60.1° N, 4.8–5.2° E, hourly from 2026-12-14T08:00Z to 13:00Z) and an AIS file
//! written here: the scenario it writes loads, runs and carries a `[live]` section,
//! its grid covers the area, its sources are the ships inside it, and its timing
//! follows the UAV speed by the rule of `app::init`. Each bad input is refused with its
//! own message, and nothing is written then.
#![cfg(feature = "netcdf")]
use std::path::{Path, PathBuf};

use spillsense::app::{init, run_one, InitOptions};
use spillsense::geo::LocalFrame;
use spillsense::scenario::{Scenario, StrategyKind};
use spillsense::simulation::RunOptions;

fn fixture() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/forecast_current.nc")
}

/// Three ships: two cross the area 59.95–60.00° N, 4.90–5.00° E during the first hour,
/// one stays 10 km east of it.
fn ais(dir: &Path) -> PathBuf {
    let mut s = String::from("mmsi,time,lat,lon\n");
    for k in 0..=12 {
        let t = format!("2026-12-14T{:02}:{:02}:00Z", 8 + k * 5 / 60, k * 5 % 60);
        let f = k as f64 / 12.0;
        s += &format!(
            "257000001,{t},{:.5},{:.5}\n",
            59.960 + 0.010 * f,
            4.920 + 0.02 * f
        );
        s += &format!(
            "257000002,{t},{:.5},{:.5}\n",
            59.990 - 0.010 * f,
            4.980 - 0.01 * f
        );
        s += &format!("257000003,{t},{:.5},{:.5}\n", 59.970, 5.150 + 0.001 * f);
    }
    let p = dir.join("ais.csv");
    std::fs::write(&p, s).unwrap();
    p
}

fn options(dir: &Path) -> InitOptions {
    InitOptions {
        area: [59.95, 4.90, 60.00, 5.00],
        current: fixture(),
        ais: ais(dir),
        uavs: 3,
        launch: [59.955, 4.91],
        out: dir.join("incident.toml"),
        resolution_m: 100.0,
        start: None,
        duration_s: 1800.0,
        incident: Some("2026-12-14T07:58:00Z".into()),
        uav_speed: 12.0,
        leak_guess: 500.0,
    }
}

#[test]
fn init_writes_a_scenario_that_runs_with_the_area_the_ships_and_the_timing() {
    let dir = tempfile::tempdir().unwrap();
    let mut o = options(dir.path());
    // The incident is before the current's first time (08:00Z): refused by name.
    let e = init(&o).unwrap_err().to_string();
    assert!(
        e.starts_with("--incident:") && e.contains("current begins"),
        "{e}"
    );
    assert!(!o.out.exists());
    o.incident = Some("2026-12-14T08:00:00Z".into());
    o.start = Some("2026-12-14T08:05:00Z".into());
    let r = init(&o).unwrap();
    let s = Scenario::load(&o.out).unwrap();

    // The grid covers the area from its south-west corner: (N + 1) h at least the
    // area's side in the local frame, less than one planner area more.
    let ne = LocalFrame::new(59.95, 4.90, 0.0).to_local(60.00, 5.00);
    let g = s.grid();
    assert_eq!(s.geo.as_ref().unwrap().origin, [59.95, 4.90]);
    assert_eq!(g.h, 100.0);
    let d_xy = s.costmap.gamma_xy as f64 * g.h;
    for (n, side) in [(g.nx, ne[0]), (g.ny, ne[1])] {
        let w = (n + 1) as f64 * g.h;
        assert!(
            w >= side && w < side + d_xy + g.h,
            "{w} m for a {side} m side"
        );
        assert!(n.is_multiple_of(s.costmap.gamma_xy));
    }
    // The ships inside, in the file's order; the one 10 km east is not a source.
    assert_eq!(r.sources, vec![257000001, 257000002]);
    assert_eq!(s.sources.len(), 2);
    // The clock: t = 0 at --start, the leaks from the incident 300 s before.
    assert_eq!(s.process.t_start, -300.0);
    assert_eq!(s.observer.leak_start, Some(-300.0));
    // Timing: one planner area per D_t at the UAV speed (to 0.5 s), N_H in 4..10.
    assert!(
        (s.costmap.dt_plan - d_xy / 12.0).abs() <= 0.25,
        "D_t {}",
        s.costmap.dt_plan
    );
    assert!((4..=10).contains(&s.costmap.steps));
    assert_eq!(s.costmap.t_past, s.costmap.steps as f64 * s.costmap.dt_plan);
    // The UAVs at the launch point, and a live section with one system id each.
    let launch = LocalFrame::new(59.95, 4.90, 0.0).to_local(59.955, 4.91);
    assert_eq!(s.uavs.len(), 3);
    assert!((s.uavs[0].q0[0] - launch[0]).abs() < 0.1 && (s.uavs[0].q0[1] - launch[1]).abs() < 0.1);
    let live = s.live.as_ref().expect("a [live] section");
    let fp = spillsense::live::live_footprint(s.sensing.footprint());
    live.validate(s.uavs.len(), fp).unwrap();

    // It runs: 60 s of the lawnmower (the file as written, shortened).
    let mut short = s.clone();
    short.process.t_end = 60.0;
    let run = run_one(
        &short,
        StrategyKind::Lawnmower,
        &RunOptions::default(),
        None,
    )
    .unwrap();
    assert!(run.summary.theta_error_integral.is_finite());
}

#[test]
fn each_bad_input_is_refused_with_its_own_message() {
    let dir = tempfile::tempdir().unwrap();
    let base = options(dir.path());
    let cases: Vec<(&str, Box<dyn Fn(&mut InitOptions)>, &str)> = vec![
        (
            "--area",
            Box::new(|o| o.area = [60.0, 5.0, 59.95, 4.9]),
            "south-west corner first",
        ),
        (
            "--current",
            Box::new(|o| o.area = [60.05, 5.10, 60.15, 5.30]),
            "choose an --area inside the forecast",
        ),
        (
            "--duration",
            Box::new(|o| o.duration_s = 6.0 * 3600.0),
            "current ends",
        ),
        (
            "--ais",
            Box::new(|o| o.area = [59.905, 5.05, 59.94, 5.10]),
            "no ship",
        ),
        (
            "--launch",
            Box::new(|o| o.launch = [59.90, 4.85]),
            "must lie inside the area",
        ),
        (
            "--resolution",
            Box::new(|o| o.resolution_m = 10.0),
            "exceed the 40000",
        ),
        ("--uavs", Box::new(|o| o.uavs = 0), "give 1 to 16"),
        (
            "--current",
            Box::new(|o| o.current = PathBuf::from("/nonexistent.nc")),
            "cannot open",
        ),
    ];
    for (opt, edit, says) in cases {
        let mut o = base.clone();
        o.incident = None;
        o.launch = if opt == "--ais" {
            [59.91, 5.07]
        } else {
            o.launch
        };
        edit(&mut o);
        let e = init(&o).expect_err(opt).to_string();
        assert!(e.starts_with(&format!("{opt}:")), "{opt}: {e}");
        assert!(e.contains(says), "{opt}: `{e}` does not say `{says}`");
        assert!(!o.out.exists(), "{opt}: a file was written");
    }
}
