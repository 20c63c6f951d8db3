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
        &s.planner,
    )
    .unwrap();
    assert_eq!(json["plans"].as_array().unwrap().len(), 2);
}
