//! The discretised process (5): `ċ = A(t) c + g(t) + B(t) θ`.
//!
//! With `process.advection = "central"` (the default), `A(t)` is the conservative
//! second-order central scheme of `PAPER-SCENARIO.md` §2 for
//! `∂c/∂t + ∇·(a c) = ∇·(d ∇c) + f` (1):
//!
//! ```text
//! ċ_mn = −[a_x(x_{m+1}, y_n) c_{m+1,n} − a_x(x_{m−1}, y_n) c_{m−1,n}] / 2h
//!        −[a_y(x_m, y_{n+1}) c_{m,n+1} − a_y(x_m, y_{n−1}) c_{m,n−1}] / 2h
//!        + d (c_{m+1,n} + c_{m−1,n} + c_{m,n+1} + c_{m,n−1} − 4 c_mn) / h²  + (B θ)_mn
//! ```
//!
//! A neighbour that is a boundary node is eliminated with the boundary condition and
//! its contribution goes to the known affine term `g(t)`: Dirichlet (3) `c = ρ` gives
//! `coef · ρ`; Neumann (2) `∂c/∂ν = κ` uses the boundary node as a ghost,
//! `c_ghost = c_adjacent + h κ` (one-sided difference along the outward normal), which
//! adds `coef` to the diagonal and `coef · h κ` to `g`. The paper's scenario is all
//! Dirichlet with `ρ = 0`, so `g = 0` there.
//!
//! The flux-form `upwind` and `tvd` schemes are assembled in `advection.rs` on the same
//! pattern and with the same boundary elimination.
//!
//! `B(t)` is (10): column `i` holds the bilinear weights (43) of the four nodes around
//! `ξ_i(t)`; weight on a boundary node is dropped. With `SourceScaling::Literal` the
//! entries are the weights themselves (`θ` in g s⁻¹ enters each node's value directly);
//! `PerArea` divides by `h²` so `c` is in g m⁻² (§3).
use std::sync::Arc;

use faer::Mat;

use super::advection::{Advection, FaceVelocities, FluxForm};
use super::flow::FlowField;
use super::source::SourceTrack;
use super::stepper::ProcessStepper;
use crate::grid::Grid;
use crate::sparse::Csr;

/// A boundary condition on one side of the rectangle.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum BoundaryCondition {
    /// (3): `c = ρ` on the side (units of `c`).
    Dirichlet { value: f64 },
    /// (2): `∂c/∂ν = κ` along the outward normal (units of `c` per m).
    Neumann { flux: f64 },
}

impl Default for BoundaryCondition {
    fn default() -> Self {
        Self::Dirichlet { value: 0.0 }
    }
}

/// Boundary conditions on the four sides (paper: all Dirichlet, `ρ = 0`).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Boundary {
    pub west: BoundaryCondition,
    pub east: BoundaryCondition,
    pub south: BoundaryCondition,
    pub north: BoundaryCondition,
}

impl Boundary {
    pub fn uniform(bc: BoundaryCondition) -> Self {
        Self {
            west: bc,
            east: bc,
            south: bc,
            north: bc,
        }
    }
}

/// How a leak rate enters `B` (§3).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SourceScaling {
    /// Entries are the bilinear weights (the paper's (10) taken literally).
    #[default]
    Literal,
    /// Weights divided by `h²`: `c` in g m⁻².
    PerArea,
}

/// The known, time-varying operators of (5) at one instant.
#[derive(Clone, Debug)]
pub struct Operators {
    pub t: f64,
    /// `A(t)`, `N_x N_y × N_x N_y`.
    pub a: Csr,
    /// Known affine boundary term `g(t)`.
    pub g: Vec<f64>,
    /// `B(t)`, `N_x N_y × N_θ`.
    pub b: Mat<f64>,
    /// Normal velocities at the faces at `t` (flux-form schemes only; empty for
    /// `central`).
    pub faces: FaceVelocities,
}

/// The true process: grid, diffusion, current, sources and boundary.
#[derive(Clone)]
pub struct ProcessModel {
    pub grid: Grid,
    /// Diffusion constant `d` (m² s⁻¹), Table IV: 60·10⁻⁶.
    pub diffusion: f64,
    pub flow: Arc<dyn FlowField>,
    pub sources: Vec<Arc<dyn SourceTrack>>,
    pub boundary: Boundary,
    pub scaling: SourceScaling,
    /// The spatial scheme of the advective term (`advection.rs`).
    pub advection: Advection,
}

/// Which neighbour of a node an entry belongs to.
#[derive(Clone, Copy)]
enum Dir {
    W,
    E,
    S,
    N,
}

impl ProcessModel {
    pub fn n_states(&self) -> usize {
        self.grid.n_states()
    }

    pub fn n_theta(&self) -> usize {
        self.sources.len()
    }

    /// Fresh operators with the fixed sparsity pattern, evaluated at `t`.
    pub fn operators(&self, t: f64) -> Operators {
        let g = &self.grid;
        let mut rows = Vec::with_capacity(g.n_states());
        for i in 0..g.n_states() {
            let (m, n) = g.node_of(i);
            let mut r = vec![(i, 0.0)];
            for (mm, nn) in [(m - 1, n), (m + 1, n), (m, n - 1), (m, n + 1)] {
                if let Some(j) = g.state(mm, nn) {
                    r.push((j, 0.0));
                }
            }
            rows.push(r);
        }
        let mut ops = Operators {
            t,
            a: Csr::from_rows(g.n_states(), &rows),
            g: vec![0.0; g.n_states()],
            b: Mat::zeros(g.n_states(), self.n_theta()),
            faces: FaceVelocities::default(),
        };
        self.update(t, &mut ops);
        ops
    }

    /// Re-evaluate `A(t)`, `g(t)`, `B(t)` in place (no allocation after the first
    /// call). For `tvd` this `A` is the upwind part `A_up(t)` (`ψ = 0`) until
    /// [`Self::freeze_limiter`] sets the limiter from a state.
    pub fn update(&self, t: f64, ops: &mut Operators) {
        ops.t = t;
        match self.advection {
            Advection::Central => self.assemble_a(t, &mut ops.a, &mut ops.g),
            Advection::Upwind | Advection::Tvd => {
                ops.faces.evaluate(&self.grid, &*self.flow, t);
                self.flux_form(&ops.faces, None)
                    .assemble(&mut ops.a, &mut ops.g);
            }
        }
        self.assemble_b(t, &mut ops.b);
    }

    /// For `tvd`: set `A` to the state-dependent coefficient matrix `A_tvd(t; c)` of
    /// `advection.rs`, so that `A c + g` is the limited scheme's operator at `c`. A
    /// no-op for the linear schemes.
    pub fn freeze_limiter(&self, ops: &mut Operators, c: &[f64]) {
        if self.advection == Advection::Tvd {
            self.flux_form(&ops.faces, Some(c))
                .assemble(&mut ops.a, &mut ops.g);
        }
    }

    /// The largest step (s) that keeps the scheme positive at the operators' time
    /// (`advection.rs`); ∞ for `central`.
    pub fn cfl_dt_max(&self, ops: &Operators) -> f64 {
        if self.advection.is_central() {
            return f64::INFINITY;
        }
        super::advection::cfl_dt_max(self.advection, &self.grid, &ops.faces, self.diffusion)
    }

    fn flux_form<'a>(&'a self, faces: &'a FaceVelocities, c: Option<&'a [f64]>) -> FluxForm<'a> {
        FluxForm {
            grid: &self.grid,
            diffusion: self.diffusion,
            boundary: &self.boundary,
            faces,
            limiter_state: c,
        }
    }

    fn assemble_a(&self, t: f64, a: &mut Csr, gvec: &mut [f64]) {
        let g = &self.grid;
        let h = g.h;
        let dd = self.diffusion / (h * h);
        for i in 0..g.n_states() {
            let (m, n) = g.node_of(i);
            let mut diag = -4.0 * dd;
            let mut affine = 0.0;
            let start = a.indptr[i];
            let end = a.indptr[i + 1];
            // Pattern order: diagonal first, then W, E, S, N among the interior ones.
            let mut k = start + 1;
            for (dir, mm, nn) in [
                (Dir::W, m - 1, n),
                (Dir::E, m + 1, n),
                (Dir::S, m, n - 1),
                (Dir::N, m, n + 1),
            ] {
                let p = g.node(mm, nn);
                let v = self.flow.velocity(t, p);
                let coef = match dir {
                    Dir::W => v[0] / (2.0 * h) + dd,
                    Dir::E => -v[0] / (2.0 * h) + dd,
                    Dir::S => v[1] / (2.0 * h) + dd,
                    Dir::N => -v[1] / (2.0 * h) + dd,
                };
                if g.state(mm, nn).is_some() {
                    a.values[k] = coef;
                    k += 1;
                } else {
                    let bc = match dir {
                        Dir::W => self.boundary.west,
                        Dir::E => self.boundary.east,
                        Dir::S => self.boundary.south,
                        Dir::N => self.boundary.north,
                    };
                    match bc {
                        BoundaryCondition::Dirichlet { value } => affine += coef * value,
                        BoundaryCondition::Neumann { flux } => {
                            diag += coef;
                            affine += coef * h * flux;
                        }
                    }
                }
            }
            debug_assert_eq!(k, end);
            a.values[start] = diag;
            gvec[i] = affine;
        }
    }

    fn assemble_b(&self, t: f64, b: &mut Mat<f64>) {
        let g = &self.grid;
        let scale = match self.scaling {
            SourceScaling::Literal => 1.0,
            SourceScaling::PerArea => 1.0 / (g.h * g.h),
        };
        for (j, s) in self.sources.iter().enumerate() {
            for i in 0..g.n_states() {
                b[(i, j)] = 0.0;
            }
            if let Some(corners) = g.cell(s.position(t)) {
                for c in corners {
                    if let Some(i) = g.state(c.m, c.n) {
                        b[(i, j)] += scale * c.w;
                    }
                }
            }
        }
    }

    /// `out = A c + g + B θ`.
    pub fn rhs(ops: &Operators, c: &[f64], theta: &[f64], out: &mut [f64]) {
        ops.a.mul_vec(c, out);
        for (i, o) in out.iter_mut().enumerate() {
            let mut s = ops.g[i];
            for (j, th) in theta.iter().enumerate() {
                s += ops.b[(i, j)] * th;
            }
            *o += s;
        }
    }
}

/// Classical RK4 for the true process over `[t, t + dt]`, given the operators at
/// `t`, `t + dt/2` and `t + dt`. The spectrum of `A(t)` on the paper grid lies within
/// about `0.2 s⁻¹` of the origin, so a step of 0.1 s is far inside RK4's stability
/// region; the convergence test in `tests/process.rs` fixes the default.
pub struct Rk4Workspace {
    k: [Vec<f64>; 4],
    tmp: Vec<f64>,
}

impl Rk4Workspace {
    pub fn new(n: usize) -> Self {
        Self {
            k: std::array::from_fn(|_| vec![0.0; n]),
            tmp: vec![0.0; n],
        }
    }

    pub fn step(&mut self, ops: [&Operators; 3], c: &mut [f64], theta: &[f64], dt: f64) {
        let [o0, om, o1] = ops;
        let [k1, k2, k3, k4] = &mut self.k;
        ProcessModel::rhs(o0, c, theta, k1);
        for i in 0..c.len() {
            self.tmp[i] = c[i] + 0.5 * dt * k1[i];
        }
        ProcessModel::rhs(om, &self.tmp, theta, k2);
        for i in 0..c.len() {
            self.tmp[i] = c[i] + 0.5 * dt * k2[i];
        }
        ProcessModel::rhs(om, &self.tmp, theta, k3);
        for i in 0..c.len() {
            self.tmp[i] = c[i] + dt * k3[i];
        }
        ProcessModel::rhs(o1, &self.tmp, theta, k4);
        for i in 0..c.len() {
            c[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
    }
}

/// The true `c` at `t = 0`: the process alone from `c(t_start) = 0` (the leaking
/// before estimation starts, spec §7), with step `dt`.
pub fn spin_up(model: &ProcessModel, theta: &[f64], t_start: f64, dt: f64) -> Vec<f64> {
    let mut c = vec![0.0; model.n_states()];
    integrate(model, &mut c, theta, t_start, 0.0, dt, |_, _| {});
    c
}

/// Integrate the true process from `t0` to `t1` with step `dt` (RK4 for `central`,
/// SSP-RK3 for `upwind` and `tvd`, `stepper.rs`), calling `each(t, c)` after every step
/// (and once at `t0`).
pub fn integrate(
    model: &ProcessModel,
    c: &mut [f64],
    theta: &[f64],
    t0: f64,
    t1: f64,
    dt: f64,
    mut each: impl FnMut(f64, &[f64]),
) {
    let steps = ((t1 - t0) / dt).round().max(0.0) as usize;
    let mut o0 = model.operators(t0);
    let mut om = o0.clone();
    let mut o1 = o0.clone();
    let mut ws = ProcessStepper::new(model);
    each(t0, c);
    for s in 0..steps {
        let t = t0 + s as f64 * dt;
        model.update(t + 0.5 * dt, &mut om);
        model.update(t + dt, &mut o1);
        ws.step(model, [&mut o0, &mut om, &mut o1], c, theta, dt);
        std::mem::swap(&mut o0, &mut o1);
        each(t + dt, c);
    }
}
