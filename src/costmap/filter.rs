//! The cost map without an `(n + N_θ)²` factorisation: a predictive filter per area
//! on the few states the area's sensor sees, fed by factors propagated once per call.
//!
//! The Gramian engine ([`super::gramian`]) forms `M = W̃ + Π` for every area and step
//! and factors it: `O((n + N_θ)³)` each, minutes per map at `n = 1521`. The measures
//! only need what a hovering sensor would *add*, and by the matrix-determinant lemma
//! and Woodbury that depends on the prior covariance `Σ` through the predicted
//! measurements alone:
//!
//! ```text
//! log det(M₀ + Sᵀ S) = log det M₀ + log det(I + S Σ Sᵀ)                 Σ = M₀⁻¹
//! ((M₀ + Sᵀ S)⁻¹)_θθ = Σ_θθ − (Σ Sᵀ)_θ (I + S Σ Sᵀ)⁻¹ (S Σ)_θ
//! ```
//!
//! `log det M₀` and `tr Σ_θθ` are the same for every area and step, so after the
//! map's `[0, 1]` normalisation only the second terms rank areas. Both are what a
//! Kalman filter on the predicted measurements computes, one scalar row at a time
//! (Sherman–Morrison): `log det(I + S Σ Sᵀ) = Σ_rows log(1 + ω hᵀ Σ h)` and
//! `Σ ← Σ − Σ h hᵀ Σ / (hᵀ Σ h + 1/ω)`, with the rows in time order.
//!
//! # The model each area's filter runs
//! With the observer's split `c = z + Ψ θ` (`ĉ = ẑ + Ψ θ̂`, (20)–(24)), a sensor row
//! `w` at the area centre `Q_mn` measures at the quadrature node `τ_j`
//!
//! ```text
//! y_j = w · z(τ_j) + (w Ψ(τ_j)) θ + noise,   noise variance 1/ω_j
//! ```
//!
//! (`ω_j` the trapezoid weights of (39), unit intensity as in `W̃`). The small state is
//! `x = (z at the ≤ 4 nodes of the area's rows, θ)`, with prior
//! `blkdiag(P₃(t)[nodes, nodes], Σ_θ)`:
//!
//! - `P₃(t)` is the observer's covariance now, dense or localized
//!   (`estimation::covariance`): it holds everything the past measurements taught
//!   about `z`, so no past Gramian is needed;
//! - `Σ_θ = (G_past + I/σ_θ²)⁻¹`, `G_past = ∫_{t₀}^{t} (CΨ)ᵀ(CΨ) dτ` the persistency-of-
//!   excitation Gramian (31) of the samples actually taken (the closed loop
//!   accumulates it), `σ_θ² = prior_theta_variance`;
//! - `Ψ(τ_j)` is the observer's `Ψ(t)` propagated open loop, `Ψ̇ = A Ψ + B`, to every
//!   node: one `n × N_θ` propagation per call, shared by all areas (the θ part of
//!   the prediction is exact under the open-loop dynamics);
//! - between nodes, `z` at the area's nodes is a random walk with the observer's own
//!   process noise, `Σ_zz ← Σ_zz + q h_q I` (`Q₃ = q I`, (34)): the transport of the
//!   `z` error over the horizon is neglected at the area's nodes. This is the model's
//!   approximation; the rank agreement with the Gramian engine is measured in
//!   `tests/costmap_filter.rs`.
//!
//! Per area the work is `O(N_H s r (4 + N_θ)²)` for `s` nodes per step and `r` rows;
//! the whole map is one `n × N_θ` propagation plus that per area. The same inputs give
//! the same map (areas are independent and each is computed by one task).
use faer::linalg::solvers::DenseSolveCore;
use faer::{Mat, MatRef};
use rayon::prelude::*;

use super::approximator::{sensitivity_values, CostMapInput, CostMapOutput};
use super::extended::propagate;
use super::gramian::{area_rows, quadrature};
use super::map::{CostMap, CostMapError};
use super::settings::{CostMapSettings, Measure};
use crate::sensing::SensorRow;

/// `Σ_θ = (G + I/σ_θ²)⁻¹`.
fn theta_prior(
    settings: &CostMapSettings,
    g: Option<MatRef<'_, f64>>,
    p: usize,
) -> Result<Mat<f64>, CostMapError> {
    let mut info = Mat::zeros(p, p);
    if let Some(g) = g {
        assert!(
            g.nrows() == p && g.ncols() == p,
            "G is {}×{}, need {p}×{p}",
            g.nrows(),
            g.ncols()
        );
        info.copy_from(g);
    }
    for i in 0..p {
        info[(i, i)] += 1.0 / settings.prior_theta_variance;
    }
    Ok(info
        .llt(faer::Side::Lower)
        .map_err(|e| CostMapError::Input(format!("G + I/σ_θ² is not positive definite ({e:?})")))?
        .inverse())
}

/// The cost map of `settings.measure` by the filter engine.
pub(crate) fn cost_map(
    settings: &CostMapSettings,
    input: &CostMapInput<'_>,
) -> Result<CostMapOutput, CostMapError> {
    let model = input.model;
    let grid = model.grid;
    settings
        .validate(&grid)
        .map_err(|(k, r)| CostMapError::Input(format!("costmap.{k}: {r}")))?;
    let measure = settings.measure;
    if !matches!(
        measure,
        Measure::ThetaTraceLogDet
            | Measure::ThetaPosteriorTrace
            | Measure::LogDet
            | Measure::Sensitivity
    ) {
        return Err(CostMapError::Input(format!(
            "costmap.measure = {measure:?} needs the Gramian engine (costmap.engine = \"gramian\"); \
             the filter engine computes theta_trace_log_det, theta_posterior_trace, log_det and sensitivity"
        )));
    }
    let t = input.t;
    if !t.is_finite() {
        return Err(CostMapError::Input(format!("time t = {t} is not finite")));
    }
    let (n, p) = (model.n_states(), model.n_theta());
    let psi = input
        .psi
        .ok_or_else(|| CostMapError::Input("the filter engine needs the observer's Ψ".into()))?;
    assert!(
        psi.nrows() == n && psi.ncols() == p,
        "Ψ is {}×{}, need {n}×{p}",
        psi.nrows(),
        psi.ncols()
    );
    let (na, areas) = area_rows(settings, &grid, input.sensor);
    let steps = settings.steps;
    let t0 = (t - settings.t_past).max(0.0).min(t);
    let past_samples = input
        .samples
        .iter()
        .filter(|(tau, _)| {
            *tau >= t0 - 1e-9 * (1.0 + t.abs()) && *tau <= t + 1e-9 * (1.0 + t.abs())
        })
        .count();

    let mut map = CostMap::new(steps, na.0, na.1);
    let mut second = CostMap::new(steps, na.0, na.1);
    if measure == Measure::Sensitivity {
        let times: Vec<f64> = (1..=steps)
            .map(|k| t + k as f64 * settings.dt_plan)
            .collect();
        let psi_future = propagate(model, psi, t, &times);
        for (a, rows) in areas.iter().enumerate() {
            let (m, nn) = (a % na.0 + 1, a / na.0 + 1);
            for (k, u) in sensitivity_values(rows, &psi_future, p)
                .into_iter()
                .enumerate()
            {
                map.set(k + 1, m, nn, u);
            }
        }
    } else {
        let (sub, h_q) = quadrature(settings);
        let times: Vec<f64> = (0..=steps * sub).map(|j| t + j as f64 * h_q).collect();
        let psi_nodes = propagate(model, psi, t, &times);
        let sigma_theta = theta_prior(settings, input.theta_information, p)?;
        let q = input.q;
        let results: Vec<(Vec<f64>, Vec<f64>)> = areas
            .par_iter()
            .map(|rows| {
                area_filter(
                    rows,
                    &|i, j| match input.covariance {
                        Some(c) => c.entry(i, j),
                        None if i == j => input.p3_initial,
                        None => 0.0,
                    },
                    &psi_nodes,
                    sigma_theta.as_ref(),
                    q,
                    steps,
                    sub,
                    h_q,
                )
            })
            .collect();
        for (a, (tr, ld)) in results.into_iter().enumerate() {
            let (m, nn) = (a % na.0 + 1, a / na.0 + 1);
            for k in 0..steps {
                let first = match measure {
                    Measure::LogDet => ld[k],
                    _ => tr[k],
                };
                map.set(k + 1, m, nn, first);
                second.set(k + 1, m, nn, ld[k]);
            }
        }
        if measure == Measure::ThetaTraceLogDet {
            map = map.blend(&second, settings.blend_weight);
        }
    }
    Ok(CostMapOutput::of(map, t0, past_samples, None))
}

/// One area's filter over the horizon: `(tr Σ_θθ, −log det(I + S Σ Sᵀ))` after each
/// step `k = 1..N_H`.
#[allow(clippy::too_many_arguments)]
fn area_filter(
    rows: &[SensorRow],
    p3: &dyn Fn(usize, usize) -> f64,
    psi_nodes: &[Mat<f64>],
    sigma_theta: MatRef<'_, f64>,
    q: f64,
    steps: usize,
    sub: usize,
    h_q: f64,
) -> (Vec<f64>, Vec<f64>) {
    // The distinct nodes the rows touch.
    let mut nodes: Vec<usize> = Vec::with_capacity(4);
    for r in rows {
        for (j, _) in r.iter() {
            if !nodes.contains(&j) {
                nodes.push(j);
            }
        }
    }
    let nc = nodes.len();
    let p = sigma_theta.nrows();
    let d = nc + p;
    let mut sig = Mat::<f64>::zeros(d, d);
    for (a, &i) in nodes.iter().enumerate() {
        for (b, &j) in nodes.iter().enumerate() {
            sig[(a, b)] = p3(i, j);
        }
    }
    for a in 0..p {
        for b in 0..p {
            sig[(nc + a, nc + b)] = sigma_theta[(a, b)];
        }
    }
    let mut h = vec![0.0; d];
    let mut u = vec![0.0; d];
    let mut log_det = 0.0;
    let mut tr = Vec::with_capacity(steps);
    let mut ld = Vec::with_capacity(steps);
    for k in 1..=steps {
        for jj in 0..=sub {
            let j = (k - 1) * sub + jj;
            let w = if jj == 0 || jj == sub { 0.5 * h_q } else { h_q };
            if jj > 0 {
                // Random walk of z between nodes: Q₃ = q I over h_q.
                for a in 0..nc {
                    sig[(a, a)] += q * h_q;
                }
            }
            let psi = &psi_nodes[j];
            for r in rows {
                h.iter_mut().for_each(|v| *v = 0.0);
                for (jn, wt) in r.iter() {
                    let a = nodes.iter().position(|&x| x == jn).unwrap_or(0);
                    h[a] += wt;
                    for c in 0..p {
                        h[nc + c] += wt * psi[(jn, c)];
                    }
                }
                for a in 0..d {
                    u[a] = (0..d).map(|b| sig[(a, b)] * h[b]).sum();
                }
                let hsh: f64 = (0..d).map(|a| h[a] * u[a]).sum::<f64>().max(0.0);
                let s = hsh + 1.0 / w;
                log_det += (w * hsh).ln_1p();
                for a in 0..d {
                    for b in 0..d {
                        sig[(a, b)] -= u[a] * u[b] / s;
                    }
                }
            }
        }
        tr.push((0..p).map(|c| sig[(nc + c, nc + c)]).sum());
        ld.push(-log_det);
    }
    (tr, ld)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// The filter's sequential rank-one updates against the batch formulas of the same
    /// model, built directly: the joint covariance `K` of all rows up to step `k`,
    /// `K_ab = w_aᵀ (P + q h_q min(j_a, j_b) I) w_b + ψ_a Σ_θ ψ_bᵀ`, noise `R =
    /// diag(1/ω)`; then `log det(I + R⁻¹ K)` and `tr(Σ_θ − Σ_θ Ψᵀ (K + R)⁻¹ Ψ Σ_θ)` by
    /// dense Cholesky. Tolerance 1e-9 relative: both are O(100) floating-point
    /// operations on well-conditioned matrices (R ≥ 1/h_q, SPD priors).
    #[test]
    fn sequential_updates_equal_the_batch_formulas() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let (n, p, steps, sub, h_q, q) = (6usize, 2usize, 3usize, 2usize, 0.5, 0.7);
        // Two rows over nodes {1, 2, 4} (a four-corner row and a one-node row).
        let mut r1 = SensorRow::default();
        r1.len = 2;
        r1.entries[0] = (1, 0.3);
        r1.entries[1] = (2, 0.7);
        let mut r2 = SensorRow::default();
        r2.len = 1;
        r2.entries[0] = (4, 1.0);
        let rows = [r1, r2];
        let a = Mat::<f64>::from_fn(n, n, |_, _| rng.random::<f64>() - 0.5);
        let mut p3 = Mat::<f64>::zeros(n, n);
        faer::linalg::matmul::matmul(
            p3.as_mut(),
            faer::Accum::Replace,
            a.as_ref(),
            a.transpose(),
            1.0,
            faer::Par::Seq,
        );
        for i in 0..n {
            p3[(i, i)] += 1.0;
        }
        let b = Mat::<f64>::from_fn(p, p, |_, _| rng.random::<f64>() - 0.5);
        let mut st = Mat::<f64>::zeros(p, p);
        faer::linalg::matmul::matmul(
            st.as_mut(),
            faer::Accum::Replace,
            b.as_ref(),
            b.transpose(),
            1.0,
            faer::Par::Seq,
        );
        for i in 0..p {
            st[(i, i)] += 0.5;
        }
        let psi_nodes: Vec<Mat<f64>> = (0..=steps * sub)
            .map(|_| Mat::from_fn(n, p, |_, _| rng.random::<f64>() - 0.5))
            .collect();
        let (tr, ld) = area_filter(
            &rows,
            &|i, j| p3[(i, j)],
            &psi_nodes,
            st.as_ref(),
            q,
            steps,
            sub,
            h_q,
        );

        for k in 1..=steps {
            // All (node j, weight ω, row) in the filter's order up to step k.
            let mut obs: Vec<(usize, f64, SensorRow)> = Vec::new();
            for kk in 1..=k {
                for jj in 0..=sub {
                    let j = (kk - 1) * sub + jj;
                    let w = if jj == 0 || jj == sub { 0.5 * h_q } else { h_q };
                    for r in &rows {
                        obs.push((j, w, *r));
                    }
                }
            }
            let m = obs.len();
            let psi_row = |j: usize, r: &SensorRow| -> Vec<f64> {
                (0..p)
                    .map(|c| r.iter().map(|(i, w)| w * psi_nodes[j][(i, c)]).sum())
                    .collect()
            };
            let mut kk = Mat::<f64>::zeros(m, m);
            for (x, (ja, _, ra)) in obs.iter().enumerate() {
                for (y, (jb, _, rb)) in obs.iter().enumerate() {
                    let walk = q * h_q * (*ja.min(jb)) as f64;
                    let mut v = 0.0;
                    for (i, wi) in ra.iter() {
                        for (l, wl) in rb.iter() {
                            v += wi * wl * (p3[(i, l)] + if i == l { walk } else { 0.0 });
                        }
                    }
                    let (pa, pb) = (psi_row(*ja, ra), psi_row(*jb, rb));
                    for c in 0..p {
                        for e in 0..p {
                            v += pa[c] * st[(c, e)] * pb[e];
                        }
                    }
                    kk[(x, y)] = v;
                }
            }
            // log det(I + R⁻¹ K) = log det(K + R) − log det R.
            let mut kr = kk.clone();
            let mut log_r = 0.0;
            for (x, (_, w, _)) in obs.iter().enumerate() {
                kr[(x, x)] += 1.0 / w;
                log_r += (1.0 / w).ln();
            }
            let llt = kr.llt(faer::Side::Lower).unwrap();
            let l = llt.L();
            let log_det: f64 = (0..m).map(|x| 2.0 * l[(x, x)].ln()).sum::<f64>() - log_r;
            // Cov(Y, θ) = Ψ Σ_θ, and the posterior trace.
            let cyt = Mat::<f64>::from_fn(m, p, |x, c| {
                let (j, _, r) = &obs[x];
                let pr = psi_row(*j, r);
                (0..p).map(|e| pr[e] * st[(e, c)]).sum()
            });
            let inv = llt.inverse();
            let mut post = st.clone();
            for c in 0..p {
                for e in 0..p {
                    let mut v = 0.0;
                    for x in 0..m {
                        for y in 0..m {
                            v += cyt[(x, c)] * inv[(x, y)] * cyt[(y, e)];
                        }
                    }
                    post[(c, e)] -= v;
                }
            }
            let trace: f64 = (0..p).map(|c| post[(c, c)]).sum();
            assert!(
                (ld[k - 1] + log_det).abs() <= 1e-9 * log_det.abs().max(1.0),
                "k = {k}: {} vs {}",
                -ld[k - 1],
                log_det
            );
            assert!(
                (tr[k - 1] - trace).abs() <= 1e-9 * trace.abs().max(1.0),
                "k = {k}: {} vs {trace}",
                tr[k - 1]
            );
        }
    }
}
