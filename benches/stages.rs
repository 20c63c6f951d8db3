//! Criterion benchmarks of every stage on the paper scenario (issue: know the cost of
//! every stage). Run: `cargo bench --bench stages`. The whole `compare` and the scaling
//! sweep are timed by `spillsense bench` (they take seconds to minutes per sample).
use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use spillsense::costmap::{cost_map, CostMapInput, Measure};
use spillsense::estimation::AdaptiveObserver;
use spillsense::planning::{Backend, PlanRequest, Planner, PlannerSettings};
use spillsense::process::{integrate, Rk4Workspace};
use spillsense::scenario::Scenario;
use spillsense::sensing::{MeasurementMatrix, SensorModel};

/// Two UAVs on the paper's circles, sampled every `dt` over `[t0, t1]`.
fn circle_samples(s: &Scenario, t0: f64, t1: f64, dt: f64) -> Vec<(f64, MeasurementMatrix)> {
    let grid = s.grid();
    let n = ((t1 - t0) / dt).round() as usize;
    (0..=n)
        .map(|k| {
            let t = t0 + k as f64 * dt;
            let w = 2.0 * std::f64::consts::PI * t / 100.0;
            let q = [
                [150.0 + 50.0 * w.cos(), 300.0 + 50.0 * w.sin()],
                [450.0 + 50.0 * w.cos(), 300.0 + 50.0 * w.sin()],
            ];
            (
                t,
                MeasurementMatrix::new(&grid, SensorModel::FourRow, &q, None),
            )
        })
        .collect()
}

fn stages(c: &mut Criterion) {
    let s = Scenario::paper();
    let model = s.process_model();
    let theta = s.theta();
    let n = model.n_states();
    let dt = s.observer.dt;
    let mut state = vec![0.0; n];
    integrate(&model, &mut state, &theta, -30.0, 100.0, dt, |_, _| {});
    let o0 = model.operators(100.0);
    let om = model.operators(100.0 + 0.5 * dt);
    let o1 = model.operators(100.0 + dt);

    c.bench_function("process: one RK4 step (81 states)", |b| {
        let mut ws = Rk4Workspace::new(n);
        let mut x = state.clone();
        b.iter(|| ws.step([&o0, &om, &o1], black_box(&mut x), &theta, dt))
    });

    c.bench_function("process: assemble A(t), g(t), B(t)", |b| {
        let mut ops = model.operators(0.0);
        b.iter(|| model.update(black_box(123.4), &mut ops))
    });

    let cm = MeasurementMatrix::new(
        &model.grid,
        SensorModel::FourRow,
        &[[160.0, 310.0], [440.0, 290.0]],
        None,
    );
    let mut y = vec![0.0; cm.nrows()];
    cm.apply(&state, &mut y);
    c.bench_function("observer: one step incl. Riccati (2 UAVs)", |b| {
        let mut obs = AdaptiveObserver::new(&s.observer, n, theta.len(), cm.nrows(), 0.0);
        b.iter(|| obs.step([&o0, &om, &o1], dt, (&cm, &y), (&cm, &y)).unwrap())
    });

    let past = circle_samples(&s, 60.0, 100.0, s.costmap.quadrature_dt);
    for measure in [
        Measure::ThetaTraceLogDet,
        Measure::ThetaPosteriorTrace,
        Measure::InverseSigmaMin,
        Measure::LogDet,
        Measure::Sensitivity,
    ] {
        let mut settings = s.costmap.clone();
        settings.measure = measure;
        let psi = faer::Mat::<f64>::zeros(n, theta.len());
        c.bench_function(
            &format!("cost map: 81 areas × 8 steps, {measure:?}"),
            |b| {
                b.iter(|| {
                    let mut input = CostMapInput::new(&model, 100.0);
                    input.samples = &past;
                    input.psi = Some(psi.as_ref());
                    cost_map(&settings, &input).unwrap()
                })
            },
        );
    }

    let mut settings = s.costmap.clone();
    settings.measure = Measure::ThetaTraceLogDet;
    let mut input = CostMapInput::new(&model, 100.0);
    input.samples = &past;
    let map = cost_map(&settings, &input).unwrap().map;
    let mut backends = vec![Backend::Exact, Backend::Microlp];
    if cfg!(feature = "highs") {
        backends.insert(0, Backend::Highs);
    }
    for backend in backends {
        let ps = PlannerSettings {
            backend,
            ..s.planner.clone()
        };
        let req = PlanRequest::new(map.clone(), vec![(3, 6), (9, 6)]);
        let mut group = c.benchmark_group("planner");
        group.sample_size(10);
        group.bench_function(
            format!("plan: 2 UAVs, 81 areas, N_H = 8, {backend:?}"),
            |b| {
                let mut planner = spillsense::planning::planner_for(&ps).unwrap();
                b.iter(|| planner.plan(&req))
            },
        );
        group.bench_function(
            format!("planning cycle: cost map + plan, {backend:?}"),
            |b| {
                let mut planner = spillsense::planning::planner_for(&ps).unwrap();
                b.iter(|| {
                    let mut input = CostMapInput::new(&model, 100.0);
                    input.samples = &past;
                    let m = cost_map(&settings, &input).unwrap().map;
                    planner.plan(&PlanRequest::new(m, vec![(3, 6), (9, 6)]))
                })
            },
        );
        group.finish();
    }
}

criterion_group!(benches, stages);
criterion_main!(benches);
