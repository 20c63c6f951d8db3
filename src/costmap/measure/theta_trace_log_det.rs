//! `(1 − β) Û_θ + β Û_logdet` (issue #9): the normalised blend of
//! [`super::theta_posterior_trace`] and [`super::log_det`], both from one Cholesky
//! factor (module docs of [`super`]); `β = costmap.blend_weight`.
use super::{About, CostMeasure, Evaluation, FilterForm};

pub(super) struct ThetaTraceLogDet;

impl CostMeasure for ThetaTraceLogDet {
    fn about(&self) -> About {
        About {
            evaluation: Evaluation::TraceAndLogDet,
            ..About::of_posterior("theta_trace_log_det").on_filter(FilterForm::Blend)
        }
    }
}
