//! Safe fallback when no solver plan is available: a cheapest-first depth-first search,
//! one UAV after another, that keeps every constraint of §9 if it can find such a path
//! within a node budget, and otherwise relaxes them in the order anti-winding (with the terminal continuation),
//! separation, no-fly/no-hover (the last level always succeeds, by holding the area).
use super::grid::{has_continuation, linf, Grid};
use super::request::PlanRequest;
use super::settings::PlannerSettings;
use crate::costmap::{Area, CostMap};

/// Node budget of one depth-first search.
const BUDGET: usize = 20_000;

struct Search<'a> {
    grid: &'a Grid,
    free_grid: &'a Grid,
    cost: &'a CostMap,
    settings: &'a PlannerSettings,
    /// 0: all constraints, 1: no anti-winding, 2: also no separation, 3: anything inside the grid, holds allowed.
    level: usize,
    others: &'a [Vec<Area>],
    horizon: usize,
    nodes: usize,
}

impl Search<'_> {
    fn ok(&self, path: &[Area], k: usize, b: Area) -> bool {
        // path[j] = area at step j−1 (path[0] = step −1 or the start repeated).
        if self.level < 1 {
            if let Some(d) = self.settings.winding() {
                if path.len() >= 2 && linf(path[path.len() - 2], b) < d {
                    return false;
                }
            }
        }
        if self.level < 1 && self.settings.terminal_continuation && k == self.horizon {
            let last = *path.last().expect("path holds the start");
            if !has_continuation(self.grid, Some(last), b, self.settings.winding()) {
                return false;
            }
        }
        if self.level < 2 && self.settings.separation > 0 {
            if self
                .others
                .iter()
                .any(|o| linf(o[k - 1], b) < self.settings.separation)
            {
                return false;
            }
        }
        true
    }

    fn dfs(&mut self, path: &mut Vec<Area>, k: usize, horizon: usize) -> bool {
        if k > horizon {
            return true;
        }
        self.nodes += 1;
        if self.nodes > BUDGET {
            return false;
        }
        let here = *path.last().expect("path holds the start");
        let grid = if self.level >= 3 {
            self.free_grid
        } else {
            self.grid
        };
        let mut next: Vec<Area> = grid.moves(here).filter(|&b| self.ok(path, k, b)).collect();
        next.sort_by(|a, b| {
            self.cost
                .get(k, a.0, a.1)
                .total_cmp(&self.cost.get(k, b.0, b.1))
        });
        for b in next {
            path.push(b);
            if self.dfs(path, k + 1, horizon) {
                return true;
            }
            path.pop();
        }
        false
    }
}

/// A flyable plan for every UAV (per UAV one area per step `1..N_H`), keeping as many
/// constraints as it can. Starts outside the grid are clamped into it. Returns no
/// plans only for a request without UAVs, steps or areas.
pub fn fallback_plan(req: &PlanRequest, settings: &PlannerSettings) -> Vec<Vec<Area>> {
    complete_plan(req, settings, &[], 3).unwrap_or_default()
}

/// Extend the given per-UAV prefixes (steps `1..`, possibly empty or missing) to the
/// full horizon, UAV by UAV, with constraint levels up to `max_level` (0 = keep all).
/// The prefixes themselves are not checked. `None` if some UAV cannot be completed.
pub(crate) fn complete_plan(
    req: &PlanRequest,
    settings: &PlannerSettings,
    given: &[Vec<Area>],
    max_level: usize,
) -> Option<Vec<Vec<Area>>> {
    let (nx, ny, horizon) = (req.cost.nx, req.cost.ny, req.horizon());
    if nx == 0 || ny == 0 || horizon == 0 {
        return None;
    }
    let cost = req.cost.normalized();
    let grid = Grid::new(nx, ny, settings);
    let relaxed = PlannerSettings {
        no_fly: Vec::new(),
        hover: true,
        ..settings.clone()
    };
    let free_grid = Grid::new(nx, ny, &relaxed);
    let clamp = |(m, n): Area| (m.clamp(1, nx), n.clamp(1, ny));
    let mut plans: Vec<Vec<Area>> = Vec::new();
    for i in 0..req.uavs() {
        let start = clamp(req.starts[i]);
        let mut prefix: Vec<Area> = match req.previous_of(i) {
            Some(p) => vec![clamp(p), start],
            None => vec![start],
        };
        let head = prefix.len();
        let given_i = given.get(i).map(Vec::as_slice).unwrap_or(&[]);
        prefix.extend(given_i.iter().take(horizon).map(|&a| clamp(a)));
        let first = prefix.len() - head + 1;
        let mut found = None;
        for level in 0..=max_level {
            let mut search = Search {
                grid: &grid,
                free_grid: &free_grid,
                cost: &cost,
                settings,
                level,
                others: &plans,
                horizon,
                nodes: 0,
            };
            let mut path = prefix.clone();
            if search.dfs(&mut path, first, horizon) {
                found = Some(path[head..].to_vec());
                break;
            }
        }
        plans.push(found?);
    }
    Some(plans)
}
