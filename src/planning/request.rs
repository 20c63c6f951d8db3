//! One planning request: the cost map `U_kmn` of (40) for steps `k = 1..N_H`, each
//! UAV's current area (step 0) and the area it left before that (step −1, for
//! anti-winding across replans, §9).
use super::settings::PlannerSettings;
use crate::costmap::{Area, CostMap};

/// Input of one solve of (42).
#[derive(Clone, Debug, PartialEq)]
pub struct PlanRequest {
    /// Raw `U_kmn` (any finite or infinite values); the horizon is `N_H = cost.steps`.
    /// Planners work on [`CostMap::normalized`].
    pub cost: CostMap,
    /// Area holding each UAV's current reference: step 0 of the plan, one per UAV.
    pub starts: Vec<Area>,
    /// Per UAV, the area executed before the current one (`None` at the first plan).
    /// Empty means `None` for every UAV.
    pub previous: Vec<Option<Area>>,
    /// Optional warm start: per UAV one area per step `1..N_H`. Used by the MILP
    /// backends only if it satisfies every constraint; otherwise ignored.
    pub hint: Option<Vec<Vec<Area>>>,
}

/// A request that cannot be planned at all (as opposed to an infeasible one).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RequestError {
    #[error("plan request has no UAVs")]
    NoUavs,
    #[error("plan request: cost map is empty ({steps} steps, {nx}×{ny} areas)")]
    EmptyCost { steps: usize, nx: usize, ny: usize },
    #[error("plan request: start of UAV {uav} = {area:?} is outside the {nx}×{ny} grid")]
    StartOutside {
        uav: usize,
        area: Area,
        nx: usize,
        ny: usize,
    },
    #[error("plan request: previous area of UAV {uav} = {area:?} is outside the {nx}×{ny} grid")]
    PreviousOutside {
        uav: usize,
        area: Area,
        nx: usize,
        ny: usize,
    },
    #[error("plan request: {got} previous areas for {uavs} UAVs")]
    PreviousLength { got: usize, uavs: usize },
    #[error("plan request: UAVs {a} and {b} both start in area {area:?}; with separation {separation} two UAVs cannot hold one area")]
    SharedStart {
        a: usize,
        b: usize,
        area: Area,
        separation: usize,
    },
}

impl PlanRequest {
    pub fn new(cost: CostMap, starts: Vec<Area>) -> Self {
        Self {
            cost,
            starts,
            previous: Vec::new(),
            hint: None,
        }
    }

    pub fn with_previous(mut self, previous: Vec<Option<Area>>) -> Self {
        self.previous = previous;
        self
    }

    pub fn with_hint(mut self, hint: Vec<Vec<Area>>) -> Self {
        self.hint = Some(hint);
        self
    }

    /// Number of UAVs `N`.
    pub fn uavs(&self) -> usize {
        self.starts.len()
    }

    /// Planning horizon `N_H`.
    pub fn horizon(&self) -> usize {
        self.cost.steps
    }

    /// The step −1 area of UAV `i`, if known.
    pub fn previous_of(&self, i: usize) -> Option<Area> {
        self.previous.get(i).copied().flatten()
    }

    fn inside(&self, (m, n): Area) -> bool {
        (1..=self.cost.nx).contains(&m) && (1..=self.cost.ny).contains(&n)
    }

    /// Reject requests no planner can interpret.
    pub fn validate(&self) -> Result<(), RequestError> {
        let (nx, ny) = (self.cost.nx, self.cost.ny);
        if self.starts.is_empty() {
            return Err(RequestError::NoUavs);
        }
        if self.cost.steps == 0 || nx == 0 || ny == 0 {
            return Err(RequestError::EmptyCost {
                steps: self.cost.steps,
                nx,
                ny,
            });
        }
        if let Some((uav, &area)) = self
            .starts
            .iter()
            .enumerate()
            .find(|(_, &a)| !self.inside(a))
        {
            return Err(RequestError::StartOutside { uav, area, nx, ny });
        }
        if !self.previous.is_empty() && self.previous.len() != self.starts.len() {
            return Err(RequestError::PreviousLength {
                got: self.previous.len(),
                uavs: self.uavs(),
            });
        }
        for (uav, p) in self.previous.iter().enumerate() {
            if let Some(area) = *p {
                if !self.inside(area) {
                    return Err(RequestError::PreviousOutside { uav, area, nx, ny });
                }
            }
        }
        Ok(())
    }

    /// [`validate`](Self::validate), and the facts that need the settings: with
    /// separation on, no two UAVs start in the same area. Starts closer than `σ` but in
    /// different areas are legal: §9 separates the planned steps `1..N_H`, and the
    /// paper's own starts (Table I: areas (1, 1) and (2, 2), `σ = 2`) are adjacent.
    pub fn validate_for(&self, settings: &PlannerSettings) -> Result<(), RequestError> {
        self.validate()?;
        let sep = settings.separation;
        for a in 0..self.uavs() {
            for b in a + 1..self.uavs() {
                if sep > 0 && self.starts[a] == self.starts[b] {
                    return Err(RequestError::SharedStart {
                        a,
                        b,
                        area: self.starts[a],
                        separation: sep,
                    });
                }
            }
        }
        Ok(())
    }
}
