//! One planning request: the cost map `U_kmn` of (40) for steps `k = 1..N_H`, each
//! UAV's current area (step 0) and the area it left before that (step −1, for
//! anti-winding across replans, §9).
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
}
