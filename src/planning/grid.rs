//! The area grid the planner moves on: L∞ distance, moves, no-fly areas, and the
//! per-UAV sets of areas that some complete path can occupy at each step.
use std::collections::BTreeSet;

use super::request::PlanRequest;
use super::settings::PlannerSettings;
use crate::costmap::{Area, CostMap};

/// L∞ (Chebyshev) distance between two areas, in areas.
pub fn linf(a: Area, b: Area) -> usize {
    a.0.abs_diff(b.0).max(a.1.abs_diff(b.1))
}

/// The `nx × ny` areas with the no-fly set removed.
#[derive(Clone, Debug)]
pub(crate) struct Grid {
    pub nx: usize,
    pub ny: usize,
    blocked: Vec<bool>,
    hover: bool,
}

impl Grid {
    pub fn new(nx: usize, ny: usize, settings: &PlannerSettings) -> Self {
        let mut blocked = vec![false; nx * ny];
        for &(m, n) in &settings.no_fly {
            if (1..=nx).contains(&m) && (1..=ny).contains(&n) {
                blocked[(n - 1) * nx + (m - 1)] = true;
            }
        }
        Self {
            nx,
            ny,
            blocked,
            hover: settings.hover,
        }
    }

    pub fn inside(&self, (m, n): Area) -> bool {
        (1..=self.nx).contains(&m) && (1..=self.ny).contains(&n)
    }

    /// Inside the grid and not no-fly.
    pub fn free(&self, a: Area) -> bool {
        self.inside(a) && !self.blocked[self.index(a)]
    }

    /// 0-based dense index `(n−1)·nx + (m−1)`.
    pub fn index(&self, (m, n): Area) -> usize {
        (n - 1) * self.nx + (m - 1)
    }

    /// Free areas one step can reach from `a`: L∞ distance 1, or 0 when hovering.
    pub fn moves(&self, a: Area) -> impl Iterator<Item = Area> + '_ {
        let hover = self.hover;
        (-1i64..=1)
            .flat_map(move |dn| (-1i64..=1).map(move |dm| (dm, dn)))
            .filter(move |&(dm, dn)| hover || (dm, dn) != (0, 0))
            .filter_map(move |(dm, dn)| {
                let m = a.0 as i64 + dm;
                let n = a.1 as i64 + dn;
                (m >= 1 && n >= 1).then_some((m as usize, n as usize))
            })
            .filter(move |&b| self.free(b))
    }
}

/// Does a UAV that flew `prev → cur` have a legal next move (§9 moves, no-fly and
/// anti-winding threshold `winding` against `prev`)?
pub(crate) fn has_continuation(
    grid: &Grid,
    prev: Option<Area>,
    cur: Area,
    winding: Option<usize>,
) -> bool {
    grid.moves(cur).any(|c| match (winding, prev) {
        (Some(d), Some(p)) => linf(p, c) >= d,
        _ => true,
    })
}

/// For one UAV, the areas it can occupy at steps `0..=N_H` on some complete path
/// that moves legally, avoids no-fly areas and satisfies anti-winding across the
/// replan (step 1 far from step −1, step 2 far from step 0). Within-horizon
/// anti-winding is left to the model. Empty layers mean the UAV alone is infeasible.
pub(crate) fn layers(
    grid: &Grid,
    start: Area,
    previous: Option<Area>,
    horizon: usize,
    winding: Option<usize>,
) -> Vec<Vec<Area>> {
    let far = |k: usize, b: Area| match (winding, k) {
        (Some(d), 1) => previous.map_or(true, |p| linf(p, b) >= d),
        (Some(d), 2) => linf(start, b) >= d,
        _ => true,
    };
    let mut fwd: Vec<BTreeSet<Area>> = vec![BTreeSet::from([start])];
    for k in 1..=horizon {
        let next: BTreeSet<Area> = fwd[k - 1]
            .iter()
            .flat_map(|&a| grid.moves(a))
            .filter(|&b| far(k, b))
            .collect();
        fwd.push(next);
    }
    // Backward: keep areas with a successor in the next layer.
    for k in (0..horizon).rev() {
        let (head, tail) = fwd.split_at_mut(k + 1);
        let next = &tail[0];
        head[k].retain(|&a| grid.moves(a).any(|b| next.contains(&b)));
    }
    fwd.into_iter().map(|s| s.into_iter().collect()).collect()
}

/// Per UAV layers for a request.
pub(crate) fn request_layers(
    grid: &Grid,
    req: &PlanRequest,
    settings: &PlannerSettings,
) -> Vec<Vec<Vec<Area>>> {
    (0..req.uavs())
        .map(|i| {
            layers(
                grid,
                req.starts[i],
                req.previous_of(i),
                req.horizon(),
                settings.winding(),
            )
        })
        .collect()
}

/// `J` of (42) for given plans (`plans[i][k−1]` = area of UAV `i` at step `k`).
/// Panics if a plan is longer than the map or leaves the grid (check it first).
pub fn plan_cost(cost: &CostMap, plans: &[Vec<Area>]) -> f64 {
    plans
        .iter()
        .flat_map(|p| p.iter().enumerate())
        .map(|(j, &(m, n))| cost.get(j + 1, m, n))
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn moves_respect_grid_no_fly_and_hover() {
        let s = PlannerSettings {
            no_fly: vec![(2, 1)],
            ..PlannerSettings::default()
        };
        let g = Grid::new(3, 3, &s);
        let m: Vec<Area> = g.moves((1, 1)).collect();
        assert_eq!(m, vec![(1, 2), (2, 2)]);
        let h = Grid::new(3, 3, &PlannerSettings { hover: true, ..s });
        assert!(h.moves((1, 1)).any(|a| a == (1, 1)));
        assert_eq!(linf((1, 1), (3, 2)), 2);
    }

    #[test]
    fn corner_entered_straight_is_a_dead_end() {
        let g = Grid::new(4, 4, &PlannerSettings::default());
        assert!(!has_continuation(&g, Some((2, 2)), (1, 1), Some(2)));
        assert!(has_continuation(&g, Some((2, 2)), (1, 1), None));
        // The layers of a UAV leaving the corner after coming from (2, 2) are empty.
        assert!(layers(&g, (1, 1), Some((2, 2)), 2, Some(2))[0].is_empty());
    }
}
