//! Persistency of excitation (Assumption 5): `U = −λ_min(W̃_θθ)`, the smallest
//! eigenvalue of the Gramian `G` of (31) on `W̃`'s trailing `N_θ × N_θ` block.
use super::{min_eig_small, About, CostMeasure, Gramian};

pub(super) struct ThetaBlockMinEig;

impl CostMeasure for ThetaBlockMinEig {
    fn about(&self) -> About {
        About::of_gramian("theta_block_min_eig")
    }

    fn value(&self, g: Gramian<'_>) -> Result<f64, String> {
        let (dim, p) = (g.w.nrows(), g.ws.n_theta());
        Ok(-min_eig_small(g.w.submatrix(dim - p, dim - p, p, p))?)
    }
}
