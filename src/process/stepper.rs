//! Time stepping of the true process `ċ = L(t, c) + g(t) + B(t) θ`, `L(t, c) = A(t) c`
//! for the linear schemes and `A_tvd(t; c) c` for the limited one (`advection.rs`).
//!
//! - `central`: classical RK4 ([`Rk4Workspace`]), unchanged (the paper's results).
//! - `upwind`, `tvd`: the three-stage, third-order strong-stability-preserving
//!   Runge–Kutta method of Shu and Osher (1988), with `L(t, ·)` at `t`, `t + dt`,
//!   `t + dt/2`:
//!
//! ```text
//! u⁽¹⁾ = cⁿ + dt F(t, cⁿ)
//! u⁽²⁾ = ¾ cⁿ + ¼ (u⁽¹⁾ + dt F(t + dt, u⁽¹⁾))
//! cⁿ⁺¹ = ⅓ cⁿ + ⅔ (u⁽²⁾ + dt F(t + dt/2, u⁽²⁾)),   F = L + g + B θ
//! ```
//!
//! Each stage is a forward-Euler step and the combinations are convex (SSP coefficient
//! 1), so positivity and the TVD property of forward Euler under `dt ≤ dt_max`
//! (`advection.rs`) carry over to the whole step. For `tvd` the limiter is evaluated at
//! each stage's own state (`ProcessModel::freeze_limiter`), so each stage applies the
//! exact nonlinear operator.
use super::model::{Operators, ProcessModel, Rk4Workspace};
use super::Advection;

/// The three SSP-RK3 stages' storage.
pub struct SspRk3Workspace {
    k: Vec<f64>,
    u: Vec<f64>,
    c0: Vec<f64>,
}

impl SspRk3Workspace {
    pub fn new(n: usize) -> Self {
        Self {
            k: vec![0.0; n],
            u: vec![0.0; n],
            c0: vec![0.0; n],
        }
    }

    /// One step over `[t, t + dt]` with the operators at `t`, `t + dt/2`, `t + dt`.
    /// For the limited scheme the operators' `A` is re-frozen at the stage states, so
    /// on return it holds `A_tvd` at the last stage.
    pub fn step(
        &mut self,
        model: &ProcessModel,
        ops: [&mut Operators; 3],
        c: &mut [f64],
        theta: &[f64],
        dt: f64,
    ) {
        let [o0, om, o1] = ops;
        let n = c.len();
        self.c0.copy_from_slice(c);
        model.freeze_limiter(o0, &self.c0);
        ProcessModel::rhs(o0, &self.c0, theta, &mut self.k);
        for i in 0..n {
            self.u[i] = self.c0[i] + dt * self.k[i];
        }
        model.freeze_limiter(o1, &self.u);
        ProcessModel::rhs(o1, &self.u, theta, &mut self.k);
        for i in 0..n {
            self.u[i] = 0.75 * self.c0[i] + 0.25 * (self.u[i] + dt * self.k[i]);
        }
        model.freeze_limiter(om, &self.u);
        ProcessModel::rhs(om, &self.u, theta, &mut self.k);
        for i in 0..n {
            c[i] = self.c0[i] / 3.0 + 2.0 / 3.0 * (self.u[i] + dt * self.k[i]);
        }
    }
}

/// The integrator the model's scheme asks for.
pub enum ProcessStepper {
    Rk4(Rk4Workspace),
    SspRk3(SspRk3Workspace),
}

impl ProcessStepper {
    pub fn new(model: &ProcessModel) -> Self {
        let n = model.n_states();
        match model.advection {
            Advection::Central => Self::Rk4(Rk4Workspace::new(n)),
            Advection::Upwind | Advection::Tvd => Self::SspRk3(SspRk3Workspace::new(n)),
        }
    }

    /// One step over `[t, t + dt]`, operators at `t`, `t + dt/2`, `t + dt`.
    pub fn step(
        &mut self,
        model: &ProcessModel,
        ops: [&mut Operators; 3],
        c: &mut [f64],
        theta: &[f64],
        dt: f64,
    ) {
        match self {
            Self::Rk4(ws) => {
                let [o0, om, o1] = ops;
                ws.step([&*o0, &*om, &*o1], c, theta, dt)
            }
            Self::SspRk3(ws) => ws.step(model, ops, c, theta, dt),
        }
    }
}
