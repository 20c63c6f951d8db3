//! What a planner returns. Not finding a plan is a status, not an `Err`.
use std::time::Duration;

use serde::Serialize;

use super::settings::Backend;
use crate::costmap::Area;

/// How a solve of (42) ended.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PlanStatus {
    /// Proven optimal (for a MILP: within the configured `mip_rel_gap`; the gap reached
    /// is in [`PlanOutcome::mip_gap`]).
    Optimal,
    /// An incumbent that satisfies every constraint, not proven within the configured
    /// gap because the time limit struck. `gap` is the solver's relative gap
    /// (`INFINITY` when the backend does not report one).
    Feasible { gap: f64 },
    /// The time limit struck before any feasible plan was found.
    TimedOut,
    /// The constraints admit no plan.
    Infeasible,
    /// The request cannot be planned (see [`super::RequestError`]) or the planner
    /// refuses it (e.g. the exact planner's state space is too large).
    Invalid(String),
    /// The solver reported an error.
    Failed(String),
}

impl PlanStatus {
    /// Did the solve itself produce a plan?
    pub fn has_plan(&self) -> bool {
        matches!(self, PlanStatus::Optimal | PlanStatus::Feasible { .. })
    }

    /// Short machine name, as used in the CLI's JSON.
    pub fn name(&self) -> &'static str {
        match self {
            PlanStatus::Optimal => "optimal",
            PlanStatus::Feasible { .. } => "feasible",
            PlanStatus::TimedOut => "timed_out",
            PlanStatus::Infeasible => "infeasible",
            PlanStatus::Invalid(_) => "invalid",
            PlanStatus::Failed(_) => "failed",
        }
    }
}

/// Where the plans in an outcome come from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PlanSource {
    /// The solve of this request.
    Solver,
    /// The remainder of the last good plan, shifted by one step ([`super::RecedingPlanner`]).
    PreviousPlan,
    /// The safe fallback path ([`super::fallback_plan`]): separation and no-fly kept.
    Fallback,
    /// No plan keeps separation and no-fly (or the starts already break separation):
    /// every UAV holds its current area ([`super::fallback_plan`]).
    Hold,
    /// No plan (only from a bare planner whose solve found none).
    None,
}

impl PlanSource {
    /// Its name in `plans.csv` and the live log (the serde name).
    pub fn name(self) -> &'static str {
        match self {
            PlanSource::Solver => "solver",
            PlanSource::PreviousPlan => "previous_plan",
            PlanSource::Fallback => "fallback",
            PlanSource::Hold => "hold",
            PlanSource::None => "none",
        }
    }
}

/// Effort of one fleet-planner solve.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct SearchStats {
    /// Lagrangian bound at the root on the normalised map.
    pub root_bound: Option<f64>,
    /// The best plan's objective after the root (before branch and bound), same map.
    pub root_upper: Option<f64>,
    /// Subgradient steps at the root.
    pub iterations: usize,
    /// Branch-and-bound nodes created (0 when the root closed the gap).
    pub nodes: usize,
}

/// Result of one planning call.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PlanOutcome {
    pub status: PlanStatus,
    /// The backend that ran.
    pub backend: Backend,
    /// `J` of (42) on the `[0, 1]`-normalised map for the returned plans.
    pub objective: Option<f64>,
    /// `J` on the raw map of the request (may be huge or infinite).
    pub raw_objective: Option<f64>,
    /// Relative gap the solver proved, `(J − LB)/J` (0 for the exact planner).
    pub mip_gap: Option<f64>,
    /// Proven lower bound `LB ≤ J*` on the normalised map, where the backend reports one
    /// (the fleet planner).
    pub lower_bound: Option<f64>,
    /// Search effort of the fleet planner.
    pub search: Option<SearchStats>,
    /// Wall-clock time of the call.
    #[serde(serialize_with = "secs")]
    pub solve_time: Duration,
    /// Per UAV, one area per step `1..N_H`; empty when `source` is `None`.
    pub plans: Vec<Vec<Area>>,
    pub source: PlanSource,
}

fn secs<S: serde::Serializer>(d: &Duration, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_f64(d.as_secs_f64())
}

impl PlanOutcome {
    /// An outcome without plans.
    pub fn without_plan(status: PlanStatus, backend: Backend, solve_time: Duration) -> Self {
        Self {
            status,
            backend,
            objective: None,
            raw_objective: None,
            mip_gap: None,
            lower_bound: None,
            search: None,
            solve_time,
            plans: Vec::new(),
            source: PlanSource::None,
        }
    }
}
