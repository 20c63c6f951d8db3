//! Primal heuristics: better plans (upper bounds) than the repairs inside the ascent.
//!
//! With many UAVs the root's Lagrangian bound is within about 1 % of the optimum
//! while the ascent's prioritised repairs (two orders) leave plans 1–5 % above it, and
//! branch and bound on conflicts seldom finds a better one. Two cheap moves close most
//! of that:
//!
//! 1. **Orders.** Prioritised planning (each UAV's cheapest path around those already
//!    planned) on the priced costs `U + π(λ*)` and on `U`, in [`ORDERS`] seeded random
//!    orders besides the fixed ones: the priced costs steer the early UAVs off the
//!    congested windows, the order decides who yields.
//! 2. **Re-insertion.** Take two UAVs out of the incumbent and plan them again, one
//!    order and then the other, around the rest (on `U`, then on the priced costs);
//!    keep the move when the plan gets cheaper, until a whole round over the pairs
//!    finds nothing (at most [`ROUNDS`] rounds).
//!
//! Every candidate is a legal plan by construction (each path from its UAV's state
//! graph under the node's masks, every other UAV's window avoided at every step); the
//! search and the final [`crate::planning::check_plan`] see only plans. The same
//! inputs give the same plans (fixed seed, fixed pair order).
use std::time::Instant;

use rand::seq::SliceRandom;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::dual::keep_best;
use super::paths::{Path, PathDp};
use super::problem::{Fleet, Mask};

/// Random orders tried by [`polish`].
const ORDERS: usize = 24;
/// Rounds of pair re-insertion, at most.
const ROUNDS: usize = 4;

fn total(p: &[Path]) -> f64 {
    p.iter().map(|x| x.cost).sum()
}

/// Plan the UAVs of `order` one after the other, each around the paths in `plan`
/// of every UAV not in `order` and those planned before it; the others keep theirs.
fn reinsert(
    fleet: &Fleet,
    plan: &[Path],
    order: &[usize],
    cost: &[f64],
    masks: &[Mask],
    dps: &mut [PathDp],
) -> Option<Vec<Path>> {
    let mut out: Vec<Path> = plan.to_vec();
    let mut fixed: Vec<usize> = (0..fleet.uavs()).filter(|u| !order.contains(u)).collect();
    for &i in order {
        let mask = &masks[i];
        let blocked = |k: usize, a: u32| {
            fixed
                .iter()
                .any(|&u| fleet.near(out[u].areas[k - 1]).binary_search(&a).is_ok())
        };
        let p = dps[i].solve(&fleet.graphs[i], fleet.n_areas, cost, |k, a| {
            mask.allowed(k, a) && !blocked(k, a)
        })?;
        out[i] = Path {
            cost: fleet.path_cost(&p.areas),
            areas: p.areas,
        };
        fixed.push(i);
    }
    Some(out)
}

/// Improve `incumbent` by orders and pair re-insertion until `deadline`, or until
/// `closed(UB)` says the plan is good enough (the gap to the bound is within the
/// tolerance), checked after the orders and after each round.
pub(crate) fn polish(
    fleet: &Fleet,
    priced: &[f64],
    masks: &mut [Mask],
    dps: &mut [PathDp],
    incumbent: &mut Option<Vec<Path>>,
    deadline: Instant,
    closed: &dyn Fn(f64) -> bool,
) {
    let n = fleet.uavs();
    if n < 2 {
        return;
    }
    let is_closed = |p: &Option<Vec<Path>>| p.as_ref().is_some_and(|p| closed(total(p)));
    let mut rng = ChaCha8Rng::seed_from_u64(0x5EED);
    let mut order: Vec<usize> = (0..n).collect();
    for _ in 0..ORDERS {
        if Instant::now() >= deadline {
            return;
        }
        order.shuffle(&mut rng);
        keep_best(incumbent, fleet.prioritised(&order, priced, masks, dps));
        keep_best(
            incumbent,
            fleet.prioritised(&order, &fleet.cost, masks, dps),
        );
    }
    for _ in 0..ROUNDS {
        if is_closed(incumbent) {
            return;
        }
        let Some(start) = incumbent.as_ref().map(|p| total(p)) else {
            return;
        };
        for i in 0..n {
            for j in (i + 1)..n {
                if Instant::now() >= deadline {
                    return;
                }
                for (order, cost) in [
                    ([i, j], &fleet.cost[..]),
                    ([j, i], &fleet.cost[..]),
                    ([i, j], priced),
                    ([j, i], priced),
                ] {
                    let plan = incumbent.as_ref().expect("checked above");
                    let cand = reinsert(fleet, plan, &order, cost, masks, dps);
                    keep_best(incumbent, cand);
                }
            }
        }
        if incumbent
            .as_ref()
            .map_or(true, |p| total(p) >= start - 1e-12)
        {
            return;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::costmap::CostMap;
    use crate::planning::{check_plan, FleetPlanner, PlanRequest, Planner, PlannerSettings};
    use rand::Rng;

    /// On seeded random maps (4 UAVs on 6×6, N_H = 4, σ = 2, i.e. congested): `polish`
    /// never makes the plan dearer, every plan it returns passes the checker and costs
    /// what its paths say, and none is cheaper than the exact optimum (the planner at
    /// gap 0, an independent search). The polished plans are better than the
    /// prioritised start on some maps, or the test says nothing.
    #[test]
    fn polish_keeps_plans_legal_and_never_worse() {
        let settings = PlannerSettings::default();
        let (mut improved, mut used) = (0, 0);
        for seed in 0..20u64 {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let mut cost = CostMap::new(4, 6, 6);
            for k in 1..=4 {
                for n in 1..=6 {
                    for m in 1..=6 {
                        cost.set(k, m, n, rng.random::<f64>());
                    }
                }
            }
            let req = PlanRequest::new(cost, vec![(1, 1), (6, 6), (6, 1), (1, 6)]);
            let fleet = Fleet::new(&req, &settings, &req.cost);
            let mut masks: Vec<Mask> = (0..4).map(|_| Mask::new(4, 36)).collect();
            let mut dps: Vec<PathDp> = fleet.graphs.iter().map(PathDp::new).collect();
            let order = [0, 1, 2, 3];
            let mut best = fleet.prioritised(&order, &fleet.cost, &mut masks, &mut dps);
            // Prioritised planning can box a late UAV in; polish starts from a plan.
            let Some(start) = best.as_ref().map(|p| total(p)) else {
                continue;
            };
            used += 1;
            let deadline = Instant::now() + std::time::Duration::from_secs(5);
            polish(
                &fleet,
                &fleet.cost,
                &mut masks,
                &mut dps,
                &mut best,
                deadline,
                &|_| false,
            );
            let paths = best.expect("still a plan");
            let j = total(&paths);
            assert!(j <= start + 1e-12, "seed {seed}: {j} > {start}");
            improved += usize::from(j < start - 1e-12);
            for p in &paths {
                assert!((p.cost - fleet.path_cost(&p.areas)).abs() < 1e-12);
            }
            let plans: Vec<Vec<_>> = paths
                .iter()
                .map(|p| p.areas.iter().map(|&a| Fleet::area_of(6, a)).collect())
                .collect();
            check_plan(&req, &settings, &plans).unwrap_or_else(|v| panic!("seed {seed}: {v}"));
            let exact = FleetPlanner::new(PlannerSettings {
                mip_rel_gap: 0.0,
                time_limit_s: 60.0,
                ..settings.clone()
            })
            .plan(&req);
            // `raw_objective`: on the map as given, like `j` (`objective` is normalised).
            let j_star = exact.raw_objective.expect("an optimum");
            // Both sums run over the same 16 terms in [0, 1]: equal up to round-off.
            assert!(
                j >= j_star - 1e-9,
                "seed {seed}: polished {j} below J* = {j_star}"
            );
        }
        assert!(used >= 10, "only {used} maps had a prioritised plan");
        assert!(improved > 0, "polish never improved a prioritised plan");
    }
}
