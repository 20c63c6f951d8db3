//! The measurement flows of one observer step (the module docs of [`super`]):
//! `ℳ_z(τ)`, the exact Kalman update of `ẑ`, `Ψ` and `P₃` with noise `R/τ`, and
//! `ℳ_θ(τ)`, the update of `θ̂` by the paper's gradient law (24) solved exactly or by
//! the two-stage filter's information update (`observer.theta_update`).
use faer::{Mat, Side};

use super::{AdaptiveObserver, ObserverError};
use crate::sensing::MeasurementMatrix;

impl AdaptiveObserver {
    /// `ℳ_z(τ)`: the exact measurement flow of `ẑ`, `Ψ`, `P₃` (a Kalman update with
    /// noise covariance `R/τ`).
    #[track_caller]
    pub(super) fn update_z(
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
    pub(super) fn update_joint(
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
    pub(super) fn prepare(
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
    pub(super) fn innovation_covariance(&mut self) -> Mat<f64> {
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
    pub(super) fn inflate_sensed(&mut self, s: &Mat<f64>) {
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
    pub(super) fn apply_z(&mut self, llt: &faer::linalg::solvers::Llt<f64>) {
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

    /// `ℳ_θ(τ)`: `θ̂̇ = b − G θ̂`, `G = γ (CΨ)ᵀ(CΨ)`, `b = γ (CΨ)ᵀ(y − C ẑ)`, exactly.
    pub(super) fn update_theta(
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
