//! The observer's covariance `P₃` of (33)–(34) behind one trait, so that the adaptive
//! observer runs the same equations on a dense matrix (the reference) or on a
//! representation that scales to real response areas.
//!
//! The observer needs four things of `P₃` (`estimation::observer`):
//!
//! ```text
//! time flow     Ṗ₃ = A P₃ + P₃ Aᵀ + Q₃                      (34) without the C terms
//! gain factor   P₃ Cᵀ                                      (33), L = P₃ Cᵀ R₃⁻¹
//! update        P₃ ← P₃ − K (P₃ Cᵀ)ᵀ,  K = P₃ Cᵀ S⁻¹        the exact measurement flow
//! variance      diag P₃                                    the standard error of ĉ
//! ```
//!
//! - [`DenseCovariance`]: the `n × n` matrix, `O(n²)` memory and `O(nnz(A)·n)` per step;
//!   the reference and the choice for small grids.
//! - [`LocalizedCovariance`]: `P₃` kept only within a box of `L` nodes (Chebyshev
//!   distance) around the diagonal, `O(n·(2L+1)²)` memory and `O(nnz(A)·(2L+1)²)` per
//!   step. Why that is the right structure for this observer, and what it drops, is in
//!   its module docs.
//!
//! [`CovarianceChoice::Auto`] takes the dense reference up to
//! [`AUTO_DENSE_MAX_STATES`] states and the localized one above.
mod dense;
mod localized;

use faer::{Mat, MatMut, MatRef};
use serde::{Deserialize, Serialize};

pub use dense::DenseCovariance;
pub use localized::LocalizedCovariance;

use crate::grid::Grid;
use crate::process::Operators;
use crate::sensing::SensorRow;

/// Largest number of states for which [`CovarianceChoice::Auto`] keeps the dense `P₃`:
/// 400 covers the paper grid (81) and the 19 × 19 variant (361), so every shipped
/// small-grid result stays the dense reference's, while 39 × 39 (1521, 125 ms per
/// dense step in `BENCHMARKS.md`) and larger go localized.
pub const AUTO_DENSE_MAX_STATES: usize = 400;

/// `observer.covariance`: which representation of `P₃` the observer uses.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CovarianceChoice {
    /// Dense up to [`AUTO_DENSE_MAX_STATES`] states, localized above.
    #[default]
    Auto,
    /// The full `n × n` matrix of (34), the reference.
    Dense,
    /// [`LocalizedCovariance`] with `observer.localization_radius`.
    Localized,
}

impl CovarianceChoice {
    /// Whether this choice takes the localized `P₃` on a grid of `n` states.
    pub fn is_localized(self, n: usize) -> bool {
        match self {
            CovarianceChoice::Dense => false,
            CovarianceChoice::Localized => true,
            CovarianceChoice::Auto => n > AUTO_DENSE_MAX_STATES,
        }
    }
}

/// What the adaptive observer needs of `P₃`. Every method is deterministic: the same
/// inputs give the same bits, whatever the thread count.
pub trait Covariance: Send + Sync {
    /// Number of states `n`.
    fn n(&self) -> usize;

    /// The time flow `𝒜(h)` of `P₃`: classical RK4 on `Ṗ = A P + P Aᵀ + q I` with the
    /// operators at `t`, `t + h/2`, `t + h` (the same as the true process's step).
    fn predict(&mut self, ops: [&Operators; 3], q: f64, h: f64);

    /// `P Cᵀ` for the active `rows` (all non-empty) into `pct` (`n × rows.len()`).
    fn times_ct(&self, rows: &[SensorRow], pct: MatMut<'_, f64>);

    /// `P ← P − K (P Cᵀ)ᵀ` with `K` and `P Cᵀ` both `n × rows.len()`, then
    /// re-symmetrised. `rows` are the rows that gave `pct`.
    fn downdate(&mut self, k: MatRef<'_, f64>, pct: MatRef<'_, f64>, rows: &[SensorRow]);

    /// The stored `P₃[i, j]` (zero where a localized `P₃` drops it).
    fn entry(&self, i: usize, j: usize) -> f64;

    /// `diag P₃` into `out` (`n`).
    fn diagonal(&self, out: &mut [f64]);

    /// `P₃[i, i] += delta` for each `i` in `nodes` (additive covariance inflation; the
    /// observer's repair of a localized `P₃` that lost definiteness on the sensed
    /// nodes).
    fn inflate(&mut self, nodes: &[usize], delta: f64);

    /// The check run every 50 observer steps: `Ok(v)` with a positive `v`, or
    /// `Err(v)` with the offending value. Dense: the smallest eigenvalue; localized:
    /// the smallest diagonal entry (an eigenvalue check is `O(n³)`).
    fn check(&self) -> Result<f64, f64>;

    /// The dense matrix, when this is the dense representation.
    fn dense(&self) -> Option<&Mat<f64>>;

    /// A dense copy (`n × n`; tests and small grids only).
    fn to_dense(&self) -> Mat<f64>;

    /// Short name for logs and benchmarks, e.g. `dense` or `localized(L=4)`.
    fn label(&self) -> String;

    fn clone_box(&self) -> Box<dyn Covariance>;
}

impl Clone for Box<dyn Covariance> {
    fn clone(&self) -> Self {
        self.clone_box()
    }
}

/// The representation `choice` selects on `grid`, with `P₃(0) = p0 I`.
pub fn build(choice: CovarianceChoice, radius: usize, grid: &Grid, p0: f64) -> Box<dyn Covariance> {
    let n = grid.n_states();
    if choice.is_localized(n) {
        Box::new(LocalizedCovariance::new(grid, radius, p0))
    } else {
        Box::new(DenseCovariance::new(n, p0))
    }
}
