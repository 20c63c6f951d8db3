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
mod measurement;

use faer::Mat;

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
    /// A Cholesky (`S`, `Σ_θ⁻¹`) or symmetric eigen (`γ ΨᵀCᵀCΨ`) factorization failed.
    #[error("observer: the factorization of {what} failed at t = {t} s")]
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
                ErrorBars::Calibrated => ThetaFilter::calibrated(
                    n_theta,
                    prior,
                    settings.score_block_s,
                    settings.score_test_alpha,
                ),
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
}
