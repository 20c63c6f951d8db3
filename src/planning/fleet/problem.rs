//! The fleet problem of one request: per-UAV path graphs, the normalised step costs,
//! the separation windows, and per-node area masks.
use super::paths::{Path, PathDp, PathGraph};
use super::windows::Windows;
use crate::costmap::{Area, CostMap};
use crate::planning::grid::{linf, Grid};
use crate::planning::request::PlanRequest;
use crate::planning::settings::PlannerSettings;
use crate::planning::state_graph::uav_graph;

/// A branching decision on one UAV at one step (`k ≥ 1`, dense area index).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Decision {
    /// The UAV may not occupy the area at step `k`.
    Forbid { uav: u16, k: u16, area: u32 },
    /// The UAV occupies the area at step `k`.
    Force { uav: u16, k: u16, area: u32 },
}

impl Decision {
    pub fn uav(&self) -> usize {
        match *self {
            Decision::Forbid { uav, .. } | Decision::Force { uav, .. } => uav as usize,
        }
    }

    /// Does a path (areas at steps `1..=N_H`) satisfy this decision?
    pub fn admits(&self, path: &[u32]) -> bool {
        match *self {
            Decision::Forbid { k, area, .. } => path[k as usize - 1] != area,
            Decision::Force { k, area, .. } => path[k as usize - 1] == area,
        }
    }
}

/// Allowed areas of one UAV per step: not forbidden, and the forced area where one is.
#[derive(Clone, Debug)]
pub(crate) struct Mask {
    n_areas: usize,
    forbid: Vec<bool>,
    forced: Vec<Option<u32>>,
}

impl Mask {
    pub fn new(horizon: usize, n_areas: usize) -> Self {
        Self {
            n_areas,
            forbid: vec![false; (horizon + 1) * n_areas],
            forced: vec![None; horizon + 1],
        }
    }

    pub fn clear(&mut self) {
        self.forbid.fill(false);
        self.forced.fill(None);
    }

    /// Apply a decision about this mask's UAV. A second, different forced area at the
    /// same step leaves no allowed area (`forced` keeps the first and forbids it).
    pub fn apply(&mut self, d: &Decision) {
        match *d {
            Decision::Forbid { k, area, .. } => {
                self.forbid[k as usize * self.n_areas + area as usize] = true
            }
            Decision::Force { k, area, .. } => match self.forced[k as usize] {
                None => self.forced[k as usize] = Some(area),
                Some(f) if f != area => self.forbid[k as usize * self.n_areas + f as usize] = true,
                Some(_) => {}
            },
        }
    }

    pub fn allowed(&self, k: usize, a: u32) -> bool {
        !self.forbid[k * self.n_areas + a as usize] && self.forced[k].map_or(true, |f| f == a)
    }
}

/// Everything the fleet search needs about one request.
pub(crate) struct Fleet {
    pub nx: usize,
    pub n_areas: usize,
    pub horizon: usize,
    pub sigma: usize,
    pub graphs: Vec<PathGraph>,
    /// Normalised `U_kmn` at `k·A + a` for `k = 1..=N_H` (row 0 unused, zero).
    pub cost: Vec<f64>,
    /// `None` when no two UAVs can conflict (one UAV, or `σ = 0`).
    pub windows: Option<Windows>,
    /// `near[near_ptr[a]..near_ptr[a+1]]`: areas closer than `σ` to `a`, itself included.
    near_ptr: Vec<u32>,
    near: Vec<u32>,
}

impl Fleet {
    pub fn new(req: &PlanRequest, settings: &PlannerSettings, cost: &CostMap) -> Self {
        let (nx, ny, horizon) = (cost.nx, cost.ny, req.horizon());
        let grid = Grid::new(nx, ny, settings);
        let graphs = (0..req.uavs())
            .map(|i| {
                let g = uav_graph(
                    &grid,
                    req.starts[i],
                    req.previous_of(i),
                    horizon,
                    settings.winding(),
                    settings.terminal_continuation,
                );
                PathGraph::new(&g, nx)
            })
            .collect();
        let n_areas = nx * ny;
        let mut c = vec![0.0; (horizon + 1) * n_areas];
        for k in 1..=horizon {
            for n in 1..=ny {
                for m in 1..=nx {
                    c[k * n_areas + (n - 1) * nx + (m - 1)] = cost.get(k, m, n);
                }
            }
        }
        let sigma = settings.separation;
        let coupled = sigma > 0 && req.uavs() > 1;
        let mut near_ptr = vec![0u32];
        let mut near = Vec::new();
        if coupled {
            // The (2σ−1)² block around each area, clipped to the grid, in index order.
            let r = sigma - 1;
            for a in 0..n_areas {
                let (m, n) = (a % nx, a / nx);
                for nn in n.saturating_sub(r)..=(n + r).min(ny - 1) {
                    for mm in m.saturating_sub(r)..=(m + r).min(nx - 1) {
                        near.push((nn * nx + mm) as u32);
                    }
                }
                near_ptr.push(near.len() as u32);
            }
        }
        Self {
            nx,
            n_areas,
            horizon,
            sigma,
            graphs,
            cost: c,
            windows: coupled.then(|| Windows::new(nx, ny, sigma)),
            near_ptr,
            near,
        }
    }

    pub fn uavs(&self) -> usize {
        self.graphs.len()
    }

    /// `(m, n)` of a dense area index.
    pub fn area_of(nx: usize, a: u32) -> Area {
        (a as usize % nx + 1, a as usize / nx + 1)
    }

    /// Areas closer than `σ` to `a` (with `a`).
    pub fn near(&self, a: u32) -> &[u32] {
        let a = a as usize;
        &self.near[self.near_ptr[a] as usize..self.near_ptr[a + 1] as usize]
    }

    /// True (unpenalised) cost of a path.
    pub fn path_cost(&self, areas: &[u32]) -> f64 {
        areas
            .iter()
            .enumerate()
            .map(|(j, &a)| self.cost[(j + 1) * self.n_areas + a as usize])
            .sum()
    }

    /// The first pair of UAVs closer than `σ`, earliest step first: `(k, i, j)`.
    pub fn first_conflict(&self, paths: &[&[u32]]) -> Option<(usize, usize, usize)> {
        self.windows.as_ref()?;
        for k in 0..self.horizon {
            for i in 0..paths.len() {
                for j in i + 1..paths.len() {
                    let (a, b) = (
                        Self::area_of(self.nx, paths[i][k]),
                        Self::area_of(self.nx, paths[j][k]),
                    );
                    if linf(a, b) < self.sigma {
                        return Some((k + 1, i, j));
                    }
                }
            }
        }
        None
    }

    /// Prioritised planning: UAVs in `order`, each the cheapest path on `cost` that
    /// keeps `σ` from those already placed and respects `masks`. `None` if one is
    /// boxed in. Returns the paths in UAV order.
    pub fn prioritised(
        &self,
        order: &[usize],
        cost: &[f64],
        masks: &mut [Mask],
        dps: &mut [PathDp],
    ) -> Option<Vec<Path>> {
        let mut taken: Vec<Vec<u32>> = Vec::with_capacity(order.len());
        let mut out: Vec<Option<Path>> = vec![None; self.uavs()];
        for &i in order {
            let mask = &masks[i];
            let near_taken = |k: usize, a: u32| {
                taken
                    .iter()
                    .any(|p| self.near(p[k - 1]).binary_search(&a).is_ok())
            };
            let p = dps[i].solve(&self.graphs[i], self.n_areas, cost, |k, a| {
                mask.allowed(k, a) && !near_taken(k, a)
            })?;
            taken.push(p.areas.clone());
            out[i] = Some(Path {
                cost: self.path_cost(&p.areas),
                areas: p.areas,
            });
        }
        out.into_iter().collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `near` is every area closer than `σ`, in index order: brute force over all pairs.
    #[test]
    fn near_areas_are_those_closer_than_sigma() {
        for &(nx, ny) in &[(5, 4), (2, 2), (1, 6), (7, 7)] {
            for sigma in 1..=3 {
                let settings = PlannerSettings {
                    separation: sigma,
                    ..PlannerSettings::default()
                };
                let req = PlanRequest::new(CostMap::new(2, nx, ny), vec![(1, 1), (nx, ny)]);
                let fleet = Fleet::new(&req, &settings, &req.cost);
                for a in 0..(nx * ny) as u32 {
                    let brute: Vec<u32> = (0..(nx * ny) as u32)
                        .filter(|&b| linf(Fleet::area_of(nx, a), Fleet::area_of(nx, b)) < sigma)
                        .collect();
                    assert_eq!(fleet.near(a), &brute[..], "{nx}×{ny} σ={sigma} area {a}");
                }
            }
        }
    }
}
