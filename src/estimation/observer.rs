//! The adaptive observer of Zhang (2002) as used in the paper, (18)–(24), (33)–(34):
//!
//! ```text
//! Ψ̇  = A_cl Ψ + B                                   (20)
//! ż̂  = A_cl ẑ + L y + g                              (23)   (g: known boundary term)
//! θ̂̇  = γ Ψᵀ Cᵀ (y − C ẑ − C Ψ θ̂)                    (24)
//! L   = P₃ Cᵀ R₃⁻¹,  A_cl = A − L C                  (33)
//! Ṗ₃  = A P₃ + P₃ Aᵀ + Q₃ − P₃ Cᵀ R₃⁻¹ C P₃          (34)
//! ĉ   = ẑ + Ψ θ̂
//! ```
//!
//! # Integration scheme
//! The system is stiff where it is measured: with `P₃(0) = 100 I` the injection
//! `−L C` has eigenvalues near `−100 s⁻¹`, and `γ ΨᵀCᵀCΨ` grows with `Ψ` to hundreds of
//! s⁻¹; the open-loop part `A(t)` is slow (spectral radius ≈ 0.2 s⁻¹ on the paper grid).
//! The right-hand side is split into a *time* flow `𝒜` (`ż = A z + g`, `Ψ̇ = A Ψ + B`,
//! `Ṗ = A P + P Aᵀ + Q`, θ̂ frozen) and a *measurement* flow `ℳ` (the terms with `C`),
//! and one step of length `h` is the symmetric (Strang) composition
//! `ℳ_θ(h/2) ℳ_z(h/2) 𝒜(h) ℳ_z(h/2) ℳ_θ(h/2)`, second-order accurate.
//!
//! - `𝒜(h)` is classical RK4 with `A`, `B`, `g` at `t`, `t + h/2`, `t + h` — the same
//!   operators as the true process. With `process.advection = "tvd"` the limited scheme
//!   is nonlinear; the closed loop then passes `A = A_tvd(t; ĉ(t))`, its
//!   state-dependent coefficient matrix frozen at this observer's `ĉ` (`A ĉ + g` is the
//!   TVD operator at `ĉ`), and (33)–(34) run on that linear time-varying `A`
//!   (`process::advection` gives the reasons).
//! - `ℳ_z(τ)` is solved *exactly* for `C`, `y` frozen: in information form
//!   `d(P⁻¹)/dt = CᵀR⁻¹C` and `d(P⁻¹ z)/dt = CᵀR⁻¹ y`, which is a Kalman update with
//!   noise covariance `R/τ`: `S = C P Cᵀ + R/τ`, `K = P Cᵀ S⁻¹`, `ẑ ← ẑ + K (y − C ẑ)`,
//!   `Ψ ← Ψ − K C Ψ`, `P ← P − K S Kᵀ`. This maps an SPD `P` to an SPD `P` for any `τ`
//!   (it is `(P⁻¹ + τ CᵀR⁻¹C)⁻¹`), so `P₃` stays positive definite by construction; it
//!   is re-symmetrised after every update and its smallest eigenvalue is checked at
//!   intervals (`ObserverError::NotPositiveDefinite`).
//! - `ℳ_θ(τ)` is the linear ODE `θ̂̇ = b − G θ̂` with `G = γ (CΨ)ᵀ(CΨ)`,
//!   `b = γ (CΨ)ᵀ(y − C ẑ)` frozen, solved exactly in the eigenbasis of `G`:
//!   `u_i ← e^{−λ_i τ} u_i + τ φ₁(−λ_i τ) β_i`, `φ₁(x) = (eˣ − 1)/x`.
//!
//! # The Kalman θ update (`observer.theta_update = "kalman"`)
//! `ℳ_θ(τ)` is replaced by the exact information update of the two-stage filter
//! (`two_stage`): with the z-residual `e = y − C ẑ`, `H = C Ψ` and
//! `S = C P₃ Cᵀ + R/τ` taken before `ℳ_z(τ)` of the same readings, `Λ ← Λ + Hᵀ S⁻¹ H`,
//! `θ̂ ← θ̂ + Λ⁻¹ Hᵀ S⁻¹ (e − H θ̂)`, then `ℳ_z(τ)` with the same `S`. Each half step is
//! thus `ℳ_z(h/2) ∘ ℳ_θ(h/2)` (θ first); a reading used in two halves of `R/(h/2)` is
//! one reading of `R/h` in information. `R` may be per row:
//! `R_k = r + ρ² ŷ_k² dt` with `ŷ_k = C_k ĉ` and `ρ = noise_relative` (a sensor whose
//! noise grows with the signal). Under `gradient` the paper's scheme is unchanged.
//!
//! A UAV outside the domain or a dropped sample is a zero row of `C`; zero rows are
//! skipped, so the observer runs on what it has. After construction a step allocates
//! only the small `m × m` and `N_θ × N_θ` factorisations.
use faer::{Mat, Side};

use super::covariance::{self, Covariance, DenseCovariance};
use super::two_stage::ThetaFilter;
use super::{ErrorBars, ObserverSettings, ThetaUpdate};
use crate::grid::Grid;
use crate::process::Operators;
use crate::sensing::{MeasurementMatrix, SensorRow};

#[derive(Debug, Clone, thiserror::Error, PartialEq)]
pub enum ObserverError {
    #[error(
        "observer: P₃ lost positive definiteness at t = {t} s (smallest eigenvalue {lambda_min:e})"
    )]
    NotPositiveDefinite { t: f64, lambda_min: f64 },
    #[error("observer: non-finite estimate at t = {t} s ({what})")]
    NonFinite { t: f64, what: &'static str },
    #[error("observer: eigen-decomposition failed at t = {t} s ({what})")]
    Decomposition { t: f64, what: &'static str },
}

/// The observer's state and its preallocated workspace.
pub struct AdaptiveObserver {
    pub settings: ObserverSettings,
    /// Current time (s).
    pub t: f64,
    /// `ẑ` (23).
    pub z_hat: Vec<f64>,
    /// `Ψ` (20), `n × N_θ`.
    pub psi: Mat<f64>,
    /// `θ̂` (24).
    pub theta_hat: Vec<f64>,
    /// `P₃` (34): dense (`n × n`) or localized, `observer.covariance`.
    pub p3: Box<dyn Covariance>,
    /// `Λ = Σ_θ⁻¹` under `theta_update = "kalman"` (`two_stage`).
    pub theta_filter: Option<ThetaFilter>,
    /// `ρ`: the relative part of each reading's noise under `kalman` (module docs).
    pub noise_relative: f64,
    /// How often a non-definite `S` was repaired by inflating the sensed nodes'
    /// variances (`kalman` only; [`Self::step`]'s docs).
    pub covariance_repairs: usize,
    ws: Workspace,
    steps: usize,
}

struct Workspace {
    // RK4 stages for z (n) and Ψ (n×p), and the stage argument (P₃ has its own).
    kz: [Vec<f64>; 4],
    kpsi: [Mat<f64>; 4],
    z_arg: Vec<f64>,
    psi_arg: Mat<f64>,
    // Measurement update: active rows, P Cᵀ (n × m), S (m × m), K (n × m).
    rows: Vec<SensorRow>,
    pct: Mat<f64>,
    kt: Mat<f64>,
    k: Mat<f64>,
    innov: Vec<f64>,
    cpsi: Mat<f64>,
    /// Per active row: `R_k / τ`.
    rvar: Vec<f64>,
}

impl AdaptiveObserver {
    /// Table III initial values: `Ψ(0) = 0`, `ẑ(0) = 0`, `θ̂(0)`, `P₃(0) = p I`, with
    /// the dense `P₃` (any `n`; tests and the reference).
    pub fn new(
        settings: &ObserverSettings,
        n: usize,
        n_theta: usize,
        max_rows: usize,
        t0: f64,
    ) -> Self {
        let p3 = Box::new(DenseCovariance::new(n, settings.p3_initial));
        Self::with_covariance(settings, p3, n_theta, max_rows, t0)
    }

    /// As [`Self::new`] on `grid`, with the `P₃` that `observer.covariance` selects.
    pub fn on_grid(
        settings: &ObserverSettings,
        grid: &Grid,
        n_theta: usize,
        max_rows: usize,
        t0: f64,
    ) -> Self {
        let p3 = covariance::build(
            settings.covariance,
            settings.localization_radius,
            grid,
            settings.p3_initial,
        );
        Self::with_covariance(settings, p3, n_theta, max_rows, t0)
    }

    /// Table III initial values with a given `P₃(0)`.
    pub fn with_covariance(
        settings: &ObserverSettings,
        p3: Box<dyn Covariance>,
        n_theta: usize,
        max_rows: usize,
        t0: f64,
    ) -> Self {
        let n = p3.n();
        let mut theta_hat = vec![0.0; n_theta];
        for (t, v) in theta_hat.iter_mut().zip(&settings.theta_initial) {
            *t = *v;
        }
        let ws = Workspace {
            kz: std::array::from_fn(|_| vec![0.0; n]),
            kpsi: std::array::from_fn(|_| Mat::zeros(n, n_theta)),
            z_arg: vec![0.0; n],
            psi_arg: Mat::zeros(n, n_theta),
            rows: Vec::with_capacity(max_rows),
            pct: Mat::zeros(n, max_rows),
            kt: Mat::zeros(max_rows, n),
            k: Mat::zeros(n, max_rows),
            innov: vec![0.0; max_rows],
            cpsi: Mat::zeros(max_rows, n_theta),
            rvar: vec![0.0; max_rows],
        };
        let theta_filter = (settings.theta_update == ThetaUpdate::Kalman).then(|| {
            let prior = settings.theta_prior_std.unwrap_or(1.0);
            match settings.theta_error_bars {
                ErrorBars::Model => ThetaFilter::new(n_theta, prior),
                ErrorBars::Calibrated => {
                    ThetaFilter::calibrated(n_theta, prior, settings.score_block_s)
                }
            }
        });
        Self {
            settings: settings.clone(),
            t: t0,
            z_hat: vec![0.0; n],
            psi: Mat::zeros(n, n_theta),
            theta_hat,
            p3,
            theta_filter,
            noise_relative: 0.0,
            covariance_repairs: 0,
            ws,
            steps: 0,
        }
    }

    pub fn n(&self) -> usize {
        self.z_hat.len()
    }

    /// `ĉ = ẑ + Ψ θ̂` into `out`.
    pub fn c_hat(&self, out: &mut [f64]) {
        for (i, o) in out.iter_mut().enumerate() {
            *o = self.z_hat[i]
                + (0..self.theta_hat.len())
                    .map(|j| self.psi[(i, j)] * self.theta_hat[j])
                    .sum::<f64>();
        }
    }

    /// One step `[t, t + h]`: measurements `(C₀, y₀)` taken at `t` and `(C₁, y₁)` at
    /// `t + h`, operators at `t`, `t + h/2`, `t + h`.
    pub fn step(
        &mut self,
        ops: [&Operators; 3],
        h: f64,
        meas0: (&MeasurementMatrix, &[f64]),
        meas1: (&MeasurementMatrix, &[f64]),
    ) -> Result<(), ObserverError> {
        self.step_split(ops, ops, h, meas0, meas1)
    }

    /// [`Self::step`] with `ẑ`, `Ψ` advanced by `ops` and `P₃`'s time flow by
    /// `cov_ops` (for `tvd`, the closed loop passes the limited scheme frozen at `ĉ` as
    /// `ops` and its upwind part as `cov_ops`: `process::advection`, `simulation`).
    pub fn step_split(
        &mut self,
        ops: [&Operators; 3],
        cov_ops: [&Operators; 3],
        h: f64,
        meas0: (&MeasurementMatrix, &[f64]),
        meas1: (&MeasurementMatrix, &[f64]),
    ) -> Result<(), ObserverError> {
        if self.theta_filter.is_some() {
            // (ℳ_z ℳ_θ)(h/2) 𝒜(h) (ℳ_z ℳ_θ)(h/2): θ first at each reading (module docs).
            self.update_joint(meas0.0, meas0.1, 0.5 * h)?;
            self.predict(ops, cov_ops, h);
            self.t += h;
            self.update_joint(meas1.0, meas1.1, 0.5 * h)?;
        } else {
            // ℳ_θ(h/2) ℳ_z(h/2) 𝒜(h) ℳ_z(h/2) ℳ_θ(h/2), applied right to left in time.
            self.update_theta(meas0.0, meas0.1, 0.5 * h)?;
            self.update_z(meas0.0, meas0.1, 0.5 * h)?;
            self.predict(ops, cov_ops, h);
            self.t += h;
            self.update_z(meas1.0, meas1.1, 0.5 * h)?;
            self.update_theta(meas1.0, meas1.1, 0.5 * h)?;
        }
        self.steps += 1;
        if !self.theta_hat.iter().all(|v| v.is_finite()) {
            return Err(ObserverError::NonFinite {
                t: self.t,
                what: "θ̂",
            });
        }
        if !self.z_hat.iter().all(|v| v.is_finite()) {
            return Err(ObserverError::NonFinite {
                t: self.t,
                what: "ẑ",
            });
        }
        if self.steps % 50 == 0 {
            self.check_p3()?;
        }
        Ok(())
    }

    /// [`Covariance::check`] of `P₃` (dense: its smallest eigenvalue; localized: its
    /// smallest diagonal entry); an error if it is not positive.
    pub fn check_p3(&self) -> Result<f64, ObserverError> {
        self.p3
            .check()
            .map_err(|v| ObserverError::NotPositiveDefinite {
                t: self.t,
                lambda_min: v,
            })
    }

    /// `diag P₃` (the variance of `ẑ`, m⁻⁴… in the units of `c` squared) into `out`.
    pub fn variance(&self, out: &mut [f64]) {
        self.p3.diagonal(out)
    }

    /// The time flow `𝒜(h)` by RK4 (`P₃`'s own flow in [`Covariance::predict`]; it
    /// does not depend on `ẑ` or `Ψ`).
    fn predict(&mut self, ops: [&Operators; 3], cov_ops: [&Operators; 3], h: f64) {
        let n = self.n();
        let p = self.theta_hat.len();
        let ws = &mut self.ws;
        let stage_ops = [ops[0], ops[1], ops[1], ops[2]];
        let coef = [0.0, 0.5, 0.5, 1.0];
        for s in 0..4 {
            let o = stage_ops[s];
            // Stage argument = state + coef·h·k_{s−1}.
            let prev = if s == 0 { None } else { Some(s - 1) };
            for i in 0..n {
                ws.z_arg[i] = self.z_hat[i] + prev.map_or(0.0, |k| coef[s] * h * ws.kz[k][i]);
            }
            for j in 0..p {
                for i in 0..n {
                    ws.psi_arg[(i, j)] =
                        self.psi[(i, j)] + prev.map_or(0.0, |k| coef[s] * h * ws.kpsi[k][(i, j)]);
                }
            }
            // k_z = A z + g
            o.a.mul_vec(&ws.z_arg, &mut ws.kz[s]);
            for i in 0..n {
                ws.kz[s][i] += o.g[i];
            }
            // k_Ψ = A Ψ + B
            o.a.mul_mat(ws.psi_arg.as_ref(), ws.kpsi[s].as_mut());
            for j in 0..p {
                for i in 0..n {
                    ws.kpsi[s][(i, j)] += o.b[(i, j)];
                }
            }
        }
        let w = [h / 6.0, h / 3.0, h / 3.0, h / 6.0];
        for s in 0..4 {
            for i in 0..n {
                self.z_hat[i] += w[s] * ws.kz[s][i];
            }
            for j in 0..p {
                for i in 0..n {
                    self.psi[(i, j)] += w[s] * ws.kpsi[s][(i, j)];
                }
            }
        }
        // k_P = A P + (A P)ᵀ + Q
        self.p3.predict(cov_ops, self.settings.q(), h);
    }

    /// `ℳ_z(τ)`: the exact measurement flow of `ẑ`, `Ψ`, `P₃` (a Kalman update with
    /// noise covariance `R/τ`).
    #[track_caller]
    fn update_z(
        &mut self,
        c: &MeasurementMatrix,
        y: &[f64],
        tau: f64,
    ) -> Result<(), ObserverError> {
        match self.prepare(c, y, tau, false)? {
            Some(llt) => {
                self.apply_z(&llt);
                Ok(())
            }
            None => Ok(()),
        }
    }

    /// `ℳ_z(τ) ∘ ℳ_θ(τ)` under `kalman`: the θ update of `two_stage` with the
    /// z-residual, `H = CΨ` and `S` before `ℳ_z(τ)`, then `ℳ_z(τ)` with the same `S`.
    #[track_caller]
    fn update_joint(
        &mut self,
        c: &MeasurementMatrix,
        y: &[f64],
        tau: f64,
    ) -> Result<(), ObserverError> {
        let Some(llt) = self.prepare(c, y, tau, true)? else {
            return Ok(());
        };
        let m = self.ws.rows.len();
        let p = self.theta_hat.len();
        for (k, r) in self.ws.rows.iter().enumerate() {
            for j in 0..p {
                self.ws.cpsi[(k, j)] = r.iter().map(|(l, w)| w * self.psi[(l, j)]).sum();
            }
        }
        if let Some(f) = self.theta_filter.as_mut() {
            f.update(
                self.t,
                &mut self.theta_hat,
                &self.ws.innov[..m],
                self.ws.cpsi.as_ref().subrows(0, m),
                &llt,
            )
            .map_err(|_| ObserverError::Decomposition {
                t: self.t,
                what: "the leak rates' information Σ_θ⁻¹",
            })?;
        }
        self.apply_z(&llt);
        Ok(())
    }

    /// The active rows of `(C, y)`, the z-residual `y − C ẑ`, `P Cᵀ` and the factor of
    /// `S = C P Cᵀ + R/τ` (per row under `kalman`, `per_row`); `None` without a row.
    #[track_caller]
    fn prepare(
        &mut self,
        c: &MeasurementMatrix,
        y: &[f64],
        tau: f64,
        per_row: bool,
    ) -> Result<Option<faer::linalg::solvers::Llt<f64>>, ObserverError> {
        let n = self.n();
        assert_eq!(
            c.ncols, n,
            "C has {} columns, the observer {} states",
            c.ncols, n
        );
        assert_eq!(
            y.len(),
            c.nrows(),
            "y has {} entries, C {} rows",
            y.len(),
            c.nrows()
        );
        let ws = &mut self.ws;
        ws.rows.clear();
        ws.innov.clear();
        ws.rvar.clear();
        let r = self.settings.r();
        let rel2 = self.noise_relative * self.noise_relative * self.settings.dt;
        for (row, &yr) in c.rows.iter().zip(y) {
            if row.len > 0 && ws.rows.len() < ws.pct.ncols() {
                ws.rows.push(*row);
                ws.innov.push(yr);
                let mut rk = r;
                if per_row && rel2 > 0.0 {
                    // ŷ_k = C_k ĉ, ĉ = ẑ + Ψ θ̂.
                    let yhat: f64 = row
                        .iter()
                        .map(|(l, w)| {
                            w * (self.z_hat[l]
                                + (0..self.theta_hat.len())
                                    .map(|j| self.psi[(l, j)] * self.theta_hat[j])
                                    .sum::<f64>())
                        })
                        .sum();
                    rk += rel2 * yhat * yhat;
                }
                ws.rvar.push(rk / tau);
            }
        }
        let m = ws.rows.len();
        if m == 0 || tau <= 0.0 {
            return Ok(None);
        }
        // Innovation y − C ẑ.
        for (k, r) in ws.rows.iter().enumerate() {
            ws.innov[k] -= r.dot(&self.z_hat);
        }
        // Under `kalman` a localized P₃ that lost definiteness on the sensed nodes (the
        // box cut-off of `covariance::localized` is not a positive-definite taper) is
        // repaired by additive inflation of those nodes' variances, at most
        // `MAX_REPAIRS` times, and counted; under `gradient` (the paper's scheme) it is
        // an error as before.
        const MAX_REPAIRS: usize = 4;
        for attempt in 0..=MAX_REPAIRS {
            let s = self.innovation_covariance();
            match s.llt(Side::Lower) {
                Ok(llt) => return Ok(Some(llt)),
                Err(_) if per_row && attempt < MAX_REPAIRS => self.inflate_sensed(&s),
                Err(_) => break,
            }
        }
        Err(ObserverError::Decomposition {
            t: self.t,
            what: "the innovation covariance S = C P₃ Cᵀ + R (P₃ is not positive definite on the sensed nodes)",
        })
    }

    /// `P Cᵀ` into the workspace and `S = C P Cᵀ + diag(R_k/τ)` for the active rows.
    fn innovation_covariance(&mut self) -> Mat<f64> {
        let ws = &mut self.ws;
        let m = ws.rows.len();
        self.p3
            .times_ct(&ws.rows, ws.pct.as_mut().subcols_mut(0, m));
        let mut s = Mat::<f64>::zeros(m, m);
        for (a, ra) in ws.rows.iter().enumerate() {
            for b in 0..m {
                s[(a, b)] = ra.iter().map(|(j, w)| w * ws.pct[(j, b)]).sum();
            }
            s[(a, a)] += ws.rvar[a];
        }
        s
    }

    /// Raise the variance of every sensed node by `δ = 2 (|λ_min(S)| + max_k R_k/τ) /
    /// min_k ‖C_k‖²`, enough to lift `C P Cᵀ` by more than `|λ_min(S)|` on each row.
    fn inflate_sensed(&mut self, s: &Mat<f64>) {
        let lmin = s
            .self_adjoint_eigenvalues(Side::Lower)
            .ok()
            .and_then(|v| v.first().copied())
            .unwrap_or(f64::NAN);
        let rmax = self.ws.rvar.iter().fold(0.0f64, |a, v| a.max(*v));
        let wmin = self
            .ws
            .rows
            .iter()
            .map(|r| r.iter().map(|(_, w)| w * w).sum::<f64>())
            .filter(|v| *v > 1e-12)
            .fold(f64::INFINITY, f64::min);
        let delta = 2.0 * (lmin.abs().min(f64::MAX) + rmax) / wmin.max(1e-12);
        let mut nodes: Vec<usize> = self
            .ws
            .rows
            .iter()
            .flat_map(|r| r.iter().map(|(j, _)| j))
            .collect();
        nodes.sort_unstable();
        nodes.dedup();
        if delta.is_finite() {
            self.p3.inflate(&nodes, delta);
        }
        self.covariance_repairs += 1;
    }

    /// `ẑ ← ẑ + K e`, `Ψ ← Ψ − K C Ψ`, `P ← P − K S Kᵀ` with `K = P Cᵀ S⁻¹`, for the
    /// rows, residual and `P Cᵀ` of [`Self::prepare`].
    fn apply_z(&mut self, llt: &faer::linalg::solvers::Llt<f64>) {
        let n = self.n();
        let p = self.theta_hat.len();
        let ws = &mut self.ws;
        let m = ws.rows.len();
        // K = P Cᵀ S⁻¹, by solving S Kᵀ = (P Cᵀ)ᵀ.
        let mut kt = ws.kt.as_mut().submatrix_mut(0, 0, m, n);
        for i in 0..n {
            for k in 0..m {
                kt[(k, i)] = ws.pct[(i, k)];
            }
        }
        use faer::linalg::solvers::Solve;
        llt.solve_in_place(kt.as_mut());
        for i in 0..n {
            for k in 0..m {
                ws.k[(i, k)] = kt[(k, i)];
            }
        }
        // ẑ ← ẑ + K (y − C ẑ).
        for i in 0..n {
            self.z_hat[i] += (0..m).map(|k| ws.k[(i, k)] * ws.innov[k]).sum::<f64>();
        }
        // Ψ ← Ψ − K (C Ψ).
        for (k, r) in ws.rows.iter().enumerate() {
            for j in 0..p {
                ws.cpsi[(k, j)] = r.iter().map(|(l, w)| w * self.psi[(l, j)]).sum();
            }
        }
        for j in 0..p {
            for i in 0..n {
                self.psi[(i, j)] -= (0..m).map(|k| ws.k[(i, k)] * ws.cpsi[(k, j)]).sum::<f64>();
            }
        }
        // P ← P − K (P Cᵀ)ᵀ  (= P − K S Kᵀ).
        self.p3.downdate(
            ws.k.as_ref().subcols(0, m),
            ws.pct.as_ref().subcols(0, m),
            &ws.rows,
        );
    }

    /// `σ(θ̂)` under `kalman`: `sqrt(diag Σ_θ)`; `None` under `gradient`.
    pub fn theta_std(&self) -> Option<Vec<f64>> {
        self.theta_filter.as_ref().map(|f| f.std())
    }

    /// `ℳ_θ(τ)`: `θ̂̇ = b − G θ̂`, `G = γ (CΨ)ᵀ(CΨ)`, `b = γ (CΨ)ᵀ(y − C ẑ)`, exactly.
    fn update_theta(
        &mut self,
        c: &MeasurementMatrix,
        y: &[f64],
        tau: f64,
    ) -> Result<(), ObserverError> {
        let p = self.theta_hat.len();
        if p == 0 || tau <= 0.0 {
            return Ok(());
        }
        let gamma = self.settings.gamma;
        let mut g = Mat::<f64>::zeros(p, p);
        let mut b = vec![0.0; p];
        for (r, &yr) in c.rows.iter().zip(y) {
            if r.len == 0 {
                continue;
            }
            let e = yr - r.dot(&self.z_hat);
            let mut cpsi = [0.0; 16];
            let cp = &mut cpsi[..p.min(16)];
            for (j, v) in cp.iter_mut().enumerate() {
                *v = r.iter().map(|(l, w)| w * self.psi[(l, j)]).sum();
            }
            for a in 0..cp.len() {
                b[a] += gamma * cp[a] * e;
                for bb in 0..cp.len() {
                    g[(a, bb)] += gamma * cp[a] * cp[bb];
                }
            }
        }
        let eig = g
            .self_adjoint_eigen(Side::Lower)
            .map_err(|_| ObserverError::Decomposition {
                t: self.t,
                what: "γ ΨᵀCᵀCΨ",
            })?;
        let v = eig.U();
        let lam = eig.S().column_vector();
        // u = Vᵀ θ̂, β = Vᵀ b; u_i ← e^{−λ τ} u_i + τ φ₁(−λ τ) β_i.
        let mut out = vec![0.0; p];
        for i in 0..p {
            let u: f64 = (0..p).map(|k| v[(k, i)] * self.theta_hat[k]).sum();
            let beta: f64 = (0..p).map(|k| v[(k, i)] * b[k]).sum();
            let l = lam[i].max(0.0);
            let x = -l * tau;
            let phi1 = if x.abs() < 1e-12 { 1.0 } else { x.exp_m1() / x };
            let u_new = x.exp() * u + tau * phi1 * beta;
            for k in 0..p {
                out[k] += v[(k, i)] * u_new;
            }
        }
        self.theta_hat.copy_from_slice(&out);
        Ok(())
    }
}
