//! Branch and bound over conflicts (conflict-based search with disjoint splitting),
//! pruned by the Lagrangian bound.
//!
//! A node is a set of [`Decision`]s. Its relaxation drops separation: every UAV takes
//! its cheapest path under its decisions, on the true costs (`J_node = Σ_i V_i(U)`)
//! and on the priced costs of the root's best multipliers
//! (`L_node = Σ_i V_i(U + π) − Σ λ`, valid for any fixed `λ ≥ 0`). Its bound is
//! `max(J_node, L_node)`. When the true-cost paths keep separation they are the node's
//! optimum. Otherwise the earliest conflict, UAV `i` at area `a` and UAV `j` closer than
//! `σ` at step `k`, splits the node in two disjoint children:
//!
//! ```text
//! child 1:  i at a at step k, and every other UAV off the areas closer than σ to a
//! child 2:  i not at a at step k
//! ```
//!
//! Every plan of the parent lies in exactly one child, so the search is exact. Nodes
//! are expanded best bound first, so the bound of the node at the front of the queue
//! is a proven lower bound on `J*`; the search ends when it reaches the incumbent
//! (within the tolerance), or reports the gap when the budget runs out.
use std::cmp::Ordering;
use std::collections::BinaryHeap;
use std::time::Instant;

use super::dual::{keep_best, Dual};
use super::paths::{Path, PathDp};
use super::problem::{Decision, Fleet, Mask};

/// How a search ended.
pub(crate) struct SearchEnd {
    pub best: Option<Vec<Path>>,
    /// Proven lower bound on `J*` (∞ when the search proved there is no plan).
    pub lower_bound: f64,
    pub nodes: usize,
}

/// Budget of one search.
pub(crate) struct Budget {
    pub deadline: Instant,
    pub max_nodes: usize,
}

struct Node {
    parent: Option<u32>,
    decisions: Vec<Decision>,
    /// Per UAV, the cheapest paths on the true and on the priced costs (emptied once
    /// the node is expanded).
    plain: Vec<Path>,
    priced: Vec<Path>,
}

#[derive(PartialEq)]
struct Open {
    bound: f64,
    depth: u32,
    id: u32,
}

impl Eq for Open {}

impl Ord for Open {
    /// Max-heap order: smaller bound first, then deeper first, then older first.
    fn cmp(&self, o: &Self) -> Ordering {
        o.bound
            .total_cmp(&self.bound)
            .then(self.depth.cmp(&o.depth))
            .then(o.id.cmp(&self.id))
    }
}

impl PartialOrd for Open {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}

struct Search<'a> {
    fleet: &'a Fleet,
    dual: &'a Dual,
    nodes: Vec<Node>,
    masks: Vec<Mask>,
    dps: Vec<PathDp>,
}

fn total(paths: &[Path]) -> f64 {
    paths.iter().map(|p| p.cost).sum()
}

impl Search<'_> {
    /// Rebuild UAV `u`'s mask from `extra` and the decisions on the chain from `node`.
    fn build_mask(&mut self, u: usize, node: Option<u32>, extra: &[Decision]) {
        let mask = &mut self.masks[u];
        mask.clear();
        extra
            .iter()
            .filter(|d| d.uav() == u)
            .for_each(|d| mask.apply(d));
        let mut at = node;
        while let Some(id) = at {
            let n = &self.nodes[id as usize];
            n.decisions
                .iter()
                .filter(|d| d.uav() == u)
                .for_each(|d| mask.apply(d));
            at = n.parent;
        }
    }

    /// The child of `parent` with `decisions` added: its paths, or `None` if some UAV
    /// has no path left.
    fn child(&mut self, parent: u32, decisions: Vec<Decision>) -> Option<Node> {
        let (mut plain, mut priced) = {
            let p = &self.nodes[parent as usize];
            (p.plain.clone(), p.priced.clone())
        };
        let mut touched: Vec<usize> = decisions.iter().map(Decision::uav).collect();
        touched.sort_unstable();
        touched.dedup();
        for u in touched {
            let mine = || decisions.iter().filter(move |d| d.uav() == u);
            let plain_ok = mine().all(|d| d.admits(&plain[u].areas));
            let priced_ok = mine().all(|d| d.admits(&priced[u].areas));
            if plain_ok && priced_ok {
                continue;
            }
            self.build_mask(u, Some(parent), &decisions);
            let (fleet, mask) = (self.fleet, &self.masks[u]);
            let allowed = |k: usize, a: u32| mask.allowed(k, a);
            if !plain_ok {
                plain[u] =
                    self.dps[u].solve(&fleet.graphs[u], fleet.n_areas, &fleet.cost, allowed)?;
            }
            if !priced_ok {
                priced[u] = self.dps[u].solve(
                    &fleet.graphs[u],
                    fleet.n_areas,
                    &self.dual.priced,
                    allowed,
                )?;
            }
        }
        Some(Node {
            parent: Some(parent),
            decisions,
            plain,
            priced,
        })
    }

    fn bound(&self, n: &Node) -> f64 {
        total(&n.plain).max(total(&n.priced) - self.dual.lambda_sum)
    }
}

/// Search from the root relaxation (`plain`, `priced`: each UAV's unconstrained
/// cheapest paths) with the incumbent `best`; `tol(UB)` is the optimality tolerance.
pub(crate) fn branch_and_bound(
    fleet: &Fleet,
    dual: &Dual,
    plain: Vec<Path>,
    priced: Vec<Path>,
    mut best: Option<Vec<Path>>,
    budget: &Budget,
    tol: impl Fn(f64) -> f64,
) -> SearchEnd {
    let n = fleet.uavs();
    let mut s = Search {
        fleet,
        dual,
        nodes: Vec::new(),
        masks: (0..n)
            .map(|_| Mask::new(fleet.horizon, fleet.n_areas))
            .collect(),
        dps: fleet.graphs.iter().map(PathDp::new).collect(),
    };
    let root = Node {
        parent: None,
        decisions: Vec::new(),
        plain,
        priced,
    };
    let ub = |b: &Option<Vec<Path>>| b.as_deref().map_or(f64::INFINITY, total);
    let mut open = BinaryHeap::new();
    open.push(Open {
        bound: s.bound(&root),
        depth: 0,
        id: 0,
    });
    s.nodes.push(root);
    let mut lower_bound = f64::INFINITY;
    // The least bound of a subtree cut off within the tolerance of the incumbent: the
    // proven bound never claims more than the pruning did.
    let mut pruned = f64::INFINITY;
    while let Some(top) = open.pop() {
        let upper = ub(&best);
        if top.bound >= upper - tol(upper) {
            lower_bound = top.bound.min(upper).min(pruned);
            open.clear();
            break;
        }
        if s.nodes.len() >= budget.max_nodes || Instant::now() >= budget.deadline {
            lower_bound = top.bound.min(pruned);
            break;
        }
        let node = &s.nodes[top.id as usize];
        let refs: Vec<&[u32]> = node.plain.iter().map(|p| p.areas.as_slice()).collect();
        let Some((k, i, _j)) = fleet.first_conflict(&refs) else {
            // A conflict-free relaxation is the node's optimum.
            let plan = node.plain.clone();
            keep_best(&mut best, Some(plan));
            continue;
        };
        let a = node.plain[i].areas[k - 1];
        let mut force = vec![Decision::Force {
            uav: i as u16,
            k: k as u16,
            area: a,
        }];
        for u in (0..n).filter(|&u| u != i) {
            force.extend(fleet.near(a).iter().map(|&b| Decision::Forbid {
                uav: u as u16,
                k: k as u16,
                area: b,
            }));
        }
        let forbid = vec![Decision::Forbid {
            uav: i as u16,
            k: k as u16,
            area: a,
        }];
        for decisions in [force, forbid] {
            let Some(child) = s.child(top.id, decisions) else {
                continue;
            };
            let bound = s.bound(&child);
            let upper = ub(&best);
            if bound >= upper - tol(upper) {
                pruned = pruned.min(bound);
                continue;
            }
            let refs: Vec<&[u32]> = child.plain.iter().map(|p| p.areas.as_slice()).collect();
            if fleet.first_conflict(&refs).is_none() {
                keep_best(&mut best, Some(child.plain));
                continue;
            }
            let id = s.nodes.len() as u32;
            s.nodes.push(child);
            open.push(Open {
                bound,
                depth: top.depth + 1,
                id,
            });
        }
        let node = &mut s.nodes[top.id as usize];
        node.plain = Vec::new();
        node.priced = Vec::new();
    }
    if open.is_empty() && lower_bound == f64::INFINITY {
        // Exhausted: the incumbent (if any) is optimal within the pruning tolerance;
        // none means no plan exists.
        lower_bound = ub(&best).min(pruned);
    }
    SearchEnd {
        best,
        lower_bound,
        nodes: s.nodes.len(),
    }
}
