//! The extended system (35)–(38) and its transition matrix.
//!
//! With `c̃ = (c, θ)`, `N = n + N_θ`:
//!
//! ```text
//! d c̃/dt = Ã(t) c̃,   Ã(t) = [[A(t), B(t)], [0, 0]]      (35), (37)
//! y      = C̃(q) c̃,   C̃(q) = [C(q), 0]                    (36), (38)
//! ```
//!
//! The transition matrix has the block form `Φ̃(τ, s) = [[Φ, Γ], [0, I]]` with
//! `∂Φ/∂τ = A Φ`, `Φ(s, s) = I` and `∂Γ/∂τ = A Γ + B`, `Γ(s, s) = 0`. Only the top block
//! row `X = [Φ Γ]` (`n × N`) is integrated and stored; it obeys `Ẋ = A X + [0 B]`. The
//! affine boundary term `g(t)` of (5) does not enter a transition matrix.
//!
//! The integrator is classical RK4 with the sparse `A(t)` (`Csr::mul_mat`), the
//! operators evaluated at `s`, `s + h/2`, `s + h`. Between consecutive requested times
//! the step is at most [`MAX_RK4_STEP`]; the spectrum of `A(t)` on the paper grid lies
//! within about `0.2 s⁻¹` of the origin, so `|hλ| ≤ 0.1` and the local error is far
//! below the quadrature error (the semigroup test in `tests/costmap.rs` measures it).
//!
//! The same right-hand side `Ẋ = A X + [0 B]` propagates the observer's sensitivity
//! `Ψ` open loop (`Ψ̇ = A Ψ + B`, the gain term `−L C Ψ` of (20) dropped because the
//! future gain is unknown): [`propagate`] with `X₀ = Ψ(t)`.
use faer::{Mat, MatRef};

use crate::process::{Operators, ProcessModel};

/// Largest RK4 step (s) between requested times.
pub const MAX_RK4_STEP: f64 = 0.5;

/// Dense `Ã(t)` of (37) (tests and small systems).
pub fn extended_a(ops: &Operators) -> Mat<f64> {
    let n = ops.a.nrows;
    let p = ops.b.ncols();
    let a = ops.a.to_dense();
    Mat::from_fn(n + p, n + p, |i, j| {
        if i >= n {
            0.0
        } else if j < n {
            a[(i, j)]
        } else {
            ops.b[(i, j - n)]
        }
    })
}

/// `Φ̃(τ_i, t_ref)` at an increasing list of times `τ_i ≥ t_ref`, stored as the top
/// block rows `[Φ Γ]` (`n × N`); the bottom block `[0 I]` is implicit.
#[derive(Clone, Debug)]
pub struct Transition {
    pub n: usize,
    pub n_theta: usize,
    pub t_ref: f64,
    pub times: Vec<f64>,
    pub top: Vec<Mat<f64>>,
}

impl Transition {
    /// Integrate `Φ̃(·, t_ref)` from `Φ̃(t_ref, t_ref) = I` through `times`
    /// (non-decreasing, all `≥ t_ref`).
    pub fn integrate(model: &ProcessModel, t_ref: f64, times: &[f64]) -> Transition {
        let n = model.n_states();
        let p = model.n_theta();
        let x0 = Mat::from_fn(n, n + p, |i, j| if i == j { 1.0 } else { 0.0 });
        Transition {
            n,
            n_theta: p,
            t_ref,
            times: times.to_vec(),
            top: propagate(model, x0.as_ref(), t_ref, times),
        }
    }

    /// Dimension `N = n + N_θ` of the extended state.
    pub fn dim(&self) -> usize {
        self.n + self.n_theta
    }

    /// The full `N × N` matrix `Φ̃(τ_i, t_ref)`.
    pub fn full(&self, i: usize) -> Mat<f64> {
        let (n, nn) = (self.n, self.dim());
        let x = &self.top[i];
        Mat::from_fn(nn, nn, |r, c| {
            if r < n {
                x[(r, c)]
            } else if r == c {
                1.0
            } else {
                0.0
            }
        })
    }
}

/// Propagate `Ẋ = A(s) X + [0 B(s)]` (`B` added to the last `N_θ` columns of `X`) from
/// `X(t_start) = x0` and return `X` at each of `times` (non-decreasing, `≥ t_start`).
#[track_caller]
pub fn propagate(
    model: &ProcessModel,
    x0: MatRef<'_, f64>,
    t_start: f64,
    times: &[f64],
) -> Vec<Mat<f64>> {
    let n = model.n_states();
    let p = model.n_theta();
    assert!(
        x0.nrows() == n && x0.ncols() >= p,
        "propagate: X₀ is {}×{}, need {n} rows and at least N_θ = {p} columns",
        x0.nrows(),
        x0.ncols()
    );
    let mut rk = Rk4Mat::new(model, t_start, x0.ncols());
    let mut x = x0.to_owned();
    let mut s = t_start;
    let mut out = Vec::with_capacity(times.len());
    for &tau in times {
        assert!(
            tau >= s - 1e-9,
            "propagate: times must be non-decreasing from {t_start}, got {tau} after {s}"
        );
        let span = tau - s;
        if span > 1e-12 {
            let steps = (span / MAX_RK4_STEP - 1e-9).ceil().max(1.0) as usize;
            let h = span / steps as f64;
            for i in 0..steps {
                let t0 = s + i as f64 * h;
                let t1 = if i + 1 == steps { tau } else { t0 + h };
                rk.step(model, &mut x, t0, t1);
            }
        }
        s = s.max(tau);
        out.push(x.clone());
    }
    out
}

/// RK4 for `Ẋ = A X + [0 B]` with preallocated stages and operators. The kernels
/// work on contiguous columns (faer's owned matrices are column-major).
struct Rk4Mat {
    o0: Operators,
    om: Operators,
    o1: Operators,
    k: [Mat<f64>; 4],
    tmp: Mat<f64>,
}

impl Rk4Mat {
    fn new(model: &ProcessModel, t: f64, width: usize) -> Self {
        let n = model.n_states();
        let o0 = model.operators(t);
        Self {
            om: o0.clone(),
            o1: o0.clone(),
            o0,
            k: std::array::from_fn(|_| Mat::zeros(n, width)),
            tmp: Mat::zeros(n, width),
        }
    }

    /// `out = A X + [0 B]`, column by column over the CSR rows of `A`.
    fn rhs(ops: &Operators, x: &Mat<f64>, out: &mut Mat<f64>) {
        let a = &ops.a;
        let w = x.ncols();
        let p = ops.b.ncols();
        for c in 0..w {
            let xc = x.col_as_slice(c);
            let oc = out.col_as_slice_mut(c);
            for (i, o) in oc.iter_mut().enumerate() {
                let r = a.indptr[i]..a.indptr[i + 1];
                *o = a.indices[r.clone()]
                    .iter()
                    .zip(&a.values[r])
                    .map(|(&j, &v)| v * xc[j])
                    .sum();
            }
            if c + p >= w {
                let bc = ops.b.col_as_slice(c + p - w);
                for (o, b) in oc.iter_mut().zip(bc) {
                    *o += b;
                }
            }
        }
    }

    fn step(&mut self, model: &ProcessModel, x: &mut Mat<f64>, t0: f64, t1: f64) {
        let h = t1 - t0;
        if self.o0.t != t0 {
            model.update(t0, &mut self.o0);
        }
        model.update(0.5 * (t0 + t1), &mut self.om);
        model.update(t1, &mut self.o1);
        let [k1, k2, k3, k4] = &mut self.k;
        let tmp = &mut self.tmp;
        Self::rhs(&self.o0, x, k1);
        axpy_into(tmp, x, 0.5 * h, k1);
        Self::rhs(&self.om, tmp, k2);
        axpy_into(tmp, x, 0.5 * h, k2);
        Self::rhs(&self.om, tmp, k3);
        axpy_into(tmp, x, h, k3);
        Self::rhs(&self.o1, tmp, k4);
        for c in 0..x.ncols() {
            let (a, b, cc, d) = (
                k1.col_as_slice(c),
                k2.col_as_slice(c),
                k3.col_as_slice(c),
                k4.col_as_slice(c),
            );
            for (i, xi) in x.col_as_slice_mut(c).iter_mut().enumerate() {
                *xi += h / 6.0 * (a[i] + 2.0 * b[i] + 2.0 * cc[i] + d[i]);
            }
        }
        std::mem::swap(&mut self.o0, &mut self.o1);
    }
}

/// `out = x + a k`.
fn axpy_into(out: &mut Mat<f64>, x: &Mat<f64>, a: f64, k: &Mat<f64>) {
    for c in 0..x.ncols() {
        let (xc, kc) = (x.col_as_slice(c), k.col_as_slice(c));
        for (i, o) in out.col_as_slice_mut(c).iter_mut().enumerate() {
            *o = xc[i] + a * kc[i];
        }
    }
}
