//! The estimation loop, written once: the observer (18)–(24), (33)–(34), its
//! operators, θ's information, the cost map's past horizon and its prior history, and
//! the plan context built from them. The closed loop ([`super::run`]) feeds it
//! simulated readings and `live` feeds it MAVLink readings; neither steps the observer
//! itself (one loop, two drivers, as an executor drives any solver).
//!
//! One call of [`Assimilator::step`] advances `[t_k, t_k + dt]` on the nodes
//! `t_k = k dt` (`dt = observer.dt`), with the readings at `t_k` (kept from the
//! previous step) and at `t_{k+1}` (given). The operators `A`, `B`, `g` are the
//! observer's own, at `t_k`, `t_k + dt/2`, `t_k + dt`: the same as the truth's when the
//! observer's model is the truth's. With `process.advection = "tvd"` the observer's
//! operator is `A_tvd(t; ĉ(t_k))`, frozen at its own estimate at the start of the step,
//! and `P₃`'s time flow takes the scheme's upwind part (`process::advection`).
use std::collections::VecDeque;

use faer::Mat;

use super::strategy::PlanContext;
use super::theta_info::{add_theta_information, theta_std_of};
use crate::estimation::two_stage::ThetaBars;
use crate::estimation::{AdaptiveObserver, Covariance, CurrentGain, ObserverError};
use crate::process::{open_loop_psi, Operators, ProcessModel};
use crate::scenario::Scenario;
use crate::sensing::MeasurementMatrix;
use crate::vehicle::{Reference, UavState};

/// Largest `n` for which the loop keeps `P₃` history as dense matrices for the
/// Gramian cost map's prior `Π = blkdiag(P₃⁻¹, …)` (a 2000² matrix is 32 MB; the
/// Gramian map itself is `O((n + N_θ)³)` per area and impractical well before that).
pub const DENSE_PRIOR_MAX_STATES: usize = 2000;

/// One reading set: `C(q)` and `y`, a zero row where a sensor gave nothing.
pub type Readings = (MeasurementMatrix, Vec<f64>);

/// The estimation loop's state (module docs).
pub struct Assimilator {
    model: ProcessModel,
    obs: AdaptiveObserver,
    /// The observer's operators at `t_k`, `t_k + dt/2`, `t_k + dt`.
    ops: [Operators; 3],
    /// Under a non-linear scheme (`tvd`): the upwind operators of `P₃`'s time flow.
    cov_ops: Option<[Operators; 3]>,
    /// The readings at `t_k`.
    meas0: Readings,
    /// `(τ, C(q(τ)))` every quadrature step over the cost map's past horizon.
    past: VecDeque<(f64, MeasurementMatrix)>,
    /// `P₃` at the `D_t` ticks of the past horizon, in the form the cost engine reads.
    p3_hist: VecDeque<(f64, HorizonPrior)>,
    /// `I/σ_θ² + Σ dt ΨᵀCᵀR₃⁻¹CΨ`: θ̂'s information, for its standard deviation.
    theta_info: Mat<f64>,
    /// Workspaces: `ĉ` (n) and one row of `CΨ` (N_θ).
    chat: Vec<f64>,
    cpsi_row: Vec<f64>,
    dt: f64,
    t_past: f64,
    uses_filter: bool,
    /// `R₃` of (33)–(34), the weight of θ's information per sample.
    r: f64,
    k: usize,
    /// The number of leak rates `N_θ`; the observer's parameters are these and, with
    /// a gain on the current, two more (`estimation::current_gain`).
    n_theta: usize,
    /// The gain on the observer's current, when `observer.current_gain_std` is set.
    gain: Option<CurrentGain>,
    /// The leak rates' columns of `Ψ` for the cost map, under a gain (the map knows
    /// only the leak rates); refreshed at each planner tick.
    psi_theta: Mat<f64>,
}

impl Assimilator {
    /// The loop at `t = 0` for a validated scenario, with `max_rows` rows of `C` at
    /// most per reading set. `model` is the observer's process model.
    pub fn new(s: &Scenario, mut model: ProcessModel, max_rows: usize) -> Self {
        let grid = model.grid;
        let n = model.n_states();
        let p = model.n_theta();
        let settings = s.observer_settings();
        let gain = settings
            .current_gain_std
            .map(|_| CurrentGain::new(model.flow.clone(), p));
        let p_obs = p + if gain.is_some() { 2 } else { 0 };
        let mut obs = AdaptiveObserver::on_grid(&settings, &grid, p_obs, max_rows, 0.0);
        obs.noise_relative = s.sensing.noise_relative;
        if let Some(t_leak) = settings.leak_start {
            obs.psi = with_columns(&open_loop_psi(&model, t_leak, settings.dt), p_obs);
        }
        if let (Some(g), Some(sd)) = (&gain, settings.current_gain_std) {
            if let Some(f) = obs.theta_filter.as_mut() {
                f.set_prior_std(p, sd);
                f.set_prior_std(p + 1, sd);
            }
            model.flow = g.flow();
        }
        let mut o = model.operators(0.0);
        o.b = with_columns(&o.b, p_obs);
        let cov_ops = (!model.advection.is_linear()).then(|| [o.clone(), o.clone(), o.clone()]);
        let theta_info = Mat::from_fn(p, p, |a, b| {
            if a == b {
                1.0 / s.costmap.prior_theta_variance
            } else {
                0.0
            }
        });
        Self {
            ops: [o.clone(), o.clone(), o],
            cov_ops,
            obs,
            meas0: (MeasurementMatrix::default(), Vec::new()),
            past: VecDeque::new(),
            p3_hist: VecDeque::new(),
            theta_info,
            chat: vec![0.0; n],
            cpsi_row: vec![0.0; p],
            dt: s.observer.dt,
            t_past: s.costmap.t_past,
            uses_filter: s.costmap.uses_filter(n),
            r: settings.r(),
            k: 0,
            n_theta: p,
            gain,
            psi_theta: Mat::zeros(0, 0),
            model,
        }
    }

    /// The readings at `t = 0`, before the first step.
    pub fn start(&mut self, m0: Readings) {
        self.meas0 = m0;
    }

    /// The node index `k` of the observer's time `t_k = k dt`.
    pub fn k(&self) -> usize {
        self.k
    }

    /// The observer's time `t_k`, s.
    pub fn t(&self) -> f64 {
        self.k as f64 * self.dt
    }

    pub fn observer(&self) -> &AdaptiveObserver {
        &self.obs
    }

    /// The observer's process model.
    pub fn model(&self) -> &ProcessModel {
        &self.model
    }

    /// The leak rates' error bars (`estimation::two_stage::ThetaBars`), in g s⁻¹:
    /// under `kalman` the filter's, the model's `sqrt(diag Σ_θ)` widened where the
    /// score check rejects the model (`estimation::score_check`); under `gradient`
    /// `sqrt(diag info⁻¹)` of the information the readings carried through `Ψ` (which
    /// the gradient law does not use), unwidened. NaN where the information is not
    /// positive definite.
    pub fn theta_bars(&self) -> ThetaBars {
        let mut b = match &self.obs.theta_filter {
            Some(f) => f.bars(&self.obs.theta_hat),
            None => ThetaBars::model(theta_std_of(&self.theta_info)),
        };
        b.truncate(self.n_theta);
        b
    }

    /// `θ̂`, g s⁻¹: the observer's estimate of the leak rates (without the gain's
    /// parameters, `estimation::current_gain`).
    pub fn theta_hat(&self) -> &[f64] {
        &self.obs.theta_hat[..self.n_theta]
    }

    /// The estimated gain `[k_r, k_i]` on the observer's current, when it is estimated.
    pub fn current_gain(&self) -> Option<[f64; 2]> {
        self.gain.as_ref().map(CurrentGain::k)
    }

    /// Record `C(q(t))` (no dropout) for the cost map's past horizon; samples older
    /// than `t − T_H` are dropped.
    pub fn push_past(&mut self, t: f64, cm: MeasurementMatrix) {
        self.past.push_back((t, cm));
        while self
            .past
            .front()
            .is_some_and(|(tp, _)| *tp < t - self.t_past - 1e-9)
        {
            self.past.pop_front();
        }
        self.past.make_contiguous();
    }

    /// At a planner tick `t = j D_t`: keep `P₃(t)` for the map's prior at a later
    /// `t₀ = t − T_H`, and drop what is older than this tick's `t₀`.
    pub fn push_prior(&mut self, t: f64) {
        let mut prior = horizon_prior(&*self.obs.p3, self.uses_filter);
        prior.theta_information = self
            .obs
            .theta_filter
            .as_ref()
            .map(|f| marginal_information(&f.info, self.n_theta));
        if self.gain.is_some() {
            let p = self.n_theta;
            self.psi_theta = Mat::from_fn(self.obs.psi.nrows(), p, |i, j| self.obs.psi[(i, j)]);
        }
        self.p3_hist.push_back((t, prior));
        let t0 = (t - self.t_past).max(0.0);
        while self.p3_hist.len() > 1 && self.p3_hist[1].0 <= t0 + 1e-9 {
            self.p3_hist.pop_front();
        }
    }

    /// What a strategy sees at a planner tick `t` (after [`Self::push_prior`]).
    pub fn plan_context<'a>(
        &'a self,
        t: f64,
        uavs: &'a [UavState],
        references: &'a [std::sync::Arc<dyn Reference>],
    ) -> PlanContext<'a> {
        let t0 = (t - self.t_past).max(0.0);
        let (past, _) = self.past.as_slices();
        let from = past.partition_point(|(tp, _)| *tp < t0 - 1e-9);
        let prior = self.p3_hist.front().map(|(_, m)| m);
        PlanContext {
            t,
            model: &self.model,
            uavs,
            references,
            past: &past[from..],
            prior_p3: prior.and_then(|m| m.dense.as_ref()),
            prior_cov: prior.and_then(|m| m.cov.as_deref()),
            prior_theta_information: prior.and_then(|m| m.theta_information.as_ref()),
            p3: &*self.obs.p3,
            psi: if self.gain.is_some() {
                &self.psi_theta
            } else {
                &self.obs.psi
            },
        }
    }

    /// Advance the observer over `[t_k, t_k + dt]` with the readings `m1` at
    /// `t_k + dt` (module docs).
    pub fn step(&mut self, m1: Readings) -> Result<(), ObserverError> {
        let (t, dt) = (self.t(), self.dt);
        if self.gain.is_some() {
            // The current changed with the last fold: `A(t)` on the new one too.
            self.model.update(t, &mut self.ops[0]);
        }
        self.model.update(t + 0.5 * dt, &mut self.ops[1]);
        self.model.update(t + dt, &mut self.ops[2]);
        if let Some(u) = self.cov_ops.as_mut() {
            // The frozen limiter jumps with the round-off of a flat ĉ, and the
            // localized P₃ loses definiteness on such an operator (large_area, L = 4,
            // t = 320 s): P₃'s flow takes the upwind part.
            self.obs.c_hat(&mut self.chat);
            for o in self.ops.iter_mut() {
                self.model.freeze_limiter(o, &self.chat);
            }
            self.model.update(t, &mut u[0]);
            self.model.update(t + 0.5 * dt, &mut u[1]);
            self.model.update(t + dt, &mut u[2]);
        }
        if let Some(g) = self.gain.as_mut() {
            // B_k at ĉ(t_k), the same at the three stages (`estimation::current_gain`).
            self.obs.c_hat(&mut self.chat);
            let [o0, om, o1] = &mut self.ops;
            g.columns(&mut self.model, &self.chat, o0);
            for o in [om, o1] {
                for j in self.n_theta..self.n_theta + 2 {
                    o.b.col_mut(j).copy_from(o0.b.col(j));
                }
            }
        }
        let [o0, om, o1] = &self.ops;
        let cov = match self.cov_ops.as_ref() {
            Some([u0, um, u1]) => [u0, um, u1],
            None => [o0, om, o1],
        };
        self.obs.step_split(
            [o0, om, o1],
            cov,
            dt,
            (&self.meas0.0, &self.meas0.1),
            (&m1.0, &m1.1),
        )?;
        if self.obs.theta_filter.is_none() {
            add_theta_information(
                &mut self.theta_info,
                &m1.0,
                &self.obs.psi,
                dt / self.r,
                &mut self.cpsi_row,
            );
        }
        if let Some(g) = self.gain.as_mut() {
            if g.fold(&mut self.obs) {
                self.model.flow = g.flow();
            }
        }
        self.ops.swap(0, 2);
        self.meas0 = m1;
        self.k += 1;
        Ok(())
    }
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
    /// `Σ_θ(τ)⁻¹` under `kalman` (`PlanContext::prior_theta_information`).
    pub theta_information: Option<Mat<f64>>,
}

/// The [`HorizonPrior`] of `p3` for the engine `uses_filter` selects.
pub(crate) fn horizon_prior(p3: &dyn Covariance, uses_filter: bool) -> HorizonPrior {
    if uses_filter {
        return HorizonPrior {
            dense: None,
            cov: Some(p3.clone_box()),
            theta_information: None,
        };
    }
    HorizonPrior {
        dense: p3
            .dense()
            .cloned()
            .or_else(|| (p3.n() <= DENSE_PRIOR_MAX_STATES).then(|| p3.to_dense())),
        cov: None,
        theta_information: None,
    }
}

/// `m` with zero columns after its own up to `q` (the gain's columns of `Ψ` and `B`).
fn with_columns(m: &Mat<f64>, q: usize) -> Mat<f64> {
    Mat::from_fn(
        m.nrows(),
        q,
        |i, j| if j < m.ncols() { m[(i, j)] } else { 0.0 },
    )
}

/// The information of the first `p` parameters with the others unknown: the Schur
/// complement `Λ₁₁ − Λ₁₂ Λ₂₂⁻¹ Λ₂₁` (the inverse of `Σ`'s leading block); `Λ` itself
/// when it has no others. `Λ₂₂` holds the gain's prior and cannot lose definiteness
/// by updates; were it not positive definite, `Λ₁₁` is returned (the leak rates'
/// information with the gain known, an over-confident map prior).
fn marginal_information(info: &Mat<f64>, p: usize) -> Mat<f64> {
    use faer::linalg::solvers::Solve;
    let q = info.nrows();
    if q == p {
        return info.clone();
    }
    let l22 = Mat::from_fn(q - p, q - p, |a, b| info[(p + a, p + b)]);
    let l21 = Mat::from_fn(q - p, p, |a, b| info[(p + a, b)]);
    match l22.llt(faer::Side::Lower) {
        Ok(llt) => {
            let x = llt.solve(l21.as_ref());
            Mat::from_fn(p, p, |a, b| {
                info[(a, b)]
                    - (0..q - p)
                        .map(|k| info[(a, p + k)] * x[(k, b)])
                        .sum::<f64>()
            })
        }
        Err(_) => Mat::from_fn(p, p, |a, b| info[(a, b)]),
    }
}
