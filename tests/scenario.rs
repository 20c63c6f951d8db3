//! Scenario loading: the shipped files load, and every kind of bad input gets an error
//! that names the key path and the reason, never a panic.
use spillsense::scenario::Scenario;

fn paper_text() -> String {
    std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/paper.toml")).unwrap()
}

fn err_of(text: &str) -> String {
    match Scenario::from_toml_str(text, "test.toml") {
        Ok(_) => panic!("expected an error"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn paper_scenario_loads_with_spec_values() {
    let s = Scenario::load(std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/scenarios/paper.toml"
    )))
    .unwrap();
    assert_eq!((s.grid.nx, s.grid.ny, s.grid.h), (9, 9, 50.0));
    assert_eq!(s.theta(), vec![0.05, 0.05]);
    assert_eq!(s.process.t_start, -30.0);
    assert_eq!(s.process.t_end, 300.0);
    assert_eq!(s.process.diffusion, 60e-6);
    // The embedded copy round-trips through TOML.
    let again = Scenario::from_toml_str(&s.to_toml(), "round-trip").unwrap();
    assert_eq!(again.to_toml(), s.to_toml());
}

#[test]
fn unknown_key_is_named() {
    let t = paper_text().replace("h = 50.0", "h = 50.0\nhh = 3");
    let e = err_of(&t);
    assert!(e.contains("grid") && e.contains("hh"), "{e}");
}

#[test]
fn wrong_type_is_named_with_its_path() {
    let t = paper_text().replace("nx = 9", "nx = \"nine\"");
    let e = err_of(&t);
    assert!(e.contains("grid.nx"), "{e}");
}

#[test]
fn negative_spacing_is_rejected() {
    let t = paper_text().replace("h = 50.0", "h = -50.0");
    let e = err_of(&t);
    assert!(e.contains("grid.h") && e.contains("positive"), "{e}");
}

#[test]
fn source_outside_the_domain_is_rejected() {
    let t = paper_text().replace(
        "track = { kind = \"paper\", scale = 0.5 }",
        "track = { kind = \"fixed\", position = [600.0, 10.0] }",
    );
    let e = err_of(&t);
    assert!(
        e.contains("sources[1].track") && e.contains("leaves the domain"),
        "{e}"
    );
}

#[test]
fn grid_too_small_is_rejected() {
    let t = paper_text().replace("nx = 9", "nx = 1");
    let e = err_of(&t);
    assert!(e.contains("grid.nx") && e.contains("too small"), "{e}");
}

#[test]
fn syntax_error_is_reported_not_panicked() {
    let e = err_of("name = \"x\"\n[grid\nnx = 3");
    assert!(e.contains("test.toml"), "{e}");
    let e = err_of("");
    assert!(e.contains("missing field"), "{e}");
}

#[test]
fn bad_enum_choice_is_named() {
    let t = paper_text().replace("model = \"four_row\"", "model = \"three_row\"");
    let e = err_of(&t);
    assert!(e.contains("sensing.model"), "{e}");
}

#[test]
fn non_increasing_waypoint_times_are_rejected() {
    let t = paper_text().replace(
        "track = { kind = \"paper\", scale = 0.5 }",
        "track = { kind = \"waypoints\", times = [0.0, 10.0, 10.0], points = [[100.0, 100.0], [110.0, 100.0], [120.0, 100.0]] }",
    );
    let e = err_of(&t);
    assert!(e.contains("sources[1].track.times[2]"), "{e}");
}

/// Every scenario shipped under `scenarios/` (and its sub-folders) loads.
#[test]
fn every_shipped_scenario_loads() {
    fn tomls(dir: &std::path::Path, out: &mut Vec<std::path::PathBuf>) {
        for e in std::fs::read_dir(dir).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                tomls(&p, out);
            } else if p.extension().is_some_and(|x| x == "toml") {
                out.push(p);
            }
        }
    }
    let mut files = Vec::new();
    tomls(
        std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios")),
        &mut files,
    );
    files.sort();
    assert!(files.len() >= 10, "{files:?}");
    for f in &files {
        // The NetCDF forcing of the geographic example needs the `netcdf` feature.
        let needs_netcdf = std::fs::read_to_string(f).unwrap().contains("\"netcdf\"");
        if needs_netcdf && !cfg!(feature = "netcdf") {
            continue;
        }
        if let Err(e) = Scenario::load(f) {
            panic!("{}: {e}", f.display());
        }
    }
}

/// `(key, reason)` of the error a paper scenario with `edit` applied gets.
fn invalid(edit: impl FnOnce(&mut toml::Table)) -> (String, String) {
    let mut doc: toml::Table = toml::from_str(&paper_text()).unwrap();
    edit(&mut doc);
    match Scenario::from_toml_str(&toml::to_string(&doc).unwrap(), "test.toml") {
        Err(spillsense::scenario::ScenarioError::Invalid { key, reason, .. }) => (key, reason),
        Err(e) => panic!("expected a key error, got {e}"),
        Ok(_) => panic!("expected an error"),
    }
}

fn section<'a>(doc: &'a mut toml::Table, name: &str) -> &'a mut toml::Table {
    doc.get_mut(name).unwrap().as_table_mut().unwrap()
}

fn uav(doc: &mut toml::Table, i: usize) -> &mut toml::Table {
    doc.get_mut("uavs").unwrap().as_array_mut().unwrap()[i]
        .as_table_mut()
        .unwrap()
}

fn pair(a: f64, b: f64) -> toml::Value {
    toml::Value::Array(vec![toml::Value::Float(a), toml::Value::Float(b)])
}

#[test]
fn vehicle_parameters_are_checked_with_their_key() {
    let (k, r) = invalid(|d| {
        section(d, "vehicle").insert("mass".into(), pair(0.0, 30.0));
    });
    assert_eq!(k, "vehicle.mass[0]", "{r}");
    let (k, r) = invalid(|d| {
        section(d, "vehicle").insert("mass".into(), pair(30.0, 1e300));
    });
    assert!(
        k == "vehicle.mass[1]" && r.contains("heavier than any aircraft"),
        "{k}: {r}"
    );
    // A gain that makes the UAV's RK4 step at observer.dt unstable (NaN positions).
    let (k, r) = invalid(|d| {
        section(d, "vehicle").insert("k_der".into(), pair(6.2835, 1e300));
    });
    assert!(
        k == "vehicle.k_der[1]" && r.contains("unstable"),
        "{k}: {r}"
    );
    let (k, r) = invalid(|d| {
        section(d, "vehicle").insert("damping".into(), pair(1e6, 1.0));
    });
    assert!(
        k == "vehicle.damping[0]" && r.contains("observer.dt"),
        "{k}: {r}"
    );
    // Λ too large for K_pro: V₁ of (46) no longer decreases along (17).
    let (k, r) = invalid(|d| {
        section(d, "vehicle").insert("lambda".into(), pair(0.001, 1.0));
    });
    assert!(k == "vehicle.lambda[1]" && r.contains("(46)"), "{k}: {r}");
    // The same checks for a UAV's own parameters.
    let (k, _) = invalid(|d| {
        let mut p = toml::Table::new();
        p.insert("mass".into(), pair(30.0, f64::NAN));
        uav(d, 1).insert("params".into(), toml::Value::Table(p));
    });
    assert_eq!(k, "uavs[1].params.mass[1]");
}

#[test]
fn uav_starts_and_speeds_are_checked() {
    let (k, r) = invalid(|d| {
        uav(d, 1).insert("q0".into(), pair(100.0, 600.0));
    });
    assert!(
        k == "uavs[1].q0" && r.contains("outside the domain"),
        "{k}: {r}"
    );
    let (k, r) = invalid(|d| {
        uav(d, 1).insert("q0".into(), pair(25.0, 25.0));
    });
    assert!(k == "uavs[1].q0" && r.contains("uavs[0]"), "{k}: {r}");
    let (k, r) = invalid(|d| {
        uav(d, 0).insert("r0".into(), pair(300.0, 300.0));
    });
    assert!(
        k == "uavs[0].r0" && r.contains("speed of sound"),
        "{k}: {r}"
    );
}

#[test]
fn planner_and_cost_map_settings_are_checked() {
    let (k, _) = invalid(|d| {
        section(d, "planner").insert("separation".into(), toml::Value::Integer(0));
    });
    assert_eq!(k, "planner.separation");
    for t in [1e300, 1e19, f64::INFINITY] {
        let (k, r) = invalid(|d| {
            section(d, "planner").insert("time_limit_s".into(), toml::Value::Float(t));
        });
        assert!(
            k == "planner.time_limit_s" && r.contains("Duration"),
            "{k}: {r}"
        );
    }
    let (k, r) = invalid(|d| {
        section(d, "costmap").insert("dt_plan".into(), toml::Value::Float(1e300));
    });
    assert!(k == "costmap.dt_plan" && r.contains("t_end"), "{k}: {r}");
    let (k, _) = invalid(|d| {
        section(d, "costmap").insert("quadrature_dt".into(), toml::Value::Float(1e-4));
    });
    assert_eq!(k, "costmap.quadrature_dt");
}

/// A backend this build lacks is an error that names the feature, at load and in
/// `spillsense plan`, never a silent substitute.
#[test]
fn a_backend_that_is_not_compiled_in_is_an_error_naming_its_feature() {
    use spillsense::planning::{run_plan_cli, Backend, PlannerSettings};
    if cfg!(feature = "highs") {
        return;
    }
    let (k, r) = invalid(|d| {
        section(d, "planner").insert("backend".into(), toml::Value::String("highs".into()));
    });
    assert!(
        k == "planner.backend" && r.contains("cargo build --features highs"),
        "{k}: {r}"
    );
    let settings = PlannerSettings {
        backend: Backend::Highs,
        ..PlannerSettings::default()
    };
    let e = run_plan_cli(
        std::path::Path::new("no-such-cost.csv"),
        &[(1, 1)],
        &[],
        &settings,
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("backend") && e.contains("cargo build --features highs"),
        "{e}"
    );
}

#[test]
fn observer_and_sensing_magnitudes_are_checked() {
    for (key, v) in [
        ("p3_initial", 1e300),
        ("q", 1e300),
        ("r", 1e-300),
        ("gamma", 1e300),
    ] {
        let (k, _) = invalid(|d| {
            section(d, "observer").insert(key.into(), toml::Value::Float(v));
        });
        assert_eq!(k, format!("observer.{key}"));
    }
    let (k, _) = invalid(|d| {
        section(d, "observer").insert("dt".into(), toml::Value::Float(1e-300));
    });
    assert_eq!(k, "observer.dt");
    let (k, _) = invalid(|d| {
        section(d, "sensing").insert("noise_std".into(), toml::Value::Float(1e300));
    });
    assert_eq!(k, "sensing.noise_std");
}

/// `sensing.model = "swath"` needs its width and readings, and they are read only with
/// it; each bad value is refused by its key.
#[test]
fn swath_geometry_is_checked_with_its_key() {
    use toml::Value::{Float, Integer, String as S};
    let swath = |d: &mut toml::Table, w: Option<toml::Value>, k: Option<toml::Value>| {
        let s = section(d, "sensing");
        s.insert("model".into(), S("swath".into()));
        if let Some(w) = w {
            s.insert("swath_m".into(), w);
        }
        if let Some(k) = k {
            s.insert("swath_samples".into(), k);
        }
    };
    for (w, k, key, why) in [
        (None, Some(Integer(5)), "sensing.swath_m", "needed"),
        (Some(Float(100.0)), None, "sensing.swath_samples", "needed"),
        (Some(Float(0.0)), Some(Integer(5)), "sensing.swath_m", ""),
        (
            Some(Float(f64::NAN)),
            Some(Integer(5)),
            "sensing.swath_m",
            "",
        ),
        (
            Some(Float(1e4)),
            Some(Integer(5)),
            "sensing.swath_m",
            "wider than the domain",
        ),
        (
            Some(Float(100.0)),
            Some(Integer(1)),
            "sensing.swath_samples",
            "2 to 64",
        ),
        (
            Some(Float(100.0)),
            Some(Integer(65)),
            "sensing.swath_samples",
            "2 to 64",
        ),
    ] {
        let (got, reason) = invalid(|d| swath(d, w.clone(), k.clone()));
        assert_eq!(got, key, "{w:?} {k:?}: {reason}");
        assert!(reason.contains(why), "{key}: {reason}");
    }
    let (k, r) = invalid(|d| {
        section(d, "sensing").insert("swath_m".into(), Float(100.0));
    });
    assert_eq!(
        (k.as_str(), r.contains("only with")),
        ("sensing.swath_m", true)
    );
    // A good swath loads.
    let mut doc: toml::Table = toml::from_str(&paper_text()).unwrap();
    swath(&mut doc, Some(Float(100.0)), Some(Integer(5)));
    let s = Scenario::from_toml_str(&toml::to_string(&doc).unwrap(), "t.toml").unwrap();
    assert_eq!(s.sensing.footprint().rows_per_sensor(), 5);
}

/// A swath whose geometry is taken away after loading, as code building a `Scenario`
/// might: `validate` names the key, and `footprint()` stops rather than reading it as
/// another sensor.
#[test]
fn a_swath_built_in_code_without_its_geometry_is_not_read_as_a_point() {
    let mut s = Scenario::from_toml_str(&paper_text(), "paper.toml").unwrap();
    s.sensing.model = spillsense::sensing::SensorModel::Swath;
    s.sensing.swath_m = Some(100.0);
    let e = s.validate().unwrap_err().to_string();
    assert!(e.contains("sensing.swath_samples"), "{e}");
    let footprint = std::panic::AssertUnwindSafe(|| s.sensing.footprint());
    let panicked = std::panic::catch_unwind(footprint).unwrap_err();
    let msg = panicked
        .downcast_ref::<String>()
        .cloned()
        .unwrap_or_default();
    assert!(msg.contains("sensing.swath_samples"), "{msg}");
}

#[test]
fn a_localized_p3_narrower_than_the_swath_is_refused_before_the_run() {
    // The paper grid (h = 50 m) with a 200 m swath: one sample reads nodes up to
    // ⌈200/50⌉ + 1 = 5 apart, so a localized P₃ of radius 4 would drop part of S.
    let swath = |d: &mut toml::Table, radius: i64, covariance: &str| {
        let s = section(d, "sensing");
        s.insert("model".into(), "swath".into());
        s.insert("swath_m".into(), toml::Value::Float(200.0));
        s.insert("swath_samples".into(), toml::Value::Integer(5));
        let o = section(d, "observer");
        o.insert("covariance".into(), covariance.into());
        o.insert("localization_radius".into(), toml::Value::Integer(radius));
    };
    let (k, r) = invalid(|d| swath(d, 4, "localized"));
    assert_eq!(k, "observer.localization_radius", "{r}");
    assert!(
        r.contains("swath_m = 200 m") && r.contains("at least 5"),
        "{r}"
    );
    for (radius, covariance) in [(5, "localized"), (4, "dense")] {
        let mut doc: toml::Table = toml::from_str(&paper_text()).unwrap();
        swath(&mut doc, radius, covariance);
        if let Err(e) = Scenario::from_toml_str(&toml::to_string(&doc).unwrap(), "t.toml") {
            panic!("radius {radius}, {covariance}: {e}");
        }
    }
}
