//! The Gramian engine's prior in covariance form: `P₃(t₀)` filtered through the past
//! horizon's samples, split into a bias-free part and the leak rates.
//!
//! The Gramian map's prior information (`super::super::gramian`, (39)–(41)) is
//! `M₀ = W̃_past + Π`, `Π = blkdiag(P₃(t₀)⁻¹, I/σ_θ²)`: the information about
//! `x(t₀) = (c(t₀), θ)` from a prior at `t₀ = max(0, t − T_H)` and the past samples,
//! through the noise-free extended system `ċ = A c + B θ`, `θ̇ = 0` (35)–(38), each
//! sample row with noise variance `1/ω_i` (the trapezoid weight, unit intensity). Its
//! inverse, carried to `t` by `Φ̃(t, t₀)`, is what a Kalman filter of that system
//! computes from the same prior and samples. In the two-stage (bias-separated) form
//! (Friedland 1969; the observer's split `c = z + Ψ θ` of (20)–(24)) that filter is
//!
//! ```text
//! between samples   Ṗ_z = A P_z + P_z Aᵀ,   Ψ̇_w = A Ψ_w + B                (Q = 0)
//! at sample i       S = C P_z Cᵀ + I/ω_i,   K = P_z Cᵀ S⁻¹,   H = C Ψ_w
//!                   Σ_θ⁻¹ ← Σ_θ⁻¹ + Hᵀ S⁻¹ H,   Ψ_w ← Ψ_w − K H,   P_z ← P_z − K C P_z
//! start (t₀)        P_z = P₃(t₀),   Ψ_w = 0,   Σ_θ = Σ_θ(t₀) (the estimator's, under
//!                   `kalman`) or σ_θ² I
//! ```
//!
//! and the joint covariance of `(c(t), θ)` is `[[P_z + Ψ_w Σ_θ Ψ_wᵀ, Ψ_w Σ_θ],
//! [Σ_θ Ψ_wᵀ, Σ_θ]]`: `z = c − Ψ_w θ` is independent of `θ`. `P_z` is any
//! [`Covariance`] (dense or localized), so nothing here is `n²` unless `P₃` is.
//!
//! This differs from the observer's own `P₃(t)` and `Ψ(t)` in what the paper's map
//! assumes: no process noise over the horizon (`Q₃ = I` in (34)), unit measurement
//! intensity instead of `R₃`, and a `Ψ` restarted at `t₀`. With the observer's prior
//! instead (and the transport of `patch`), the map ranked areas less like the Gramian
//! map on the paper run: median Spearman 0.96 for `log_det` and 0.93 for the θ trace,
//! against 0.9993 and 0.9998 with this prior (`RESULTS.md`).
use faer::linalg::solvers::{DenseSolveCore, Solve};
use faer::{Mat, Side};

use super::super::gramian::past_weights;
use super::super::map::CostMapError;
use crate::estimation::two_stage::add_information;
use crate::estimation::Covariance;
use crate::process::{rk4_psi, Operators, ProcessModel};
use crate::sensing::{MeasurementMatrix, SensorRow};

/// `(P_z(t), Ψ_w(t), Σ_θ(t))` of the module docs.
pub(crate) struct WindowPrior {
    pub p_z: Box<dyn Covariance>,
    /// `n × N_θ`.
    pub psi_w: Mat<f64>,
    /// `N_θ × N_θ`.
    pub sigma_theta: Mat<f64>,
}

/// Largest RK4 step (s) for a linear flow with the operators `ops`: `0.25 / ρ̄`, with
/// `ρ̄ = maxᵢ Σⱼ |A_ij|` the Gershgorin bound of `A`'s spectral radius, so that RK4's
/// local error on the fastest mode, `(ρ h)⁵ / 120`, stays below `1e-5`.
pub(crate) fn rk4_step_max(ops: &Operators) -> f64 {
    let a = &ops.a;
    let rho = (0..a.nrows)
        .map(|i| {
            a.values[a.indptr[i]..a.indptr[i + 1]]
                .iter()
                .map(|v| v.abs())
                .sum::<f64>()
        })
        .fold(0.0f64, f64::max);
    if rho > 0.0 {
        0.25 / rho
    } else {
        f64::INFINITY
    }
}

/// Run the filter of the module docs from `P₃(t₀) = p_z` over the samples in
/// `[t₀, t]` and on to `t`.
pub(crate) fn window_prior(
    model: &ProcessModel,
    mut p_z: Box<dyn Covariance>,
    samples: &[(f64, MeasurementMatrix)],
    theta_information: Mat<f64>,
    t0: f64,
    t: f64,
) -> Result<WindowPrior, CostMapError> {
    let (n, p) = (model.n_states(), model.n_theta());
    assert_eq!(p_z.n(), n, "P₃(t₀) has {} states, the model {n}", p_z.n());
    let mut psi_w = Mat::<f64>::zeros(n, p);
    assert!(
        theta_information.nrows() == p && theta_information.ncols() == p,
        "Σ_θ(t₀)⁻¹ is {}×{}, the model has {p} leak rates",
        theta_information.nrows(),
        theta_information.ncols()
    );
    let mut info = theta_information;
    let mut ops = [
        model.operators(t0),
        model.operators(t0),
        model.operators(t0),
    ];
    let mut ws = [Mat::zeros(n, p), Mat::zeros(n, p), Mat::zeros(n, p)];
    let mut s = t0;
    let mut advance =
        |p_z: &mut Box<dyn Covariance>, psi_w: &mut Mat<f64>, s: &mut f64, to: f64| {
            let span = to - *s;
            if span <= 1e-12 {
                return;
            }
            model.update(*s, &mut ops[0]);
            let steps = (span / rk4_step_max(&ops[0]) - 1e-9).ceil().max(1.0) as usize;
            let h = span / steps as f64;
            for k in 0..steps {
                let a = *s + k as f64 * h;
                model.update(a, &mut ops[0]);
                model.update(a + 0.5 * h, &mut ops[1]);
                model.update(a + h, &mut ops[2]);
                p_z.predict([&ops[0], &ops[1], &ops[2]], 0.0, h);
                rk4_psi([&ops[0], &ops[1], &ops[2]], psi_w, h, &mut ws);
            }
            *s = to;
        };
    let mut rows: Vec<SensorRow> = Vec::new();
    for (i, tau, w) in past_weights(samples, t0, t) {
        let c = &samples[i].1;
        assert_eq!(
            c.ncols, n,
            "past sample {i}: C has {} columns, the model {n} states",
            c.ncols
        );
        advance(&mut p_z, &mut psi_w, &mut s, tau);
        rows.clear();
        rows.extend(c.rows.iter().filter(|r| r.len > 0).copied());
        if rows.is_empty() || w <= 0.0 {
            continue;
        }
        let m = rows.len();
        let mut pct = Mat::<f64>::zeros(n, m);
        p_z.times_ct(&rows, pct.as_mut());
        let mut sm = Mat::<f64>::zeros(m, m);
        let mut h = Mat::<f64>::zeros(m, p);
        for (a, r) in rows.iter().enumerate() {
            for b in 0..m {
                sm[(a, b)] = r.iter().map(|(j, wt)| wt * pct[(j, b)]).sum();
            }
            sm[(a, a)] += 1.0 / w;
            for c in 0..p {
                h[(a, c)] = r.iter().map(|(j, wt)| wt * psi_w[(j, c)]).sum();
            }
        }
        let llt = sm.llt(Side::Lower).map_err(|e| {
            CostMapError::Input(format!(
                "the past sample at t = {tau} s: C P₃ Cᵀ + I/ω is not positive definite ({e:?})"
            ))
        })?;
        // Σ_θ⁻¹ += Hᵀ S⁻¹ H (the two-stage filter's θ information, shared with the
        // observer's `kalman` update).
        add_information(&mut info, h.as_ref(), &llt);
        // K = P Cᵀ S⁻¹; Ψ_w −= K H; P_z −= K (P Cᵀ)ᵀ.
        let k = llt.solve(pct.transpose()).transpose().to_owned();
        psi_w -= &k * &h;
        p_z.downdate(k.as_ref(), pct.as_ref(), &rows);
    }
    advance(&mut p_z, &mut psi_w, &mut s, t);
    let sigma_theta = info
        .llt(Side::Lower)
        .map_err(|e| {
            CostMapError::Input(format!(
                "the leak rates' information is not positive definite ({e:?})"
            ))
        })?
        .inverse();
    Ok(WindowPrior {
        p_z,
        psi_w,
        sigma_theta,
    })
}
