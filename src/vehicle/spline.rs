//! C² cubic-spline reference through timed waypoints (Section IV: "cubic spline
//! interpolation is used to find the reference trajectories q_ref, r_ref and ṙ_ref").
//!
//! On each interval `[τ_j, τ_{j+1}]`, `h_j = τ_{j+1} − τ_j`, `u = (t − τ_j)/h_j`, each
//! coordinate is `s_j(u) = a_j + b_j u + c_j u² + d_j u³`, so
//! `q_ref = s_j`, `r_ref = s_j'/h_j`, `ṙ_ref = s_j''/h_j²`. Conditions (4 per segment):
//! - value at both ends of every segment whose knot value is given;
//! - `C¹` and `C²` at every interior knot, plus `C⁰` where the knot value is free;
//! - start ([`SplineStart`]): natural `q̈ = 0`, clamped `q̇ = v`, or the full state
//!   `q̇ = v, q̈ = a`; end: natural `q̈ = 0`.
//!
//! A cubic cannot take three conditions at its first knot and still interpolate, so
//! [`SplineStart::State`] inserts one extra knot halfway into the first interval whose
//! value is an unknown. This keeps the system square (`4K × 4K` for `K` segments); it is
//! solved densely with faer's partial-pivot LU, both coordinates at once. (The
//! "initial value spline" that marches the start state forward without an end
//! condition is avoided: its errors grow ≈ `2 + √3 ≈ 3.7×` per knot.)
//!
//! Outside the knots: before `τ_0` the state at `τ_0` is returned unchanged; after
//! `τ_K` the reference continues in a straight line at the end velocity,
//! `q_ref = q(τ_K) + r(τ_K)(t − τ_K)`, `ṙ_ref = 0`. With the natural end this
//! extension is C² as well, so a plan that runs out is not a jump in force.

use faer::prelude::*;
use faer::Mat;
use serde::{Deserialize, Serialize};

use super::error::{check_finite, VehicleError};
use super::reference::{RefState, Reference};

/// A position `q` (m) to be reached at time `t` (s).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Waypoint {
    /// Time (s).
    pub t: f64,
    /// Position (m), east then north.
    pub q: [f64; 2],
}

/// Boundary condition at the first knot.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SplineStart {
    /// `q̈_ref(τ_0) = 0`.
    Natural,
    /// `q̇_ref(τ_0) = v` (m s⁻¹), clamped spline.
    Velocity([f64; 2]),
    /// `q̇_ref(τ_0) = r` (m s⁻¹) and `q̈_ref(τ_0) = r_dot` (m s⁻²); adds a free knot at
    /// the middle of the first interval.
    State {
        /// Start velocity (m s⁻¹).
        r: [f64; 2],
        /// Start acceleration (m s⁻²).
        r_dot: [f64; 2],
    },
}

/// Piecewise-cubic C² reference. Evaluation is a binary search plus Horner: no
/// allocation.
#[derive(Clone, Debug, PartialEq)]
pub struct SplineReference {
    /// Knot times `τ_0 < … < τ_K` (s), including an inserted free knot if any.
    knots: Vec<f64>,
    /// Per segment, per coordinate, `[a, b, c, d]` in the normalised variable `u`.
    coeffs: Vec<[[f64; 4]; 2]>,
}

fn validate_waypoints(wps: &[Waypoint], need: usize) -> Result<(), VehicleError> {
    if wps.len() < need {
        return Err(VehicleError::TooFewWaypoints {
            got: wps.len(),
            need,
        });
    }
    for (i, w) in wps.iter().enumerate() {
        check_finite(&[w.t], || format!("waypoint {i} time"))?;
        check_finite(&w.q, || format!("waypoint {i} position"))?;
        if i > 0 && w.t <= wps[i - 1].t {
            return Err(VehicleError::NonIncreasingTimes {
                index: i,
                prev_index: i - 1,
                prev: wps[i - 1].t,
                next: w.t,
            });
        }
    }
    Ok(())
}

impl SplineReference {
    /// Spline through `waypoints` (at least 2, strictly increasing finite times, finite
    /// positions) with the given start condition and a natural end.
    pub fn new(waypoints: &[Waypoint], start: SplineStart) -> Result<Self, VehicleError> {
        validate_waypoints(waypoints, 2)?;
        match start {
            SplineStart::Natural => {}
            SplineStart::Velocity(v) => check_finite(&v, || "spline start velocity".into())?,
            SplineStart::State { r, r_dot } => {
                check_finite(&r, || "spline start velocity".into())?;
                check_finite(&r_dot, || "spline start acceleration".into())?;
            }
        }
        // Knots, and which knot values are given (`Some`) or free (`None`).
        let mut knots: Vec<f64> = Vec::with_capacity(waypoints.len() + 1);
        let mut values: Vec<Option<[f64; 2]>> = Vec::with_capacity(waypoints.len() + 1);
        for (i, w) in waypoints.iter().enumerate() {
            if i == 1 && matches!(start, SplineStart::State { .. }) {
                knots.push(0.5 * (waypoints[0].t + w.t));
                values.push(None);
            }
            knots.push(w.t);
            values.push(Some(w.q));
        }
        let coeffs = solve_coefficients(&knots, &values, start)?;
        Ok(SplineReference { knots, coeffs })
    }

    /// Receding-horizon re-plan: a spline that starts at `t_switch` from `old`'s state
    /// `(q_ref, r_ref, ṙ_ref)(t_switch)` and then passes through the `waypoints` later
    /// than `t_switch`. Waypoints at or before `t_switch` are ignored (the past belongs
    /// to `old`), so the planner's whole list may be passed; at least one must remain.
    ///
    /// Pair with [`SwitchedReference`](super::SwitchedReference) to keep the history, or
    /// use the spline alone (before its first knot it holds the switch state).
    pub fn replan_from<R: Reference + ?Sized>(
        old: &R,
        t_switch: f64,
        waypoints: &[Waypoint],
    ) -> Result<Self, VehicleError> {
        check_finite(&[t_switch], || "switch time".into())?;
        let s = old.eval(t_switch);
        check_finite(
            &[s.q[0], s.q[1], s.r[0], s.r[1], s.r_dot[0], s.r_dot[1]],
            || format!("old reference state at t = {t_switch} s"),
        )?;
        for (i, w) in waypoints.iter().enumerate() {
            check_finite(&[w.t], || format!("waypoint {i} time"))?;
        }
        let future: Vec<Waypoint> = waypoints
            .iter()
            .copied()
            .filter(|w| w.t > t_switch)
            .collect();
        if future.is_empty() {
            return Err(VehicleError::TooFewWaypoints { got: 0, need: 1 });
        }
        let mut all = Vec::with_capacity(future.len() + 1);
        all.push(Waypoint {
            t: t_switch,
            q: s.q,
        });
        all.extend_from_slice(&future);
        SplineReference::new(
            &all,
            SplineStart::State {
                r: s.r,
                r_dot: s.r_dot,
            },
        )
    }

    /// Knot times (s), including the inserted free knot of [`SplineStart::State`].
    pub fn knots(&self) -> &[f64] {
        &self.knots
    }

    /// First knot time (s).
    pub fn start_time(&self) -> f64 {
        self.knots[0]
    }

    /// Last knot time (s).
    pub fn end_time(&self) -> f64 {
        self.knots[self.knots.len() - 1]
    }

    /// Value, first and second time derivative of segment `j` at `u ∈ [0, 1]`.
    fn eval_segment(&self, j: usize, u: f64) -> RefState {
        let h = self.knots[j + 1] - self.knots[j];
        let mut out = RefState::default();
        for (k, &[a, b, c, d]) in self.coeffs[j].iter().enumerate() {
            out.q[k] = a + u * (b + u * (c + u * d));
            out.r[k] = (b + u * (2.0 * c + u * 3.0 * d)) / h;
            out.r_dot[k] = (2.0 * c + u * 6.0 * d) / (h * h);
        }
        out
    }
}

impl Reference for SplineReference {
    fn eval(&self, t: f64) -> RefState {
        let n_seg = self.coeffs.len();
        if t.is_nan() || t <= self.knots[0] {
            return self.eval_segment(0, 0.0);
        }
        let t_end = self.end_time();
        if t >= t_end {
            let mut s = self.eval_segment(n_seg - 1, 1.0);
            let dt = t - t_end;
            for k in 0..2 {
                s.q[k] += s.r[k] * dt;
                s.r_dot[k] = 0.0;
            }
            return s;
        }
        // Segment j with τ_j ≤ t < τ_{j+1}.
        let j = (self.knots.partition_point(|&k| k <= t) - 1).min(n_seg - 1);
        let u = (t - self.knots[j]) / (self.knots[j + 1] - self.knots[j]);
        self.eval_segment(j, u)
    }
}

/// Assemble and solve the `4K × 4K` system for both coordinates.
#[allow(clippy::needless_range_loop)] // knot indices mirror the equations
fn solve_coefficients(
    knots: &[f64],
    values: &[Option<[f64; 2]>],
    start: SplineStart,
) -> Result<Vec<[[f64; 4]; 2]>, VehicleError> {
    let k_seg = knots.len() - 1;
    let n = 4 * k_seg;
    let h: Vec<f64> = knots.windows(2).map(|w| w[1] - w[0]).collect();
    let mut a = Mat::<f64>::zeros(n, n);
    let mut rhs = Mat::<f64>::zeros(n, 2);
    let mut row = 0;
    let idx = |j: usize, c: usize| 4 * j + c;
    let set_rhs = |rhs: &mut Mat<f64>, row: usize, v: [f64; 2]| {
        rhs[(row, 0)] = v[0];
        rhs[(row, 1)] = v[1];
    };
    for j in 0..k_seg {
        // s_j(0) = y_j
        if let Some(y) = values[j] {
            a[(row, idx(j, 0))] = 1.0;
            set_rhs(&mut rhs, row, y);
            row += 1;
        }
        // s_j(1) = y_{j+1}
        if let Some(y) = values[j + 1] {
            for c in 0..4 {
                a[(row, idx(j, c))] = 1.0;
            }
            set_rhs(&mut rhs, row, y);
            row += 1;
        }
    }
    for k in 1..k_seg {
        let (l, r) = (k - 1, k);
        let ratio = h[l] / h[r];
        if values[k].is_none() {
            // C⁰: s_l(1) − s_r(0) = 0
            for c in 0..4 {
                a[(row, idx(l, c))] = 1.0;
            }
            a[(row, idx(r, 0))] = -1.0;
            row += 1;
        }
        // C¹ (scaled by h_l): s_l'(1) − (h_l/h_r) s_r'(0) = 0
        a[(row, idx(l, 1))] = 1.0;
        a[(row, idx(l, 2))] = 2.0;
        a[(row, idx(l, 3))] = 3.0;
        a[(row, idx(r, 1))] = -ratio;
        row += 1;
        // C² (scaled by h_l²): s_l''(1) − (h_l/h_r)² s_r''(0) = 0
        a[(row, idx(l, 2))] = 2.0;
        a[(row, idx(l, 3))] = 6.0;
        a[(row, idx(r, 2))] = -2.0 * ratio * ratio;
        row += 1;
    }
    let h0 = h[0];
    match start {
        SplineStart::Natural => {
            a[(row, idx(0, 2))] = 1.0;
            row += 1;
        }
        SplineStart::Velocity(v) => {
            a[(row, idx(0, 1))] = 1.0;
            set_rhs(&mut rhs, row, [v[0] * h0, v[1] * h0]);
            row += 1;
        }
        SplineStart::State { r, r_dot } => {
            a[(row, idx(0, 1))] = 1.0;
            set_rhs(&mut rhs, row, [r[0] * h0, r[1] * h0]);
            row += 1;
            a[(row, idx(0, 2))] = 1.0;
            set_rhs(
                &mut rhs,
                row,
                [0.5 * r_dot[0] * h0 * h0, 0.5 * r_dot[1] * h0 * h0],
            );
            row += 1;
        }
    }
    // Natural end: s_{K-1}''(1) = 0.
    a[(row, idx(k_seg - 1, 2))] = 2.0;
    a[(row, idx(k_seg - 1, 3))] = 6.0;
    row += 1;
    assert_eq!(row, n, "spline system must be square");

    let x = a.partial_piv_lu().solve(&rhs);
    // Accept only a finite solution with a small residual relative to the data.
    let res = &a * &x - &rhs;
    let scale = 1.0 + rhs.norm_max() + x.norm_max();
    let small_residual = res.norm_max() <= 1e-9 * scale; // false for NaN too
    if !x.norm_max().is_finite() || !small_residual {
        return Err(VehicleError::SingularSpline { size: n });
    }
    Ok((0..k_seg)
        .map(|j| {
            let mut seg = [[0.0; 4]; 2];
            for (k, s) in seg.iter_mut().enumerate() {
                for (c, v) in s.iter_mut().enumerate() {
                    *v = x[(idx(j, c), k)];
                }
            }
            seg
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eval_at_knots_and_outside() {
        let w = [
            Waypoint {
                t: 1.0,
                q: [0.0, 0.0],
            },
            Waypoint {
                t: 2.0,
                q: [1.0, 2.0],
            },
            Waypoint {
                t: 4.0,
                q: [3.0, 2.0],
            },
        ];
        let s = SplineReference::new(&w, SplineStart::Natural).unwrap();
        for wp in &w {
            let e = s.eval(wp.t);
            assert!((e.q[0] - wp.q[0]).abs() < 1e-12 && (e.q[1] - wp.q[1]).abs() < 1e-12);
        }
        assert_eq!(s.eval(f64::NAN), s.eval(1.0));
        assert_eq!(s.eval(0.0), s.eval(1.0));
        assert_eq!(s.eval(4.0).r_dot, [0.0, 0.0]);
        // Two waypoints, natural ends: a straight line at constant speed.
        let l = SplineReference::new(&w[..2], SplineStart::Natural).unwrap();
        let e = l.eval(1.5);
        assert!((e.q[0] - 0.5).abs() < 1e-12 && (e.r[1] - 2.0).abs() < 1e-12);
        assert!(e.r_dot[0].abs() < 1e-12);
    }
}
