//! The localized `P₃` (`estimation::covariance`) against the dense reference: exact
//! when its box covers the grid, converging as the radius widens, and within 5 % of
//! the dense observer's error integrals in closed loop.
use faer::Mat;
use spillsense::app::run_one;
use spillsense::estimation::covariance::{Covariance, DenseCovariance, LocalizedCovariance};
use spillsense::estimation::{AdaptiveObserver, CovarianceChoice};
use spillsense::planning::Backend;
use spillsense::process::ProcessModel;
use spillsense::scenario::{Scenario, StrategyKind};
use spillsense::sensing::{Footprint, MeasurementMatrix};
use spillsense::simulation::RunOptions;

fn max_abs(m: &Mat<f64>) -> f64 {
    let mut v: f64 = 0.0;
    for j in 0..m.ncols() {
        for i in 0..m.nrows() {
            v = v.max(m[(i, j)].abs());
        }
    }
    v
}

fn max_diff(a: &Mat<f64>, b: &Mat<f64>) -> f64 {
    let mut v: f64 = 0.0;
    for j in 0..a.ncols() {
        for i in 0..a.nrows() {
            v = v.max((a[(i, j)] - b[(i, j)]).abs());
        }
    }
    v
}

/// The observer on the paper model with two sensors on fixed circles, `steps` steps
/// of `dt`, with the given `P₃`; returns the final dense `P₃` and `(θ̂, ẑ)`.
fn run_observer(
    model: &ProcessModel,
    p3: Box<dyn Covariance>,
    steps: usize,
) -> (Mat<f64>, Vec<f64>, Vec<f64>) {
    run_sensor(model, p3, steps, Footprint::FourRow).unwrap()
}

/// [`run_observer`] with the sensor `fp`; the observer's error as text.
fn run_sensor(
    model: &ProcessModel,
    p3: Box<dyn Covariance>,
    steps: usize,
    fp: Footprint,
) -> Result<(Mat<f64>, Vec<f64>, Vec<f64>), String> {
    let s = Scenario::paper();
    let theta = s.theta();
    let n = model.n_states();
    let dt = 0.1;
    let m = 2 * fp.rows_per_sensor();
    let mut obs = AdaptiveObserver::with_covariance(&s.observer, p3, theta.len(), m, 0.0);
    let mut c = vec![0.0; n];
    let mut y0 = vec![0.0; m];
    let mut y1 = vec![0.0; m];
    let ext = model.grid.extent();
    let q_at = |t: f64| -> Vec<[f64; 2]> {
        // Two UAVs circling the domain centre at 1/4 and 1/3 of its size.
        (0..2)
            .map(|u| {
                let rad = ext[0] * (0.25 + 0.08 * u as f64);
                let w = 0.02 * (1.0 + u as f64);
                [
                    0.5 * ext[0] + rad * (w * t).cos(),
                    0.5 * ext[1] + rad * (w * t).sin(),
                ]
            })
            .collect()
    };
    let mut rk = spillsense::process::Rk4Workspace::new(n);
    let mut o0 = model.operators(0.0);
    let mut om = o0.clone();
    let mut o1 = o0.clone();
    for k in 0..steps {
        let t = k as f64 * dt;
        model.update(t + 0.5 * dt, &mut om);
        model.update(t + dt, &mut o1);
        let c0 = MeasurementMatrix::new(&model.grid, fp, &q_at(t), None);
        let c1 = MeasurementMatrix::new(&model.grid, fp, &q_at(t + dt), None);
        c0.apply(&c, &mut y0);
        rk.step([&o0, &om, &o1], &mut c, &theta, dt);
        c1.apply(&c, &mut y1);
        obs.step([&o0, &om, &o1], dt, (&c0, &y0), (&c1, &y1))
            .map_err(|e| e.to_string())?;
        std::mem::swap(&mut o0, &mut o1);
    }
    Ok((obs.p3.to_dense(), obs.theta_hat.clone(), obs.z_hat.clone()))
}

#[test]
fn a_box_that_covers_the_grid_is_the_dense_reference() {
    // 9 × 9: L = 8 stores every pair. Only the summation order differs from the dense
    // code, so the two agree to round-off: 1e-10 of max |P₃| (P₃ ≈ 100, unit round-off
    // 1.1e-16, 600 steps of O(10) operations each stay far below 1e-10 relative).
    let model = Scenario::paper().process_model();
    let g = model.grid;
    let p0 = Scenario::paper().observer.p3_initial;
    let (pd, thd, zd) = run_observer(
        &model,
        Box::new(DenseCovariance::new(g.n_states(), p0)),
        600,
    );
    let (pl, thl, zl) = run_observer(&model, Box::new(LocalizedCovariance::new(&g, 8, p0)), 600);
    let scale = max_abs(&pd);
    let d = max_diff(&pd, &pl);
    println!("max |P_dense − P_L=8| = {d:e} (max |P| = {scale})");
    assert!(d <= 1e-10 * scale, "{d:e}");
    for (a, b) in thd.iter().zip(&thl) {
        assert!((a - b).abs() <= 1e-9 * (1.0 + a.abs()), "θ̂ {a} vs {b}");
    }
    for (a, b) in zd.iter().zip(&zl) {
        assert!((a - b).abs() <= 1e-9 * (1.0 + a.abs()), "ẑ {a} vs {b}");
    }
}

#[test]
fn widening_the_radius_converges_to_the_dense_covariance() {
    // 19 × 19 (h = 25 m), 30 s: the error of P₃ and of θ̂ against the dense reference
    // for L = 1, 2, 3, 4, 6, 9, 18. It must fall (each wider box keeps every entry the
    // narrower one kept, so its truncation is smaller) and reach round-off at L = 18.
    let s = Scenario::load(std::path::Path::new("scenarios/variant_large_grid.toml")).unwrap();
    let model = s.process_model();
    let g = model.grid;
    let p0 = s.observer.p3_initial;
    let steps = 300;
    let (pd, thd, _) = run_observer(
        &model,
        Box::new(DenseCovariance::new(g.n_states(), p0)),
        steps,
    );
    let scale = max_abs(&pd);
    let mut prev = f64::INFINITY;
    println!("L  max|ΔP|/max|P|  |Δθ̂|/|θ̂|");
    for l in [1, 2, 3, 4, 6, 9, 18] {
        let (pl, thl, _) =
            run_observer(&model, Box::new(LocalizedCovariance::new(&g, l, p0)), steps);
        let dp = max_diff(&pd, &pl) / scale;
        let dth = thd
            .iter()
            .zip(&thl)
            .map(|(a, b)| (a - b).powi(2))
            .sum::<f64>()
            .sqrt()
            / thd.iter().map(|a| a * a).sum::<f64>().sqrt();
        println!("{l:2} {dp:.3e} {dth:.3e}");
        // Non-increasing up to round-off (1e-12 relative).
        assert!(dp <= prev + 1e-12, "L = {l}: {dp:e} after {prev:e}");
        prev = dp;
    }
    assert!(prev <= 1e-10, "L = 18 covers 19 × 19: {prev:e}");
}

#[test]
fn a_box_as_wide_as_the_swath_keeps_p3_definite_and_a_narrower_one_does_not() {
    // 19 × 19 (h = 25 m), two UAVs with a 100 m, 5-reading swath for 60 s: one sample
    // reads nodes up to ⌈100/25⌉ + 1 = 5 apart (`Footprint::reach_nodes`). With the
    // radius at that reach or wider (5–8) the localized P₃ stays positive definite (its
    // smallest eigenvalue, computed densely, > 0) and θ̂ stays within 1e-4 relative of
    // the dense reference (measured 7.5e-6 at 5 and less above; the truncation of the
    // far pairs is what differs). Narrower (1–4), the pairs of the swath's outer
    // readings are dropped from S and the observer stops on a P₃ that lost
    // definiteness: the reason `observer.localization_radius` is checked against the
    // sensor at load.
    let s = Scenario::load(std::path::Path::new("scenarios/variant_large_grid.toml")).unwrap();
    let model = s.process_model();
    let g = model.grid;
    let p0 = s.observer.p3_initial;
    let fp = Footprint::Swath {
        width_m: 100.0,
        samples: 5,
    };
    let reach = fp.reach_nodes(g.h);
    assert_eq!(reach, 5);
    let steps = 600;
    let dense = Box::new(DenseCovariance::new(g.n_states(), p0));
    let (_, thd, _) = run_sensor(&model, dense, steps, fp).unwrap();
    let norm = |v: &[f64]| v.iter().map(|a| a * a).sum::<f64>().sqrt();
    for l in reach..=8 {
        let wide = Box::new(LocalizedCovariance::new(&g, l, p0));
        let (pl, thl, _) = run_sensor(&model, wide, steps, fp).unwrap();
        let lmin = pl.self_adjoint_eigenvalues(faer::Side::Lower).unwrap()[0];
        let dth: Vec<f64> = thd.iter().zip(&thl).map(|(a, b)| a - b).collect();
        let rel = norm(&dth) / norm(&thd);
        println!("L = {l}: λ_min(P₃) = {lmin:.3e}, |Δθ̂|/|θ̂| = {rel:.2e}");
        assert!(lmin > 0.0, "L = {l}: λ_min(P₃) = {lmin:e}");
        assert!(rel <= 1e-4, "L = {l}: |Δθ̂|/|θ̂| = {rel:e}");
    }
    for l in 1..reach {
        let narrow = Box::new(LocalizedCovariance::new(&g, l, p0));
        let e = run_sensor(&model, narrow, steps, fp).unwrap_err();
        println!("L = {l}: {e}");
        assert!(e.contains("positive definite"), "L = {l}: {e}");
    }
}

fn closed_loop(path: &str, cov: CovarianceChoice, k: StrategyKind, t_end: f64) -> (f64, f64) {
    let mut s = Scenario::load(std::path::Path::new(path)).unwrap();
    s.process.t_end = t_end;
    s.process.snapshot_times.retain(|&t| t <= t_end);
    s.observer.covariance = cov;
    s.planner.backend = Backend::Fleet;
    s.validate().unwrap();
    let r = run_one(&s, k, &RunOptions::default(), None).unwrap();
    (
        r.summary.theta_error_integral,
        r.summary.concentration_error_integral,
    )
}

fn within_5_percent(path: &str, k: StrategyKind, t_end: f64) {
    let d = closed_loop(path, CovarianceChoice::Dense, k, t_end);
    let l = closed_loop(path, CovarianceChoice::Localized, k, t_end);
    println!(
        "{path} {k:?}: dense ∫‖θ−θ̂‖ {:.4} ∫‖c−ĉ‖ {:.3}; localized {:.4} {:.3}",
        d.0, d.1, l.0, l.1
    );
    // The criterion: within 5 % of the dense observer.
    assert!((l.0 - d.0).abs() <= 0.05 * d.0, "θ: {l:?} vs {d:?}");
    assert!((l.1 - d.1).abs() <= 0.05 * d.1, "c: {l:?} vs {d:?}");
}

#[test]
fn localized_observer_matches_dense_in_closed_loop_on_the_paper_scenario() {
    within_5_percent("scenarios/paper.toml", StrategyKind::Adaptive, 300.0);
}

#[test]
fn localized_observer_matches_dense_in_closed_loop_on_the_19x19_variant() {
    // The Gramian cost map costs minutes per map at n = 361, so the loop is closed
    // here by the circular strategy, over 100 s of the 300 s (CI time; the full runs
    // and the adaptive loop are commands in BENCHMARKS.md).
    within_5_percent(
        "scenarios/variant_large_grid.toml",
        StrategyKind::Circular,
        100.0,
    );
}

#[test]
fn large_area_runs_in_closed_loop_on_the_localized_p3_and_the_filter_engine() {
    // 10⁴ states: `auto` must pick the localized P₃ and the filter engine (a dense P₃
    // would be 800 MB), and the loop must stay finite past t = 320 s, where the
    // localized P₃ once lost definiteness on the frozen TVD operator: 340 s, one plan
    // past it (CI time; the 1800 s runs are in BENCHMARKS.md and RESULTS.md).
    let mut s = Scenario::load(std::path::Path::new("scenarios/large_area.toml")).unwrap();
    s.process.t_end = 340.0;
    s.process.snapshot_times = vec![0.0, 340.0];
    s.validate().unwrap();
    let model = s.process_model();
    let obs = AdaptiveObserver::on_grid(&s.observer, &model.grid, 3, 16, 0.0);
    assert_eq!(obs.p3.label(), "localized(L=4)");
    assert!(s.costmap.uses_filter(model.n_states()));
    let r = run_one(&s, StrategyKind::Adaptive, &RunOptions::default(), None).unwrap();
    // Plans at t = 0, 25, …, 325 s, every one delivered.
    assert_eq!(r.summary.plans, 14);
    assert_eq!(r.summary.plans_failed, 0);
    assert!(r.summary.theta_error_integral.is_finite());
    assert!(r.summary.concentration_error_integral.is_finite());
}
