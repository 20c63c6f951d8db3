//! `U = 1/λ_min(W̃ + Π)`: (40) on the predicted posterior information, which the
//! prior keeps positive definite.
use super::{About, CostMeasure, Gramian};

pub(super) struct InverseSigmaMinPrior;

impl CostMeasure for InverseSigmaMinPrior {
    fn about(&self) -> About {
        About::of_posterior("inverse_sigma_min_prior")
    }

    fn value(&self, g: Gramian<'_>) -> Result<f64, String> {
        let lmin = g.ws.min_eigenvalue_of_sum(g.w, g.prior)?;
        if lmin > 0.0 {
            Ok(1.0 / lmin)
        } else {
            Err(format!("λ_min(W̃ + Π) = {lmin:e} is not positive"))
        }
    }
}
