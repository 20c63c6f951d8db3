//! The rows of a sweep: one per (strategy, seed) run in `runs.csv`, its wall-clock
//! facts in `timing.csv`; the metrics are [`Metric`]'s.
use serde::Serialize;

use crate::simulation::{Metric, RunSummary};

/// One row of `runs.csv`: the summary of one (strategy, seed) run.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SweepRow {
    pub strategy: String,
    pub seed: u64,
    /// The value of each of [`Metric::all`], in that order.
    pub metrics: Vec<Option<f64>>,
    pub plans: usize,
    pub plans_optimal: usize,
    pub plans_failed: usize,
    pub limit_steps: usize,
    pub final_theta_hat: Vec<f64>,
    /// `σ(θ̂ᵢ)` at the end as reported, and the model's own (`RunSummary`), g s⁻¹:
    /// with `final_theta_hat` and the truth they give each run's scaled errors.
    pub final_theta_std: Vec<f64>,
    pub final_theta_model_std: Vec<f64>,
    /// The estimated gain `[k_r, k_i]` on the observer's current at the end
    /// (`observer.current_gain_std`), dimensionless; empty where it is not estimated.
    pub final_current_gain: Vec<f64>,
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

impl SweepRow {
    pub(crate) fn from_summary(strategy: &str, seed: u64, s: &RunSummary) -> Self {
        Self {
            strategy: strategy.into(),
            seed,
            metrics: Metric::all().iter().map(|m| m.of(s)).collect(),
            plans: s.plans,
            plans_optimal: s.plans_optimal,
            plans_failed: s.plans_failed,
            limit_steps: s.limit_steps,
            final_theta_hat: s.final_theta_hat.clone(),
            final_theta_std: s.final_theta_std.clone(),
            final_theta_model_std: s.final_theta_model_std.clone(),
            final_current_gain: s.final_current_gain.map_or_else(Vec::new, |k| k.to_vec()),
        }
    }

    /// The value of metric `m` (`None` where the run did not reach it).
    pub fn metric(&self, m: Metric) -> Option<f64> {
        let i = Metric::all().iter().position(|x| *x == m)?;
        self.metrics.get(i).copied().flatten()
    }
}
