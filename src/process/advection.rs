//! The spatial scheme of the advective term in (1), `process.advection`.
//!
//! # Schemes
//! - [`Advection::Central`] (default, the paper's): the conservative central scheme of
//!   `model.rs`, with the current at the nodes. Second order, not monotone: on the paper
//!   scenario `c` reaches −1.27 against a maximum of 2.9 at `t = 300 s`.
//! - [`Advection::Upwind`]: first-order donor cell in flux form,
//!   `ċ_mn = −(F_{m+½,n} − F_{m−½,n})/h − (G_{m,n+½} − G_{m,n−½})/h + d Δ_h c + (Bθ)_mn`,
//!   `F_{m+½,n} = a⁺ c_mn + a⁻ c_{m+1,n}`, `a = a_x(t, (m+½)h, nh)` the normal velocity
//!   at the face midpoint (m s⁻¹), `a⁺ = max(a, 0)`, `a⁻ = min(a, 0)`; likewise `G`
//!   with `a_y`. Linear: `ċ = A_up(t) c + g(t) + B(t) θ`, and `A_up` is Metzler (all
//!   off-diagonal entries ≥ 0), so the semi-discrete system is positive.
//! - [`Advection::Tvd`]: the flux-limited (van Leer) scheme in the same flux form:
//!   with donor node `D`, the node downwind of the face `W` and the node upwind of the
//!   donor `U`,
//!   `F = a (c_D + ½ ψ (c_W − c_D))`, `ψ = φ(r)`, `r = (c_D − c_U)/(c_W − c_D)`,
//!   `φ(r) = (r + |r|)/(1 + |r|)` (van Leer), i.e. `ψ = 2 Δ⁻/(Δ⁻ + Δ⁺)` when the upwind
//!   and downwind differences `Δ⁻ = c_D − c_U`, `Δ⁺ = c_W − c_D` have the same sign and
//!   `ψ = 0` otherwise. `0 ≤ φ(r) ≤ min(2, 2r)`: TVD (Sweby's region). Second order where
//!   `c` is smooth and monotone (`φ(1) = 1`, the face value is then the centred one to
//!   `O(h²)`), first order at extrema, where `r ≤ 0` clips it to upwind.
//!
//! # Boundaries
//! The boundary nodes (`m ∈ {0, N_x+1}` or `n ∈ {0, N_y+1}`) keep the meaning of
//! `model.rs`: Dirichlet (3) `c = ρ`, Neumann (2) `c_ghost = c_adjacent + h κ`. A face
//! between a boundary node and an interior node is always first-order upwind: on
//! inflow (`a·ν < 0`) the donor is the boundary value, which goes to `g(t)` (Dirichlet)
//! or to the diagonal and `g` (Neumann ghost); on outflow the donor is the interior node
//! and nothing is asked of the boundary (a free outflow). The limiter of the first
//! interior face uses the boundary value as `c_U`. Diffusion is the 5-point stencil with
//! the same elimination as the central scheme. Every flux leaves one node and enters
//! its neighbour, so with zero normal velocity and zero Neumann flux on the boundary
//! faces `Σ_i ċ_i = Σ_i (Bθ)_i`: mass is conserved to round-off.
//!
//! # One linear operator for the observer: the state-dependent coefficient form
//! The limited flux is nonlinear in `c`, but with `ψ` frozen it is linear in the two
//! nodes of its face, `F = α_L c_L + α_R c_R` (`a ≥ 0`: `α_L = a(1 − ψ/2)`,
//! `α_R = aψ/2`; `a < 0` mirrored). Assembled like `A_up`, this gives a matrix
//! `A_tvd(t; c)` on the same 5-point pattern with
//!
//! ```text
//! A_tvd(t; c) c + g(t) = L_tvd(t, c)     exactly (the nonlinear TVD operator),
//! A_tvd(t; c) = A_up(t)  where ψ = 0.
//! ```
//!
//! This is the state-dependent coefficient (SDC) factorisation used by SDRE filters
//! (Mracek, Cloutier and D'Souza 1996). The observer of (18)–(24), (33)–(34) runs on the
//! linear time-varying system `ċ = Â(t) c + g + B θ` with `Â(t) = A_tvd(t; ĉ(t))`,
//! frozen at the observer's own estimate `ĉ = ẑ + Ψ θ̂` at the start of each step:
//! `ẑ`, `Ψ` and `P₃` all use `Â`. Why this and not the Jacobian or `A_up`:
//! - `ĉ` itself is then advanced by the same TVD operator as the truth `c`:
//!   `d(ẑ + Ψθ̂)/dt = Â(ẑ + Ψθ̂) + g + Bθ̂ + (terms with C) = L_tvd(ĉ) + g + Bθ̂ + …`,
//!   so with `ĉ = c` and `θ̂ = θ` the observer reproduces the process (no model error
//!   of order `h`, which `A_up` for `ẑ`, `Ψ` would leave).
//! - The Riccati equation (34) needs a linear `A`; the Jacobian `∂L_tvd/∂c` contains
//!   `φ'(r) ∂r/∂c`, which is discontinuous at `r = 0` and unbounded where `Δ⁺ → 0`
//!   (flat or smooth regions), whereas the SDC entries are bounded,
//!   `|α| ≤ |a|` since `0 ≤ ψ ≤ 2`, so `P₃` sees an operator of the same size as `A_up`.
//! - The error `e = c − ĉ` obeys `ė = Â e + [A_tvd(t; c) − A_tvd(t; ĉ)] c + …`; the
//!   bracket is the (bounded) difference of two limiter states, treated like the
//!   modelling error that `Q₃` covers. Where `ĉ` is flat (at the start, `ĉ = 0`) `ψ = 0`
//!   and `Â = A_up`, the monotone low-order part.
//!
//! The cost map's prediction of `P₃` over the future horizon (`costmap`) uses
//! `model.operators(t)`, which for `tvd` is `A_up(t)` (no future `ĉ` is known).
//! For `upwind` the truth and the observer use one linear `A_up(t)`.
//!
//! # Time stepping and the CFL bound
//! RK4 is not strong-stability preserving, so `upwind` and `tvd` advance the truth with
//! the SSP-RK3 of Shu and Osher (1988) (`stepper.rs`), a convex combination of forward
//! Euler steps (SSP coefficient 1). A forward-Euler step of either scheme keeps
//! `c ≥ 0` (and, for `tvd`, does not increase the total variation in 1-D) when, for
//! every interior node `i` with faces `f`, outward unit normals `ν_f`,
//!
//! ```text
//! dt ≤ dt_max = 1 / max_i ( k Σ_f (a_f·ν_f)⁺ / h + 4 d / h² ),   k = 1 (upwind), 2 (tvd)
//! ```
//!
//! (`a` in m s⁻¹, `h` in m, `d` in m² s⁻¹, `dt` in s): writing the step as
//! `c_i⁺ = (1 − dt Σ_f k_f (a_f·ν_f)⁺/h − dt·4d/h²) c_i + Σ_j w_ij c_j` with `w_ij ≥ 0`,
//! the outflow coefficient is `1 + ½ φ(r)/r ≤ 2` for van Leer and the inflow ones are
//! `1 − ½ φ ≥ 0` (Harten's incremental form). The scenario validation checks both
//! `process.dt` and `observer.dt` against `dt_max` over the run ([`cfl_dt_max`]).
use serde::{Deserialize, Serialize};

use super::flow::FlowField;
use super::model::{Boundary, BoundaryCondition};
use crate::grid::Grid;
use crate::sparse::Csr;

/// The spatial scheme of the advective term (`process.advection`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Advection {
    /// The paper's central differences, integrated with RK4.
    #[default]
    Central,
    /// First-order donor cell in flux form, SSP-RK3.
    Upwind,
    /// Van Leer flux-limited second-order flux in flux form, SSP-RK3.
    Tvd,
}

impl Advection {
    pub fn is_central(&self) -> bool {
        matches!(self, Advection::Central)
    }

    /// Whether the spatial operator is linear in `c` (`A(t) c + g`).
    pub fn is_linear(self) -> bool {
        !matches!(self, Advection::Tvd)
    }

    pub fn name(self) -> &'static str {
        match self {
            Advection::Central => "central",
            Advection::Upwind => "upwind",
            Advection::Tvd => "tvd",
        }
    }

    /// `k` of the CFL bound (module docs); `None` for the central scheme, which has no
    /// positivity bound.
    pub fn cfl_factor(self) -> Option<f64> {
        match self {
            Advection::Central => None,
            Advection::Upwind => Some(1.0),
            Advection::Tvd => Some(2.0),
        }
    }
}

/// Normal velocities (m s⁻¹) at the face midpoints at one time.
#[derive(Clone, Debug, Default)]
pub struct FaceVelocities {
    /// `a_x` at `((m + ½)h, n h)`, `m = 0..=N_x`, `n = 1..=N_y`: index `(n−1)(N_x+1) + m`.
    pub ux: Vec<f64>,
    /// `a_y` at `(m h, (n + ½)h)`, `m = 1..=N_x`, `n = 0..=N_y`: index `n N_x + (m−1)`.
    pub uy: Vec<f64>,
}

impl FaceVelocities {
    /// Evaluate the current at every face at time `t` (allocates only on first use).
    pub fn evaluate(&mut self, grid: &Grid, flow: &dyn FlowField, t: f64) {
        let (nx, ny, h) = (grid.nx, grid.ny, grid.h);
        self.ux.resize((nx + 1) * ny, 0.0);
        self.uy.resize(nx * (ny + 1), 0.0);
        for n in 1..=ny {
            for m in 0..=nx {
                let p = [(m as f64 + 0.5) * h, n as f64 * h];
                self.ux[(n - 1) * (nx + 1) + m] = flow.velocity(t, p)[0];
            }
        }
        for n in 0..=ny {
            for m in 1..=nx {
                let p = [m as f64 * h, (n as f64 + 0.5) * h];
                self.uy[n * nx + (m - 1)] = flow.velocity(t, p)[1];
            }
        }
    }

    /// Face between `(m, n)` and `(m + 1, n)`.
    fn x(&self, grid: &Grid, m: usize, n: usize) -> f64 {
        self.ux[(n - 1) * (grid.nx + 1) + m]
    }

    /// Face between `(m, n)` and `(m, n + 1)`.
    fn y(&self, grid: &Grid, m: usize, n: usize) -> f64 {
        self.uy[n * grid.nx + (m - 1)]
    }
}

/// `dt_max` of the module docs for the face velocities of one time (∞ without
/// transport or for the central scheme).
pub fn cfl_dt_max(scheme: Advection, grid: &Grid, faces: &FaceVelocities, diffusion: f64) -> f64 {
    let Some(k) = scheme.cfl_factor() else {
        return f64::INFINITY;
    };
    let h = grid.h;
    let mut worst: f64 = 0.0;
    for n in 1..=grid.ny {
        for m in 1..=grid.nx {
            let out = faces.x(grid, m, n).max(0.0)
                + (-faces.x(grid, m - 1, n)).max(0.0)
                + faces.y(grid, m, n).max(0.0)
                + (-faces.y(grid, m, n - 1)).max(0.0);
            worst = worst.max(k * out / h + 4.0 * diffusion / (h * h));
        }
    }
    if worst > 0.0 {
        1.0 / worst
    } else {
        f64::INFINITY
    }
}

/// The number of samples the scenario check uses for [`cfl_dt_max_over`] over
/// `[t0, t1]`: about one per second (a current changes over minutes at the least),
/// at most [`MAX_BOUND_SAMPLES`]. Whoever picks a step for a scenario samples the same
/// way, so the step it picks passes the check.
pub fn cfl_samples(t0: f64, t1: f64) -> usize {
    ((t1 - t0).ceil() as usize).clamp(1, MAX_BOUND_SAMPLES)
}

/// At most this many times are sampled when a bound is checked over a run.
pub const MAX_BOUND_SAMPLES: usize = 2000;

/// The smallest `dt_max` over `samples + 1` equally spaced times of `[t0, t1]`, and the
/// time where it is reached.
pub fn cfl_dt_max_over(
    scheme: Advection,
    grid: &Grid,
    flow: &dyn FlowField,
    diffusion: f64,
    (t0, t1): (f64, f64),
    samples: usize,
) -> (f64, f64) {
    let mut faces = FaceVelocities::default();
    let mut best = (f64::INFINITY, t0);
    for k in 0..=samples.max(1) {
        let t = t0 + (t1 - t0) * k as f64 / samples.max(1) as f64;
        faces.evaluate(grid, flow, t);
        let d = cfl_dt_max(scheme, grid, &faces, diffusion);
        if d < best.0 {
            best = (d, t);
        }
    }
    best
}

/// Van Leer's `ψ = φ(r)`, `r = up/down`, written without the division by `down`.
fn van_leer(up: f64, down: f64) -> f64 {
    if up * down > 0.0 {
        2.0 * up / (up + down)
    } else {
        0.0
    }
}

/// `(α_L, α_R)` of a face flux `F = α_L c_L + α_R c_R` with velocity `a` and frozen `ψ`.
fn face_coefficients(a: f64, psi: f64) -> (f64, f64) {
    if a >= 0.0 {
        (a * (1.0 - 0.5 * psi), a * 0.5 * psi)
    } else {
        (a * 0.5 * psi, a * (1.0 - 0.5 * psi))
    }
}

/// The spatial data one assembly needs.
pub(crate) struct FluxForm<'a> {
    pub grid: &'a Grid,
    pub diffusion: f64,
    pub boundary: &'a Boundary,
    pub faces: &'a FaceVelocities,
    /// `Some(c)`: the limiter coefficients `ψ` of the TVD scheme from `c`; `None`:
    /// `ψ = 0` (upwind).
    pub limiter_state: Option<&'a [f64]>,
}

impl FluxForm<'_> {
    fn bc(&self, m: usize, n: usize) -> (BoundaryCondition, usize, usize) {
        let g = self.grid;
        if m == 0 {
            (self.boundary.west, 1, n)
        } else if m == g.nx + 1 {
            (self.boundary.east, g.nx, n)
        } else if n == 0 {
            (self.boundary.south, m, 1)
        } else {
            (self.boundary.north, m, g.ny)
        }
    }

    /// `c` at a node, with the boundary value (Dirichlet) or ghost (Neumann) outside.
    fn value(&self, c: &[f64], m: usize, n: usize) -> f64 {
        if let Some(i) = self.grid.state(m, n) {
            return c[i];
        }
        match self.bc(m, n) {
            (BoundaryCondition::Dirichlet { value }, _, _) => value,
            (BoundaryCondition::Neumann { flux }, mm, nn) => {
                c[self.grid.index(mm, nn)] + self.grid.h * flux
            }
        }
    }

    /// `ψ` of the x-face between `(m, n)` and `(m + 1, n)` (0 on boundary faces).
    fn psi_x(&self, m: usize, n: usize, a: f64) -> f64 {
        let Some(c) = self.limiter_state else {
            return 0.0;
        };
        if m == 0 || m == self.grid.nx {
            return 0.0;
        }
        let (d, w, u) = if a >= 0.0 {
            (m, m + 1, m - 1)
        } else {
            (m + 1, m, m + 2)
        };
        let cd = self.value(c, d, n);
        van_leer(cd - self.value(c, u, n), self.value(c, w, n) - cd)
    }

    /// `ψ` of the y-face between `(m, n)` and `(m, n + 1)`.
    fn psi_y(&self, m: usize, n: usize, a: f64) -> f64 {
        let Some(c) = self.limiter_state else {
            return 0.0;
        };
        if n == 0 || n == self.grid.ny {
            return 0.0;
        }
        let (d, w, u) = if a >= 0.0 {
            (n, n + 1, n - 1)
        } else {
            (n + 1, n, n + 2)
        };
        let cd = self.value(c, m, d);
        van_leer(cd - self.value(c, m, u), self.value(c, m, w) - cd)
    }

    /// Assemble `A` (on the 5-point pattern of `ProcessModel::operators`) and `g`.
    pub fn assemble(&self, a: &mut Csr, gvec: &mut [f64]) {
        let g = self.grid;
        let h = g.h;
        let dd = self.diffusion / (h * h);
        for i in 0..g.n_states() {
            let (m, n) = g.node_of(i);
            let mut diag = -4.0 * dd;
            // Neighbour coefficients W, E, S, N: diffusion plus advective flux.
            let mut coef = [dd; 4];
            let ax = self.faces.x(g, m, n);
            let (l, r) = face_coefficients(ax, self.psi_x(m, n, ax));
            diag -= l / h;
            coef[1] -= r / h;
            let ax = self.faces.x(g, m - 1, n);
            let (l, r) = face_coefficients(ax, self.psi_x(m - 1, n, ax));
            coef[0] += l / h;
            diag += r / h;
            let ay = self.faces.y(g, m, n);
            let (l, r) = face_coefficients(ay, self.psi_y(m, n, ay));
            diag -= l / h;
            coef[3] -= r / h;
            let ay = self.faces.y(g, m, n - 1);
            let (l, r) = face_coefficients(ay, self.psi_y(m, n - 1, ay));
            coef[2] += l / h;
            diag += r / h;
            let start = a.indptr[i];
            let mut k = start + 1;
            let mut affine = 0.0;
            for (cf, (mm, nn)) in
                coef.into_iter()
                    .zip([(m - 1, n), (m + 1, n), (m, n - 1), (m, n + 1)])
            {
                if g.state(mm, nn).is_some() {
                    a.values[k] = cf;
                    k += 1;
                } else {
                    match self.bc(mm, nn).0 {
                        BoundaryCondition::Dirichlet { value } => affine += cf * value,
                        BoundaryCondition::Neumann { flux } => {
                            diag += cf;
                            affine += cf * h * flux;
                        }
                    }
                }
            }
            debug_assert_eq!(k, a.indptr[i + 1]);
            a.values[start] = diag;
            gvec[i] = affine;
        }
    }
}
