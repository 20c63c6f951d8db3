//! The sampling strategy: how the UAV references come about. The closed loop asks a
//! strategy for initial references at `t = 0` and lets it replace them at every
//! planner tick `t = k D_t`; it never knows what stands behind them.
use crate::estimation::Covariance;
use std::sync::Arc;

use faer::Mat;

use crate::costmap::Area;
use crate::planning::PlanStatus;
use crate::process::ProcessModel;
use crate::sensing::MeasurementMatrix;
use crate::vehicle::{Reference, UavState};

/// How the sensors move.
pub enum Motion {
    /// Sensors fixed at these positions, no dynamics (the static baseline).
    Fixed(Vec<[f64; 2]>),
    /// UAVs that track references with the controller (15).
    Tracking,
}

/// What a strategy may look at when it replans.
pub struct PlanContext<'a> {
    pub t: f64,
    pub model: &'a ProcessModel,
    pub uavs: &'a [UavState],
    /// The references in force, one per UAV.
    pub references: &'a [Arc<dyn Reference>],
    /// Measurements taken since `max(0, t − T_H)`: `(τ, C(q(τ)))` every quadrature step.
    pub past: &'a [(f64, MeasurementMatrix)],
    /// The observer's `P₃` at `t₀ = max(0, t − T_H)` (the prior at the Gramian's
    /// reference time) as a dense matrix, for the Gramian engine.
    pub prior_p3: Option<&'a Mat<f64>>,
    /// The same `P₃(t₀)` in its own representation, for the filter engine.
    pub prior_cov: Option<&'a dyn Covariance>,
    /// `Σ_θ(t₀)⁻¹`, the estimator's information about θ at `t₀` (under
    /// `observer.theta_update = "kalman"`; `None`: the map's fixed prior).
    pub prior_theta_information: Option<&'a Mat<f64>>,
    /// The observer's `P₃(t)` and `Ψ(t)` now.
    pub p3: &'a dyn Covariance,
    pub psi: &'a Mat<f64>,
}

/// What a replan did, for the record.
#[derive(Clone, Debug, Default)]
pub struct PlanEvent {
    pub status: Option<PlanStatus>,
    /// Wall time of cost map and plan, s.
    pub cost_seconds: f64,
    pub plan_seconds: f64,
    /// Where the plans came from (`None`: no plan was made).
    pub source: Option<crate::planning::PlanSource>,
    /// The planned areas per UAV, steps 1..N_H.
    pub plans: Vec<Vec<Area>>,
    /// Diagnostic of the cost map (e.g. the range of σ_min).
    pub note: String,
    /// The raw cost map `U_kmn` the plan was made on.
    pub cost: Option<crate::costmap::CostMap>,
}

#[derive(Debug, thiserror::Error)]
pub enum StrategyError {
    #[error("strategy {strategy}: {reason}")]
    Setup { strategy: String, reason: String },
}

pub trait Strategy: Send {
    fn name(&self) -> &str;
    fn motion(&self) -> Motion;
    /// References from `t = 0` given the initial UAV states.
    fn initial_references(
        &mut self,
        uavs: &[UavState],
    ) -> Result<Vec<Arc<dyn Reference>>, StrategyError>;
    /// Called at every planner tick; may replace references in `refs`. A failed plan is
    /// a status in the event, not an error: the UAVs keep their references.
    fn replan(
        &mut self,
        _ctx: &PlanContext<'_>,
        _refs: &mut Vec<Arc<dyn Reference>>,
    ) -> Option<PlanEvent> {
        None
    }
}
