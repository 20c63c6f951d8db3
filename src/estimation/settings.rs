//! Observer parameters, Table III and Section IV of the paper. Matrices that the paper
//! gives as multiples of the identity are scalars here.
use serde::{Deserialize, Serialize};

use super::covariance::CovarianceChoice;
use crate::field_error::FieldError;

/// The observer's current as a forecast of the truth's (`observer.forecast`).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ForecastError {
    /// The forecast's speed over the truth's, dimensionless (0.8: 20 % slower).
    pub speed_factor: f64,
    /// The forecast's direction against the truth's, degrees counter-clockwise.
    pub rotation_deg: f64,
}

/// How `θ̂` learns from the readings.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ThetaUpdate {
    /// The paper's adaptive law (24): `θ̂̇ = γ (CΨ)ᵀ(y − C ẑ − C Ψ θ̂)`, a gradient law
    /// with the fixed gain `γ`. Its time constant scales with `1/‖CΨ‖²`, so its answer
    /// changes with the units of `c` and `θ`.
    #[default]
    Gradient,
    /// The two-stage (bias-separated) Kalman filter of the augmented system
    /// `(z, θ)` (`estimation::two_stage`): the gain `Σ_θ (CΨ)ᵀ S⁻¹`,
    /// `S = C P₃ Cᵀ + R₃`. Invariant to the units when `R₃`, `Q₃`, `P₃(0)` and the θ
    /// prior are in them.
    Kalman,
}

/// What `σ(θ̂)` reports under `kalman` (`estimation::two_stage`, "Error bars").
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ErrorBars {
    /// `σ` of the model's `Σ_θ`: exact when the observer's model is the truth's.
    Model,
    /// The model's `σ`, widened by `√λᵢ` where the readings' scores (block sums over
    /// `score_block_s`) reject the model at level `score_test_alpha`
    /// (`estimation::score_check`): what a responder should read.
    #[default]
    Calibrated,
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct ObserverSettings {
    /// `P₃(0) = p3_initial · I` (Table III: 100), in the unit of `c` squared (the
    /// variance of each node's `z(0)`).
    pub p3_initial: f64,
    /// `Q₃ = q · I` in (34) (Table III: 1), in the unit of `c` squared per s (a
    /// continuous-time intensity). Replaced by `model_error²` when that is set.
    pub q: f64,
    /// `σ_q`, the model error of (1) as a random walk of each node's `c`, in the unit of
    /// `c` per √s: `Q₃ = σ_q² I`. A physical statement (how fast the field may depart
    /// from the forecast model) that replaces the literal `q`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub model_error: Option<f64>,
    /// `R₃ = r · I` in (33)–(34) (Table III: 1), in the unit of `c` squared times s
    /// (the intensity of a reading every observer step: `R₃ = σ² · dt` for a sensor of
    /// standard deviation `σ`). Left out: Table III's 1 under `gradient`, and under
    /// `kalman` the sensor's own, `R₃ = sensing.noise_std² · dt` (`Scenario::load`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub r: Option<f64>,
    /// `γ = gamma · I` in (24) (Section IV: 1), under `theta_update = "gradient"`.
    pub gamma: f64,
    /// How θ̂ learns: `gradient` (the paper's (24), the default, so that a file that
    /// says nothing is the paper's observer, whose `q`, `r` and `p3_initial` are
    /// Table III's literals) or `kalman` (the scale-invariant two-stage filter, for
    /// physical units and real-size areas).
    pub theta_update: ThetaUpdate,
    /// `σ_θ(0)`: the prior standard deviation of each leak rate under `kalman`, g s⁻¹
    /// (`Σ_θ(0) = σ_θ(0)² I`). Left out: `sqrt(costmap.prior_theta_variance)`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub theta_prior_std: Option<f64>,
    /// Under `kalman`: `calibrated` (default) or `model` error bars (`ErrorBars`).
    pub theta_error_bars: ErrorBars,
    /// Block length of the scores' block sums for `calibrated` error bars, s. Longer
    /// than one pass over a plume (a 250 m area at 10 m/s takes 25 s), so that the
    /// correlated readings of one pass fall in one block; short enough for tens of
    /// blocks in a run.
    pub score_block_s: f64,
    /// The false-alarm probability of the score test for `calibrated` error bars,
    /// dimensionless: a bar is widened only where its variance factor exceeds the
    /// `1 − α` quantile of its `χ²` spread under the model (`estimation::score_check`).
    /// 0.05, the conventional level: when the model is right, 95 % of the bars are
    /// the model's.
    pub score_test_alpha: f64,
    /// When the leaks began, s of mission time (≤ 0), as the incident report gives it
    /// (a collision's time, an AIS track that stops). The observer then starts from
    /// `Ψ(0)` of the leaks since then (`process::open_loop_psi`), so the oil already on
    /// the water at `t = 0` is `Ψ(0) θ`, not an unexplained `z(0)`. Left out: Table III's
    /// `Ψ(0) = 0` (the leaks begin when estimation does).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub leak_start: Option<f64>,
    /// Model error in the current: the observer and the cost map use the truth's
    /// current scaled and turned by this (`process::ForecastFlow`), while the truth
    /// keeps `process.current`. Left out: the observer knows the current.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub forecast: Option<ForecastError>,
    /// Under `kalman`: also estimate a complex gain `k` on the observer's current,
    /// `a = k · a_f` (`|k|` its speed factor, `arg k` its turn; `estimation::current_gain`),
    /// with θ, from the prior `k = 1` with this standard deviation in each of its real
    /// and imaginary parts, dimensionless (0.3: the speed to about 30 %, the direction
    /// to about 17°). Left out: the current is taken as given.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub current_gain_std: Option<f64>,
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
            model_error: None,
            r: None,
            gamma: 1.0,
            theta_update: ThetaUpdate::Gradient,
            theta_prior_std: None,
            theta_error_bars: ErrorBars::Calibrated,
            score_block_s: 60.0,
            score_test_alpha: 0.05,
            leak_start: None,
            forecast: None,
            current_gain_std: None,
            theta_initial: Vec::new(),
            dt: 0.1,
            covariance: CovarianceChoice::Auto,
            localization_radius: DEFAULT_LOCALIZATION_RADIUS,
        }
    }
}

/// Table III's `R₃ = I`: the intensity a file that leaves out `r` gets under
/// `gradient`.
pub const TABLE_III_R: f64 = 1.0;

impl ObserverSettings {
    /// `R₃` of (33)–(34): `r`, or Table III's 1 when it is left out (the loader fills
    /// it from the sensor under `kalman`).
    pub fn r(&self) -> f64 {
        self.r.unwrap_or(TABLE_III_R)
    }

    /// `Q₃` of (34): `model_error²` when set, else `q`.
    pub fn q(&self) -> f64 {
        self.model_error.map_or(self.q, |s| s * s)
    }

    /// The first bad field, its key relative to `[observer]`.
    pub fn validate(&self) -> Result<(), FieldError> {
        for (k, v) in [
            ("p3_initial", self.p3_initial),
            ("q", self.q),
            ("r", self.r()),
            ("gamma", self.gamma),
            ("dt", self.dt),
            ("score_block_s", self.score_block_s),
            ("model_error", self.model_error.unwrap_or(1.0)),
            ("theta_prior_std", self.theta_prior_std.unwrap_or(1.0)),
            ("current_gain_std", self.current_gain_std.unwrap_or(1.0)),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(FieldError::new(
                    k,
                    format!(
                        "must be positive and finite (a positive-definite multiple of I), got {v}"
                    ),
                ));
            }
        }
        // The squares of the standard deviations must stay representable (and P₃'s
        // products with them): 1e150² = 1e300 is the largest f64 order of magnitude.
        for (k, v) in [
            ("model_error", self.model_error),
            ("theta_prior_std", self.theta_prior_std),
        ] {
            if v.is_some_and(|v| v > 1e150) {
                return Err(FieldError::new(
                    k,
                    format!("must be at most 1e150 (its square must stay finite), got {v:?}"),
                ));
            }
        }
        let a = self.score_test_alpha;
        if !(a.is_finite() && a > 0.0 && a < 1.0) {
            return Err(FieldError::new(
                "score_test_alpha",
                format!("must be a probability strictly between 0 and 1, got {a}"),
            ));
        }
        if let Some(t) = self.leak_start {
            if !(t.is_finite() && t <= 0.0) {
                return Err(FieldError::new(
                    "leak_start",
                    format!("must be a finite time at or before t = 0 (s), got {t}"),
                ));
            }
        }
        if let Some(f) = &self.forecast {
            if !(f.speed_factor.is_finite() && f.speed_factor >= 0.0 && f.speed_factor <= 10.0) {
                return Err(FieldError::new(
                "forecast.speed_factor",
                format!("must be in [0, 10] (a forecast within an order of magnitude of the truth), got {}", f.speed_factor),
                ));
            }
            if !(f.rotation_deg.is_finite() && f.rotation_deg.abs() <= 180.0) {
                return Err(FieldError::new(
                    "forecast.rotation_deg",
                    format!("must be in [-180, 180] degrees, got {}", f.rotation_deg),
                ));
            }
        }
        if self.current_gain_std.is_some() && self.theta_update != ThetaUpdate::Kalman {
            return Err(FieldError::new(
                "current_gain_std",
                "needs theta_update = \"kalman\": the gain is estimated with θ by its filter",
            ));
        }
        if self.current_gain_std.is_some_and(|v| v > 10.0) {
            return Err(FieldError::new(
                "current_gain_std",
                format!(
                    "must be at most 10 (a current known to within an order of magnitude), got {:?}",
                    self.current_gain_std
                ),
            ));
        }
        if self.localization_radius == 0 {
            return Err(FieldError::new(
                "localization_radius",
                "must be at least 1 node (0 would keep only the variances)",
            ));
        }
        if let Some(v) = self.theta_initial.iter().find(|v| !v.is_finite()) {
            return Err(FieldError::new(
                "theta_initial",
                format!("must be finite, got {v}"),
            ));
        }
        Ok(())
    }
}
