//! The extended observability Gramian of each area and future step, (39) with the
//! reference time of (41) (`PAPER-SCENARIO.md` §8):
//!
//! ```text
//! W̃ᵏ_mn = ∫_{t₀}^{t} Φ̃ᵀ(τ, t₀) C̃ᵀ(q(τ)) C̃(q(τ)) Φ̃(τ, t₀) dτ                 (past)
//!        + ∫_{t}^{t + k D_t} Φ̃ᵀ(τ, r) C̃ᵀ(Q_mn) C̃(Q_mn) Φ̃(τ, r) dτ,  k = 1..N_H  (future)
//! ```
//!
//! with `t₀ = max(0, t − T_H)`, `Q_mn = (D_xy m, D_xy n)`, `D_xy = γ_xy h`, and the
//! future reference `r = t₀` ([`GramianReference::PastStart`], (41), default) or `r = t`
//! ([`GramianReference::Now`], the literal (39), by a second transition matrix
//! integrated from `Φ̃(t, t) = I`).
//!
//! **Past part.** The caller passes the measurement matrices actually used,
//! `(τ_i, C(q(τ_i)))`; those with `t₀ ≤ τ_i ≤ t` enter by the trapezoid rule on their
//! own (possibly uneven) times, so the past integral covers `[τ_first, τ_last]` of the
//! samples it is given (the simulator records one every `quadrature_dt`, from `t₀` to
//! `t`). It is shared by all areas.
//!
//! **Future part.** The trapezoid rule on `τ_j = t + j h_q`, `h_q = D_t / s`,
//! `s = ⌈D_t / quadrature_dt⌉`, accumulated step by step:
//! `W̃ᵏ = W̃ᵏ⁻¹ + Σ_j ω_j (C̃ Φ̃(τ_j))ᵀ (C̃ Φ̃(τ_j))` over the nodes of step `k`.
//!
//! **Sparsity.** `C̃ Φ̃ = C X` with `X = [Φ Γ]` the top block rows, and every sensor
//! row has at most four entries, so `C̃ Φ̃` costs a few row combinations of `X`. At a
//! node (the default sensor at an area centre) it is one unit row `e_j`, and each
//! quadrature node adds the rank-one term `φ_jᵀ φ_j`, `φ_j` = row `j` of `Φ̃`. The
//! rows of one step are stacked, scaled by `√ω_j`, into `S_k` and added as one product
//! `S_kᵀ S_k`.
use faer::linalg::matmul::matmul;
use faer::{Accum, Mat, MatMut, MatRef, Par};

use super::approximator::CostMapInput;
use super::extended::Transition;
use super::map::{Area, CostMapError};
use super::settings::{CostMapSettings, GramianReference};
use crate::sensing::{moving_rows, sensor_rows, Footprint, SensorRow};

/// Everything shared by the areas of one cost-map call.
pub(crate) struct Plan {
    pub t0: f64,
    pub n: usize,
    pub n_theta: usize,
    /// Areas per side.
    pub na: (usize, usize),
    pub steps: usize,
    /// Quadrature intervals per planner step, `s`.
    pub sub: usize,
    pub h_q: f64,
    /// Past part of `W̃`.
    pub past: Mat<f64>,
    pub past_samples: usize,
    /// `Φ̃(τ_j, r)` at the future nodes `τ_j = t + j h_q`, `j = 0..=N_H s`.
    pub future: Transition,
    /// Non-empty sensor rows of a static sensor at each area centre, area index
    /// `(n − 1) N_areas,x + (m − 1)`.
    pub areas: Vec<Vec<SensorRow>>,
}

/// Per-thread buffers of the future accumulation.
pub(crate) struct GramianWorkspace {
    pub w: Mat<f64>,
    s: Mat<f64>,
}

impl GramianWorkspace {
    pub fn new(plan: &Plan) -> Self {
        let rows = plan.areas.iter().map(Vec::len).max().unwrap_or(0) * (plan.sub + 1);
        let dim = plan.n + plan.n_theta;
        Self {
            w: Mat::zeros(dim, dim),
            s: Mat::zeros(rows, dim),
        }
    }
}

/// `out = √ω · (row · X)`, one row of `C̃ Φ̃`.
fn sensor_row_times(row: &SensorRow, x: MatRef<'_, f64>, scale: f64, mut out: MatMut<'_, f64>) {
    for c in 0..x.ncols() {
        out[(0, c)] = scale * row.iter().map(|(j, w)| w * x[(j, c)]).sum::<f64>();
    }
}

/// Quadrature intervals per planner step `s = ⌈D_t / quadrature_dt⌉` and their length
/// `h_q = D_t / s` (s).
pub(crate) fn quadrature(settings: &CostMapSettings) -> (usize, f64) {
    let sub = ((settings.dt_plan / settings.quadrature_dt) * (1.0 - 1e-9)).ceil() as usize;
    let sub = sub.max(1);
    (sub, settings.dt_plan / sub as f64)
}

/// The past samples inside `[t₀, t]` in time order, as `(index into samples, τ_i
/// clamped to [t₀, t], ω_i)` with the trapezoid weights of the past part of (39) on
/// their own (possibly uneven) times: `ω_i = (τ_{i+1} − τ_{i−1}) / 2`, one-sided at the
/// ends (s).
pub(crate) fn past_weights(
    samples: &[(f64, crate::sensing::MeasurementMatrix)],
    t0: f64,
    t: f64,
) -> Vec<(usize, f64, f64)> {
    let eps = 1e-9 * (1.0 + t.abs());
    let mut used: Vec<usize> = (0..samples.len())
        .filter(|&i| {
            let tau = samples[i].0;
            tau >= t0 - eps && tau <= t + eps
        })
        .collect();
    used.sort_by(|&a, &b| samples[a].0.total_cmp(&samples[b].0));
    let times: Vec<f64> = used.iter().map(|&i| samples[i].0.clamp(t0, t)).collect();
    let nt = times.len();
    (0..nt)
        .map(|k| {
            let lo = times[k.saturating_sub(1)];
            let hi = times[(k + 1).min(nt - 1)];
            (used[k], times[k], 0.5 * (hi - lo))
        })
        .collect()
}

/// Areas per side and the non-empty sensor rows of a static sensor at each area
/// centre `Q_mn = (D_xy m, D_xy n)`, area index `(n − 1) N_areas,x + (m − 1)`.
///
/// A swath reads across the track a UAV will fly, which the map does not know: an
/// area's rows are those of a swath flown along `x` and of one flown along `y`, each
/// scaled by `1/√2`, so that their `CᵀC` is the mean of the two headings' (the
/// information of a heading drawn at random from the two).
pub(crate) fn area_rows(
    settings: &CostMapSettings,
    grid: &crate::grid::Grid,
    sensor: Footprint,
) -> ((usize, usize), Vec<Vec<SensorRow>>) {
    let na = settings.areas(grid);
    let d_xy = settings.gamma_xy as f64 * grid.h;
    let mut areas = Vec::with_capacity(na.0 * na.1);
    for an in 1..=na.1 {
        for am in 1..=na.0 {
            let q = Some([d_xy * am as f64, d_xy * an as f64]);
            let mut r = match sensor {
                Footprint::Swath { .. } => {
                    let mut r = moving_rows(grid, sensor, q, [1.0, 0.0]);
                    r.extend(moving_rows(grid, sensor, q, [0.0, 1.0]));
                    for row in &mut r {
                        row.scale(std::f64::consts::FRAC_1_SQRT_2);
                    }
                    r
                }
                _ => sensor_rows(grid, sensor, q),
            };
            r.retain(|r| r.len > 0);
            areas.push(r);
        }
    }
    (na, areas)
}

impl Plan {
    pub fn new(settings: &CostMapSettings, input: &CostMapInput<'_>) -> Result<Plan, CostMapError> {
        let model = input.model;
        let grid = model.grid;
        settings
            .validate(&grid)
            .map_err(|e| CostMapError::Input(e.within("costmap").to_string()))?;
        let t = input.t;
        if !t.is_finite() {
            return Err(CostMapError::Input(format!("time t = {t} is not finite")));
        }
        let (n, p) = (model.n_states(), model.n_theta());
        let dim = n + p;
        let t0 = (t - settings.t_past).max(0.0).min(t);

        let past_w = past_weights(input.samples, t0, t);
        let past_times: Vec<f64> = past_w.iter().map(|&(_, tau, _)| tau).collect();
        for &(i, _, _) in &past_w {
            assert_eq!(
                input.samples[i].1.ncols, n,
                "past sample {i}: C has {} columns, the model {n} states",
                input.samples[i].1.ncols
            );
        }

        let (sub, h_q) = quadrature(settings);
        let steps = settings.steps;
        let fut_times: Vec<f64> = (0..=steps * sub).map(|j| t + j as f64 * h_q).collect();

        let (past_tr, future) = match settings.reference {
            GramianReference::PastStart => {
                let mut all = past_times.clone();
                all.extend_from_slice(&fut_times);
                let mut tr = Transition::integrate(model, t0, &all);
                let fut_top = tr.top.split_off(past_times.len());
                tr.times.truncate(past_times.len());
                let future = Transition {
                    n,
                    n_theta: p,
                    t_ref: t0,
                    times: fut_times,
                    top: fut_top,
                };
                (tr, future)
            }
            GramianReference::Now => (
                Transition::integrate(model, t0, &past_times),
                Transition::integrate(model, t, &fut_times),
            ),
        };

        // Past part: trapezoid on the sample times, as one product SᵀS.
        let rows: Vec<(usize, f64, &SensorRow)> = past_w
            .iter()
            .enumerate()
            .filter(|(_, &(_, _, w))| w > 0.0)
            .flat_map(|(k, &(i, _, w))| {
                input.samples[i]
                    .1
                    .rows
                    .iter()
                    .filter(|r| r.len > 0)
                    .map(move |r| (k, w, r))
            })
            .collect();
        let mut s = Mat::zeros(rows.len(), dim);
        for (r, &(k, w, row)) in rows.iter().enumerate() {
            sensor_row_times(
                row,
                past_tr.top[k].as_ref(),
                w.sqrt(),
                s.as_mut().subrows_mut(r, 1),
            );
        }
        let mut past = Mat::zeros(dim, dim);
        matmul(
            past.as_mut(),
            Accum::Replace,
            s.transpose(),
            s.as_ref(),
            1.0,
            Par::Seq,
        );

        let (na, areas) = area_rows(settings, &grid, input.sensor);
        Ok(Plan {
            t0,
            n,
            n_theta: p,
            na,
            steps,
            sub,
            h_q,
            past,
            past_samples: past_w.len(),
            future,
            areas,
        })
    }

    /// The 1-based area `(m, n)` of area index `a`.
    pub fn area(&self, a: usize) -> Area {
        (a % self.na.0 + 1, a / self.na.0 + 1)
    }

    /// Build `W̃ᵏ` of area `a` for `k = 1..N_H` in `ws.w`, calling `f(k, W̃ᵏ)` after each.
    pub fn area_steps(
        &self,
        a: usize,
        ws: &mut GramianWorkspace,
        mut f: impl FnMut(usize, MatRef<'_, f64>) -> Result<(), CostMapError>,
    ) -> Result<(), CostMapError> {
        ws.w.copy_from(&self.past);
        let rows = &self.areas[a];
        let per = rows.len() * (self.sub + 1);
        for k in 1..=self.steps {
            let mut r = 0;
            for jj in 0..=self.sub {
                let j = (k - 1) * self.sub + jj;
                let w = if jj == 0 || jj == self.sub {
                    0.5 * self.h_q
                } else {
                    self.h_q
                };
                for row in rows {
                    sensor_row_times(
                        row,
                        self.future.top[j].as_ref(),
                        w.sqrt(),
                        ws.s.as_mut().subrows_mut(r, 1),
                    );
                    r += 1;
                }
            }
            let s = ws.s.as_ref().subrows(0, per);
            matmul(ws.w.as_mut(), Accum::Add, s.transpose(), s, 1.0, Par::Seq);
            f(k, ws.w.as_ref())?;
        }
        Ok(())
    }
}

/// All Gramians `W̃ᵏ_mn` of one call, for analysis and tests (the cost map itself does
/// not keep them: 81 areas × 8 steps × 83² doubles is 36 MB).
#[derive(Clone, Debug)]
pub struct Gramians {
    /// Start of the past horizon, `t₀ = max(0, t − T_H)`.
    pub t0: f64,
    /// The past part alone.
    pub past: Mat<f64>,
    /// Number of past samples that entered.
    pub past_samples: usize,
    pub steps: usize,
    /// Areas per side.
    pub nx: usize,
    pub ny: usize,
    w: Vec<Mat<f64>>,
}

impl Gramians {
    /// `W̃ᵏ_mn`, 1-based `k, m, n`.
    #[track_caller]
    pub fn get(&self, k: usize, m: usize, n: usize) -> MatRef<'_, f64> {
        assert!(
            (1..=self.steps).contains(&k)
                && (1..=self.nx).contains(&m)
                && (1..=self.ny).contains(&n)
        );
        self.w[((n - 1) * self.nx + (m - 1)) * self.steps + (k - 1)].as_ref()
    }
}

/// Compute and keep every `W̃ᵏ_mn` (same numbers as [`super::cost_map`] uses).
pub fn extended_gramians(
    settings: &CostMapSettings,
    input: &CostMapInput<'_>,
) -> Result<Gramians, CostMapError> {
    let plan = Plan::new(settings, input)?;
    let mut ws = GramianWorkspace::new(&plan);
    let mut w = Vec::with_capacity(plan.areas.len() * plan.steps);
    for a in 0..plan.areas.len() {
        plan.area_steps(a, &mut ws, |_, m| {
            w.push(m.to_owned());
            Ok(())
        })?;
    }
    Ok(Gramians {
        t0: plan.t0,
        past: plan.past.clone(),
        past_samples: plan.past_samples,
        steps: plan.steps,
        nx: plan.na.0,
        ny: plan.na.1,
        w,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::Grid;
    use crate::sensing::MeasurementMatrix;

    /// A swath's area rows carry the mean information of the two headings: their
    /// `Σ rᵀr` equals `½ (C_xᵀC_x + C_yᵀC_y)` of the swath flown along x and along y at
    /// the area centre, built by `MeasurementMatrix::moving` (tolerance 1e-15: one
    /// product of weights in [0, 1] and a factor ½).
    #[test]
    fn swath_area_rows_average_the_two_headings() {
        let grid = Grid::new(9, 9, 50.0);
        let settings = CostMapSettings::default();
        let fp = Footprint::Swath {
            width_m: 120.0,
            samples: 4,
        };
        let (na, areas) = area_rows(&settings, &grid, fp);
        let d_xy = settings.gamma_xy as f64 * grid.h;
        let n = grid.n_states();
        for (k, rows) in areas.iter().enumerate() {
            let q = [d_xy * (k % na.0 + 1) as f64, d_xy * (k / na.0 + 1) as f64];
            let mut want = faer::Mat::<f64>::zeros(n, n);
            for v in [[1.0, 0.0], [0.0, 1.0]] {
                let c = MeasurementMatrix::moving(&grid, fp, &[q], Some(&[v]), None).to_dense();
                want += 0.5 * c.transpose() * &c;
            }
            let mut got = faer::Mat::<f64>::zeros(n, n);
            for r in rows {
                for (i, a) in r.iter() {
                    for (j, b) in r.iter() {
                        got[(i, j)] += a * b;
                    }
                }
            }
            let err = (&got - &want).norm_max();
            assert!(err < 1e-15, "area {k} at {q:?}: {err:e}");
        }
    }
}
