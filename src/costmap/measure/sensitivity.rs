//! Sensitivity energy: `U = −Σ_rows ‖C(Q_mn) Ψ‖²`, where `c` is most sensitive to
//! `θ`. It needs no Gramian: the approximator evaluates it from `Ψ` at the future steps.
use super::{About, CostMeasure, Evaluation, FilterForm};

pub(super) struct Sensitivity;

impl CostMeasure for Sensitivity {
    fn about(&self) -> About {
        About {
            evaluation: Evaluation::Sensitivity,
            ..About::of_gramian("sensitivity").on_filter(FilterForm::Sensitivity)
        }
    }
}
