//! The cost approximator of Section III-E: `U_kmn` for every future planner step
//! `k = 1..N_H` and area `(m, n)`, from the extended Gramians of [`super::gramian`]
//! through a [`Measure`] (see [`super::measure`] for the formulas).
//!
//! The prior information of the well-posed measures is
//! `Π = blkdiag(P₃⁻¹, I/σ_θ²)`, `σ_θ² = prior_theta_variance`, with the observer's `P₃`
//! from the caller (it should be the covariance at the Gramian's reference time; the
//! simulator passes its current `P₃`) or `P₃(0) = p3_initial · I` (Table III: 100) when
//! none is given.
//!
//! **Sensitivity.** `U_kmn = −Σ_rows ‖C(Q_mn) Ψ(t + k D_t)‖²`, where `Ψ` is the
//! observer's sensitivity (20) at `t`, propagated open loop, `Ψ̇ = A Ψ + B`, to the end
//! of step `k` (the observer's future gain is unknown, so `−L C Ψ` is dropped). No
//! Gramian is formed for it unless spectrum diagnostics are asked for.
//!
//! Areas are independent and are computed in parallel (rayon), each thread with its
//! own workspaces, allocated once per call.
use faer::linalg::solvers::DenseSolveCore;
use faer::{Mat, MatRef};
use rayon::prelude::*;

use super::extended::propagate;
use super::gramian::{GramianWorkspace, Plan};
use super::map::{CostMap, CostMapError};
use super::measure::{CostMeasure, Evaluation, Gramian, MeasureWorkspace, Spectrum};
use super::settings::CostMapSettings;
use crate::estimation::Covariance;
use crate::process::ProcessModel;
use crate::sensing::{Footprint, MeasurementMatrix, SensorRow};

/// What the cost approximator needs from the rest of the loop at time `t`.
#[derive(Clone, Copy)]
pub struct CostMapInput<'a> {
    pub model: &'a ProcessModel,
    /// Sensor model of the static sensor at each area centre (§4).
    pub sensor: Footprint,
    /// Now (s).
    pub t: f64,
    /// Past measurement matrices `(τ, C(q(τ)))` as the observer used them; those in
    /// `[t₀, t]` enter the past Gramian. Any order.
    pub samples: &'a [(f64, MeasurementMatrix)],
    /// The observer's `P₃` (`n × n`, symmetric positive definite), or `None` for
    /// `p3_initial · I`.
    pub p3: Option<MatRef<'a, f64>>,
    /// `P₃(0) = p3_initial · I` when `p3` is `None` (Table III: 100).
    pub p3_initial: f64,
    /// The observer's `Ψ(t)` (`n × N_θ`), required by [`super::Measure::Sensitivity`].
    pub psi: Option<MatRef<'a, f64>>,
    /// Compute the spectrum of every `W̃ᵏ_mn` for the diagnostics (one symmetric
    /// eigenvalue problem per area and step; always done for `InverseSigmaMin`).
    pub spectrum: bool,
    /// `P₃(t₀)`, the observer's covariance at the start of the past horizon, in its
    /// own representation (dense or localized): the filter engine's prior
    /// ([`super::filter`]). `None`: `p3` if given, else `p3_initial · I`.
    pub p3_start: Option<&'a dyn Covariance>,
    /// `Σ_θ(t₀)⁻¹`, the estimator's information about the leak rates at the start of
    /// the past horizon (`N_θ × N_θ`, in the inverse unit of θ squared; under
    /// `observer.theta_update = "kalman"`). `None`: `I / costmap.prior_theta_variance`.
    pub theta_information: Option<MatRef<'a, f64>>,
}

impl<'a> CostMapInput<'a> {
    /// No past samples, no observer state, default sensor, no spectrum diagnostics.
    pub fn new(model: &'a ProcessModel, t: f64) -> Self {
        Self {
            model,
            sensor: Footprint::FourRow,
            t,
            samples: &[],
            p3: None,
            p3_initial: 100.0,
            psi: None,
            spectrum: false,
            p3_start: None,
            theta_information: None,
        }
    }
}

/// Whether every value of the map is finite.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CostMapStatus {
    Finite,
    /// Some values are `±∞` (e.g. `1/σ_min` of an exactly singular `W̃`); the planner
    /// should use [`CostMap::normalized`], which maps them to the worst cost.
    NonFinite {
        count: usize,
    },
}

/// Range over the map of the spectrum of `W̃ᵏ_mn`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpectrumRange {
    /// `N = n + N_θ`.
    pub dim: usize,
    /// Smallest and largest `σ_min` over all `(k, m, n)`.
    pub sigma_min: (f64, f64),
    /// Smallest and largest `σ_max`.
    pub sigma_max: (f64, f64),
    /// Smallest and largest numerical rank (`|λ| > N ε σ_max`).
    pub rank: (usize, usize),
}

impl SpectrumRange {
    fn of(dim: usize, s: impl Iterator<Item = Spectrum>) -> Option<Self> {
        let mut out: Option<Self> = None;
        for s in s {
            let o = out.get_or_insert(Self {
                dim,
                sigma_min: (s.sigma_min, s.sigma_min),
                sigma_max: (s.sigma_max, s.sigma_max),
                rank: (s.rank, s.rank),
            });
            o.sigma_min = (
                o.sigma_min.0.min(s.sigma_min),
                o.sigma_min.1.max(s.sigma_min),
            );
            o.sigma_max = (
                o.sigma_max.0.min(s.sigma_max),
                o.sigma_max.1.max(s.sigma_max),
            );
            o.rank = (o.rank.0.min(s.rank), o.rank.1.max(s.rank));
        }
        out
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct CostMapDiagnostics {
    /// Start of the past horizon, `t₀ = max(0, t − T_H)`.
    pub t0: f64,
    /// Past samples that entered the Gramian.
    pub past_samples: usize,
    /// Finite `(min, max)` of the raw map, `None` if no value is finite.
    pub range: Option<(f64, f64)>,
    /// Spectrum of `W̃` over the map, when computed.
    pub spectrum: Option<SpectrumRange>,
}

#[derive(Clone, Debug)]
pub struct CostMapOutput {
    /// Raw `U_kmn` as the measure gives it (not normalised).
    pub map: CostMap,
    /// For [`super::Measure::ThetaTraceLogDet`], the two raw maps it blends: the
    /// `theta_posterior_trace` and the `log_det` map (the same numbers those measures
    /// give, from the same Gramians); `None` for the other measures.
    pub parts: Option<(CostMap, CostMap)>,
    pub status: CostMapStatus,
    pub diagnostics: CostMapDiagnostics,
}

/// The prior information `Π = blkdiag(P₃⁻¹, I/σ_θ²)`.
fn prior_information(
    settings: &CostMapSettings,
    input: &CostMapInput<'_>,
) -> Result<Mat<f64>, CostMapError> {
    let (n, p) = (input.model.n_states(), input.model.n_theta());
    let mut pi = Mat::zeros(n + p, n + p);
    match input.p3 {
        Some(p3) => {
            assert!(
                p3.nrows() == n && p3.ncols() == n,
                "P₃ is {}×{}, the model has {n} states",
                p3.nrows(),
                p3.ncols()
            );
            let inv = p3
                .llt(faer::Side::Lower)
                .map_err(|e| CostMapError::Input(format!("P₃ is not positive definite ({e:?})")))?
                .inverse();
            pi.as_mut().submatrix_mut(0, 0, n, n).copy_from(&inv);
        }
        None => {
            let v = input.p3_initial;
            if !(v.is_finite() && v > 0.0) {
                return Err(CostMapError::Input(format!(
                    "p3_initial must be positive and finite, got {v}"
                )));
            }
            for i in 0..n {
                pi[(i, i)] = 1.0 / v;
            }
        }
    }
    let info = theta_prior_information(settings, input, p);
    for i in 0..p {
        for j in 0..p {
            pi[(n + i, n + j)] = info[(i, j)];
        }
    }
    Ok(pi)
}

/// The θ block of the map's prior information: `input.theta_information`, else
/// `I / prior_theta_variance` (`N_θ = p`).
#[track_caller]
pub(crate) fn theta_prior_information(
    settings: &CostMapSettings,
    input: &CostMapInput<'_>,
    p: usize,
) -> Mat<f64> {
    match input.theta_information {
        Some(m) => {
            assert!(
                m.nrows() == p && m.ncols() == p,
                "Σ_θ⁻¹ is {}×{}, the model has {p} leak rates",
                m.nrows(),
                m.ncols()
            );
            m.to_owned()
        }
        None => Mat::from_fn(p, p, |a, b| {
            if a == b {
                1.0 / settings.prior_theta_variance
            } else {
                0.0
            }
        }),
    }
}

/// Per-area results.
struct AreaResult {
    values: Vec<f64>,
    /// The `LogDet` values of the blend, one per step; empty otherwise.
    second: Vec<f64>,
    spectra: Vec<Spectrum>,
}

/// `−Σ_rows ‖row · Ψ(t + k D_t)‖²` for each step `k` (the sensitivity measure).
/// The observer's `Ψ` propagated open loop to the ends of the planner steps,
/// `t + k D_t`, `k = 1..N_H` (the sensitivity measure's input, either engine).
pub(crate) fn psi_at_steps(
    settings: &CostMapSettings,
    input: &CostMapInput<'_>,
) -> Result<Vec<Mat<f64>>, CostMapError> {
    let (n, p) = (input.model.n_states(), input.model.n_theta());
    let psi = input.psi.ok_or_else(|| {
        CostMapError::Input("the sensitivity measure needs the observer's Ψ".into())
    })?;
    assert!(
        psi.nrows() == n && psi.ncols() == p,
        "Ψ is {}×{}, need {n}×{p}",
        psi.nrows(),
        psi.ncols()
    );
    let times: Vec<f64> = (1..=settings.steps)
        .map(|k| input.t + k as f64 * settings.dt_plan)
        .collect();
    Ok(propagate(input.model, psi, input.t, &times))
}

pub(crate) fn sensitivity_values(
    rows: &[SensorRow],
    psi_future: &[Mat<f64>],
    p: usize,
) -> Vec<f64> {
    psi_future
        .iter()
        .map(|psi| {
            let e: f64 = rows
                .iter()
                .map(|row| {
                    (0..p)
                        .map(|c| {
                            let v: f64 = row.iter().map(|(j, w)| w * psi[(j, c)]).sum();
                            v * v
                        })
                        .sum::<f64>()
                })
                .sum();
            -e
        })
        .collect()
}

/// The cost map `U_kmn` of `settings.measure` at `input.t`, by the engine
/// `settings.engine` selects for the model's size ([`super::filter`] or the Gramians).
pub fn cost_map(
    settings: &CostMapSettings,
    input: &CostMapInput<'_>,
) -> Result<CostMapOutput, CostMapError> {
    cost_map_with(settings, input, settings.measure.rule())
}

/// [`cost_map`] of the measure `rule` in place of `settings.measure`: any
/// [`CostMeasure`], a crate's own or one defined elsewhere.
pub fn cost_map_with(
    settings: &CostMapSettings,
    input: &CostMapInput<'_>,
    rule: &dyn CostMeasure,
) -> Result<CostMapOutput, CostMapError> {
    if settings.uses_filter(input.model.n_states()) {
        return super::filter::cost_map(settings, input, rule);
    }
    let about = rule.about();
    let evaluation = about.evaluation;
    let plan = Plan::new(settings, input)?;
    let (n, p) = (plan.n, plan.n_theta);
    let dim = n + p;
    let prior = if about.needs_prior {
        prior_information(settings, input)?
    } else {
        Mat::zeros(0, 0)
    };
    let psi_future = if evaluation == Evaluation::Sensitivity {
        psi_at_steps(settings, input)?
    } else {
        Vec::new()
    };
    let want_spectrum = input.spectrum || about.wants_spectrum;
    let want_gramian = want_spectrum || evaluation != Evaluation::Sensitivity;

    let results: Vec<Result<AreaResult, CostMapError>> = (0..plan.areas.len())
        .into_par_iter()
        .map_init(
            || (GramianWorkspace::new(&plan), MeasureWorkspace::new(dim, p)),
            |(gw, mw), a| {
                let area = plan.area(a);
                let mut res = AreaResult {
                    values: Vec::with_capacity(plan.steps),
                    second: Vec::new(),
                    spectra: Vec::new(),
                };
                if evaluation == Evaluation::Sensitivity {
                    res.values = sensitivity_values(&plan.areas[a], &psi_future, p);
                }
                if !want_gramian {
                    return Ok(res);
                }
                plan.area_steps(a, gw, |k, w| {
                    let fail = |what: String| CostMapError::Numerical {
                        area,
                        step: k,
                        what,
                    };
                    let spec = if want_spectrum {
                        let s = mw.spectrum(w).map_err(fail)?;
                        res.spectra.push(s);
                        Some(s)
                    } else {
                        None
                    };
                    match evaluation {
                        Evaluation::Sensitivity => {}
                        Evaluation::TraceAndLogDet => {
                            let (tr, ld) = mw
                                .theta_trace_and_log_det(w, prior.as_ref())
                                .map_err(fail)?;
                            res.values.push(tr);
                            res.second.push(ld);
                        }
                        Evaluation::Value => {
                            let g = Gramian {
                                ws: mw,
                                w,
                                prior: prior.as_ref(),
                                spectrum: spec,
                            };
                            res.values.push(rule.value(g).map_err(fail)?)
                        }
                    }
                    Ok(())
                })?;
                Ok(res)
            },
        )
        .collect();

    let (nax, nay) = plan.na;
    let mut map = CostMap::new(plan.steps, nax, nay);
    let mut second = CostMap::new(plan.steps, nax, nay);
    let mut spectra = Vec::new();
    for (a, r) in results.into_iter().enumerate() {
        let r = r?;
        let (m, nn) = plan.area(a);
        for (k, &u) in r.values.iter().enumerate() {
            map.set(k + 1, m, nn, u);
        }
        for (k, &u) in r.second.iter().enumerate() {
            second.set(k + 1, m, nn, u);
        }
        spectra.extend(r.spectra);
    }
    let mut parts = None;
    if evaluation == Evaluation::TraceAndLogDet {
        let blended = map.blend(&second, settings.blend_weight);
        parts = Some((std::mem::replace(&mut map, blended), second));
    }
    let mut out = CostMapOutput::of(
        map,
        plan.t0,
        plan.past_samples,
        SpectrumRange::of(dim, spectra.into_iter()),
    );
    out.parts = parts;
    Ok(out)
}

impl CostMapOutput {
    /// The output of a finished map: its status and range, with the call's diagnostics.
    pub(crate) fn of(
        map: CostMap,
        t0: f64,
        past_samples: usize,
        spectrum: Option<SpectrumRange>,
    ) -> Self {
        let non_finite = map.values().iter().filter(|v| !v.is_finite()).count();
        let range = map.values().iter().copied().filter(|v| v.is_finite()).fold(
            None,
            |acc: Option<(f64, f64)>, v| {
                Some(acc.map_or((v, v), |(lo, hi)| (lo.min(v), hi.max(v))))
            },
        );
        CostMapOutput {
            map,
            parts: None,
            status: if non_finite == 0 {
                CostMapStatus::Finite
            } else {
                CostMapStatus::NonFinite { count: non_finite }
            },
            diagnostics: CostMapDiagnostics {
                t0,
                past_samples,
                range,
                spectrum,
            },
        }
    }
}
