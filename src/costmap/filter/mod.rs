//! The cost map without an `(n + N_θ)²` factorisation: the Gramian map's prior in
//! covariance form, and a predictive filter per area on a transport patch.
//!
//! The Gramian engine ([`super::gramian`]) forms `M = W̃_past + W̃ᵏ_mn + Π` for every
//! area and step and factors it: `O((n + N_θ)³)` each, minutes per map at `n = 1521`.
//! The measures only need what a hovering sensor would *add* to the prior
//! `M₀ = W̃_past + Π`, and by the matrix-determinant lemma and Woodbury that depends on
//! `Σ = M₀⁻¹` through the predicted measurements alone:
//!
//! ```text
//! log det(M₀ + Sᵀ S) = log det M₀ + log det(I + S Σ Sᵀ)
//! ((M₀ + Sᵀ S)⁻¹)_θθ = Σ_θθ − (Σ Sᵀ)_θ (I + S Σ Sᵀ)⁻¹ (S Σ)_θ
//! ```
//!
//! `log det M₀` is the same for every area and step, so after the map's `[0, 1]`
//! normalisation only the second terms rank areas. Both are what a Kalman filter on the
//! predicted measurements computes, one scalar row at a time. The engine has two
//! stages, `O(n)` in memory beyond `P₃`'s own representation and the patches' `m × m`:
//!
//! 1. [`window`]: `Σ` itself, as the filter of the noise-free extended system run from
//!    `P₃(t₀)` through the past samples, in the two-stage form `(P_z, Ψ_w, Σ_θ)`. With a
//!    localized `P₃` (`estimation::covariance`) this is `O(nnz(A)·(2L+1)²)` per sample.
//! 2. [`patch`]: per area, the rows `w Φ(τ_j, t)` restricted to a patch of
//!    `costmap.filter_radius` cells, and the sequential filter on `(z_patch, θ)`.
//!
//! The rank agreement with the Gramian engine and its convergence in the radius are
//! measured in `tests/costmap_filter.rs`. The same inputs give the same map: the areas
//! are independent, each computed by one task, in a fixed order.
mod patch;
mod window;

use faer::Mat;
use rayon::prelude::*;

use self::patch::{AreaPatch, Scratch};
use self::window::{rk4_step_max, window_prior};
use super::approximator::{
    psi_at_steps, sensitivity_values, theta_prior_information, CostMapInput, CostMapOutput,
};
use super::gramian::{area_rows, past_weights, quadrature};
use super::map::{CostMap, CostMapError};
use super::measure::{CostMeasure, FilterForm};
use super::settings::CostMapSettings;
use crate::estimation::covariance::{self, CovarianceChoice, DenseCovariance};
use crate::estimation::Covariance;
use crate::estimation::DEFAULT_LOCALIZATION_RADIUS;
use crate::process::rk4_psi;

/// The cost map of the measure `rule` by the filter engine.
pub(crate) fn cost_map(
    settings: &CostMapSettings,
    input: &CostMapInput<'_>,
    rule: &dyn CostMeasure,
) -> Result<CostMapOutput, CostMapError> {
    let model = input.model;
    let grid = model.grid;
    settings
        .validate(&grid)
        .map_err(|e| CostMapError::Input(e.within("costmap").to_string()))?;
    let Some(form) = rule.about().filter_form else {
        return Err(CostMapError::Input(format!(
            "costmap.measure = \"{}\" needs the Gramian engine (costmap.engine = \"gramian\"); \
             the filter engine computes theta_trace_log_det, theta_posterior_trace, log_det and sensitivity",
            rule.about().name
        )));
    };
    let t = input.t;
    if !t.is_finite() {
        return Err(CostMapError::Input(format!("time t = {t} is not finite")));
    }
    let (na, areas) = area_rows(settings, &grid, input.sensor);
    let steps = settings.steps;
    let t0 = (t - settings.t_past).max(0.0).min(t);
    let past_samples = past_weights(input.samples, t0, t).len();

    let mut map = CostMap::new(steps, na.0, na.1);
    let mut second = CostMap::new(steps, na.0, na.1);
    if form == FilterForm::Sensitivity {
        let p = model.n_theta();
        let psi_future = psi_at_steps(settings, input)?;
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
        // ThetaTrace and Blend map tr Σ_θ first (Blend adds log det below); LogDet alone
        // maps log det (Sensitivity was mapped above).
        let log_det_first = form == FilterForm::LogDet;
        let (tr, ld) = horizon_filters(settings, input, t0)?;
        for (a, (tr, ld)) in tr.into_iter().zip(ld).enumerate() {
            let (m, nn) = (a % na.0 + 1, a / na.0 + 1);
            for k in 0..steps {
                let first = if log_det_first { ld[k] } else { tr[k] };
                map.set(k + 1, m, nn, first);
                second.set(k + 1, m, nn, ld[k]);
            }
        }
        if form == FilterForm::Blend {
            let blended = map.blend(&second, settings.blend_weight);
            let mut out = CostMapOutput::of(blended, t0, past_samples, None);
            out.parts = Some((map, second));
            return Ok(out);
        }
    }
    Ok(CostMapOutput::of(map, t0, past_samples, None))
}

/// `P₃(t₀)` as the caller gave it (any representation, or the dense matrix of the
/// Gramian engine), else `P₃(0) = p3_initial · I` in the representation `auto` picks.
fn start_covariance(input: &CostMapInput<'_>) -> Result<Box<dyn Covariance>, CostMapError> {
    let n = input.model.n_states();
    if let Some(c) = input.p3_start {
        return Ok(c.clone_box());
    }
    if let Some(p3) = input.p3 {
        assert!(
            p3.nrows() == n && p3.ncols() == n,
            "P₃ is {}×{}, the model has {n} states",
            p3.nrows(),
            p3.ncols()
        );
        return Ok(Box::new(DenseCovariance::from_matrix(p3.to_owned())));
    }
    let v = input.p3_initial;
    if !(v.is_finite() && v > 0.0) {
        return Err(CostMapError::Input(format!(
            "p3_initial must be positive and finite, got {v}"
        )));
    }
    Ok(covariance::build(
        CovarianceChoice::Auto,
        DEFAULT_LOCALIZATION_RADIUS,
        &input.model.grid,
        v,
    ))
}

/// Every area's `(tr Σ_θθ, −log det)` after each step `k = 1..N_H`, area index
/// `(n − 1) N_areas,x + (m − 1)`.
#[allow(clippy::type_complexity)]
fn horizon_filters(
    settings: &CostMapSettings,
    input: &CostMapInput<'_>,
    t0: f64,
) -> Result<(Vec<Vec<f64>>, Vec<Vec<f64>>), CostMapError> {
    let model = input.model;
    let grid = model.grid;
    let t = input.t;
    let prior = window_prior(
        model,
        start_covariance(input)?,
        input.samples,
        theta_prior_information(settings, input, model.n_theta()),
        t0,
        t,
    )?;
    let (_, areas) = area_rows(settings, &grid, input.sensor);
    let (sub, h_q) = quadrature(settings);
    let steps = settings.steps;
    let times: Vec<f64> = (0..=steps * sub).map(|j| t + j as f64 * h_q).collect();
    // Ψ_ol(τ) from Ψ_w(t), stepped with the patches (the same operators and steps).
    let mut psi_ol = prior.psi_w.clone();
    let mut psi_ws = [Mat::zeros(0, 0), Mat::zeros(0, 0), Mat::zeros(0, 0)];
    let mut ops = [model.operators(t), model.operators(t), model.operators(t)];
    let mut patches: Vec<AreaPatch> = areas
        .par_iter()
        .map(|rows| {
            AreaPatch::new(
                &grid,
                rows,
                settings.filter_radius,
                &ops[0],
                &*prior.p_z,
                prior.sigma_theta.as_ref(),
            )
        })
        .collect();
    let sub_steps = (h_q / rk4_step_max(&ops[0]) - 1e-9).ceil().max(1.0) as usize;
    let h = h_q / sub_steps as f64;
    // Node j's weight in step k's trapezoid: a node shared by two steps is observed
    // twice with half the weight, once on each side of the step's record.
    let mut at = 0usize;
    for k in 1..=steps {
        for jj in 0..=sub {
            let j = (k - 1) * sub + jj;
            while at < j {
                for i in 0..sub_steps {
                    let a = times[at] + i as f64 * h;
                    model.update(a, &mut ops[0]);
                    model.update(a + 0.5 * h, &mut ops[1]);
                    model.update(a + h, &mut ops[2]);
                    patches
                        .par_iter_mut()
                        .for_each_init(Scratch::default, |s, area| {
                            area.advance([&ops[0], &ops[1], &ops[2]], h, s)
                        });
                    rk4_psi([&ops[0], &ops[1], &ops[2]], &mut psi_ol, h, &mut psi_ws);
                }
                at += 1;
            }
            let w = if jj == 0 || jj == sub { 0.5 * h_q } else { h_q };
            let psi = psi_ol.as_ref();
            patches
                .par_iter_mut()
                .for_each_init(Scratch::default, |s, area| area.observe(psi, w, s));
        }
        patches.iter_mut().for_each(AreaPatch::record);
    }
    Ok(patches.into_iter().map(|a| (a.tr, a.ld)).unzip())
}
