//! The bias part of the two-stage (bias-separated) Kalman filter (Friedland 1969),
//! shared by the observer's `kalman` θ update (`observer`) and the filter cost
//! engine's window prior (`costmap::filter::window`).
//!
//! The augmented state `(c, θ)`, `θ̇ = 0`, is carried as `c = z + Ψ θ` with `z ⊥ θ`:
//! the bias-free filter `(ẑ, P_z)` is the observer's (23), (33)–(34), `Ψ` its
//! sensitivity (20), and the leak rates have the information `Λ = Σ_θ⁻¹` and the
//! estimate `θ̂`. A reading set `y = C c + v`, `v ~ N(0, R)`, has the z-residual
//! `e = y − C ẑ` with covariance `S = C P_z Cᵀ + R`, and `e = H θ + (noise of
//! covariance S)` with `H = C Ψ`. The exact update of the augmented filter is then,
//! with `Ψ`, `ẑ`, `P_z` taken *before* their own update,
//!
//! ```text
//! Λ  ← Λ + Hᵀ S⁻¹ H
//! θ̂  ← θ̂ + Λ⁻¹ Hᵀ S⁻¹ (e − H θ̂)          (the gain Σ_θ Hᵀ (H Σ_θ Hᵀ + S)⁻¹, in information form)
//! ẑ  ← ẑ + K e,   Ψ ← Ψ − K H,   P_z ← P_z − K S Kᵀ,   K = P_z Cᵀ S⁻¹
//! ```
//!
//! and the joint covariance is `[[P_z + Ψ Σ_θ Ψᵀ, Ψ Σ_θ], [Σ_θ Ψᵀ, Σ_θ]]`. Between
//! readings `Λ` and `θ̂` do not move (`θ` is constant; `Ψ` carries the cross-covariance
//! with the flow). The information form keeps a prior of any size exact and costs one
//! `N_θ × N_θ` Cholesky factorisation per update.
use faer::linalg::solvers::{DenseSolveCore, Solve};
use faer::{Mat, MatRef, Side};

/// `Λ += Hᵀ S⁻¹ H`, with `S` given by its Cholesky factor; returns `S⁻¹ H` (`m × N_θ`).
pub fn add_information(
    info: &mut Mat<f64>,
    h: MatRef<'_, f64>,
    s_llt: &faer::linalg::solvers::Llt<f64>,
) -> Mat<f64> {
    let sih = s_llt.solve(h);
    *info += h.transpose() * &sih;
    sih
}

/// The leak rates' part of the filter: the information `Λ = Σ_θ⁻¹` of `θ̂` (which the
/// caller keeps).
#[derive(Clone, Debug)]
pub struct ThetaFilter {
    /// `Λ = Σ_θ⁻¹`, `N_θ × N_θ`, in the inverse unit of θ squared.
    pub info: Mat<f64>,
}

/// The θ update failed: `Λ` lost positive definiteness (round-off on a prior of
/// a very different scale than the information).
#[derive(Debug, Clone, PartialEq)]
pub struct NotPositiveDefinite;

impl ThetaFilter {
    /// `Σ_θ(0) = σ² I` for `p` leak rates.
    pub fn new(p: usize, prior_std: f64) -> Self {
        let w = 1.0 / (prior_std * prior_std);
        Self {
            info: Mat::from_fn(p, p, |a, b| if a == b { w } else { 0.0 }),
        }
    }

    /// The update of the module docs for the z-residual `e = y − C ẑ` (`m`), `H = CΨ`
    /// (`m × N_θ`) and the factor of `S`.
    #[track_caller]
    pub fn update(
        &mut self,
        theta_hat: &mut [f64],
        e: &[f64],
        h: MatRef<'_, f64>,
        s_llt: &faer::linalg::solvers::Llt<f64>,
    ) -> Result<(), NotPositiveDefinite> {
        let (m, p) = (h.nrows(), h.ncols());
        assert_eq!(e.len(), m, "e has {} entries, H {m} rows", e.len());
        assert_eq!(
            p,
            theta_hat.len(),
            "H has {p} columns, θ̂ {} entries",
            theta_hat.len()
        );
        let sih = add_information(&mut self.info, h, s_llt);
        // g = Hᵀ S⁻¹ (e − H θ̂) = (S⁻¹H)ᵀ (e − H θ̂).
        let mut g = Mat::<f64>::zeros(p, 1);
        for k in 0..m {
            let r = e[k] - (0..p).map(|j| h[(k, j)] * theta_hat[j]).sum::<f64>();
            for j in 0..p {
                g[(j, 0)] += sih[(k, j)] * r;
            }
        }
        let llt = self
            .info
            .llt(Side::Lower)
            .map_err(|_| NotPositiveDefinite)?;
        let d = llt.solve(g.as_ref());
        for j in 0..p {
            theta_hat[j] += d[(j, 0)];
        }
        Ok(())
    }

    /// `Σ_θ = Λ⁻¹`; `None` where `Λ` is not positive definite.
    pub fn sigma(&self) -> Option<Mat<f64>> {
        self.info.llt(Side::Lower).ok().map(|l| l.inverse())
    }

    /// `σᵢ = sqrt((Σ_θ)ᵢᵢ)`; NaN where `Λ` is not positive definite.
    pub fn std(&self) -> Vec<f64> {
        match self.sigma() {
            Some(s) => (0..s.nrows()).map(|i| s[(i, i)].sqrt()).collect(),
            None => vec![f64::NAN; self.info.nrows()],
        }
    }
}
