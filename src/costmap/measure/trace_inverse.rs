//! A-optimal: `U = tr((W̃ + Π)⁻¹) = ‖L⁻¹‖²_F` from the Cholesky factor.
use super::{About, CostMeasure, Gramian};

pub(super) struct TraceInverse;

impl CostMeasure for TraceInverse {
    fn about(&self) -> About {
        About::of_posterior("trace_inverse")
    }

    fn value(&self, g: Gramian<'_>) -> Result<f64, String> {
        g.ws.trace_of_inverse(g.w, g.prior)
    }
}
