//! The Lagrangian bound: the window rows of [`super::windows`] priced by `λ ≥ 0`.
//!
//! With `π_k(a) = Σ_{W ∋ a} λ_kW` and `V_i(c)` UAV `i`'s cheapest path on step costs
//! `c` (under the node's masks),
//!
//! ```text
//! L(λ) = Σ_i V_i(U + π) − Σ_{k,W} λ_kW  ≤  J*      for every λ ≥ 0,
//! ```
//!
//! because a feasible plan puts at most one UAV in each window, so its penalties sum to
//! at most `Σ λ`. `L` is maximised by projected subgradient ascent,
//! `λ ← max(0, λ + t g)` with `g_kW = (UAVs in W at k) − 1`, Polyak steps
//! `t = μ (UB − L) / ‖g‖²`, and `μ` halved after [`STALL`] steps without progress.
//! Along the way the relaxed paths are repaired into plans by prioritised planning on
//! the penalised costs, which gives the upper bound `UB`.
use std::time::Instant;

use super::paths::{Path, PathDp};
use super::problem::{Fleet, Mask};

/// Steps without a better bound before the step factor `μ` is halved.
const STALL: usize = 8;

/// What the search needs of the best multipliers `λ*` found: the priced costs, `Σ λ*`
/// and the bound `L(λ*)`.
pub(crate) struct Dual {
    /// The priced costs `U + π(λ*)`, laid out like [`Fleet::cost`].
    pub priced: Vec<f64>,
    /// `Σ λ*`.
    pub lambda_sum: f64,
    pub bound: f64,
    pub iterations: usize,
    /// `λ*` (`λ[k·W + w]`) and the step factor `μ` reached: where a further ascent
    /// starts ([`ascend_from`]).
    pub lambda: Vec<f64>,
    pub mu: f64,
}

/// `U + π(λ)` into `c`, on the layout of [`Fleet::cost`]; `λ[k·W + w]` for steps
/// `k = 1..=N_H` (row 0 unused).
fn price_into(fleet: &Fleet, lambda: &[f64], c: &mut [f64]) {
    c.copy_from_slice(&fleet.cost);
    let Some(w) = &fleet.windows else { return };
    for k in 1..=fleet.horizon {
        let row = &lambda[k * w.count..(k + 1) * w.count];
        for a in 0..fleet.n_areas {
            let p: f64 = w.of(a as u32).iter().map(|&x| row[x as usize]).sum();
            c[k * fleet.n_areas + a] += p;
        }
    }
}

/// Keep `best` as the cheaper of itself and `cand`.
pub(crate) fn keep_best(best: &mut Option<Vec<Path>>, cand: Option<Vec<Path>>) {
    let total = |p: &Vec<Path>| p.iter().map(|x| x.cost).sum::<f64>();
    if let Some(c) = cand {
        if best.as_ref().map_or(true, |b| total(&c) < total(b)) {
            *best = Some(c);
        }
    }
}

/// Subgradient ascent from `λ = 0` for at most `max_iter` steps, stopping early when
/// `UB − L ≤ tol` or at the deadline (after at least one step). `incumbent` is improved
/// in place by every repair.
pub(crate) fn ascend(
    fleet: &Fleet,
    masks: &mut [Mask],
    dps: &mut [PathDp],
    incumbent: &mut Option<Vec<Path>>,
    max_iter: usize,
    deadline: Instant,
    tol: impl Fn(f64) -> f64,
) -> Dual {
    let n_w = fleet.windows.as_ref().map_or(0, |w| w.count);
    let start = (vec![0.0; (fleet.horizon + 1) * n_w], 2.0);
    ascend_from(fleet, masks, dps, incumbent, start, max_iter, deadline, tol)
}

/// [`ascend`] from multipliers `λ₀` and step factor `μ₀` (a previous ascent's
/// `λ*` and `μ`, continued once a better incumbent sharpens the Polyak target).
#[allow(clippy::too_many_arguments)]
pub(crate) fn ascend_from(
    fleet: &Fleet,
    masks: &mut [Mask],
    dps: &mut [PathDp],
    incumbent: &mut Option<Vec<Path>>,
    (lambda0, mu0): (Vec<f64>, f64),
    max_iter: usize,
    deadline: Instant,
    tol: impl Fn(f64) -> f64,
) -> Dual {
    let n = fleet.uavs();
    let mut lambda = lambda0;
    let order: Vec<usize> = (0..n).collect();
    let reverse: Vec<usize> = (0..n).rev().collect();
    let mut priced = fleet.cost.clone();
    let mut best = Dual {
        priced: fleet.cost.clone(),
        lambda_sum: 0.0,
        bound: f64::NEG_INFINITY,
        iterations: 0,
        lambda: lambda.clone(),
        mu: mu0,
    };
    let mut mu = mu0;
    let mut stall = 0;
    let mut usage = vec![0u32; lambda.len()];
    for it in 0..max_iter.max(1) {
        price_into(fleet, &lambda, &mut priced);
        let lambda_sum: f64 = lambda.iter().sum();
        let mut paths = Vec::with_capacity(n);
        for i in 0..n {
            let m = &masks[i];
            match dps[i].solve(&fleet.graphs[i], fleet.n_areas, &priced, |k, a| {
                m.allowed(k, a)
            }) {
                Some(p) => paths.push(p),
                None => {
                    best.bound = f64::INFINITY;
                    best.iterations = it + 1;
                    return best;
                }
            }
        }
        let l = paths.iter().map(|p| p.cost).sum::<f64>() - lambda_sum;
        if l > best.bound + 1e-12 {
            best.bound = l;
            best.priced.copy_from_slice(&priced);
            best.lambda_sum = lambda_sum;
            best.lambda.copy_from_slice(&lambda);
            stall = 0;
        } else {
            stall += 1;
            if stall >= STALL {
                mu *= 0.5;
                stall = 0;
            }
        }
        best.iterations = it + 1;
        best.mu = mu;
        // The relaxed paths are a plan when no window is shared.
        let refs: Vec<&[u32]> = paths.iter().map(|p| p.areas.as_slice()).collect();
        if fleet.first_conflict(&refs).is_none() {
            let plan = paths
                .iter()
                .map(|p| Path {
                    cost: fleet.path_cost(&p.areas),
                    areas: p.areas.clone(),
                })
                .collect();
            keep_best(incumbent, Some(plan));
        }
        if it % 3 == 0 {
            keep_best(incumbent, fleet.prioritised(&order, &priced, masks, dps));
            keep_best(incumbent, fleet.prioritised(&reverse, &priced, masks, dps));
        }
        let ub = incumbent
            .as_ref()
            .map(|p| p.iter().map(|x| x.cost).sum::<f64>());
        if let Some(ub) = ub {
            if ub - best.bound <= tol(ub) {
                break;
            }
        }
        if Instant::now() >= deadline {
            break;
        }
        let Some(w) = &fleet.windows else { break };
        usage.fill(0);
        for p in &paths {
            for (j, &a) in p.areas.iter().enumerate() {
                for &x in w.of(a) {
                    usage[(j + 1) * w.count + x as usize] += 1;
                }
            }
        }
        let mut norm2 = 0.0;
        for (u, l) in usage.iter().zip(&lambda).skip(w.count) {
            let g = *u as f64 - 1.0;
            if g > 0.0 || *l > 0.0 {
                norm2 += g * g;
            }
        }
        if norm2 == 0.0 {
            break; // no window is shared and no price is left to lower
        }
        // Without a plan yet, aim a few per cent above the bound.
        let target = ub.unwrap_or(l + 0.05 * l.abs().max(1.0));
        let t = mu * (target - l).max(1e-9) / norm2;
        for (x, u) in lambda.iter_mut().zip(&usage).skip(w.count) {
            *x = (*x + t * (*u as f64 - 1.0)).max(0.0);
        }
    }
    best
}
