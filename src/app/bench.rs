//! `spillsense bench`: the scaling sweep of the benchmarks issue — grid size and number
//! of UAVs against the time of an observer step, a cost map and a plan, and the
//! closed loop's real-time factor. Every figure is the median of `repeats` samples with
//! the minimum and maximum beside it. Grids keep the paper's domain `[0, 500]²` and
//! refine `h` (9×9 at 50 m, 19×19 at 25 m, 39×39 at 12.5 m).
use std::time::Instant;

use super::AppError;
use crate::costmap::{cost_map, CostMapInput, Measure};
use crate::estimation::AdaptiveObserver;
use crate::planning::{planner_for, Backend, PlanRequest};
use crate::scenario::{Scenario, StrategyKind, UavSpec};
use crate::sensing::MeasurementMatrix;
use crate::simulation::{run, RunOptions};

/// Median, minimum, maximum (s).
#[derive(Clone, Copy, Debug)]
pub struct Spread {
    pub median: f64,
    pub min: f64,
    pub max: f64,
}

impl std::fmt::Display for Spread {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} [{}–{}]",
            secs(self.median),
            secs(self.min),
            secs(self.max)
        )
    }
}

fn secs(s: f64) -> String {
    if s < 1e-3 {
        format!("{:.1} µs", s * 1e6)
    } else if s < 1.0 {
        format!("{:.1} ms", s * 1e3)
    } else {
        format!("{s:.2} s")
    }
}

fn spread(mut v: Vec<f64>) -> Spread {
    v.sort_by(f64::total_cmp);
    Spread {
        median: v[v.len() / 2],
        min: v[0],
        max: v[v.len() - 1],
    }
}

fn time(repeats: usize, mut f: impl FnMut()) -> Spread {
    spread(
        (0..repeats.max(1))
            .map(|_| {
                let t = Instant::now();
                f();
                t.elapsed().as_secs_f64()
            })
            .collect(),
    )
}

/// One row of the sweep.
pub struct BenchRow {
    pub nx: usize,
    pub uavs: usize,
    pub observer_step: Spread,
    pub cost_map: Option<Spread>,
    pub plan: Option<Spread>,
    pub plan_backend: Backend,
    /// Simulated seconds per wall second of the closed loop (adaptive strategy).
    pub real_time_factor: Option<f64>,
    /// `P₃`'s representation (`dense`, `localized(L=4)`) and the cost-map engine.
    pub covariance: String,
    pub engine: &'static str,
    /// Peak resident memory of this process so far (MiB; `VmHWM`, Linux only).
    pub peak_mib: Option<f64>,
    pub note: String,
}

/// Peak resident set size of this process so far, MiB (`VmHWM` of `/proc/self/status`).
pub fn peak_rss_mib() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = text.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kib: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib / 1024.0)
}

/// The paper scenario on an `nx × nx` grid of the same domain with `uavs` UAVs.
pub fn scaled_scenario(nx: usize, uavs: usize) -> Scenario {
    let mut s = Scenario::paper();
    s.grid.nx = nx;
    s.grid.ny = nx;
    s.grid.h = 500.0 / (nx + 1) as f64;
    // Keep the area side D_xy = 50 m (γ_xy grid cells) where the grid allows it.
    s.costmap.gamma_xy = ((50.0 / s.grid.h).round() as usize).max(1);
    while nx % s.costmap.gamma_xy != 0 {
        s.costmap.gamma_xy -= 1;
    }
    s.uavs = (0..uavs)
        .map(|i| {
            let a = i as f64 / uavs as f64 * std::f64::consts::TAU;
            UavSpec {
                q0: [250.0 + 150.0 * a.cos(), 250.0 + 150.0 * a.sin()],
                q0_lat_lon: None,
                r0: [0.0, 0.0],
                params: None,
            }
        })
        .collect();
    s.strategies.circular.centres = s.uavs.iter().map(|u| u.q0).collect();
    s
}

/// Notes the wall clock at the first record at or after `from_t` (s).
struct Stopwatch {
    from_t: f64,
    start: Option<(f64, Instant)>,
}

impl Stopwatch {
    fn from(from_t: f64) -> Self {
        Self {
            from_t,
            start: None,
        }
    }
}

impl crate::simulation::Observe for Stopwatch {
    fn observe_step(&mut self, rec: &crate::simulation::StepRecord<'_>) {
        if self.start.is_none() && rec.t >= self.from_t - 1e-9 {
            self.start = Some((rec.t, Instant::now()));
        }
    }
}

/// Run the sweep. `closed_loop_seconds` of simulated time per real-time-factor sample,
/// timed after the cost map's past horizon `T_H` has filled.
pub fn bench_sweep(
    grids: &[usize],
    uavs: &[usize],
    measure: Measure,
    repeats: usize,
    closed_loop_seconds: f64,
    mut each: impl FnMut(&BenchRow),
) -> Result<Vec<BenchRow>, AppError> {
    let mut rows = Vec::new();
    for &nx in grids {
        for &nu in uavs {
            let mut s = scaled_scenario(nx, nu);
            s.costmap.measure = measure;
            s.validate().map_err(AppError::from)?;
            let model = s.process_model();
            let n = model.n_states();
            let theta = s.theta();
            let dt = s.observer.dt;
            let (o0, om, o1) = (
                model.operators(100.0),
                model.operators(100.0 + dt / 2.0),
                model.operators(100.0 + dt),
            );
            let q: Vec<[f64; 2]> = s.uavs.iter().map(|u| u.q0).collect();
            let cm = MeasurementMatrix::new(&model.grid, s.sensing.footprint(), &q, None);
            let y = vec![0.01; cm.nrows()];
            let mut obs = AdaptiveObserver::on_grid(
                &s.observer_settings(),
                &model.grid,
                theta.len(),
                cm.nrows(),
                0.0,
            );
            let covariance = obs.p3.label();
            let filter = s.costmap.uses_filter(n);
            let observer_step = time(repeats.max(5), || {
                let _ = obs.step([&o0, &om, &o1], dt, (&cm, &y), (&cm, &y));
            });
            let mut note = String::new();
            // Past samples: the UAVs at rest for T_H.
            let past: Vec<(f64, MeasurementMatrix)> =
                (0..=((s.costmap.t_past / s.costmap.quadrature_dt) as usize))
                    .map(|k| (60.0 + k as f64 * s.costmap.quadrature_dt, cm.clone()))
                    .collect();
            let psi = faer::Mat::<f64>::zeros(n, theta.len());
            // A Gramian map costs ~ areas × N_H × n³ / 3: skip what would take minutes.
            let areas = (nx / s.costmap.gamma_xy).pow(2);
            let predicted = areas as f64 * s.costmap.steps as f64 * (n as f64).powi(3) / 3.0 / 2e9;
            let gramian_measure = !matches!(measure, Measure::Sensitivity);
            let mut map = None;
            let cost = if gramian_measure && !filter && predicted > 60.0 {
                note.push_str(&format!("cost map skipped (≈{predicted:.0} s predicted: {areas} areas × 8 steps of an {}-dim factorisation); ", n + 2));
                None
            } else {
                let mut input = CostMapInput::new(&model, 100.0);
                input.samples = &past;
                input.psi = Some(psi.as_ref());
                // No history in the bench: P₃ now stands in for P₃(t₀).
                input.p3_start = Some(&*obs.p3);
                Some(time(repeats, || {
                    map = cost_map(&s.costmap, &input).ok().map(|o| o.map);
                }))
            };
            let backend = Backend::Fleet;
            let plan = map.as_ref().map(|m| {
                let ps = crate::planning::PlannerSettings {
                    backend,
                    ..s.planner.clone()
                };
                let starts: Vec<_> = q
                    .iter()
                    .map(|p| {
                        (
                            ((p[0] / 50.0).round() as usize).clamp(1, nx / s.costmap.gamma_xy),
                            ((p[1] / 50.0).round() as usize).clamp(1, nx / s.costmap.gamma_xy),
                        )
                    })
                    .collect();
                let mut planner = planner_for(&ps).expect("valid settings");
                time(repeats, || {
                    let _ = planner.plan(&PlanRequest::new(m.clone(), starts.clone()));
                })
            });
            let rtf = if cost.is_some() && closed_loop_seconds > 0.0 {
                // Timed from T_H on, so that every map in the window has its full past
                // horizon (the maps before it are nearly empty and cheap).
                let mut s2 = s.clone();
                let t_h = s2.costmap.t_past;
                s2.process.t_end = t_h + closed_loop_seconds;
                s2.process.snapshot_times.clear();
                s2.planner.backend = backend;
                let mut strat = super::build_strategy(&s2, StrategyKind::Adaptive, 0)?;
                let mut watch = Stopwatch::from(t_h);
                run(
                    &s2,
                    strat.as_mut(),
                    &RunOptions::default(),
                    &mut [&mut watch],
                )?;
                watch
                    .start
                    .map(|(t0, w0)| (s2.process.t_end - t0) / w0.elapsed().as_secs_f64())
            } else {
                None
            };
            let row = BenchRow {
                nx,
                uavs: nu,
                observer_step,
                cost_map: cost,
                plan,
                plan_backend: backend,
                real_time_factor: rtf,
                covariance,
                engine: if filter { "filter" } else { "gramian" },
                peak_mib: peak_rss_mib(),
                note,
            };
            each(&row);
            rows.push(row);
        }
    }
    Ok(rows)
}

/// Median wall time of `compare` on a scenario, over `repeats` runs.
pub fn bench_compare(s: &Scenario, repeats: usize) -> Result<Spread, AppError> {
    let dir = std::env::temp_dir().join(format!("spillsense-bench-{}", std::process::id()));
    let mut err = None;
    let sp = time(repeats, || {
        if let Err(e) = super::compare(s, &dir, &s.strategies.run, false) {
            err = Some(e);
        }
    });
    let _ = std::fs::remove_dir_all(&dir);
    match err {
        Some(e) => Err(e),
        None => Ok(sp),
    }
}
