//! The closed-loop mission simulation: strategy, UAVs, measurements, observer and
//! planner on one timeline.
mod assimilator;
mod closed_loop;
mod metric;
mod observe;
mod record;
pub mod strategies;
mod strategy;
pub(crate) mod theta_info;

pub use assimilator::{Assimilator, Readings, DENSE_PRIOR_MAX_STATES};
pub use closed_loop::{run, RunOptions, SimulationError};
pub use metric::Metric;
pub use observe::{Observe, ProgressObserver};
pub use record::{RunInfo, RunSummary, Snapshot, StepRecord, StepTruth};
pub use strategy::{Motion, PlanContext, PlanEvent, Strategy, StrategyError};
