//! D-optimal: `U = −log det(W̃ + Π) = −2 Σ log L_ii` from the Cholesky factor
//! `W̃ + Π = L Lᵀ`.
use super::{About, CostMeasure, FilterForm, Gramian};

pub(super) struct LogDet;

impl CostMeasure for LogDet {
    fn about(&self) -> About {
        About::of_posterior("log_det").on_filter(FilterForm::LogDet)
    }

    fn value(&self, g: Gramian<'_>) -> Result<f64, String> {
        Ok(g.ws.theta_trace_and_log_det(g.w, g.prior)?.1)
    }
}
