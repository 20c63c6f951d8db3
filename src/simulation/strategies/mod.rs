//! Concrete strategies.
mod adaptive;
mod baselines;

pub use adaptive::{Adaptive, CostSource, GramianCost, RandomCost};
pub use baselines::{Circular, Lawnmower, StaticSensors};
