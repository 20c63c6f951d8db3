//! The fleet planner: (42) solved exactly for any number of UAVs.
//!
//! Every constraint of §9 except separation concerns one UAV and lives in its layered
//! state graph ([`crate::planning::state_graph`]): moves, hover, no-fly, anti-winding
//! within the plan and across the replan, terminal continuation. Separation couples
//! the UAVs, and is exactly "at most one UAV in every `σ×σ` window at every step"
//! ([`windows`]). So (42) is `N` shortest-path problems tied by set-packing rows:
//!
//! ```text
//! J* = min Σ_i Σ_{k=1}^{N_H} U_k(a_ik)   s.t. path_i legal for UAV i,
//!      Σ_i [a_ik ∈ W] ≤ 1  for every window W and step k                     (42)
//! ```
//!
//! The planner
//! 1. prices the window rows by Lagrangian relaxation ([`dual`]): a lower bound
//!    `L(λ) ≤ J*` from `N` independent dynamic programmes per subgradient step, and
//!    plans from prioritised planning on the priced costs (an upper bound). While the
//!    gap is open, the plan is polished ([`heuristic`]: more orders, pair
//!    re-insertion) and the ascent continues from `λ*` towards the better plan;
//! 2. closes the remaining gap by branch and bound on conflicts with disjoint
//!    splitting ([`search`]), each node bounded by its relaxation on the true and on
//!    the priced costs.
//!
//! A plan is returned only if [`check_plan`] accepts it. The status is `Optimal` when
//! `UB − LB ≤ max(mip_rel_gap·UB, 1e-9)`, `Feasible { gap }` with the proven relative
//! gap `(UB − LB)/UB` when the time limit (`time_limit_s`) or the node budget stops
//! the search first, `Infeasible` when the search proves that no plan exists, and
//! `TimedOut` when the budget ran out before any plan was found.
mod dual;
mod heuristic;
mod paths;
mod problem;
mod search;
mod windows;

use std::time::{Duration, Instant};

use self::dual::{ascend, ascend_from, keep_best, Dual};
use self::paths::{Path, PathDp};
use self::problem::{Fleet, Mask};
use self::search::{branch_and_bound, Budget};
use super::check::check_plan;
use super::grid::plan_cost;
use super::outcome::{PlanOutcome, PlanSource, PlanStatus, SearchStats};
use super::request::PlanRequest;
use super::settings::{Backend, PlannerSettings};
use super::Planner;
use crate::costmap::Area;

/// Subgradient steps of each continued ascent at the root, at most. 60 plain steps
/// bring the bound within 0–1.6 % of the optimum on recorded three-UAV maps (issue
/// #14); with eight UAVs on 9×9 the bound still rose by 0.5 % between 60 and 400
/// steps. An ascent stops as soon as the bound meets the incumbent; the search closes
/// the rest.
const ROOT_ITERATIONS: usize = 150;

/// Subgradient steps before the first polish: enough for priced costs that steer
/// the heuristics, so that the rest of the ascent aims at a good plan.
const ROOT_FIRST_ITERATIONS: usize = 40;

/// Rounds of (polish the plan, continue the ascent) at the root while the gap is open
/// ([`heuristic`]).
const ROOT_ROUNDS: usize = 3;

/// Open-node budget of one search (memory guard; the time limit usually binds first).
const MAX_NODES: usize = 2_000_000;

/// The exact fleet planner (`backend = "fleet"`).
#[derive(Clone, Debug)]
pub struct FleetPlanner {
    settings: PlannerSettings,
}

impl FleetPlanner {
    pub fn new(settings: PlannerSettings) -> Self {
        Self { settings }
    }

    fn tol(&self) -> impl Fn(f64) -> f64 {
        let rel = self.settings.mip_rel_gap;
        move |ub: f64| (rel * ub.abs()).max(1e-9)
    }

    /// The request's hint as paths, when it is a legal plan.
    fn hint_paths(&self, req: &PlanRequest, fleet: &Fleet) -> Option<Vec<Path>> {
        let h = req.hint.as_ref()?;
        check_plan(req, &self.settings, h).ok()?;
        let paths = h
            .iter()
            .map(|p| {
                let areas: Vec<u32> = p
                    .iter()
                    .map(|&(m, nn)| ((nn - 1) * fleet.nx + (m - 1)) as u32)
                    .collect();
                Path {
                    cost: fleet.path_cost(&areas),
                    areas,
                }
            })
            .collect();
        Some(paths)
    }

    fn solve(&self, req: &PlanRequest, t0: Instant) -> PlanOutcome {
        let cost = req.cost.normalized();
        let fleet = Fleet::new(req, &self.settings, &cost);
        let n = fleet.uavs();
        let done = |status, plans: Vec<Vec<Area>>, lb: Option<f64>, stats| {
            let objective = (!plans.is_empty()).then(|| plan_cost(&cost, &plans));
            let gap = match (objective, lb) {
                (Some(j), Some(lb)) => Some(((j - lb) / j.abs().max(1e-12)).max(0.0)),
                _ => None,
            };
            PlanOutcome {
                status,
                backend: Backend::Fleet,
                objective,
                raw_objective: (!plans.is_empty()).then(|| plan_cost(&req.cost, &plans)),
                mip_gap: gap,
                lower_bound: lb,
                search: Some(stats),
                solve_time: t0.elapsed(),
                source: if plans.is_empty() {
                    PlanSource::None
                } else {
                    PlanSource::Solver
                },
                plans,
            }
        };
        let mut stats = SearchStats::default();
        if fleet.graphs.iter().any(|g| !g.feasible()) {
            return done(PlanStatus::Infeasible, Vec::new(), None, stats);
        }
        let mut masks: Vec<Mask> = (0..n)
            .map(|_| Mask::new(fleet.horizon, fleet.n_areas))
            .collect();
        let mut dps: Vec<PathDp> = fleet.graphs.iter().map(PathDp::new).collect();
        let to_areas = |p: &[Path]| -> Vec<Vec<Area>> {
            p.iter()
                .map(|x| {
                    x.areas
                        .iter()
                        .map(|&a| Fleet::area_of(fleet.nx, a))
                        .collect()
                })
                .collect()
        };
        // Incumbents: the hint when it is a legal plan, prioritised planning.
        let mut best = self.hint_paths(req, &fleet);
        let order: Vec<usize> = (0..n).collect();
        keep_best(
            &mut best,
            fleet.prioritised(&order, &fleet.cost, &mut masks, &mut dps),
        );
        let tol = self.tol();
        let deadline = t0 + Duration::from_secs_f64(self.settings.time_limit_s);
        let (dual, iterations) = root(&fleet, &mut masks, &mut dps, &mut best, deadline, &tol);
        stats.root_bound = Some(dual.bound);
        stats.iterations = iterations;
        let ub = best
            .as_deref()
            .map(|b| b.iter().map(|p| p.cost).sum::<f64>());
        stats.root_upper = ub;
        let (best, lb) = match ub {
            Some(ub) if ub - dual.bound <= tol(ub) => (best, dual.bound),
            _ => {
                let solve = |c: &[f64], dps: &mut [PathDp]| -> Option<Vec<Path>> {
                    (0..n)
                        .map(|i| dps[i].solve(&fleet.graphs[i], fleet.n_areas, c, |_, _| true))
                        .collect()
                };
                let (Some(plain), Some(priced)) =
                    (solve(&fleet.cost, &mut dps), solve(&dual.priced, &mut dps))
                else {
                    return done(PlanStatus::Infeasible, Vec::new(), None, stats);
                };
                let budget = Budget {
                    deadline,
                    max_nodes: MAX_NODES,
                };
                let end = branch_and_bound(&fleet, &dual, plain, priced, best, &budget, &tol);
                stats.nodes = end.nodes;
                (end.best, end.lower_bound.max(dual.bound))
            }
        };
        let Some(best) = best else {
            let status = if lb == f64::INFINITY {
                PlanStatus::Infeasible
            } else {
                PlanStatus::TimedOut
            };
            return done(status, Vec::new(), (lb.is_finite()).then_some(lb), stats);
        };
        let plans = to_areas(&best);
        if let Err(v) = check_plan(req, &self.settings, &plans) {
            return done(
                PlanStatus::Failed(format!("fleet planner: plan breaks a constraint: {v}")),
                Vec::new(),
                None,
                stats,
            );
        }
        let ub = plan_cost(&cost, &plans); // the objective `done` reports
        let lb = lb.min(ub);
        let status = if ub - lb <= tol(ub) {
            PlanStatus::Optimal
        } else {
            PlanStatus::Feasible {
                gap: (ub - lb) / ub.abs().max(1e-12),
            }
        };
        done(status, plans, Some(lb), stats)
    }
}

/// The root of the search: the dual ascent, then rounds of (polish the plan on the
/// priced costs; with the better plan as the Polyak target, continue the ascent from
/// `λ*` for a sharper bound). The first continuation completes the `ROOT_ITERATIONS`
/// steps the search's bounds want; later ones run only while polishing still improves
/// the plan. Returns the best dual and the ascent's iterations.
fn root(
    fleet: &Fleet,
    masks: &mut [Mask],
    dps: &mut [PathDp],
    best: &mut Option<Vec<Path>>,
    deadline: Instant,
    tol: &dyn Fn(f64) -> f64,
) -> (Dual, usize) {
    let mut dual = ascend(
        fleet,
        masks,
        dps,
        best,
        ROOT_FIRST_ITERATIONS,
        deadline,
        tol,
    );
    let mut iterations = dual.iterations;
    let gap_open = |best: &Option<Vec<Path>>, lb: f64| {
        best.as_deref()
            .map(|b| b.iter().map(|p| p.cost).sum::<f64>())
            .is_none_or(|ub| ub - lb > tol(ub))
    };
    let total_of = |b: &Option<Vec<Path>>| {
        b.as_deref()
            .map_or(f64::INFINITY, |b| b.iter().map(|p| p.cost).sum::<f64>())
    };
    for round in 0..ROOT_ROUNDS {
        if !gap_open(best, dual.bound) {
            break;
        }
        let before = total_of(best);
        let lb = dual.bound;
        let closed = |ub: f64| ub - lb <= tol(ub);
        heuristic::polish(fleet, &dual.priced, masks, dps, best, deadline, &closed);
        let improved = total_of(best) < before - tol(before);
        if !gap_open(best, dual.bound) || Instant::now() >= deadline || (round > 0 && !improved) {
            break;
        }
        let steps = if round == 0 {
            ROOT_ITERATIONS - ROOT_FIRST_ITERATIONS
        } else {
            ROOT_ITERATIONS
        };
        let more = ascend_from(
            fleet,
            masks,
            dps,
            best,
            (dual.lambda.clone(), dual.mu),
            steps,
            deadline,
            tol,
        );
        iterations += more.iterations;
        if more.bound > dual.bound {
            dual = more;
        }
    }
    (dual, iterations)
}

impl Planner for FleetPlanner {
    fn plan(&mut self, req: &PlanRequest) -> PlanOutcome {
        let t0 = Instant::now();
        let invalid = self
            .settings
            .validate()
            .map_err(|e| e.within("planner").to_string())
            .and_then(|()| req.validate_for(&self.settings).map_err(|e| e.to_string()));
        if let Err(e) = invalid {
            return PlanOutcome::without_plan(PlanStatus::Invalid(e), Backend::Fleet, t0.elapsed());
        }
        self.solve(req, t0)
    }
}
