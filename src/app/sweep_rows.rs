//! The rows of a sweep: one per (strategy, seed) run in `runs.csv`, its wall-clock
//! facts in `timing.csv`, and the metric names the summary and the box plots use.
use serde::Serialize;

use crate::simulation::RunSummary;

/// One row of `runs.csv`: the summary of one (strategy, seed) run.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SweepRow {
    pub strategy: String,
    pub seed: u64,
    pub theta_error_integral: f64,
    pub concentration_error_integral: f64,
    pub chi3_error_integral: f64,
    pub theta_error_t100: Option<f64>,
    pub theta_error_t300: Option<f64>,
    pub concentration_error_t100: Option<f64>,
    pub concentration_error_t300: Option<f64>,
    /// `RunSummary::theta_time_to_10pct_all`, s.
    pub theta_time_to_10pct_all: Option<f64>,
    /// `RunSummary::theta_coverage_t600`, a fraction.
    pub theta_coverage_t600: Option<f64>,
    /// `RunSummary::theta_coverage_end`, a fraction.
    pub theta_coverage_end: Option<f64>,
    pub plans: usize,
    pub plans_optimal: usize,
    pub plans_failed: usize,
    pub limit_steps: usize,
    pub final_theta_hat: Vec<f64>,
}

/// One row of `timing.csv` (wall-clock facts, not reproducible).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TimingRow {
    pub strategy: String,
    pub seed: u64,
    pub wall_seconds: f64,
    pub plan_seconds_mean: f64,
    pub plan_seconds_max: f64,
    /// The seed whose run was copied to this one (seed-independent pairs), if any.
    pub copied_from_seed: Option<u64>,
}

/// The metrics of `summary.csv` and the box plots, in `runs.csv` column order.
pub const METRICS: [&str; 10] = [
    "theta_error_integral",
    "concentration_error_integral",
    "chi3_error_integral",
    "theta_error_t100",
    "theta_error_t300",
    "concentration_error_t100",
    "concentration_error_t300",
    "theta_time_to_10pct_all",
    "theta_coverage_t600",
    "theta_coverage_end",
];

/// Metrics with a box plot `box_<metric>.png`.
pub const BOX_METRICS: [&str; 3] = [
    "theta_error_integral",
    "concentration_error_integral",
    "chi3_error_integral",
];

impl SweepRow {
    pub(crate) fn from_summary(strategy: &str, seed: u64, s: &RunSummary) -> Self {
        Self {
            strategy: strategy.into(),
            seed,
            theta_error_integral: s.theta_error_integral,
            concentration_error_integral: s.concentration_error_integral,
            chi3_error_integral: s.chi3_error_integral,
            theta_error_t100: s.theta_error_t100,
            theta_error_t300: s.theta_error_t300,
            concentration_error_t100: s.concentration_error_t100,
            concentration_error_t300: s.concentration_error_t300,
            theta_time_to_10pct_all: s.theta_time_to_10pct_all,
            theta_coverage_t600: s.theta_coverage_t600,
            theta_coverage_end: s.theta_coverage_end,
            plans: s.plans,
            plans_optimal: s.plans_optimal,
            plans_failed: s.plans_failed,
            limit_steps: s.limit_steps,
            final_theta_hat: s.final_theta_hat.clone(),
        }
    }

    /// The value of a metric of [`METRICS`].
    pub fn metric(&self, name: &str) -> Option<f64> {
        match name {
            "theta_error_integral" => Some(self.theta_error_integral),
            "concentration_error_integral" => Some(self.concentration_error_integral),
            "chi3_error_integral" => Some(self.chi3_error_integral),
            "theta_error_t100" => self.theta_error_t100,
            "theta_error_t300" => self.theta_error_t300,
            "concentration_error_t100" => self.concentration_error_t100,
            "concentration_error_t300" => self.concentration_error_t300,
            "theta_time_to_10pct_all" => self.theta_time_to_10pct_all,
            "theta_coverage_t600" => self.theta_coverage_t600,
            "theta_coverage_end" => self.theta_coverage_end,
            _ => None,
        }
    }
}
