//! Safe fallback when no solver plan is available. A fallback never breaks separation
//! or enters a no-fly area:
//! 1. a cheapest-first depth-first search, one UAV after another, that keeps every
//!    constraint of §9 within a node budget;
//! 2. else the fleet planner with anti-winding and the terminal continuation relaxed
//!    and holds allowed, which finds a plan that keeps separation and no-fly whenever
//!    one exists;
//! 3. else no safe plan exists: every UAV holds (loiters at) its current area
//!    ([`PlanSource::Hold`]).
use super::fleet::FleetPlanner;
use super::grid::{has_continuation, linf, Grid};
use super::outcome::PlanSource;
use super::request::PlanRequest;
use super::settings::Backend;
use super::settings::PlannerSettings;
use super::Planner;
use crate::costmap::{Area, CostMap};

/// Node budget of one depth-first search.
const BUDGET: usize = 20_000;

/// Time limit of the relaxed fleet solve (step 2), s: a small share of `D_t = 5 s`.
const RELAXED_TIME_LIMIT_S: f64 = 0.25;

struct Search<'a> {
    grid: &'a Grid,
    cost: &'a CostMap,
    settings: &'a PlannerSettings,
    others: &'a [Vec<Area>],
    horizon: usize,
    nodes: usize,
}

impl Search<'_> {
    fn ok(&self, path: &[Area], k: usize, b: Area) -> bool {
        // path[j] = area at step j−1 (path[0] = step −1 or the start repeated).
        if let Some(d) = self.settings.winding() {
            if path.len() >= 2 && linf(path[path.len() - 2], b) < d {
                return false;
            }
        }
        if self.settings.terminal_continuation && k == self.horizon {
            let last = *path.last().expect("path holds the start");
            if !has_continuation(self.grid, Some(last), b, self.settings.winding()) {
                return false;
            }
        }
        if self.settings.separation > 0 {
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
        let mut next: Vec<Area> = self
            .grid
            .moves(here)
            .filter(|&b| self.ok(path, k, b))
            .collect();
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

/// A flyable plan for every UAV (per UAV one area per step `1..N_H`) that keeps
/// separation and no-fly, and where it is: [`PlanSource::Fallback`]; or, when no such
/// plan exists (or the starts already break separation), every UAV holding its start
/// area: [`PlanSource::Hold`]. Starts outside the grid are clamped into it. Returns no
/// plans only for a request without UAVs, steps or areas.
pub fn fallback_plan(
    req: &PlanRequest,
    settings: &PlannerSettings,
) -> (Vec<Vec<Area>>, PlanSource) {
    if let Some(plans) = complete_plan(req, settings, &[]) {
        return (plans, PlanSource::Fallback);
    }
    let relaxed = PlannerSettings {
        backend: Backend::Fleet,
        anti_winding: None,
        terminal_continuation: false,
        hover: true,
        time_limit_s: RELAXED_TIME_LIMIT_S,
        ..settings.clone()
    };
    let out = FleetPlanner::new(relaxed).plan(req);
    if out.status.has_plan() {
        return (out.plans, PlanSource::Fallback);
    }
    let (nx, ny, horizon) = (req.cost.nx, req.cost.ny, req.horizon());
    if nx == 0 || ny == 0 || horizon == 0 {
        return (Vec::new(), PlanSource::None);
    }
    let hold = req
        .starts
        .iter()
        .map(|&(m, n)| vec![(m.clamp(1, nx), n.clamp(1, ny)); horizon])
        .collect();
    (hold, PlanSource::Hold)
}

/// Extend the given per-UAV prefixes (steps `1..`, possibly empty or missing) to the
/// full horizon, UAV by UAV, keeping every constraint of §9 against the UAVs before.
/// The prefixes themselves are not checked. `None` if some UAV cannot be completed.
pub(crate) fn complete_plan(
    req: &PlanRequest,
    settings: &PlannerSettings,
    given: &[Vec<Area>],
) -> Option<Vec<Vec<Area>>> {
    let (nx, ny, horizon) = (req.cost.nx, req.cost.ny, req.horizon());
    if nx == 0 || ny == 0 || horizon == 0 {
        return None;
    }
    let cost = req.cost.normalized();
    let grid = Grid::new(nx, ny, settings);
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
        let mut search = Search {
            grid: &grid,
            cost: &cost,
            settings,
            others: &plans,
            horizon,
            nodes: 0,
        };
        let mut path = prefix;
        if !search.dfs(&mut path, first, horizon) {
            return None;
        }
        plans.push(path[head..].to_vec());
    }
    Some(plans)
}
