//! Error bars that hold under model error: the score check of the two-stage filter's
//! leak rates (`estimation::two_stage`).
//!
//! `Σ_θ` is exact only when the observer's model is: a forecast current, a frozen
//! limiter or oil already on the water at `t = 0` make it overconfident. The filter
//! therefore checks its fit against its readings, as a regression checks its
//! covariance against its residuals. Under the model the z-residuals are a regression
//! on θ, `e_k = H_k θ + ε_k` with `ε_k ~ N(0, S_k)` independent (the innovations of the
//! bias-free filter), and `θ̂` is its generalised least-squares fit with the prior. Its
//! scores at the fit, `s_k = H_kᵀ S_k⁻¹ (e_k − H_k θ̂) = b_k − M_k θ̂` with
//! `b_k = H_kᵀ S_k⁻¹ e_k` and `M_k = H_kᵀ S_k⁻¹ H_k`, are what the readings still say
//! about θ.
//!
//! Model errors are correlated in time (one pass over a plume sees one mis-placed
//! slick), so the scores are summed over blocks of `block_s` seconds: the filter keeps
//! `B_b = Σ_block b_k` and `M_b = Σ_block M_k` (`N_θ + N_θ²` numbers a block), from which
//! `S_b = B_b − M_b θ̂` follows at any later `θ̂`.
//!
//! A score is not an error, though: `θ̂ − θ ≈ Σ_θ Σ_b S_b(θ)`, so a misfit that looks
//! like a change of θ₃ alone puts score on θ₁ wherever their columns overlap (ship C's
//! plume beside ship A's) and none on `θ̂₁`. The variance factor of `θ̂ᵢ` is therefore
//! taken on the scores mapped to its error, as the cluster-robust (sandwich,
//! Liang–Zeger 1986) covariance `Σ_θ (Σ_b S_b S_bᵀ) Σ_θ` does, over its value under the
//! model. With the prior, `E[S_b S_bᵀ] = M_b − M_b Σ_θ M_b` there (the fit absorbs part
//! of each block: the leverage), so
//!
//! ```text
//! a_b = (Σ_θ S_b)ᵢ,   v_b = (Σ_θ (M_b − M_b Σ_θ M_b) Σ_θ)ᵢᵢ,
//! λᵢ = Σ_b a_b² / Σ_b v_b,   νᵢ = (Σ_b v_b)² / Σ_b v_b²
//! ```
//!
//! over the closed blocks, with the current `θ̂` and `Σ_θ`: `E[λᵢ] = 1` under the model,
//! and `νᵢ λᵢ` is spread about as `χ²` on `νᵢ` degrees of freedom (Satterthwaite's
//! effective number of blocks: a few where a source was crossed a few times).
//!
//! The reported standard deviation is `σᵢ √λᵢ` where the data reject the model,
//! `νᵢ λᵢ > χ²_{νᵢ}(1 − α)`, and the model's `σᵢ` where they do not: never tighter than
//! the model's, and no wider when the model is right but for the test's false alarms
//! (`α`, `observer.score_test_alpha`). Widening by `max(1, λᵢ)` instead would widen
//! every bar whose `λᵢ` fell above 1 by chance: `P(χ²_ν > ν)`, 39 % of them at 3 blocks
//! and 47 % at 30. `θ̂` and `Λ`, and so the estimate and the cost map's prior, do not
//! change.
//!
//! The current gain's fold (`estimation::current_gain`) moves its parameters' origin
//! after every step; [`super::two_stage::ThetaFilter::recentre`] moves the stored `B_b`
//! with it, so that `e − H θ` and the factors stay the same.
use faer::{Mat, MatRef};
use statrs::distribution::{ChiSquared, ContinuousCDF};

/// Batch sums of the readings' scores over blocks of `block_s` seconds (module docs).
#[derive(Clone, Debug)]
pub struct ScoreCheck {
    /// Block length, s.
    pub block_s: f64,
    /// `α`, the score test's false-alarm probability (module docs).
    pub alpha: f64,
    /// Start of the open block, s; `None` before the first update.
    start: Option<f64>,
    /// `B` (unit of θ⁻¹) and `M` (θ⁻², `N_θ × N_θ`) of the open block.
    b: Vec<f64>,
    m: Mat<f64>,
    /// `(B_b, M_b)` of the closed blocks: `N_θ + N_θ²` numbers a block, a few kB an
    /// hour at one block a minute.
    closed: Vec<(Vec<f64>, Mat<f64>)>,
}

/// The variance check of one parameter's error bar (module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VarianceFactor {
    /// `λᵢ`, dimensionless: 1 in expectation under the model.
    pub lambda: f64,
    /// `νᵢ`, its effective number of blocks: `λᵢ` is spread as `χ²_ν / ν` under
    /// the model.
    pub dof: f64,
}

impl VarianceFactor {
    /// No check: no block yet, or no score check at all (`λ = 1`, `ν = 0`).
    pub const NONE: Self = Self {
        lambda: 1.0,
        dof: 0.0,
    };

    /// Whether the data reject the model's bar at level `alpha`: `ν λ` above the
    /// `1 − α` quantile of `χ²_ν` (module docs). Never with no block (`ν = 0`).
    pub fn rejects(&self, alpha: f64) -> bool {
        if !(self.dof > 0.0 && self.lambda.is_finite()) {
            return false;
        }
        match ChiSquared::new(self.dof) {
            Ok(chi2) => self.dof * self.lambda > chi2.inverse_cdf(1.0 - alpha),
            Err(_) => false,
        }
    }

    /// The factor applied to the model's variance: `λ` where the test rejects the
    /// model, 1 where it does not.
    pub fn widening(&self, alpha: f64) -> f64 {
        if self.rejects(alpha) {
            self.lambda.max(1.0)
        } else {
            1.0
        }
    }
}

impl ScoreCheck {
    pub fn new(p: usize, block_s: f64, alpha: f64) -> Self {
        Self {
            block_s,
            alpha,
            start: None,
            b: vec![0.0; p],
            m: Mat::zeros(p, p),
            closed: Vec::new(),
        }
    }

    /// Add one update's `b = Hᵀ S⁻¹ e` and `M = Hᵀ S⁻¹ H` at time `t`, closing the
    /// open block first when `t` is `block_s` or more past its start.
    pub(super) fn add(&mut self, t: f64, b: &[f64], m: MatRef<'_, f64>) {
        match self.start {
            Some(t0) if t - t0 >= self.block_s - 1e-9 => {
                self.close();
                self.start = Some(t);
            }
            None => self.start = Some(t),
            _ => {}
        }
        for i in 0..b.len() {
            self.b[i] += b[i];
        }
        self.m += m;
    }

    fn close(&mut self) {
        let p = self.b.len();
        let b = std::mem::replace(&mut self.b, vec![0.0; p]);
        let m = std::mem::replace(&mut self.m, Mat::zeros(p, p));
        self.closed.push((b, m));
    }

    /// The parameters' origin moved: `θ_new = θ_old − shift` (`current_gain`'s
    /// fold). `e − H θ` is unchanged when `B` takes `− M shift`.
    pub(super) fn recentre(&mut self, shift: &[f64]) {
        let p = shift.len();
        let move_b = |b: &mut Vec<f64>, m: &Mat<f64>| {
            for i in 0..p {
                b[i] -= (0..p).map(|j| m[(i, j)] * shift[j]).sum::<f64>();
            }
        };
        for (b, m) in self.closed.iter_mut() {
            move_b(b, m);
        }
        move_b(&mut self.b, &self.m);
    }

    /// `(B_b, M_b)` of the closed blocks, oldest first.
    pub(crate) fn blocks(&self) -> &[(Vec<f64>, Mat<f64>)] {
        &self.closed
    }

    /// `(λᵢ, νᵢ)` over the closed blocks at `θ̂` with `Σ_θ` (module docs): λ = 1,
    /// ν = 0 where θᵢ has had no information yet.
    pub fn factors(&self, theta_hat: &[f64], sigma: MatRef<'_, f64>) -> Vec<VarianceFactor> {
        let p = self.b.len();
        let (mut a2, mut v, mut v2) = (vec![0.0; p], vec![0.0; p], vec![0.0; p]);
        for (b, m) in &self.closed {
            // S_b = B_b − M_b θ̂; a_b = Σ_θ S_b; v_b = diag(Σ_θ (M_b − M_b Σ_θ M_b) Σ_θ).
            let s_b = Mat::from_fn(p, 1, |i, _| {
                b[i] - (0..p).map(|j| m[(i, j)] * theta_hat[j]).sum::<f64>()
            });
            let a = sigma * &s_b;
            let x = sigma * m;
            let xs = &x * sigma;
            let xxs = &x * &xs;
            for i in 0..p {
                let vb = xs[(i, i)] - xxs[(i, i)];
                a2[i] += a[(i, 0)] * a[(i, 0)];
                v[i] += vb;
                v2[i] += vb * vb;
            }
        }
        (0..p)
            .map(|i| {
                if v[i] > 0.0 {
                    VarianceFactor {
                        lambda: a2[i] / v[i],
                        dof: v[i] * v[i] / v2[i],
                    }
                } else {
                    VarianceFactor::NONE
                }
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The test's threshold is the `χ²_ν(0.95)` quantile of the tables (Abramowitz
    /// and Stegun, Table 26.8, to the 4 digits given): the bar is kept just below it
    /// and widened just above.
    #[test]
    fn the_test_rejects_above_the_tabulated_chi_square_quantile() {
        for (nu, q) in [(1.0, 3.8415), (3.0, 7.8147), (10.0, 18.3070)] {
            let at = |x: f64| VarianceFactor {
                lambda: x / nu,
                dof: nu,
            };
            assert!(!at(q * 0.999).rejects(0.05), "ν = {nu}: kept below {q}");
            assert!(at(q * 1.001).rejects(0.05), "ν = {nu}: widened above {q}");
            assert_eq!(at(q * 0.999).widening(0.05), 1.0);
            assert_eq!(at(q * 1.001).widening(0.05), q * 1.001 / nu);
        }
        let none = VarianceFactor {
            lambda: 50.0,
            dof: 0.0,
        };
        assert!(!none.rejects(0.05), "no block, no test");
    }
}
