//! Observer parameters, Table III and Section IV of the paper. Matrices that the paper
//! gives as multiples of the identity are scalars here.
use serde::{Deserialize, Serialize};

use super::covariance::CovarianceChoice;

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct ObserverSettings {
    /// `P₃(0) = p3_initial · I` (Table III: 100).
    pub p3_initial: f64,
    /// `Q₃ = q · I` in (34) (Table III: 1).
    pub q: f64,
    /// `R₃ = r · I` in (33)–(34) (Table III: 1).
    pub r: f64,
    /// `γ = gamma · I` in (24) (Section IV: 1).
    pub gamma: f64,
    /// `θ̂(0)` in g s⁻¹ (Table III: 0); empty means all zero.
    pub theta_initial: Vec<f64>,
    /// Observer step in s. The scheme (`estimation::observer`) treats the stiff
    /// measurement terms exactly, so the step is set by accuracy, not stability; the
    /// step-halving test in `tests/observer.rs` supports the default 0.1 s.
    pub dt: f64,
    /// Representation of `P₃`: `auto` (dense up to
    /// [`super::covariance::AUTO_DENSE_MAX_STATES`] states, localized above), `dense`
    /// (the reference) or `localized` (`estimation::covariance`).
    pub covariance: CovarianceChoice,
    /// Radius `L` of the localized `P₃`, in grid nodes (Chebyshev distance): entries
    /// of nodes more than `L` apart are dropped. Memory and cost grow as `(2L + 1)²`.
    pub localization_radius: usize,
}

/// Default radius `L` of the localized `P₃` (nodes); the convergence sequence in
/// `tests/covariance.rs` and `BENCHMARKS.md` supports it.
pub const DEFAULT_LOCALIZATION_RADIUS: usize = 4;

impl Default for ObserverSettings {
    fn default() -> Self {
        Self {
            p3_initial: 100.0,
            q: 1.0,
            r: 1.0,
            gamma: 1.0,
            theta_initial: Vec::new(),
            dt: 0.1,
            covariance: CovarianceChoice::Auto,
            localization_radius: DEFAULT_LOCALIZATION_RADIUS,
        }
    }
}

impl ObserverSettings {
    /// `Err((key, reason))` for the first bad field.
    pub fn validate(&self) -> Result<(), (String, String)> {
        for (k, v) in [
            ("p3_initial", self.p3_initial),
            ("q", self.q),
            ("r", self.r),
            ("gamma", self.gamma),
            ("dt", self.dt),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err((
                    k.into(),
                    format!(
                        "must be positive and finite (a positive-definite multiple of I), got {v}"
                    ),
                ));
            }
        }
        if self.localization_radius == 0 {
            return Err((
                "localization_radius".into(),
                "must be at least 1 node (0 would keep only the variances)".into(),
            ));
        }
        if let Some(v) = self.theta_initial.iter().find(|v| !v.is_finite()) {
            return Err(("theta_initial".into(), format!("must be finite, got {v}")));
        }
        Ok(())
    }
}
