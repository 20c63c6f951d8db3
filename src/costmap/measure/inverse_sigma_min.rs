//! (40) as written: `U = 1/σ_min(W̃)`, from the spectrum of `W̃` (module docs of
//! [`super`] on why `σ_min = min |λ_i|`). The map's diagnostics report its range.
use super::{About, CostMeasure, Gramian};

pub(super) struct InverseSigmaMin;

impl CostMeasure for InverseSigmaMin {
    fn about(&self) -> About {
        About {
            wants_spectrum: true,
            ..About::of_gramian("inverse_sigma_min")
        }
    }

    fn value(&self, g: Gramian<'_>) -> Result<f64, String> {
        let s = match g.spectrum {
            Some(s) => s,
            None => g.ws.spectrum(g.w)?,
        };
        Ok(1.0 / s.sigma_min)
    }
}
