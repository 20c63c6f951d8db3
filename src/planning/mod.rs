//! Receding-horizon trajectory planner (42), after Yilmaz et al. (2008), with the
//! constraints of `PAPER-SCENARIO.md` §9.
//!
//! Given the cost map `U_kmn` of (40) for steps `k = 1..N_H`, choose for every UAV
//! `i = 1..N` one area `(m, n)` per step, `Γ_ikmn ∈ {0, 1}`, minimising
//!
//! ```text
//! J = Σ_i Σ_{k=1}^{N_H} Σ_{m,n} U_kmn Γ_ikmn                                      (42)
//! ```
//!
//! subject to: one area per UAV and step; step 0 is the UAV's current area; each step
//! moves to one of the 8 neighbouring areas (L∞ distance 1; 0 too if hovering is
//! allowed); no-fly areas and areas outside the grid are excluded; anti-winding with
//! threshold `d` (default 2): `L∞(a_{k+2}, a_k) ≥ d`, also across replans (step 1
//! against step −1, step 2 against step 0); collision avoidance: `L∞(a_ik, a_jk) ≥ σ`
//! (default 2) for `i ≠ j`, `k = 1..N_H`.
//!
//! Solvers see the map affinely normalised to `[0, 1]` ([`CostMap::normalized`]); this
//! leaves the minimiser unchanged because every plan has exactly `N·N_H` terms.
//!
//! - [`FleetPlanner`] (`fleet/`): exact for any number of UAVs, by a Lagrangian bound
//!   over the separation windows and branch and bound on conflicts; the default.
//! - [`MilpPlanner`] (`milp.rs`): the MILP in network-flow form, HiGHS (feature
//!   `highs`) or microlp; cross-checks.
//! - [`ExactPlanner`] (`exact.rs`): dynamic programming over the joint state, the test
//!   oracle for N ≤ 2 (per-UAV state graphs in `state_graph.rs`).
//! - [`check_plan`] (`check.rs`): independent constraint checker.
//! - [`RecedingPlanner`] (`receding.rs`): warm starts, keeps the last plan, never
//!   returns without a flyable plan ([`fallback_plan`]).
//! - [`run_plan_cli`] (`cli.rs`): the `spillsense plan` command as a function.
//!
//! [`CostMap::normalized`]: crate::costmap::CostMap::normalized
mod check;
mod cli;
mod exact;
mod fallback;
mod fleet;
mod grid;
mod milp;
mod outcome;
mod receding;
mod request;
mod settings;
mod state_graph;

pub use check::{check_plan, Violation};
pub use cli::{parse_area, run_plan_cli, PlanCliError};
pub use exact::ExactPlanner;
pub use fallback::fallback_plan;
pub use fleet::FleetPlanner;
pub use grid::{linf, plan_cost};
pub use milp::MilpPlanner;
pub use outcome::{PlanOutcome, PlanSource, PlanStatus, SearchStats};
pub use receding::RecedingPlanner;
pub use request::{PlanRequest, RequestError};
pub use settings::{Backend, PlannerSettings, MAX_TIME_LIMIT_S};

use crate::field_error::FieldError;

/// A trajectory planner for (42). Never panics on infeasible or invalid input: the
/// outcome's status says what happened.
pub trait Planner {
    fn plan(&mut self, req: &PlanRequest) -> PlanOutcome;
}

impl<P: Planner + ?Sized> Planner for Box<P> {
    fn plan(&mut self, req: &PlanRequest) -> PlanOutcome {
        (**self).plan(req)
    }
}

/// The planner `settings.backend` selects (validated settings).
pub fn planner_for(settings: &PlannerSettings) -> Result<Box<dyn Planner + Send>, FieldError> {
    settings.validate().map_err(|e| e.within("planner"))?;
    Ok(match settings.backend {
        Backend::Fleet => Box::new(FleetPlanner::new(settings.clone())),
        Backend::Exact => Box::new(ExactPlanner::new(settings.clone())),
        Backend::Highs | Backend::Microlp => Box::new(MilpPlanner::new(settings.clone())),
    })
}
