//! `U = tr((W̃ + Π)⁻¹)_θθ = ‖L_θθ⁻¹‖²_F`: the leak rates' predicted posterior
//! variance, from the trailing block of the Cholesky factor (module docs of [`super`]).
use super::{About, CostMeasure, FilterForm, Gramian};

pub(super) struct ThetaPosteriorTrace;

impl CostMeasure for ThetaPosteriorTrace {
    fn about(&self) -> About {
        About::of_posterior("theta_posterior_trace").on_filter(FilterForm::ThetaTrace)
    }

    fn value(&self, g: Gramian<'_>) -> Result<f64, String> {
        Ok(g.ws.theta_trace_and_log_det(g.w, g.prior)?.0)
    }
}
