//! The closed loop of the paper's Fig. 1 on one timeline (Section IV, `PAPER-SCENARIO.md`
//! §7): the true process from `t_start` (−30 s), then from `t = 0` the UAVs under the
//! tracking controller, the measurements, the observer, and every `D_t` the strategy's
//! replan. The process and the observer share one step `observer.dt` (and the same
//! operators `A`, `B`, `g` at `t`, `t + dt/2`, `t + dt`); the UAVs are integrated with
//! RK4 at the same step; the planner runs on its own period `D_t`. With
//! `process.advection = "tvd"` the truth applies the limited operator at its own stage
//! states and the observer gets `A_tvd(t; ĉ)`, frozen at its estimate `ĉ(t)`
//! (`process::advection`); for `central` and `upwind` both share one linear `A(t)`.
use std::collections::VecDeque;
use std::sync::Arc;
use std::time::Instant;

use faer::Mat;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

use super::observe::Observe;
use super::record::{RunInfo, RunSummary, Snapshot, StepRecord};
use super::strategy::{Motion, PlanContext, Strategy, StrategyError};
use super::theta_info::{add_theta_information, theta_std_of};
use crate::estimation::{AdaptiveObserver, Covariance, ObserverError};
use crate::planning::PlanStatus;
use crate::process::{integrate, ProcessStepper};
use crate::scenario::Scenario;
use crate::sensing::MeasurementMatrix;
use crate::vehicle::{step_rk4, Reference, UavState};

#[derive(Debug, thiserror::Error)]
pub enum SimulationError {
    #[error(transparent)]
    Strategy(#[from] StrategyError),
    #[error("{strategy}: {source}")]
    Observer {
        strategy: String,
        source: ObserverError,
    },
    #[error("{strategy}: the true process became non-finite at t = {t} s")]
    Process { strategy: String, t: f64 },
}

/// Per-run options beyond the scenario.
#[derive(Clone, Debug, Default)]
pub struct RunOptions {
    /// Added to every seed of the run (noise, dropout, random costs): a sweep's seed.
    pub seed_offset: u64,
}

/// Largest `n` for which the loop keeps `P₃` history as dense matrices for the
/// Gramian cost map's prior `Π = blkdiag(P₃⁻¹, …)` (a 2000² matrix is 32 MB; the
/// Gramian map itself is `O((n + N_θ)³)` per area and impractical well before that).
pub const DENSE_PRIOR_MAX_STATES: usize = 2000;

/// Run one strategy on a scenario.
pub fn run(
    s: &Scenario,
    strategy: &mut dyn Strategy,
    opts: &RunOptions,
    observers: &mut [&mut dyn Observe],
) -> Result<RunSummary, SimulationError> {
    let wall = Instant::now();
    let name = strategy.name().to_string();
    let model = s.process_model();
    let grid = model.grid;
    let theta = s.theta();
    let n = model.n_states();
    let p = theta.len();
    let dt = s.observer.dt;
    let t_end = s.process.t_end;
    let cm_set = &s.costmap;

    // The process alone before estimation starts.
    let mut c = vec![0.0; n];
    integrate(
        &model,
        &mut c,
        &theta,
        s.process.t_start,
        0.0,
        s.process.dt,
        |_, _| {},
    );

    // Sensors.
    let motion = strategy.motion();
    let mut uavs: Vec<UavState> = s
        .uavs
        .iter()
        .map(|u| UavState { q: u.q0, r: u.r0 })
        .collect();
    let params: Vec<_> = s
        .uavs
        .iter()
        .map(|u| u.params.clone().unwrap_or_else(|| s.vehicle.clone()))
        .collect();
    let mut refs: Vec<Arc<dyn Reference>> = match motion {
        Motion::Fixed(_) => Vec::new(),
        Motion::Tracking => strategy.initial_references(&uavs)?,
    };
    let positions_of = |uavs: &[UavState]| -> Vec<[f64; 2]> {
        match &motion {
            Motion::Fixed(p) => p.clone(),
            Motion::Tracking => uavs.iter().map(|u| u.q).collect(),
        }
    };
    let mut q = positions_of(&uavs);
    let n_sensors = q.len();
    let rows = n_sensors * s.sensing.model.rows_per_sensor();

    let mut rng = ChaCha8Rng::seed_from_u64(
        s.sensing
            .seed
            .wrapping_add(opts.seed_offset.wrapping_mul(0x9E37_79B9)),
    );
    let measure =
        |q: &[[f64; 2]], c: &[f64], rng: &mut ChaCha8Rng| -> (MeasurementMatrix, Vec<f64>) {
            let active: Vec<bool> = (0..q.len())
                .map(|_| !(s.sensing.dropout > 0.0 && rng.random::<f64>() < s.sensing.dropout))
                .collect();
            let cm = MeasurementMatrix::new(&grid, s.sensing.model, q, Some(&active));
            let mut y = vec![0.0; cm.nrows()];
            cm.apply(c, &mut y);
            if s.sensing.noise_std > 0.0 {
                for (yi, r) in y.iter_mut().zip(&cm.rows) {
                    if r.len > 0 {
                        let e: f64 = rng.sample(StandardNormal);
                        *yi += s.sensing.noise_std * e;
                    }
                }
            }
            (cm, y)
        };

    let mut obs = AdaptiveObserver::on_grid(&s.observer, &grid, p, rows, 0.0);
    let info = RunInfo {
        strategy: name.clone(),
        n_uavs: n_sensors,
        n_theta: p,
        t_end,
        scenario_toml: s.to_toml(),
    };
    for o in observers.iter_mut() {
        o.observe_init(&info);
    }

    let steps = (t_end / dt).round() as usize;
    let every = |x: f64| ((x / dt).round() as usize).max(1);
    let (tick_every, quad_every, record_every) = (
        every(cm_set.dt_plan),
        every(cm_set.quadrature_dt),
        every(s.strategies.record_dt),
    );
    let snap_steps: Vec<usize> = s
        .process
        .snapshot_times
        .iter()
        .filter(|&&t| t >= 0.0)
        .map(|&t| (t / dt).round() as usize)
        .collect();

    let mut o0 = model.operators(0.0);
    let mut om = o0.clone();
    let mut o1 = o0.clone();
    let mut rk = ProcessStepper::new(&model);
    // For the non-linear `tvd`: the upwind operators of P₃'s time flow.
    let mut cov_ops = (!model.advection.is_linear()).then(|| [o0.clone(), om.clone(), o1.clone()]);
    let mut chat = vec![0.0; n];
    let (mut m0, mut y0) = measure(&q, &c, &mut rng);
    let mut past: VecDeque<(f64, MeasurementMatrix)> = VecDeque::new();
    // P₃ history for the cost map's prior at t₀ (`horizon_prior`).
    let mut p3_hist: VecDeque<(f64, HorizonPrior)> = VecDeque::new();
    let mut paths: Vec<Vec<[f64; 2]>> = q.iter().map(|&x| vec![x]).collect();
    let mut summary = RunSummary::default();
    let mut plan_status: Option<PlanStatus> = None;
    let mut plan_seconds = 0.0;
    let mut plan_total = 0.0;
    let mut limit_hit = false;
    // Information about θ through Ψ (for θ̂'s standard deviation in the records):
    // I/σ_θ² + Σ dt ΨᵀCᵀR₃⁻¹CΨ, and a buffer for one row of CΨ.
    let mut theta_info = Mat::<f64>::zeros(p, p);
    for i in 0..p {
        theta_info[(i, i)] = 1.0 / cm_set.prior_theta_variance;
    }
    let mut cpsi_row = vec![0.0; p];

    let errors = |obs: &AdaptiveObserver, c: &[f64], chat: &mut [f64]| -> (f64, f64, f64) {
        obs.c_hat(chat);
        let te = theta
            .iter()
            .zip(&obs.theta_hat)
            .map(|(a, b)| (a - b).powi(2))
            .sum::<f64>()
            .sqrt();
        let ce = c
            .iter()
            .zip(chat.iter())
            .map(|(a, b)| (a - b).powi(2))
            .sum::<f64>()
            .sqrt();
        let chi = (0..c.len())
            .map(|i| chi3(obs, c, &theta, i).powi(2))
            .sum::<f64>()
            .sqrt();
        (te, ce, chi)
    };
    let mut prev_err = errors(&obs, &c, &mut chat);
    let refs_at = |refs: &[Arc<dyn Reference>], t: f64, q: &[[f64; 2]]| -> Vec<[f64; 2]> {
        if refs.is_empty() {
            q.to_vec()
        } else {
            refs.iter().map(|r| r.eval(t).q).collect()
        }
    };
    let emit = |k: usize,
                t: f64,
                err: (f64, f64, f64),
                obs: &AdaptiveObserver,
                theta_info: &Mat<f64>,
                q: &[[f64; 2]],
                refs: &[Arc<dyn Reference>],
                c: &[f64],
                chat: &[f64],
                paths: &[Vec<[f64; 2]>],
                status: Option<&PlanStatus>,
                plan_s: f64,
                limit: bool,
                observers: &mut [&mut dyn Observe]| {
        if k % record_every == 0 || k == steps {
            let rp = refs_at(refs, t, q);
            let mut var = vec![0.0; obs.n()];
            obs.variance(&mut var);
            let chi: Vec<f64> = (0..c.len()).map(|i| chi3(obs, c, &theta, i)).collect();
            let theta_std = theta_std_of(theta_info);
            let sources: Vec<[f64; 2]> = model.sources.iter().map(|s| s.position(t)).collect();
            let rec = StepRecord {
                t,
                theta: &theta,
                theta_hat: &obs.theta_hat,
                theta_error: err.0,
                concentration_error: err.1,
                chi3_error: err.2,
                positions: q,
                references: &rp,
                plan_status: status,
                plan_seconds: plan_s,
                limit_hit: limit,
                estimate: chat,
                variance: &var,
                concentration: c,
                chi3: &chi,
                theta_std: &theta_std,
                sources: &sources,
            };
            for o in observers.iter_mut() {
                o.observe_step(&rec);
            }
        }
        if snap_steps.contains(&k) {
            let chi3_abs: Vec<f64> = (0..c.len())
                .map(|i| chi3(obs, c, &theta, i).abs())
                .collect();
            let snap = Snapshot {
                t,
                chi3_abs,
                concentration: c.to_vec(),
                estimate: chat.to_vec(),
                paths: paths.to_vec(),
            };
            for o in observers.iter_mut() {
                o.observe_snapshot(&snap);
            }
        }
    };
    emit(
        0,
        0.0,
        prev_err,
        &obs,
        &theta_info,
        &q,
        &refs,
        &c,
        &chat,
        &paths,
        None,
        0.0,
        false,
        observers,
    );
    let mark = |t: f64, target: f64| (t - target).abs() < 0.5 * dt;

    for k in 0..steps {
        let t = k as f64 * dt;
        // Measurements for the cost map's past horizon.
        if k % quad_every == 0 {
            let cm = MeasurementMatrix::new(&grid, s.sensing.model, &q, None);
            past.push_back((t, cm));
            while past
                .front()
                .is_some_and(|(tp, _)| *tp < t - cm_set.t_past - 1e-9)
            {
                past.pop_front();
            }
        }
        if k % tick_every == 0 {
            p3_hist.push_back((t, horizon_prior(&*obs.p3, cm_set.uses_filter(n))));
            let t0 = (t - cm_set.t_past).max(0.0);
            while p3_hist.len() > 1 && p3_hist[1].0 <= t0 + 1e-9 {
                p3_hist.pop_front();
            }
            if matches!(motion, Motion::Tracking) {
                let past_v: Vec<(f64, MeasurementMatrix)> = past
                    .iter()
                    .filter(|(tp, _)| *tp >= t0 - 1e-9)
                    .cloned()
                    .collect();
                let refs_now = refs.clone();
                let ctx = PlanContext {
                    t,
                    model: &model,
                    uavs: &uavs,
                    references: &refs_now,
                    past: &past_v,
                    prior_p3: p3_hist.front().and_then(|(_, m)| m.dense.as_ref()),
                    prior_cov: p3_hist.front().and_then(|(_, m)| m.cov.as_deref()),
                    p3: &*obs.p3,
                    psi: &obs.psi,
                };
                if let Some(ev) = strategy.replan(&ctx, &mut refs) {
                    plan_seconds = ev.cost_seconds + ev.plan_seconds;
                    plan_total += plan_seconds;
                    summary.plan_seconds_max = summary.plan_seconds_max.max(plan_seconds);
                    if let Some(st) = &ev.status {
                        summary.plans += 1;
                        match st {
                            PlanStatus::Optimal => summary.plans_optimal += 1,
                            PlanStatus::Feasible { .. } => {}
                            _ => summary.plans_failed += 1,
                        }
                    }
                    plan_status = ev.status.clone();
                    for o in observers.iter_mut() {
                        o.observe_plan(t, &ev);
                    }
                }
            }
        }
        // Advance the truth, the UAVs and the observer over [t, t + dt].
        model.update(t + 0.5 * dt, &mut om);
        model.update(t + dt, &mut o1);
        rk.step(&model, [&mut o0, &mut om, &mut o1], &mut c, &theta, dt);
        if !c.iter().all(|v| v.is_finite()) {
            return Err(SimulationError::Process {
                strategy: name,
                t: t + dt,
            });
        }
        if matches!(motion, Motion::Tracking) {
            let mut hit = false;
            for (i, u) in uavs.iter_mut().enumerate() {
                let (next, lim) = step_rk4(&params[i], u, &*refs[i], t, dt);
                *u = next;
                hit |= lim.any();
            }
            if hit {
                summary.limit_steps += 1;
            }
            limit_hit |= hit;
            q = positions_of(&uavs);
        }
        let (m1, y1) = measure(&q, &c, &mut rng);
        if let Some(u) = cov_ops.as_mut() {
            // The observer's operator is A_tvd(·; ĉ(t)), frozen at its own estimate at
            // the start of the step (`process::advection`), not at the truth's stages.
            // P₃'s flow takes the scheme's upwind part: the frozen limiter jumps with
            // the round-off of a flat ĉ, and the localized P₃ loses definiteness on
            // such an operator (large_area, L = 4, t = 320 s).
            obs.c_hat(&mut chat);
            for o in [&mut o0, &mut om, &mut o1] {
                model.freeze_limiter(o, &chat);
            }
            model.update(t, &mut u[0]);
            model.update(t + 0.5 * dt, &mut u[1]);
            model.update(t + dt, &mut u[2]);
        }
        let cov = match cov_ops.as_ref() {
            Some(u) => [&u[0], &u[1], &u[2]],
            None => [&o0, &om, &o1],
        };
        obs.step_split([&o0, &om, &o1], cov, dt, (&m0, &y0), (&m1, &y1))
            .map_err(|source| SimulationError::Observer {
                strategy: name.clone(),
                source,
            })?;
        add_theta_information(
            &mut theta_info,
            &m1,
            &obs.psi,
            dt / s.observer.r,
            &mut cpsi_row,
        );
        std::mem::swap(&mut o0, &mut o1);
        m0 = m1;
        y0 = y1;
        let tn = t + dt;
        let err = errors(&obs, &c, &mut chat);
        summary.theta_error_integral += 0.5 * dt * (prev_err.0 + err.0);
        summary.concentration_error_integral += 0.5 * dt * (prev_err.1 + err.1);
        summary.chi3_error_integral += 0.5 * dt * (prev_err.2 + err.2);
        prev_err = err;
        if mark(tn, 100.0) {
            summary.theta_error_t100 = Some(err.0);
            summary.concentration_error_t100 = Some(err.1);
        }
        if mark(tn, 300.0) {
            summary.theta_error_t300 = Some(err.0);
            summary.concentration_error_t300 = Some(err.1);
        }
        if (k + 1) % record_every == 0 {
            for (path, x) in paths.iter_mut().zip(&q) {
                path.push(*x);
            }
        }
        emit(
            k + 1,
            tn,
            err,
            &obs,
            &theta_info,
            &q,
            &refs,
            &c,
            &chat,
            &paths,
            plan_status.as_ref(),
            plan_seconds,
            limit_hit,
            observers,
        );
        if (k + 1) % record_every == 0 {
            limit_hit = false;
        }
    }
    summary.plan_seconds_mean = if summary.plans > 0 {
        plan_total / summary.plans as f64
    } else {
        0.0
    };
    summary.final_theta_hat = obs.theta_hat.clone();
    summary.wall_seconds = wall.elapsed().as_secs_f64();
    for o in observers.iter_mut() {
        o.observe_final(&summary);
    }
    Ok(summary)
}

/// `χ₃` at state `i` (27): `z_i − ẑ_i` with `z = c − Ψ θ` for the true `θ`.
fn chi3(obs: &AdaptiveObserver, c: &[f64], theta: &[f64], i: usize) -> f64 {
    let psi_theta: f64 = theta
        .iter()
        .enumerate()
        .map(|(j, th)| obs.psi[(i, j)] * th)
        .sum();
    c[i] - psi_theta - obs.z_hat[i]
}

/// `P₃(τ)` kept for the cost map's prior when `τ` becomes the start `t₀` of the past
/// horizon, in the form its engine reads.
pub(crate) struct HorizonPrior {
    /// For the Gramian engine (`PlanContext::prior_p3`): the dense matrix, or a
    /// localized one expanded up to [`DENSE_PRIOR_MAX_STATES`] states (above that the
    /// map uses `P₃(0)`).
    pub dense: Option<Mat<f64>>,
    /// For the filter engine (`PlanContext::prior_cov`): a copy in its own
    /// representation, `O(n·(2L+1)²)` when localized.
    pub cov: Option<Box<dyn Covariance>>,
}

/// The [`HorizonPrior`] of `p3` for the engine `uses_filter` selects.
pub(crate) fn horizon_prior(p3: &dyn Covariance, uses_filter: bool) -> HorizonPrior {
    if uses_filter {
        return HorizonPrior {
            dense: None,
            cov: Some(p3.clone_box()),
        };
    }
    HorizonPrior {
        dense: p3
            .dense()
            .cloned()
            .or_else(|| (p3.n() <= DENSE_PRIOR_MAX_STATES).then(|| p3.to_dense())),
        cov: None,
    }
}
