//! Cost approximator and planner-horizon parameters (Table II and `PAPER-SCENARIO.md`
//! §8, which fixes the values Table II lost).
use serde::{Deserialize, Serialize};

use crate::field_error::FieldError;
use crate::grid::Grid;

/// The measure that turns the extended Gramian `W̃` of an area into a cost `U_kmn`
/// (lower is better for the planner, which minimises (42)). Each variant's rule, its
/// properties and its value, is in its own file of `costmap/measure/`
/// ([`Measure::rule`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
#[value(rename_all = "snake_case")]
pub enum Measure {
    /// (40) as written: `U = 1/σ_min(W̃)`.
    InverseSigmaMin,
    /// `1/λ_min(W̃ + Π)` with the observer's prior information `Π`.
    InverseSigmaMinPrior,
    /// D-optimal: `U = −log det(W̃ + Π)`.
    LogDet,
    /// A-optimal: `U = tr((W̃ + Π)⁻¹)`.
    TraceInverse,
    /// Persistency of excitation (Assumption 5): `U = −λ_min(W̃_θθ)`.
    ThetaBlockMinEig,
    /// Trace of the leak-rate block of the predicted posterior covariance
    /// `((W̃ + Π)⁻¹)_θθ`.
    ThetaPosteriorTrace,
    /// Sensitivity energy: `U = −‖C(Q_mn) Ψ‖²`, measure where `c` is most sensitive to `θ`.
    Sensitivity,
    /// `(1 − β)·Û(ThetaPosteriorTrace) + β·Û(LogDet)`, each map normalised to `[0, 1]`
    /// first, `β = blend_weight` (issue #9).
    ThetaTraceLogDet,
}

/// Which time the future part of (39) is referred to.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GramianReference {
    /// (41): both parts use `Φ̃(τ, t₀)`, `t₀ = max(0, t − T_H)` (default, §8).
    #[default]
    PastStart,
    /// The literal (39): the future part uses `Φ̃(τ, t)`.
    Now,
}

/// How the map is computed (`costmap.engine`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CostEngine {
    /// Gramians up to [`AUTO_GRAMIAN_MAX_STATES`] states, the filter above.
    #[default]
    Auto,
    /// One `(n + N_θ)²` extended Gramian and factorisation per area and step,
    /// (39)–(41) (`costmap::gramian`): the reference.
    Gramian,
    /// The same prior in covariance form, `P₃(t₀)` filtered through the past samples,
    /// and a predictive filter per area on a transport patch (`costmap::filter`): no
    /// `n²` object, for real-size grids.
    Filter,
}

/// Largest `n` for which [`CostEngine::Auto`] takes the Gramians: the paper grid (81)
/// and the 19 × 19 variant (361) keep the reference; the Gramian map costs about 13
/// minutes at `n = 1521` (`BENCHMARKS.md`).
pub const AUTO_GRAMIAN_MAX_STATES: usize = 400;

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct CostMapSettings {
    pub measure: Measure,
    /// `auto`, `gramian` or `filter`: see [`CostEngine`].
    pub engine: CostEngine,
    /// Areas of side `D_xy = γ_xy d_xy` (Table II: γ_xy = 1).
    pub gamma_xy: usize,
    /// Planner step `D_t` in s (§8 default 5).
    pub dt_plan: f64,
    /// Future horizon `N_H` in planner steps (§8 default 8).
    pub steps: usize,
    /// Past horizon `T_H` in s (§8 default 40).
    pub t_past: f64,
    /// Quadrature step of the Gramian integrals in s.
    pub quadrature_dt: f64,
    pub reference: GramianReference,
    /// Prior variance of each leak rate in the prior information `Π = blkdiag(P₃⁻¹,
    /// I/σ_θ²)`, (g s⁻¹)².
    pub prior_theta_variance: f64,
    /// `β` of [`Measure::ThetaTraceLogDet`], dimensionless in `[0, 1]` (0 is
    /// `ThetaPosteriorTrace`, 1 is `LogDet`); unused by the other measures.
    pub blend_weight: f64,
    /// The filter engine's transport patch: the states within this many grid cells
    /// (Chebyshev distance) of an area's sensor nodes carry the transport of the
    /// `z` error over the future horizon (`costmap::filter`); the Gramian engine
    /// ignores it. Larger converges to the Gramian map (`tests/costmap_filter.rs`).
    pub filter_radius: usize,
}

impl Default for CostMapSettings {
    fn default() -> Self {
        Self {
            measure: Measure::ThetaTraceLogDet,
            engine: CostEngine::Auto,
            gamma_xy: 1,
            dt_plan: 5.0,
            steps: 8,
            t_past: 40.0,
            quadrature_dt: 0.5,
            reference: GramianReference::PastStart,
            prior_theta_variance: 1.0,
            blend_weight: 0.5,
            filter_radius: 2,
        }
    }
}

impl CostMapSettings {
    /// Whether a model with `n` states is mapped by the filter engine.
    pub fn uses_filter(&self, n: usize) -> bool {
        match self.engine {
            CostEngine::Gramian => false,
            CostEngine::Filter => true,
            CostEngine::Auto => n > AUTO_GRAMIAN_MAX_STATES,
        }
    }

    /// The first bad field, its key relative to `[costmap]`.
    pub fn validate(&self, grid: &Grid) -> Result<(), FieldError> {
        if self.gamma_xy == 0
            || !grid.nx.is_multiple_of(self.gamma_xy)
            || !grid.ny.is_multiple_of(self.gamma_xy)
        {
            return Err(FieldError::new(
                "gamma_xy",
                format!(
                    "must be a positive divisor of both N_x = {} and N_y = {}, got {}",
                    grid.nx, grid.ny, self.gamma_xy
                ),
            ));
        }
        for (k, v) in [
            ("dt_plan", self.dt_plan),
            ("quadrature_dt", self.quadrature_dt),
            ("prior_theta_variance", self.prior_theta_variance),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(FieldError::new(
                    k,
                    format!("must be positive and finite, got {v}"),
                ));
            }
        }
        // The prior information I/σ_θ² and the covariance (I/σ_θ² + …)⁻¹ are both
        // formed (the map's prior Π, θ̂'s standard deviation): σ_θ² within
        // [1e-100, 1e100] keeps both finite and non-zero.
        let var = self.prior_theta_variance;
        if !(1e-100..=1e100).contains(&var) {
            return Err(FieldError::new(
                "prior_theta_variance",
                format!(
                    "{var} (g/s)² is outside [1e-100, 1e100]: its inverse is the prior \
                     information, and both must stay representable"
                ),
            ));
        }
        if !(self.t_past.is_finite() && self.t_past >= 0.0) {
            return Err(FieldError::new(
                "t_past",
                format!("must be non-negative, got {}", self.t_past),
            ));
        }
        if !(0.0..=1.0).contains(&self.blend_weight) {
            return Err(FieldError::new(
                "blend_weight",
                format!("must lie in [0, 1], got {}", self.blend_weight),
            ));
        }
        if self.steps == 0 {
            return Err(FieldError::new(
                "steps",
                "the future horizon needs at least one step",
            ));
        }
        if self.quadrature_dt > self.dt_plan {
            return Err(FieldError::new(
                "quadrature_dt",
                format!("must not exceed dt_plan = {}", self.dt_plan),
            ));
        }
        Ok(())
    }

    /// Areas per side `(N_x/γ_xy, N_y/γ_xy)`.
    pub fn areas(&self, grid: &Grid) -> (usize, usize) {
        (grid.nx / self.gamma_xy, grid.ny / self.gamma_xy)
    }
}
