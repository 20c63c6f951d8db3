//! The closed loop (Section IV): the paper's claim, determinism, and robustness.
use spillsense::app::{run_one, StrategyRun};
use spillsense::planning::Backend;
use spillsense::scenario::{Scenario, StrategyKind};
use spillsense::simulation::RunOptions;

/// The paper scenario cut to `t_end`, planned by the exact DP planner (it returns the
/// same optimum as the MILP, `tests/planning.rs`, and needs no C++ solver).
fn shortened(t_end: f64) -> Scenario {
    let mut s = Scenario::paper();
    s.process.t_end = t_end;
    s.process.snapshot_times = vec![0.0, t_end];
    s.planner.backend = Backend::Exact;
    s.validate().unwrap();
    s
}

fn go(s: &Scenario, k: StrategyKind) -> StrategyRun {
    run_one(s, k, &RunOptions::default(), None).unwrap()
}

#[test]
fn adaptive_beats_static_and_circular_on_both_integrals() {
    // 120 s of the paper scenario (CI time): two full circle periods plus margin.
    let s = shortened(120.0);
    let a = go(&s, StrategyKind::Adaptive);
    for k in [StrategyKind::Static, StrategyKind::Circular] {
        let b = go(&s, k);
        println!(
            "{}: ∫|θ−θ̂| {:.3} vs adaptive {:.3}; ∫‖c−ĉ‖ {:.2} vs {:.2}",
            b.name,
            b.summary.theta_error_integral,
            a.summary.theta_error_integral,
            b.summary.concentration_error_integral,
            a.summary.concentration_error_integral
        );
        assert!(
            a.summary.theta_error_integral < b.summary.theta_error_integral,
            "θ: adaptive vs {}",
            b.name
        );
        assert!(
            a.summary.concentration_error_integral < b.summary.concentration_error_integral,
            "c: adaptive vs {}",
            b.name
        );
    }
    // The planner produced optimal plans throughout.
    // Plans at t = 0, 5, …, 115 s.
    assert_eq!(a.summary.plans, 24);
    assert_eq!(a.summary.plans_failed, 0);
}

#[test]
fn two_runs_give_identical_outputs_with_seeded_noise() {
    let mut s = shortened(30.0);
    s.sensing.noise_std = 0.01;
    s.sensing.dropout = 0.05;
    for k in [
        StrategyKind::Adaptive,
        StrategyKind::RandomCost,
        StrategyKind::Circular,
    ] {
        let a = go(&s, k);
        let b = go(&s, k);
        assert_eq!(
            without_wall_time(&a.collected.csv),
            without_wall_time(&b.collected.csv),
            "{} time series differ",
            a.name
        );
        assert_eq!(
            a.summary.theta_error_integral.to_bits(),
            b.summary.theta_error_integral.to_bits()
        );
    }
    // A different seed gives a different noisy run.
    let a = go(&s, StrategyKind::Circular);
    let c = run_one(
        &s,
        StrategyKind::Circular,
        &RunOptions { seed_offset: 1 },
        None,
    )
    .unwrap();
    assert_ne!(a.collected.csv, c.collected.csv);
}

/// The CSV without its `plan_seconds` column, the one wall-clock (so not reproducible)
/// value in it.
fn without_wall_time(csv: &str) -> String {
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let j = header.iter().position(|h| *h == "plan_seconds").unwrap();
    csv.lines()
        .map(|l| {
            l.split(',')
                .enumerate()
                .filter(|(i, _)| *i != j)
                .map(|(_, v)| v)
                .collect::<Vec<_>>()
                .join(",")
        })
        .collect::<Vec<_>>()
        .join("\n")
}

#[test]
fn time_series_has_one_row_per_record_interval_and_the_documented_columns() {
    let s = shortened(20.0);
    let r = go(&s, StrategyKind::Lawnmower);
    let mut lines = r.collected.csv.lines();
    let header = lines.next().unwrap();
    assert!(header.starts_with("t,theta_hat_1,theta_hat_2,theta_err_1,theta_err_2,theta_error_norm,chi3_norm,c_error_norm,x_1,y_1,x_ref_1,y_ref_1"));
    let rows: Vec<&str> = lines.collect();
    assert_eq!(rows.len(), 21, "t = 0, 1, …, 20");
    let cols = header.split(',').count();
    assert!(rows.iter().all(|r| r.split(',').count() == cols));
    assert_eq!(r.collected.snapshots.len(), 2);
}

/// A swath (100 m, 5 readings) sees the plume beside the track as well as under it: on
/// 60 s of the paper scenario it estimates the field better than the one-reading point
/// sensor on the same tracks' planner, and both run to the end with every plan made.
#[test]
fn a_swath_estimates_the_field_better_than_a_point_sensor() {
    use spillsense::sensing::SensorModel;
    let mut point = shortened(60.0);
    point.sensing.model = SensorModel::Point;
    let mut swath = point.clone();
    swath.sensing.model = SensorModel::Swath;
    swath.sensing.swath_m = Some(100.0);
    swath.sensing.swath_samples = Some(5);
    swath.validate().unwrap();
    let (p, w) = (
        go(&point, StrategyKind::Adaptive),
        go(&swath, StrategyKind::Adaptive),
    );
    let (cp, cw) = (
        p.summary.concentration_error_integral,
        w.summary.concentration_error_integral,
    );
    println!("∫‖c−ĉ‖: point {cp:.3}, swath {cw:.3}");
    assert!(cw.is_finite() && cw < cp, "swath {cw} vs point {cp}");
    assert_eq!((p.summary.plans_failed, w.summary.plans_failed), (0, 0));
}
