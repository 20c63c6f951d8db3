//! The records of a closed-loop run: the error integrals and θ's accuracy of
//! `summary.json`, the time series and the snapshots, handed to the observers' hooks
//! ([`crate::simulation::Observe`]) (the module docs of [`super`]).
use super::{Fleet, Truth};
use crate::estimation::AdaptiveObserver;
use crate::planning::PlanStatus;
use crate::scenario::Scenario;
use crate::simulation::assimilator::Assimilator;
use crate::simulation::observe::Observe;
use crate::simulation::record::{RunSummary, Snapshot, StepRecord, StepTruth, ThetaAccuracy};
use crate::simulation::strategy::PlanEvent;

/// The records of a run: the error integrals of `summary.json`, the time series and
/// the snapshots through the observers' hooks.
pub(super) struct Recorder {
    pub(super) summary: RunSummary,
    dt: f64,
    pub(super) steps: usize,
    record_every: usize,
    snap_steps: Vec<usize>,
    paths: Vec<Vec<[f64; 2]>>,
    /// `(‖θ − θ̂‖, ‖c − ĉ‖, ‖χ₃‖)` at the last step.
    prev_err: (f64, f64, f64),
    plan_status: Option<PlanStatus>,
    plan_seconds: f64,
    plan_total: f64,
    chat: Vec<f64>,
    accuracy: ThetaAccuracy,
}

impl Recorder {
    pub(super) fn new(s: &Scenario, truth: &Truth, fleet: &Fleet) -> Self {
        let dt = s.observer.dt;
        let snap_steps = s
            .process
            .snapshot_times
            .iter()
            .filter(|&&t| t >= 0.0)
            .map(|&t| (t / dt).round() as usize)
            .collect();
        Self {
            summary: RunSummary::default(),
            dt,
            steps: (s.process.t_end / dt).round() as usize,
            record_every: ((s.strategies.record_dt / dt).round() as usize).max(1),
            snap_steps,
            paths: fleet.q.iter().map(|&x| vec![x]).collect(),
            prev_err: (0.0, 0.0, 0.0),
            plan_status: None,
            plan_seconds: 0.0,
            plan_total: 0.0,
            chat: vec![0.0; truth.c.len()],
            accuracy: ThetaAccuracy::default(),
        }
    }

    pub(super) fn plan(&mut self, t: f64, ev: &PlanEvent, observers: &mut [&mut dyn Observe]) {
        let sm = &mut self.summary;
        self.plan_seconds = ev.cost_seconds + ev.plan_seconds;
        self.plan_total += self.plan_seconds;
        sm.plan_seconds_max = sm.plan_seconds_max.max(self.plan_seconds);
        if let Some(st) = &ev.status {
            sm.plans += 1;
            match st {
                PlanStatus::Optimal => sm.plans_optimal += 1,
                PlanStatus::Feasible { .. } => {}
                _ => sm.plans_failed += 1,
            }
        }
        self.plan_status = ev.status.clone();
        for o in observers.iter_mut() {
            o.observe_plan(t, ev);
        }
    }

    /// `(‖θ − θ̂‖, ‖c − ĉ‖, ‖χ₃‖)`, with `ĉ` into the workspace.
    fn errors(&mut self, asm: &Assimilator, truth: &Truth) -> (f64, f64, f64) {
        let obs = asm.observer();
        obs.c_hat(&mut self.chat);
        let norm = |it: &mut dyn Iterator<Item = f64>| it.map(|d| d.powi(2)).sum::<f64>().sqrt();
        let te = norm(&mut truth.theta.iter().zip(asm.theta_hat()).map(|(a, b)| a - b));
        let ce = norm(&mut truth.c.iter().zip(&self.chat).map(|(a, b)| a - b));
        let chi = norm(&mut (0..truth.c.len()).map(|i| chi3(obs, &truth.c, &truth.theta, i)));
        (te, ce, chi)
    }

    /// The records at step `k` (`t = k dt`), `t = 0` included.
    pub(super) fn emit(
        &mut self,
        k: usize,
        t: f64,
        asm: &Assimilator,
        truth: &Truth,
        fleet: &Fleet,
        observers: &mut [&mut dyn Observe],
    ) {
        let obs = asm.observer();
        if k == 0 {
            self.prev_err = self.errors(asm, truth);
        }
        let (c, theta) = (&truth.c, &truth.theta);
        if k % self.record_every == 0 || k == self.steps {
            let rp = fleet.references_at(t);
            let mut var = vec![0.0; obs.n()];
            obs.variance(&mut var);
            let chi: Vec<f64> = (0..c.len()).map(|i| chi3(obs, c, theta, i)).collect();
            let bars = asm.theta_bars();
            let sources: Vec<[f64; 2]> =
                truth.model.sources.iter().map(|s| s.position(t)).collect();
            let err = self.prev_err;
            let positions: Vec<Option<[f64; 2]>> = fleet.q.iter().copied().map(Some).collect();
            let rec = StepRecord {
                t,
                theta_hat: asm.theta_hat(),
                positions: &positions,
                references: &rp,
                lost: &vec![false; fleet.q.len()],
                readings: None,
                plan_status: self.plan_status.as_ref(),
                plan_seconds: self.plan_seconds,
                limit_hit: fleet.limit_hit,
                estimate: &self.chat,
                variance: &var,
                theta_std: &bars.std,
                theta_variance_factor: &bars.lambda,
                theta_variance_dof: &bars.dof,
                theta_model_std: &bars.model_std,
                sources: &sources,
                truth: Some(StepTruth {
                    theta,
                    theta_error: err.0,
                    concentration_error: err.1,
                    chi3_error: err.2,
                    concentration: c,
                    chi3: &chi,
                }),
            };
            for o in observers.iter_mut() {
                o.observe_step(&rec);
            }
        }
        if self.snap_steps.contains(&k) {
            let snap = Snapshot {
                t,
                chi3_abs: (0..c.len()).map(|i| chi3(obs, c, theta, i).abs()).collect(),
                concentration: c.to_vec(),
                estimate: self.chat.clone(),
                paths: self.paths.clone(),
            };
            for o in observers.iter_mut() {
                o.observe_snapshot(&snap);
            }
        }
    }

    /// After step `k` (to `t = (k + 1) dt`): the integrals, the marks at 100 s and 300 s,
    /// the paths and the records.
    pub(super) fn after_step(
        &mut self,
        k: usize,
        asm: &Assimilator,
        truth: &Truth,
        fleet: &mut Fleet,
        observers: &mut [&mut dyn Observe],
    ) {
        // `t + dt` as the loop has always summed it (the records' `t` column).
        let (dt, tn) = (self.dt, k as f64 * self.dt + self.dt);
        let err = self.errors(asm, truth);
        let (sm, pe) = (&mut self.summary, self.prev_err);
        sm.theta_error_integral += 0.5 * dt * (pe.0 + err.0);
        sm.concentration_error_integral += 0.5 * dt * (pe.1 + err.1);
        sm.chi3_error_integral += 0.5 * dt * (pe.2 + err.2);
        self.prev_err = err;
        let mark = |target: f64| (tn - target).abs() < 0.5 * dt;
        if mark(100.0) {
            sm.theta_error_t100 = Some(err.0);
            sm.concentration_error_t100 = Some(err.1);
        }
        if mark(300.0) {
            sm.theta_error_t300 = Some(err.0);
            sm.concentration_error_t300 = Some(err.1);
        }
        let theta_hat = asm.theta_hat();
        self.accuracy.observe(tn, &truth.theta, theta_hat);
        if mark(600.0) {
            let bars = asm.theta_bars();
            sm.theta_coverage_t600 = ThetaAccuracy::coverage(&truth.theta, theta_hat, &bars.std);
            sm.theta_model_coverage_t600 =
                ThetaAccuracy::coverage(&truth.theta, theta_hat, &bars.model_std);
        }
        let recorded = (k + 1) % self.record_every == 0;
        if recorded {
            for (path, x) in self.paths.iter_mut().zip(&fleet.q) {
                path.push(*x);
            }
        }
        self.emit(k + 1, tn, asm, truth, fleet, observers);
        if recorded {
            fleet.limit_hit = false;
        }
    }

    pub(super) fn finish(mut self, asm: &Assimilator, theta: &[f64]) -> RunSummary {
        let obs = asm.observer();
        let sm = &mut self.summary;
        let bars = asm.theta_bars();
        sm.final_theta_std = bars.std;
        sm.covariance_repairs = obs.covariance_repairs;
        sm.theta_coverage_end =
            ThetaAccuracy::coverage(theta, asm.theta_hat(), &sm.final_theta_std);
        sm.final_theta_model_std = bars.model_std;
        sm.theta_model_coverage_end =
            ThetaAccuracy::coverage(theta, asm.theta_hat(), &sm.final_theta_model_std);
        sm.theta_time_to_10pct = self.accuracy.time_to_10pct();
        sm.theta_time_to_10pct_all = sm
            .theta_time_to_10pct
            .iter()
            .try_fold(0.0f64, |a, t| t.map(|t| a.max(t)));
        sm.plan_seconds_mean = if sm.plans > 0 {
            self.plan_total / sm.plans as f64
        } else {
            0.0
        };
        sm.final_theta_hat = asm.theta_hat().to_vec();
        sm.final_current_gain = asm.current_gain();
        self.summary
    }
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
