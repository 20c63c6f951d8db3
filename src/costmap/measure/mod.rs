//! From an extended Gramian `W̃` (`N × N`, symmetric positive semi-definite, `θ` last)
//! to a cost `U` (lower is better; the planner minimises (42)).
//!
//! With the prior information `Π = blkdiag(P₃⁻¹, I/σ_θ²)` and `M = W̃ + Π`:
//!
//! | [`Measure`]            | `U`                                   | how                      |
//! |------------------------|---------------------------------------|--------------------------|
//! | `InverseSigmaMin`      | `1/σ_min(W̃)` (40)                     | eigenvalues of `W̃`       |
//! | `InverseSigmaMinPrior` | `1/λ_min(M)`                          | eigenvalues of `M`       |
//! | `LogDet`               | `−log det M = −2 Σ log L_ii`          | Cholesky `M = L Lᵀ`      |
//! | `TraceInverse`         | `tr M⁻¹ = ‖L⁻¹‖²_F`                   | Cholesky, `L⁻¹`          |
//! | `ThetaBlockMinEig`     | `−λ_min(W̃_θθ)`                        | `N_θ × N_θ` eigenvalues  |
//! | `ThetaPosteriorTrace`  | `tr (M⁻¹)_θθ = ‖L_θθ⁻¹‖²_F`           | Cholesky                 |
//! | `Sensitivity`          | `−Σ_rows ‖C(Q_mn) Ψ‖²`                 | no Gramian (approximator)|
//! | `ThetaTraceLogDet`     | `(1−β) Û_θ + β Û_logdet`              | one Cholesky, two maps   |
//!
//! `ThetaTraceLogDet` blends `ThetaPosteriorTrace` (what the observer will learn about
//! `θ`) with `LogDet` (what it will learn about the whole `(c, θ)`): each of the two maps
//! is first normalised to `[0, 1]` over all `(k, m, n)` (the `Û`, as
//! [`crate::costmap::CostMap::normalized`]), so that `β = blend_weight` is
//! dimensionless. Both terms come from the same factor `L`.
//!
//! `(M⁻¹)_θθ` is the inverse of the Schur complement `M_θθ − M_θc M_cc⁻¹ M_cθ`, which
//! equals `L_θθ L_θθᵀ` for the trailing `N_θ × N_θ` block of the Cholesky factor, so one
//! factorisation gives it. `W̃_θθ` is the persistency-of-excitation Gramian `G` of (31)
//! (Theorem 2's proof: `W̃` has `W` (32) and `G` on its diagonal).
//!
//! **(40) as written.** `W̃` is symmetric, so its singular values are the moduli of
//! its eigenvalues: `σ_min = min_i |λ_i|`, taken literally. A PSD matrix's round-off
//! eigenvalues are of size `N ε σ_max` with either sign; `|λ|` keeps them as the tiny
//! positive numbers a direct SVD would return, so `1/σ_min` is finite (and meaningless:
//! see the numerical rank in the diagnostics). Only an exactly zero `σ_min` gives `+∞`,
//! which [`crate::costmap::CostMap::normalized`] maps to the worst cost 1.
//!
//! **Numerical rank.** `#{i : |λ_i| > N ε σ_max}`, the usual SVD rank tolerance.
use faer::diag::Diag;
use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::cholesky::llt::factor::{cholesky_in_place, cholesky_in_place_scratch};
use faer::linalg::evd::{self_adjoint_evd, self_adjoint_evd_scratch, ComputeEigenvectors};
use faer::linalg::triangular_inverse::invert_lower_triangular;
use faer::{Mat, MatRef, Par};

use super::settings::Measure;

mod inverse_sigma_min;
mod inverse_sigma_min_prior;
mod log_det;
mod sensitivity;
mod theta_block_min_eig;
mod theta_posterior_trace;
mod theta_trace_log_det;
mod trace_inverse;

/// Spectrum summary of one `W̃`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Spectrum {
    /// `σ_min = min |λ_i|`.
    pub sigma_min: f64,
    /// `σ_max = max |λ_i|`.
    pub sigma_max: f64,
    /// `#{|λ_i| > N ε σ_max}`.
    pub rank: usize,
}

/// How the Gramian engine turns one area's `W̃` into `U` for a measure.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Evaluation {
    /// One value per `(area, step)` from [`CostMeasure::value`].
    Value,
    /// No Gramian: `U` from the observer's sensitivities `Ψ` (the approximator's
    /// `sensitivity_values`).
    Sensitivity,
    /// Two values per `(area, step)`, `tr (M⁻¹)_θθ` and `−log det M` from one Cholesky
    /// factor, blended after each map is normalised ([`super::CostMap::blend`]).
    TraceAndLogDet,
}

/// What the filter engine (`costmap::filter`) computes for a measure: the leak-rate
/// posterior trace `tr(Σ_θ)`, the log-determinant, their blend, or the sensitivity.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FilterForm {
    ThetaTrace,
    LogDet,
    /// `(1 − β)·Û(tr) + β·Û(log det)` of [`Measure::ThetaTraceLogDet`].
    Blend,
    Sensitivity,
}

/// A measure's properties ([`CostMeasure::about`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct About {
    /// The name in scenario files and on the command line.
    pub name: &'static str,
    /// Whether `U` reads the prior information `Π = blkdiag(P₃(t₀)⁻¹, Σ_θ(t₀)⁻¹)`,
    /// i.e. measures the predicted posterior `M = W̃ + Π`; the others read `W̃` (or
    /// `Ψ`) alone.
    pub needs_prior: bool,
    /// The filter engine's form, `None` when only the Gramian engine computes it (a
    /// spectrum or the whole inverse, which the filter never forms).
    pub filter_form: Option<FilterForm>,
    /// How the Gramian engine evaluates it.
    pub evaluation: Evaluation,
    /// Whether the engine computes the spectrum of every `W̃` for it (passed to
    /// [`CostMeasure::value`]).
    pub wants_spectrum: bool,
}

impl About {
    /// A measure of `W̃` alone, one value per `(area, step)`, Gramian engine only.
    pub const fn of_gramian(name: &'static str) -> Self {
        Self {
            name,
            needs_prior: false,
            filter_form: None,
            evaluation: Evaluation::Value,
            wants_spectrum: false,
        }
    }

    /// A measure of the predicted posterior `W̃ + Π`.
    pub const fn of_posterior(name: &'static str) -> Self {
        Self {
            needs_prior: true,
            ..Self::of_gramian(name)
        }
    }

    /// The same, with the filter engine's form `f`.
    pub const fn on_filter(self, f: FilterForm) -> Self {
        Self {
            filter_form: Some(f),
            ..self
        }
    }
}

/// What the Gramian engine hands a measure for one `(area, step)`.
pub struct Gramian<'a> {
    /// Dense workspaces of this thread (a measure of its own may ignore them).
    pub ws: &'a mut MeasureWorkspace,
    /// `W̃` (`(n + N_θ)²`, lower triangle authoritative, `θ` last).
    pub w: MatRef<'a, f64>,
    /// `Π` (lower triangle), empty unless [`About::needs_prior`].
    pub prior: MatRef<'a, f64>,
    /// The spectrum of `W̃` when the engine computed it.
    pub spectrum: Option<Spectrum>,
}

/// A cost measure: its properties and its value. Each variant of [`Measure`] is one
/// of these in its own file of this folder, and [`Measure::rule`] is the one match that
/// names them; a new measure is a new file and an arm of the enum (and of that match,
/// which the compiler asks for). [`super::cost_map_with`] builds a map with any rule,
/// including one defined outside the crate.
pub trait CostMeasure: Sync {
    fn about(&self) -> About;
    /// `U` for one `(area, step)`, for [`Evaluation::Value`]. `Err` is a numerical
    /// failure, described.
    fn value(&self, _g: Gramian<'_>) -> Result<f64, String> {
        Err(format!(
            "{} is not evaluated as one value per W̃ ({:?})",
            self.about().name,
            self.about().evaluation
        ))
    }
}

impl Measure {
    /// The measure's rule: its properties and its value.
    pub fn rule(self) -> &'static dyn CostMeasure {
        match self {
            Measure::InverseSigmaMin => &inverse_sigma_min::InverseSigmaMin,
            Measure::InverseSigmaMinPrior => &inverse_sigma_min_prior::InverseSigmaMinPrior,
            Measure::LogDet => &log_det::LogDet,
            Measure::TraceInverse => &trace_inverse::TraceInverse,
            Measure::ThetaBlockMinEig => &theta_block_min_eig::ThetaBlockMinEig,
            Measure::ThetaPosteriorTrace => &theta_posterior_trace::ThetaPosteriorTrace,
            Measure::Sensitivity => &sensitivity::Sensitivity,
            Measure::ThetaTraceLogDet => &theta_trace_log_det::ThetaTraceLogDet,
        }
    }

    /// [`About::needs_prior`] of its rule.
    pub fn needs_prior(self) -> bool {
        self.rule().about().needs_prior
    }

    /// [`About::filter_form`] of its rule.
    pub fn filter_form(self) -> Option<FilterForm> {
        self.rule().about().filter_form
    }
}

/// Dense workspaces for one thread: allocated once, reused for every area and step
/// (opaque outside the crate; a [`CostMeasure`] of its own may ignore it).
pub struct MeasureWorkspace {
    m: Mat<f64>,
    inv: Mat<f64>,
    /// `L_θθ⁻¹`.
    small: Mat<f64>,
    eig: Diag<f64>,
    buf: MemBuffer,
    n_theta: usize,
}

impl MeasureWorkspace {
    pub fn new(dim: usize, n_theta: usize) -> Self {
        let req = StackReq::any_of(&[
            self_adjoint_evd_scratch::<f64>(
                dim,
                ComputeEigenvectors::No,
                Par::Seq,
                Default::default(),
            ),
            cholesky_in_place_scratch::<f64>(dim, Par::Seq, Default::default()),
        ]);
        Self {
            m: Mat::zeros(dim, dim),
            inv: Mat::zeros(dim, dim),
            small: Mat::zeros(n_theta, n_theta),
            eig: Diag::zeros(dim),
            buf: MemBuffer::new(req),
            n_theta,
        }
    }

    /// `N_θ`, the size of `W̃`'s trailing leak-rate block.
    pub fn n_theta(&self) -> usize {
        self.n_theta
    }

    /// Spectrum summary of the symmetric `w`.
    pub fn spectrum(&mut self, w: MatRef<'_, f64>) -> Result<Spectrum, String> {
        eigenvalues(&mut self.buf, &mut self.eig, w)?;
        let e = self.eig.column_vector();
        Ok(summarise((0..e.nrows()).map(|i| e[i])))
    }

    /// `self.m = w + prior`.
    fn load(&mut self, w: MatRef<'_, f64>, prior: MatRef<'_, f64>) {
        let dim = w.nrows();
        for j in 0..dim {
            for i in j..dim {
                self.m[(i, j)] = w[(i, j)] + prior[(i, j)];
            }
        }
    }

    /// Cholesky of `self.m` in place (lower triangle).
    fn cholesky(&mut self) -> Result<(), String> {
        let stack = MemStack::new(&mut self.buf);
        cholesky_in_place(
            self.m.as_mut(),
            Default::default(),
            Par::Seq,
            stack,
            Default::default(),
        )
        .map(|_| ())
        .map_err(|e| format!("Cholesky of W̃ + Π failed: {e:?}"))
    }

    /// `(tr (M⁻¹)_θθ, −log det M)` for `M = w + prior`, from one Cholesky factor.
    pub fn theta_trace_and_log_det(
        &mut self,
        w: MatRef<'_, f64>,
        prior: MatRef<'_, f64>,
    ) -> Result<(f64, f64), String> {
        let dim = w.nrows();
        let p = self.n_theta;
        self.load(w, prior);
        self.cholesky()?;
        let log_det = -2.0 * (0..dim).map(|i| self.m[(i, i)].ln()).sum::<f64>();
        let l = self.m.submatrix(dim - p, dim - p, p, p);
        let li = &mut self.small;
        invert_lower_triangular(li.as_mut(), l, Par::Seq);
        let mut s = 0.0;
        for j in 0..p {
            for i in j..p {
                s += li[(i, j)] * li[(i, j)];
            }
        }
        Ok((s, log_det))
    }

    /// `U` of a measure evaluated as one value ([`Evaluation::Value`]) from `w` and
    /// `prior`. `Err` is a numerical failure, described.
    pub fn value(
        &mut self,
        measure: Measure,
        w: MatRef<'_, f64>,
        prior: MatRef<'_, f64>,
    ) -> Result<f64, String> {
        let g = Gramian {
            ws: self,
            w,
            prior,
            spectrum: None,
        };
        measure.rule().value(g)
    }

    /// `tr M⁻¹ = ‖L⁻¹‖²_F` for `M = w + prior = L Lᵀ`.
    pub(crate) fn trace_of_inverse(
        &mut self,
        w: MatRef<'_, f64>,
        prior: MatRef<'_, f64>,
    ) -> Result<f64, String> {
        self.load(w, prior);
        self.cholesky()?;
        let dim = self.m.nrows();
        invert_lower_triangular(self.inv.as_mut(), self.m.as_ref(), Par::Seq);
        let mut s = 0.0;
        for j in 0..dim {
            for i in j..dim {
                s += self.inv[(i, j)] * self.inv[(i, j)];
            }
        }
        Ok(s)
    }

    /// The smallest eigenvalue of `w + prior` (no allocation: read off the workspace).
    pub(crate) fn min_eigenvalue_of_sum(
        &mut self,
        w: MatRef<'_, f64>,
        prior: MatRef<'_, f64>,
    ) -> Result<f64, String> {
        self.load(w, prior);
        eigenvalues(&mut self.buf, &mut self.eig, self.m.as_ref())?;
        Ok(self.eig.column_vector()[0])
    }
}

/// Eigenvalues (ascending) of the symmetric `a` (lower triangle read) into `eig`.
fn eigenvalues(buf: &mut MemBuffer, eig: &mut Diag<f64>, a: MatRef<'_, f64>) -> Result<(), String> {
    let stack = MemStack::new(buf);
    self_adjoint_evd(a, eig.as_mut(), None, Par::Seq, stack, Default::default())
        .map_err(|e| format!("symmetric eigenvalue iteration failed: {e:?}"))
}

/// σ range and numerical rank of a symmetric matrix from its eigenvalues.
pub(crate) fn summarise(eigs: impl Iterator<Item = f64> + Clone) -> Spectrum {
    let dim = eigs.clone().count();
    let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
    for l in eigs.clone() {
        lo = lo.min(l.abs());
        hi = hi.max(l.abs());
    }
    let tol = dim as f64 * f64::EPSILON * hi;
    let rank = eigs.filter(|l| l.abs() > tol).count();
    Spectrum {
        sigma_min: lo,
        sigma_max: hi,
        rank,
    }
}

/// Smallest eigenvalue of a small symmetric block (`N_θ` is 1 or 2 in practice).
pub(crate) fn min_eig_small(g: MatRef<'_, f64>) -> Result<f64, String> {
    match g.nrows() {
        0 => Ok(0.0),
        1 => Ok(g[(0, 0)]),
        2 => {
            let (a, b, d) = (g[(0, 0)], g[(1, 0)], g[(1, 1)]);
            let mean = 0.5 * (a + d);
            let rad = (0.25 * (a - d) * (a - d) + b * b).sqrt();
            Ok(mean - rad)
        }
        _ => g
            .self_adjoint_eigenvalues(faer::Side::Lower)
            .map(|v| v[0])
            .map_err(|e| format!("eigenvalues of W̃_θθ failed: {e:?}")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use faer::linalg::solvers::DenseSolveCore;
    use rand::{Rng, SeedableRng};

    /// A seeded SPD-ish `W` (rank-deficient PSD) and a diagonal prior.
    fn fixture(dim: usize, rank: usize) -> (Mat<f64>, Mat<f64>) {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let f = Mat::from_fn(rank, dim, |_, _| rng.random_range(-1.0..1.0));
        let w = f.transpose() * &f;
        let prior = Mat::from_fn(dim, dim, |i, j| {
            if i == j {
                0.01 + 0.1 * i as f64 / dim as f64
            } else {
                0.0
            }
        });
        (w, prior)
    }

    #[test]
    fn measures_match_dense_formulas() {
        let (dim, p) = (12, 2);
        let (w, prior) = fixture(dim, 5);
        let m = &w + &prior;
        let eig = m.self_adjoint_eigenvalues(faer::Side::Lower).unwrap();
        let inv = m.partial_piv_lu().inverse();
        let mut ws = MeasureWorkspace::new(dim, p);
        let u = |ws: &mut MeasureWorkspace, me| ws.value(me, w.as_ref(), prior.as_ref()).unwrap();
        // Sizes: dim 12, values O(1..100); 1e-10 relative is round-off with margin.
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-10 * b.abs().max(1.0);
        let logdet: f64 = eig.iter().map(|l| l.ln()).sum();
        assert!(close(u(&mut ws, Measure::LogDet), -logdet));
        let tr: f64 = (0..dim).map(|i| inv[(i, i)]).sum();
        assert!(close(u(&mut ws, Measure::TraceInverse), tr));
        let trt: f64 = (dim - p..dim).map(|i| inv[(i, i)]).sum();
        assert!(close(u(&mut ws, Measure::ThetaPosteriorTrace), trt));
        let (trt2, ld2) = ws
            .theta_trace_and_log_det(w.as_ref(), prior.as_ref())
            .unwrap();
        assert!(close(trt2, trt) && close(ld2, -logdet));
        assert!(close(
            u(&mut ws, Measure::InverseSigmaMinPrior),
            1.0 / eig[0]
        ));
        let g = w.as_ref().submatrix(dim - p, dim - p, p, p).to_owned();
        let ge = g.self_adjoint_eigenvalues(faer::Side::Lower).unwrap();
        assert!(close(u(&mut ws, Measure::ThetaBlockMinEig), -ge[0]));
        // (40): W has rank 5 of 12, so σ_min is round-off, far below N ε σ_max.
        let s = ws.spectrum(w.as_ref()).unwrap();
        assert_eq!(s.rank, 5);
        assert!(s.sigma_min < 12.0 * f64::EPSILON * s.sigma_max);
        assert!(close(
            u(&mut ws, Measure::InverseSigmaMin),
            1.0 / s.sigma_min
        ));
    }

    #[test]
    fn indefinite_matrix_is_a_numerical_error_not_a_panic() {
        let (dim, p) = (6, 2);
        let (w, _) = fixture(dim, 3);
        let bad = Mat::from_fn(dim, dim, |i, j| if i == j { -1.0 } else { 0.0 });
        let mut ws = MeasureWorkspace::new(dim, p);
        for m in [
            Measure::LogDet,
            Measure::TraceInverse,
            Measure::ThetaPosteriorTrace,
            Measure::InverseSigmaMinPrior,
        ] {
            let e = ws.value(m, w.as_ref(), bad.as_ref()).unwrap_err();
            assert!(
                e.contains("Cholesky") || e.contains("not positive"),
                "{m:?}: {e}"
            );
        }
    }
}
