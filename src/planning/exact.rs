//! Exact planner for (42): dynamic programming over the time-expanded grid.
//!
//! A UAV's state at step `k` is `(a_{k−1}, a_k)`, its last two areas (just `a_k` when
//! anti-winding is off), so that a move `a_k → a_{k+1}` can be checked against
//! `L∞(a_{k−1}, a_{k+1}) ≥ d`; step 0 is `(p_i, s_i)` with the step −1 area `p_i`.
//! The joint state is the tuple of the `N` UAV states. With `V_{N_H} = 0` on
//! collision-free joint states,
//!
//! ```text
//! V_k(x) = min_{x' ∈ succ(x)} Σ_i U_{k+1, a(x'_i)} + V_{k+1}(x'),   V_k(x) = ∞ if x collides (k ≥ 1)
//! ```
//!
//! and `J* = V_0(x_0)`. The minimum over joint successors is taken one UAV at a time
//! (`W_t` has UAVs `< t` already at step `k+1`), so a step costs `N · |X_k| · 8`
//! operations instead of `|X_k| · 8^N`. With terminal continuation on, states at
//! `N_H` without a legal next move are dropped. Per-UAV states are pruned to those on some
//! complete legal path. The planner refuses (status `Invalid`) when the joint state
//! space exceeds [`ExactPlanner::MAX_STATES`]: in practice `N ≤ 2` on a 9×9 grid, or
//! `N = 3` on grids up to about 5×5.
use std::time::Instant;

use super::grid::{linf, plan_cost, Grid};
use super::outcome::{PlanOutcome, PlanSource, PlanStatus};
use super::request::PlanRequest;
use super::settings::{Backend, PlannerSettings};
use super::state_graph::{uav_graph, UavGraph};
use super::Planner;
use crate::costmap::{Area, CostMap};

/// The exact dynamic-programming planner (the oracle for the MILP in tests).
#[derive(Clone, Debug)]
pub struct ExactPlanner {
    settings: PlannerSettings,
}

/// Mixed-radix strides (component 0 slowest).
fn strides(dims: &[usize]) -> Vec<usize> {
    let mut s = vec![1; dims.len()];
    for t in (0..dims.len().saturating_sub(1)).rev() {
        s[t] = s[t + 1] * dims[t + 1];
    }
    s
}

impl ExactPlanner {
    /// Largest total number of joint states (summed over steps) the planner accepts.
    pub const MAX_STATES: usize = 12_000_000;

    pub fn new(settings: PlannerSettings) -> Self {
        Self { settings }
    }

    /// Solve; `Err` is a refusal or an infeasible request (as a status).
    fn solve(&self, req: &PlanRequest, cost: &CostMap) -> Result<Vec<Vec<Area>>, PlanStatus> {
        let horizon = req.horizon();
        let grid = Grid::new(req.cost.nx, req.cost.ny, &self.settings);
        let winding = self.settings.winding();
        let graphs: Vec<UavGraph> = (0..req.uavs())
            .map(|i| {
                uav_graph(
                    &grid,
                    req.starts[i],
                    req.previous_of(i),
                    horizon,
                    winding,
                    self.settings.terminal_continuation,
                )
            })
            .collect();
        if graphs.iter().any(|g| g.states[0].is_empty()) {
            return Err(PlanStatus::Infeasible);
        }
        let dims: Vec<Vec<usize>> = (0..=horizon)
            .map(|k| graphs.iter().map(|g| g.states[k].len()).collect())
            .collect();
        let mut total: usize = 0;
        for d in &dims {
            let p = d.iter().try_fold(1usize, |acc, &x| acc.checked_mul(x));
            total = p.and_then(|p| total.checked_add(p)).unwrap_or(usize::MAX);
        }
        if total > Self::MAX_STATES {
            return Err(PlanStatus::Invalid(format!(
                "exact planner: {} UAVs need {total} joint states over {horizon} steps, above the limit of {}; use a MILP backend",
                req.uavs(),
                Self::MAX_STATES
            )));
        }
        let sep = self.settings.separation;
        let n_uav = graphs.len();
        // Joint state `x` at step k collides?
        let collides = |k: usize, x: usize| -> bool {
            if sep == 0 || n_uav < 2 || k == 0 {
                return false;
            }
            let st = strides(&dims[k]);
            let areas: Vec<Area> = (0..n_uav)
                .map(|i| graphs[i].states[k][(x / st[i]) % dims[k][i]].1)
                .collect();
            (0..n_uav).any(|a| (a + 1..n_uav).any(|b| linf(areas[a], areas[b]) < sep))
        };
        let size = |d: &[usize]| d.iter().product::<usize>();
        let mut values: Vec<Vec<f64>> = vec![Vec::new(); horizon + 1];
        values[horizon] = (0..size(&dims[horizon]))
            .map(|x| {
                if collides(horizon, x) {
                    f64::INFINITY
                } else {
                    0.0
                }
            })
            .collect();
        for k in (0..horizon).rev() {
            // W_N = V_{k+1}; W_t from W_{t+1} by moving UAV t.
            let mut w = values[k + 1].clone();
            for t in (0..n_uav).rev() {
                let outer: usize = dims[k + 1][..t].iter().product();
                let inner: usize = dims[k][t + 1..].iter().product();
                let (d_now, d_next) = (dims[k][t], dims[k + 1][t]);
                let mut w_t = vec![f64::INFINITY; outer * d_now * inner];
                for hi in 0..outer {
                    for s in 0..d_now {
                        let dst = (hi * d_now + s) * inner;
                        for &s2 in &graphs[t].succ[k][s] {
                            let (m, n) = graphs[t].states[k + 1][s2].1;
                            let u = cost.get(k + 1, m, n);
                            let src = (hi * d_next + s2) * inner;
                            for (o, &v) in
                                w_t[dst..dst + inner].iter_mut().zip(&w[src..src + inner])
                            {
                                *o = o.min(u + v);
                            }
                        }
                    }
                }
                w = w_t;
            }
            for (x, v) in w.iter_mut().enumerate() {
                if collides(k, x) {
                    *v = f64::INFINITY;
                }
            }
            values[k] = w;
        }
        if !values[0][0].is_finite() {
            return Err(PlanStatus::Infeasible);
        }
        // Forward reconstruction: at each step the best joint successor.
        let mut current = vec![0usize; n_uav];
        let mut plans = vec![Vec::with_capacity(horizon); n_uav];
        for k in 0..horizon {
            let st = strides(&dims[k + 1]);
            let lists: Vec<&Vec<usize>> =
                (0..n_uav).map(|i| &graphs[i].succ[k][current[i]]).collect();
            let mut pick = vec![0usize; n_uav];
            let mut best: Option<(f64, Vec<usize>)> = None;
            'odometer: loop {
                let next: Vec<usize> = (0..n_uav).map(|i| lists[i][pick[i]]).collect();
                let x: usize = next.iter().zip(&st).map(|(s, m)| s * m).sum();
                let step: f64 = (0..n_uav)
                    .map(|i| {
                        let (m, n) = graphs[i].states[k + 1][next[i]].1;
                        cost.get(k + 1, m, n)
                    })
                    .sum();
                let v = step + values[k + 1][x];
                if v.is_finite() && best.as_ref().map_or(true, |b| v < b.0) {
                    best = Some((v, next));
                }
                for i in (0..n_uav).rev() {
                    pick[i] += 1;
                    if pick[i] < lists[i].len() {
                        continue 'odometer;
                    }
                    pick[i] = 0;
                }
                break;
            }
            let Some((_, next)) = best else {
                return Err(PlanStatus::Failed(
                    "exact planner: reconstruction lost the optimal path".into(),
                ));
            };
            for i in 0..n_uav {
                plans[i].push(graphs[i].states[k + 1][next[i]].1);
            }
            current = next;
        }
        Ok(plans)
    }
}

impl Planner for ExactPlanner {
    fn plan(&mut self, req: &PlanRequest) -> PlanOutcome {
        let t0 = Instant::now();
        if let Err(e) = self.settings.validate() {
            return PlanOutcome::without_plan(
                PlanStatus::Invalid(e.within("planner").to_string()),
                Backend::Exact,
                t0.elapsed(),
            );
        }
        if let Err(e) = req.validate_for(&self.settings) {
            return PlanOutcome::without_plan(
                PlanStatus::Invalid(e.to_string()),
                Backend::Exact,
                t0.elapsed(),
            );
        }
        let cost = req.cost.normalized();
        match self.solve(req, &cost) {
            Ok(plans) => PlanOutcome {
                status: PlanStatus::Optimal,
                backend: Backend::Exact,
                objective: Some(plan_cost(&cost, &plans)),
                raw_objective: Some(plan_cost(&req.cost, &plans)),
                mip_gap: Some(0.0),
                lower_bound: None,
                search: None,
                solve_time: t0.elapsed(),
                plans,
                source: PlanSource::Solver,
            },
            Err(status) => PlanOutcome::without_plan(status, Backend::Exact, t0.elapsed()),
        }
    }
}
