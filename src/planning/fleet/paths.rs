//! One UAV's shortest path through its layered state graph on given step costs and
//! an allowed-area mask: the low level of the fleet planner.
//!
//! With `c_k(a)` the cost of occupying area `a` at step `k` (the normalised `U_kmn`
//! of (40), possibly plus Lagrangian penalties) and `M_k` the areas the node allows
//! at step `k`,
//!
//! ```text
//! V_{N_H}(s) = 0,   V_k(s) = min_{s' ∈ succ(s), a(s') ∈ M_{k+1}} c_{k+1}(a(s')) + V_{k+1}(s')
//! ```
//!
//! and the UAV's best cost is `V_0(s_0)`. One solve costs `Σ_k Σ_s |succ(s)|`
//! operations (at most 8 successors), on a workspace allocated once per plan.
use crate::planning::state_graph::UavGraph;

/// A UAV's state graph flattened: per step the dense area index of each state and
/// the successors in compressed rows.
#[derive(Clone, Debug)]
pub(crate) struct PathGraph {
    /// `area[k][s]`: dense area index `(n−1)·nx + (m−1)` of state `s` at step `k`.
    pub area: Vec<Vec<u32>>,
    /// `succ_ptr[k][s]..succ_ptr[k][s+1]` indexes `succ_idx[k]`, states at `k+1`.
    succ_ptr: Vec<Vec<u32>>,
    succ_idx: Vec<Vec<u32>>,
}

impl PathGraph {
    pub fn new(g: &UavGraph, nx: usize) -> Self {
        let index = |(m, n): (usize, usize)| ((n - 1) * nx + (m - 1)) as u32;
        let area = g
            .states
            .iter()
            .map(|layer| layer.iter().map(|&(_, c)| index(c)).collect())
            .collect();
        let mut succ_ptr = Vec::with_capacity(g.succ.len());
        let mut succ_idx = Vec::with_capacity(g.succ.len());
        for layer in &g.succ {
            let mut ptr = Vec::with_capacity(layer.len() + 1);
            let mut idx = Vec::new();
            ptr.push(0);
            for list in layer {
                idx.extend(list.iter().map(|&t| t as u32));
                ptr.push(idx.len() as u32);
            }
            succ_ptr.push(ptr);
            succ_idx.push(idx);
        }
        Self {
            area,
            succ_ptr,
            succ_idx,
        }
    }

    /// Planning horizon `N_H`.
    pub fn horizon(&self) -> usize {
        self.area.len() - 1
    }

    /// Does the UAV have any legal path (step 0 survived pruning)?
    pub fn feasible(&self) -> bool {
        !self.area[0].is_empty()
    }

    fn succ(&self, k: usize, s: usize) -> &[u32] {
        let p = &self.succ_ptr[k];
        &self.succ_idx[k][p[s] as usize..p[s + 1] as usize]
    }
}

/// A path: the dense area index at steps `1..=N_H`, and its cost.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Path {
    pub areas: Vec<u32>,
    pub cost: f64,
}

/// Reusable value arrays for [`PathGraph`] solves.
#[derive(Clone, Debug)]
pub(crate) struct PathDp {
    values: Vec<Vec<f64>>,
}

impl PathDp {
    pub fn new(g: &PathGraph) -> Self {
        Self {
            values: g.area.iter().map(|l| vec![0.0; l.len()]).collect(),
        }
    }

    /// The cheapest path on `cost[k·A + a]` through areas with `allowed(k, a)`; `None`
    /// when the mask leaves no path. Ties go to the successor listed first, so the
    /// result depends only on the inputs.
    pub fn solve(
        &mut self,
        g: &PathGraph,
        n_areas: usize,
        cost: &[f64],
        allowed: impl Fn(usize, u32) -> bool,
    ) -> Option<Path> {
        let h = g.horizon();
        for (v, &a) in self.values[h].iter_mut().zip(&g.area[h]) {
            *v = if allowed(h, a) { 0.0 } else { f64::INFINITY };
        }
        for k in (0..h).rev() {
            let (head, tail) = self.values.split_at_mut(k + 1);
            let (now, next) = (&mut head[k], &tail[0]);
            let c = &cost[(k + 1) * n_areas..(k + 2) * n_areas];
            let areas_next = &g.area[k + 1];
            for (s, v) in now.iter_mut().enumerate() {
                if k > 0 && !allowed(k, g.area[k][s]) {
                    *v = f64::INFINITY;
                    continue;
                }
                let mut best = f64::INFINITY;
                for &t in g.succ(k, s) {
                    let t = t as usize;
                    let x = c[areas_next[t] as usize] + next[t];
                    if x < best {
                        best = x;
                    }
                }
                *v = best;
            }
        }
        let total = *self.values[0].first()?;
        if !total.is_finite() {
            return None;
        }
        let mut areas = Vec::with_capacity(h);
        let mut s = 0usize;
        for k in 0..h {
            let c = &cost[(k + 1) * n_areas..(k + 2) * n_areas];
            let target = self.values[k][s];
            let mut pick = None;
            let mut best = f64::INFINITY;
            for &t in g.succ(k, s) {
                let t = t as usize;
                let x = c[g.area[k + 1][t] as usize] + self.values[k + 1][t];
                if x < best {
                    best = x;
                    pick = Some(t);
                }
            }
            let t = pick?;
            debug_assert!(best <= target);
            areas.push(g.area[k + 1][t]);
            s = t;
        }
        Some(Path { areas, cost: total })
    }
}
