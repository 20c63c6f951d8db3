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
