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
//!
//! ## Error bars that hold under model error
//!
//! `Σ_θ` is exact only when the observer's model is. The filter keeps its readings'
//! scores in blocks and reports bars widened where they reject the model
//! ([`super::score_check`]); `θ̂` and `Λ` do not depend on them.
use faer::linalg::solvers::{DenseSolveCore, Solve};
use faer::{Mat, MatRef, Side};

use super::score_check::{ScoreCheck, VarianceFactor};

/// `Λ += M`, `M = Hᵀ S⁻¹ H`, with `S` given by its Cholesky factor; returns `S⁻¹ H`
/// (`m × N_θ`) and `M`.
pub fn add_information(
    info: &mut Mat<f64>,
    h: MatRef<'_, f64>,
    s_llt: &faer::linalg::solvers::Llt<f64>,
) -> (Mat<f64>, Mat<f64>) {
    let sih = s_llt.solve(h);
    let m = h.transpose() * &sih;
    *info += &m;
    (sih, m)
}

/// The leak rates' part of the filter: the information `Λ = Σ_θ⁻¹` of `θ̂` (which the
/// caller keeps).
#[derive(Clone, Debug)]
pub struct ThetaFilter {
    /// `Λ = Σ_θ⁻¹`, `N_θ × N_θ`, in the inverse unit of θ squared.
    pub info: Mat<f64>,
    /// The scores' block sums (`score_check`); `None`: the model's `Σ_θ` is reported.
    pub scores: Option<ScoreCheck>,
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
            scores: None,
        }
    }

    /// The prior standard deviation of parameter `j` alone (`Σ(0)ⱼⱼ = σ²`), before
    /// any update: for parameters in other units than the leak rates
    /// (`current_gain`).
    #[track_caller]
    pub fn set_prior_std(&mut self, j: usize, prior_std: f64) {
        assert!(
            j < self.info.nrows(),
            "parameter {j} of {}",
            self.info.nrows()
        );
        self.info[(j, j)] = 1.0 / (prior_std * prior_std);
    }

    /// As [`Self::new`], reporting error bars checked on the scores' block sums
    /// over blocks of `block_s` seconds, tested at level `alpha` (`score_check`).
    pub fn calibrated(p: usize, prior_std: f64, block_s: f64, alpha: f64) -> Self {
        Self {
            scores: Some(ScoreCheck::new(p, block_s, alpha)),
            ..Self::new(p, prior_std)
        }
    }

    /// The update of the module docs at time `t` (s) for the z-residual `e = y − C ẑ`
    /// (`m`), `H = CΨ` (`m × N_θ`) and the factor of `S`.
    #[track_caller]
    pub fn update(
        &mut self,
        t: f64,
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
        let (sih, mut mk) = add_information(&mut self.info, h, s_llt);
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
        if let Some(sc) = self.scores.as_mut() {
            // b = Hᵀ S⁻¹ e = (S⁻¹H)ᵀ e, beside the update's M = Hᵀ S⁻¹ H.
            let b: Vec<f64> = (0..p)
                .map(|j| (0..m).map(|k| sih[(k, j)] * e[k]).sum())
                .collect();
            // M is symmetric up to round-off; the blocks keep it exactly so.
            for i in 0..p {
                for j in 0..i {
                    let v = 0.5 * (mk[(i, j)] + mk[(j, i)]);
                    mk[(i, j)] = v;
                    mk[(j, i)] = v;
                }
            }
            sc.add(t, &b, mk.as_ref());
        }
        Ok(())
    }

    /// `(λᵢ, νᵢ)` of the error bars (`score_check`); λ = 1, ν = 0 without the score
    /// check or where `Λ` is not positive definite.
    pub fn variance_checks(&self, theta_hat: &[f64]) -> Vec<VarianceFactor> {
        match self.sigma() {
            Some(sigma) => self.checks_at(theta_hat, sigma.as_ref()),
            None => vec![VarianceFactor::NONE; self.info.nrows()],
        }
    }

    fn checks_at(&self, theta_hat: &[f64], sigma: MatRef<'_, f64>) -> Vec<VarianceFactor> {
        match &self.scores {
            Some(sc) => sc.factors(theta_hat, sigma),
            None => vec![VarianceFactor::NONE; self.info.nrows()],
        }
    }

    /// The parameters' origin moved, `θ_new = θ_old − shift` (`current_gain`'s fold):
    /// the score check's past blocks follow.
    #[track_caller]
    pub fn recentre(&mut self, shift: &[f64]) {
        assert_eq!(
            shift.len(),
            self.info.nrows(),
            "shift of {} parameters",
            shift.len()
        );
        if let Some(sc) = self.scores.as_mut() {
            sc.recentre(shift);
        }
    }

    /// `Σ_θ = Λ⁻¹`; `None` where `Λ` is not positive definite.
    pub fn sigma(&self) -> Option<Mat<f64>> {
        self.info.llt(Side::Lower).ok().map(|l| l.inverse())
    }

    /// `σᵢ = sqrt((Σ_θ)ᵢᵢ)` of the model; NaN where `Λ` is not positive definite.
    pub fn model_std(&self) -> Vec<f64> {
        match self.sigma() {
            Some(s) => (0..s.nrows()).map(|i| s[(i, i)].sqrt()).collect(),
            None => vec![f64::NAN; self.info.nrows()],
        }
    }

    /// The reported `σᵢ √λᵢ` where the score test rejects the model and `σᵢ` where it
    /// does not (`score_check`): the model's `σᵢ` without the score check.
    pub fn std(&self, theta_hat: &[f64]) -> Vec<f64> {
        self.bars(theta_hat).std
    }

    /// Every parameter's error bar at `θ̂`, from one `Σ_θ`.
    pub fn bars(&self, theta_hat: &[f64]) -> ThetaBars {
        let p = self.info.nrows();
        let Some(sigma) = self.sigma() else {
            return ThetaBars::model(vec![f64::NAN; p]);
        };
        let model_std: Vec<f64> = (0..p).map(|i| sigma[(i, i)].sqrt()).collect();
        let checks = self.checks_at(theta_hat, sigma.as_ref());
        let alpha = self.scores.as_ref().map_or(1.0, |s| s.alpha);
        ThetaBars {
            std: model_std
                .iter()
                .zip(&checks)
                .map(|(s, c)| s * c.widening(alpha).sqrt())
                .collect(),
            lambda: checks.iter().map(|c| c.lambda).collect(),
            dof: checks.iter().map(|c| c.dof).collect(),
            model_std,
        }
    }
}

/// The error bars of the parameters at one time, in the unit of each: what is
/// reported, the model's own, and the score check between them (`score_check`).
#[derive(Clone, Debug, PartialEq)]
pub struct ThetaBars {
    /// The reported `σᵢ`.
    pub std: Vec<f64>,
    /// The model's own `σᵢ = √(Σ_θ)ᵢᵢ`.
    pub model_std: Vec<f64>,
    /// `λᵢ`, dimensionless (1 without a check).
    pub lambda: Vec<f64>,
    /// `νᵢ`, the effective number of blocks behind `λᵢ` (0 without a check).
    pub dof: Vec<f64>,
}

impl ThetaBars {
    /// The model's bars reported as they are (no score check).
    pub fn model(model_std: Vec<f64>) -> Self {
        let p = model_std.len();
        Self {
            std: model_std.clone(),
            model_std,
            lambda: vec![VarianceFactor::NONE.lambda; p],
            dof: vec![VarianceFactor::NONE.dof; p],
        }
    }

    /// The first `p` parameters' bars (the leak rates, before the gain's).
    pub fn truncate(&mut self, p: usize) {
        for v in [
            &mut self.std,
            &mut self.model_std,
            &mut self.lambda,
            &mut self.dof,
        ] {
            v.truncate(p);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_distr::{Distribution, Normal};

    /// A regression `e = H θ + v`, one reading per second, `H` random, filtered with
    /// `S = s²`; the true noise has standard deviation `k s`. Returns `(λ, θ̂ − θ, σ)`.
    fn regress(k: f64, n: usize, block_s: f64) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let theta = [3.0, -1.0];
        let s = 0.5;
        let noise = Normal::new(0.0, k * s).unwrap();
        let mut f = ThetaFilter::calibrated(2, 100.0, block_s, 0.05);
        let mut th = vec![0.0; 2];
        let s_llt = Mat::from_fn(1, 1, |_, _| s * s).llt(Side::Lower).unwrap();
        for i in 0..n {
            let h = Mat::from_fn(1, 2, |_, _| rng.random_range(-1.0..1.0));
            let e = [h[(0, 0)] * theta[0] + h[(0, 1)] * theta[1] + noise.sample(&mut rng)];
            f.update(i as f64, &mut th, &e, h.as_ref(), &s_llt).unwrap();
        }
        let err = th.iter().zip(theta).map(|(a, b)| a - b).collect();
        (
            f.variance_checks(&th).iter().map(|c| c.lambda).collect(),
            err,
            f.model_std(),
        )
    }

    /// Under the model the variance factor is 1, and with noise `k` times the model's
    /// it is `k²`. 4000 readings in blocks of 10 s give 400 blocks, so `λ` has a
    /// relative standard deviation of `√(2/400) = 7 %`: 25 % is 3.5 of them.
    #[test]
    fn the_variance_factor_measures_how_wrong_the_noise_model_is() {
        for k in [1.0, 3.0] {
            let (lam, err, sd) = regress(k, 4000, 10.0);
            for (i, l) in lam.iter().enumerate() {
                assert!(
                    (l / (k * k) - 1.0).abs() < 0.25,
                    "k = {k}: λ_{i} = {l}, expected {}",
                    k * k
                );
            }
            // The estimate is the least-squares fit whatever the noise: its error is
            // within 4 of the true σ (k times the model's).
            for i in 0..2 {
                assert!(
                    err[i].abs() < 4.0 * k * sd[i],
                    "k = {k}: θ̂_{i} off by {}",
                    err[i]
                );
            }
        }
    }

    /// Errors that stay the same for a whole block (one pass over a mis-placed slick)
    /// are white noise to each reading's χ² but not to the blocks' sums: with an
    /// offset per 10 s block of the reading noise's size, `λ` exceeds 1 by the
    /// block's ten readings' share.
    #[test]
    fn errors_correlated_within_a_block_widen_the_bars() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let s = 0.5;
        let noise = Normal::new(0.0, s).unwrap();
        let mut f = ThetaFilter::calibrated(1, 100.0, 10.0, 0.05);
        let mut th = vec![0.0];
        let s_llt = Mat::from_fn(1, 1, |_, _| s * s).llt(Side::Lower).unwrap();
        let mut offset = 0.0;
        for i in 0..4000 {
            if i % 10 == 0 {
                offset = noise.sample(&mut rng);
            }
            let h = Mat::from_fn(1, 1, |_, _| 1.0);
            let e = [2.0 + offset + noise.sample(&mut rng)];
            f.update(i as f64, &mut th, &e, h.as_ref(), &s_llt).unwrap();
        }
        // Per block of 10 equal-weight readings: Var(Σ v) = 10 s² + 100 s² against the
        // model's 10 s², so λ → 11 (less the share the estimate absorbs).
        let l = f.variance_checks(&th)[0].lambda;
        assert!(l > 8.0 && l < 14.0, "λ = {l}");
    }

    /// A misfit that only moves θ₂ (θ₂ drifts by `δ_b ~ N(0, τ²)` from block to
    /// block) puts score on θ₁ too when their columns are correlated, but not error
    /// on `θ̂₁`. The factors must follow the error of each `θ̂ᵢ`, not its score: they
    /// are compared with the exact variance of the estimate under the true noise,
    /// computed here from the readings' `H` by the batch formula
    /// `Λ⁻¹ (Σₖ hₖhₖᵀ/s² + τ² Σ_b m_b m_bᵀ) Λ⁻¹`, `m_b = Σ_{k∈b} hₖ hₖ₂ / s²`, over its
    /// model value `Λ⁻¹`. 400 blocks give `λ` a relative spread of `√(2/ν)`: the
    /// tolerance is four of them.
    #[test]
    fn the_factors_follow_the_error_of_each_estimate_not_its_score() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let (s, tau, block) = (0.5, 1.0, 10);
        let noise = Normal::new(0.0, s).unwrap();
        let drift = Normal::new(0.0, tau).unwrap();
        let theta = [3.0, -1.0];
        let mut f = ThetaFilter::calibrated(2, 1e4, block as f64, 0.05);
        let mut th = vec![0.0; 2];
        let s_llt = Mat::from_fn(1, 1, |_, _| s * s).llt(Side::Lower).unwrap();
        let mut info = Mat::<f64>::zeros(2, 2);
        let mut meat = Mat::<f64>::zeros(2, 2);
        let mut m_b = [0.0; 2];
        let mut delta = 0.0;
        let n = 4000;
        for k in 0..n {
            if k % block == 0 {
                delta = drift.sample(&mut rng);
            }
            let a: f64 = rng.random_range(-1.0..1.0);
            let b: f64 = rng.random_range(-1.0..1.0);
            let h = [a, a + 0.3 * b];
            let hm = Mat::from_fn(1, 2, |_, j| h[j]);
            let e = [h[0] * theta[0] + h[1] * (theta[1] + delta) + noise.sample(&mut rng)];
            f.update(k as f64, &mut th, &e, hm.as_ref(), &s_llt)
                .unwrap();
            for i in 0..2 {
                m_b[i] += h[i] * h[1] / (s * s);
                for j in 0..2 {
                    info[(i, j)] += h[i] * h[j] / (s * s);
                    meat[(i, j)] += h[i] * h[j] / (s * s);
                }
            }
            if (k + 1) % block == 0 {
                for i in 0..2 {
                    for j in 0..2 {
                        meat[(i, j)] += tau * tau * m_b[i] * m_b[j];
                    }
                }
                m_b = [0.0; 2];
            }
        }
        let sigma = info.llt(Side::Lower).unwrap().inverse();
        let truth = &sigma * &meat * &sigma;
        let checks = f.variance_checks(&th);
        for i in 0..2 {
            let exact = truth[(i, i)] / sigma[(i, i)];
            let c = checks[i];
            let tol = 4.0 * (2.0 / c.dof).sqrt();
            assert!(
                (c.lambda / exact - 1.0).abs() < tol,
                "θ_{}: λ = {}, exact {exact}, ν = {}",
                i + 1,
                c.lambda,
                c.dof
            );
        }
        // The case is one where the scores mislead: the variance factor of each
        // parameter's own score, `Σ_b (B_b − M_b θ̂)ᵢ² / Σ_b (M_b)ᵢᵢ`, exceeds the exact
        // factor of its estimate several times over.
        let sc = f.scores.as_ref().unwrap();
        for i in 0..2 {
            let u2: f64 = sc
                .blocks()
                .iter()
                .map(|(b, m)| (b[i] - m[(i, 0)] * th[0] - m[(i, 1)] * th[1]).powi(2))
                .sum();
            let w: f64 = sc.blocks().iter().map(|(_, m)| m[(i, i)]).sum();
            let exact = truth[(i, i)] / sigma[(i, i)];
            eprintln!(
                "θ_{}: λ {}, score factor {}, exact {exact}",
                i + 1,
                checks[i].lambda,
                u2 / w
            );
            assert!(
                u2 / w > 3.0 * exact,
                "θ_{}: score factor {}, exact {exact}",
                i + 1,
                u2 / w
            );
        }
    }

    /// Replications of a short regression of `n` readings, one a second, in blocks of
    /// 10 s (`n = 300`: 30 blocks, as a 30 min run has of 60 s): `(fraction of bars
    /// widened, ±2σ coverage of the reported bars)` over `reps` runs of two
    /// parameters, noise `k` times the model's.
    fn replicate(k: f64, n: usize, reps: u64) -> (f64, f64) {
        let (s, theta) = (0.5, [3.0, -1.0]);
        let noise = Normal::new(0.0, k * s).unwrap();
        let s_llt = Mat::from_fn(1, 1, |_, _| s * s).llt(Side::Lower).unwrap();
        let (mut widened, mut covered, mut bars) = (0, 0, 0);
        for rep in 0..reps {
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1000 + rep);
            let mut f = ThetaFilter::calibrated(2, 1e4, 10.0, 0.05);
            let mut th = vec![0.0; 2];
            for i in 0..n {
                let a: f64 = rng.random_range(-1.0..1.0);
                let b: f64 = rng.random_range(-1.0..1.0);
                let h = Mat::from_fn(1, 2, |_, j| if j == 0 { a } else { a + b });
                let e = [h[(0, 0)] * theta[0] + h[(0, 1)] * theta[1] + noise.sample(&mut rng)];
                f.update(i as f64, &mut th, &e, h.as_ref(), &s_llt).unwrap();
            }
            let (sd, model) = (f.std(&th), f.model_std());
            for i in 0..2 {
                widened += usize::from(sd[i] > model[i]);
                covered += usize::from((th[i] - theta[i]).abs() <= 2.0 * sd[i]);
                bars += 1;
            }
        }
        (widened as f64 / bars as f64, covered as f64 / bars as f64)
    }

    /// When the model is right the test widens about `α` of the bars (not the 39–47 %
    /// whose `λ` falls above 1 by chance), and the bars cover about 95 %; when the
    /// noise is twice the model's it widens nearly all and restores the coverage
    /// that the model's bars (±2σ of half the true spread: 68 %) lose. 500
    /// replications give 1000 bars: a binomial proportion near 0.05 has a standard
    /// deviation of 0.007 and one near 0.95 of 0.007, so the bounds are about four
    /// of them from the nominal values (and from what `max(1, λ)` would give).
    #[test]
    fn the_score_test_widens_only_where_the_model_is_wrong() {
        // 30 blocks, and 3 (a source crossed three times): the level holds with few
        // blocks too.
        for n in [300, 30] {
            let (w, cov) = replicate(1.0, n, 500);
            eprintln!("model right, {n} readings: widened {w}, coverage {cov}");
            assert!(
                (0.02..=0.09).contains(&w),
                "{n} readings: widened {w} of the bars under the model"
            );
            assert!(
                (0.92..=0.98).contains(&cov),
                "{n} readings: coverage {cov} under the model"
            );
        }
        let (w, cov) = replicate(2.0, 300, 500);
        eprintln!("noise 2x: widened {w}, coverage {cov}");
        assert!(w > 0.95, "widened {w} of the bars with twice the noise");
        assert!(
            (0.90..=0.98).contains(&cov),
            "coverage {cov} with twice the noise"
        );
    }

    /// Moving the parameters' origin (the current gain's fold) with `θ̂` leaves the
    /// factors as they were: the residuals `e − H θ` do not depend on the origin.
    #[test]
    fn recentring_with_the_estimate_leaves_the_factors() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let s = 0.5;
        let noise = Normal::new(0.0, 2.0 * s).unwrap();
        let mut f = ThetaFilter::calibrated(2, 100.0, 10.0, 0.05);
        let mut th = vec![0.0; 2];
        let s_llt = Mat::from_fn(1, 1, |_, _| s * s).llt(Side::Lower).unwrap();
        for i in 0..200 {
            let h = Mat::from_fn(1, 2, |_, _| rng.random_range(-1.0..1.0));
            let e = [h[(0, 0)] * 3.0 - h[(0, 1)] + noise.sample(&mut rng)];
            f.update(i as f64, &mut th, &e, h.as_ref(), &s_llt).unwrap();
        }
        let before = f.variance_checks(&th);
        let shift = [0.7, -0.2];
        f.recentre(&shift);
        let moved: Vec<f64> = th.iter().zip(shift).map(|(t, d)| t - d).collect();
        let after = f.variance_checks(&moved);
        for i in 0..2 {
            // Round-off of sums of a few hundred terms of size 1e2.
            assert!(
                (before[i].lambda - after[i].lambda).abs() < 1e-9 * before[i].lambda,
                "{before:?} against {after:?}"
            );
            assert_eq!(before[i].dof, after[i].dof);
        }
        assert!(
            before[0].lambda > 1.5,
            "twice the noise: λ = {}",
            before[0].lambda
        );
    }
}
