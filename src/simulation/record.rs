//! What a closed-loop run reports: a record per `record_dt`, snapshots, the summary.
use serde::Serialize;

use crate::planning::PlanStatus;

/// Static facts of a run, given to observers first.
#[derive(Clone, Debug)]
pub struct RunInfo {
    pub strategy: String,
    pub n_uavs: usize,
    pub n_theta: usize,
    pub t_end: f64,
    /// The resolved scenario as TOML.
    pub scenario_toml: String,
}

/// One row of the time series: what the estimator knows at `t` (the closed loop and
/// `live` alike), and the truth where there is one (a simulation).
#[derive(Clone, Debug)]
pub struct StepRecord<'a> {
    pub t: f64,
    pub theta_hat: &'a [f64],
    /// Each UAV's position `q_i(t)`, m; `None` where it is not known (a live UAV not
    /// heard from by `t`).
    pub positions: &'a [Option<[f64; 2]>],
    /// Each UAV's reference `r_i(t)`, m (empty where the references are the autopilot's,
    /// in `live`).
    pub references: &'a [[f64; 2]],
    /// Whether each UAV is lost (a live link gone silent); all `false` in a simulation.
    pub lost: &'a [bool],
    /// UAVs whose latest reading has come in (`live`); `None` in a simulation, whose
    /// sensor model draws every reading itself.
    pub readings: Option<usize>,
    /// Status of the latest plan (adaptive strategies).
    pub plan_status: Option<&'a PlanStatus>,
    /// Wall time of the latest cost map + plan, s.
    pub plan_seconds: f64,
    /// Whether a force limit bound or a speed limit was exceeded in the last interval.
    pub limit_hit: bool,
    /// The estimate `ĉ = ẑ + Ψ θ̂` on the grid (natural ordering).
    pub estimate: &'a [f64],
    /// The diagonal of `P₃`: the observer's variance of each node's state.
    pub variance: &'a [f64],
    /// Standard deviation of each `θ̂_i`, g s⁻¹: the square root of the diagonal of
    /// `P_θ = (I/σ_θ² + ∫₀ᵗ Ψᵀ Cᵀ R₃⁻¹ C Ψ dτ)⁻¹`, the information about `θ` the
    /// measurements carried through the observer's sensitivities `Ψ` (20), with the
    /// cost map's prior variance `σ_θ²` (`costmap.prior_theta_variance`).
    pub theta_std: &'a [f64],
    /// `λᵢ`, the variance factor of the score check (`σᵢ` is the model's times `√λᵢ`
    /// where its test rejects the model; `estimation::score_check`), dimensionless; 1
    /// without it.
    pub theta_variance_factor: &'a [f64],
    /// `νᵢ`, the effective number of score blocks behind `λᵢ` (0 where none).
    pub theta_variance_dof: &'a [f64],
    /// The model's own `σ(θ̂ᵢ)` (`theta_std` before the score test's widening).
    pub theta_model_std: &'a [f64],
    /// Position `ξ_i(t)` of each source, m.
    pub sources: &'a [[f64; 2]],
    /// The truth and the errors against it; `None` in `live`.
    pub truth: Option<StepTruth<'a>>,
}

/// What only a simulation knows at one record: the truth, and the errors against it.
#[derive(Clone, Debug)]
pub struct StepTruth<'a> {
    pub theta: &'a [f64],
    /// `‖θ − θ̂‖₂`.
    pub theta_error: f64,
    /// `‖c − ĉ‖₂`.
    pub concentration_error: f64,
    /// `‖χ₃‖₂ = ‖z − ẑ‖₂`.
    pub chi3_error: f64,
    /// The true concentration `c` on the grid (natural ordering).
    pub concentration: &'a [f64],
    /// `χ₃ = z − ẑ` (27) per node, signed.
    pub chi3: &'a [f64],
}

/// `|χ₃|` over the grid at one time, with the sensor paths so far (Figs 4–6).
#[derive(Clone, Debug)]
pub struct Snapshot {
    pub t: f64,
    pub chi3_abs: Vec<f64>,
    pub concentration: Vec<f64>,
    pub estimate: Vec<f64>,
    pub paths: Vec<Vec<[f64; 2]>>,
}

/// The integrated figures of a run (`PAPER-SCENARIO.md` §11), the schema of
/// `summary.json`.
#[derive(Clone, Debug, Serialize, Default)]
pub struct RunSummary {
    /// `∫₀^T ‖θ − θ̂‖₂ dt`, (g s⁻¹)·s.
    pub theta_error_integral: f64,
    /// `∫₀^T ‖c − ĉ‖₂ dt`.
    pub concentration_error_integral: f64,
    /// `∫₀^T ‖χ₃‖₂ dt`.
    pub chi3_error_integral: f64,
    pub theta_error_t100: Option<f64>,
    pub theta_error_t300: Option<f64>,
    pub concentration_error_t100: Option<f64>,
    pub concentration_error_t300: Option<f64>,
    pub wall_seconds: f64,
    /// Number of plans by status, and the solve times.
    pub plans: usize,
    pub plans_optimal: usize,
    pub plans_failed: usize,
    pub plan_seconds_max: f64,
    pub plan_seconds_mean: f64,
    /// Steps at which a physical limit bound.
    pub limit_steps: usize,
    pub final_theta_hat: Vec<f64>,
    /// `σ(θ̂ᵢ)` at the end, g s⁻¹ ([`StepRecord::theta_std`]).
    pub final_theta_std: Vec<f64>,
    /// The model's own `σ(θ̂ᵢ)` at the end, g s⁻¹: [`Self::final_theta_std`] before the
    /// score check's widening (`estimation::score_check`).
    pub final_theta_model_std: Vec<f64>,
    /// Per source: the first `t` (s after estimation starts) from which
    /// `|θ̂ᵢ − θᵢ| ≤ 0.1 |θᵢ|` holds for the rest of the run; `None` if it does not hold
    /// at the end.
    pub theta_time_to_10pct: Vec<Option<f64>>,
    /// The largest of [`Self::theta_time_to_10pct`]: when every leak rate is within
    /// 10 % for good; `None` if one never is.
    pub theta_time_to_10pct_all: Option<f64>,
    /// The fraction of sources whose `θᵢ` lies in `θ̂ᵢ ± 2σᵢ` at `t = 600 s` (`None`
    /// for a shorter run).
    pub theta_coverage_t600: Option<f64>,
    /// The same at the end of the run.
    pub theta_coverage_end: Option<f64>,
    /// [`Self::theta_coverage_t600`] with the model's own `σᵢ = √(Σ_θ)ᵢᵢ`, before the
    /// score check's widening (`estimation::score_check`): how often the bars would hold
    /// without it. Equal to the reported coverage under `theta_error_bars = "model"`
    /// and under `gradient`.
    pub theta_model_coverage_t600: Option<f64>,
    /// The same at the end of the run.
    pub theta_model_coverage_end: Option<f64>,
    /// The estimated gain `[k_r, k_i]` on the observer's current at the end
    /// (`observer.current_gain_std`), dimensionless; `None` when it is not estimated.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub final_current_gain: Option<[f64; 2]>,
    /// Reading sets at which a localized `P₃` that had lost definiteness on the sensed
    /// nodes was repaired by inflation (`estimation::observer`, `kalman` only).
    pub covariance_repairs: usize,
}

/// Tracks when each `θ̂ᵢ` came within 10 % of `θᵢ` for good, and the ±2σ coverage
/// (`RunSummary::theta_time_to_10pct`, `theta_coverage_*`).
#[derive(Clone, Debug, Default)]
pub(crate) struct ThetaAccuracy {
    /// The `t` at which the current run of steps within 10 % began.
    since: Vec<Option<f64>>,
}

impl ThetaAccuracy {
    /// The estimate at `t`.
    pub fn observe(&mut self, t: f64, theta: &[f64], theta_hat: &[f64]) {
        self.since.resize(theta.len(), None);
        for ((s, th), hat) in self.since.iter_mut().zip(theta).zip(theta_hat) {
            if (hat - th).abs() <= 0.1 * th.abs() {
                s.get_or_insert(t);
            } else {
                *s = None;
            }
        }
    }

    pub fn time_to_10pct(&self) -> Vec<Option<f64>> {
        self.since.clone()
    }

    /// The fraction of `i` with `|θ̂ᵢ − θᵢ| ≤ 2σᵢ` (a NaN σ covers nothing).
    pub fn coverage(theta: &[f64], theta_hat: &[f64], std: &[f64]) -> Option<f64> {
        if theta.is_empty() {
            return None;
        }
        let hit = theta
            .iter()
            .zip(theta_hat)
            .zip(std)
            .filter(|((th, hat), sd)| (*hat - *th).abs() <= 2.0 * **sd)
            .count();
        Some(hit as f64 / theta.len() as f64)
    }
}
