//! One UAV's layered state graph over the time-expanded grid, shared by the exact
//! dynamic programme and the fleet planner.
//!
//! The state at step `k` is `(a_{k−1}, a_k)`, the UAV's last two areas (just `a_k`
//! when anti-winding is off), so that a move `a_k → a_{k+1}` can be checked against
//! `L∞(a_{k−1}, a_{k+1}) ≥ d` (§9); step 0 is `(p_i, s_i)` with the step −1 area `p_i`,
//! which carries anti-winding across replans. Every per-UAV constraint of §9 and the
//! project's additions is in the graph: unit moves (or holds with `hover`), no-fly and
//! grid bounds ([`Grid::moves`]), anti-winding, and terminal continuation (states at
//! `N_H` without a legal next move are dropped). States that lie on no complete legal
//! path are pruned, so every state reaches step `N_H`. Only separation, which couples
//! UAVs, is left to the planners.
use std::collections::HashMap;

use super::grid::{has_continuation, linf, Grid};
use crate::costmap::Area;

/// One UAV's layered state graph: `states[k]` and `succ[k][s]` (indices into `k+1`).
pub(crate) struct UavGraph {
    pub states: Vec<Vec<(Option<Area>, Area)>>,
    pub succ: Vec<Vec<Vec<usize>>>,
}

pub(crate) fn uav_graph(
    grid: &Grid,
    start: Area,
    previous: Option<Area>,
    horizon: usize,
    winding: Option<usize>,
    terminal: bool,
) -> UavGraph {
    let prev0 = if winding.is_some() { previous } else { None };
    let mut states = vec![vec![(prev0, start)]];
    let mut succ: Vec<Vec<Vec<usize>>> = Vec::new();
    for k in 0..horizon {
        let mut next: Vec<(Option<Area>, Area)> = Vec::new();
        let mut index: HashMap<(Option<Area>, Area), usize> = HashMap::new();
        let mut succ_k = Vec::new();
        for &(p, c) in &states[k] {
            let mut list = Vec::new();
            for n in grid.moves(c) {
                if let (Some(d), Some(p)) = (winding, p) {
                    if linf(p, n) < d {
                        continue;
                    }
                }
                let key = (winding.map(|_| c), n);
                let id = *index.entry(key).or_insert_with(|| {
                    next.push(key);
                    next.len() - 1
                });
                list.push(id);
            }
            succ_k.push(list);
        }
        states.push(next);
        succ.push(succ_k);
    }
    // Backward pruning: keep states with a complete continuation, renumber.
    let mut alive: Vec<Vec<bool>> = states.iter().map(|s| vec![true; s.len()]).collect();
    if terminal {
        alive[horizon] = states[horizon]
            .iter()
            .map(|&(p, c)| has_continuation(grid, p, c, winding))
            .collect();
    }
    for k in (0..horizon).rev() {
        for s in 0..states[k].len() {
            alive[k][s] = succ[k][s].iter().any(|&t| alive[k + 1][t]);
        }
    }
    let renumber: Vec<Vec<Option<usize>>> = alive
        .iter()
        .map(|a| {
            let mut next = 0;
            a.iter()
                .map(|&on| {
                    on.then(|| {
                        next += 1;
                        next - 1
                    })
                })
                .collect()
        })
        .collect();
    let states: Vec<Vec<(Option<Area>, Area)>> = states
        .iter()
        .zip(&alive)
        .map(|(s, a)| {
            s.iter()
                .zip(a)
                .filter(|(_, &on)| on)
                .map(|(&x, _)| x)
                .collect()
        })
        .collect();
    let succ = succ
        .iter()
        .enumerate()
        .map(|(k, succ_k)| {
            succ_k
                .iter()
                .zip(&alive[k])
                .filter(|(_, &on)| on)
                .map(|(list, _)| list.iter().filter_map(|&t| renumber[k + 1][t]).collect())
                .collect()
        })
        .collect();
    UavGraph { states, succ }
}
