//! Fully actuated UAV model (11)–(12) and its closed-loop RK4 step.
//!
//! `q̇_i = r_i`                                   (11)
//! `ṙ_i = M_i⁻¹ (−D_i r_i + f_i)`                  (12)
//!
//! with diagonal `M_i = 30 I kg`, `D_i = 1 I kg s⁻¹` (Table I) and `f_i` from the
//! controller (15), optionally saturated. [`step_rk4`] integrates one UAV over `dt`
//! with the classical fourth-order Runge–Kutta scheme, evaluating the reference at the
//! stage times `t, t + dt/2, t + dt/2, t + dt`. It allocates nothing.

use super::controller::{saturate_force, tracking_force};
use super::params::{UavParams, UavState};
use super::reference::Reference;

/// Which physical limits were hit during a step.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct LimitReport {
    /// The force limit bound at one or more RK4 stages, so `f` was saturated.
    pub force_saturated: bool,
    /// `‖r‖₂` exceeded the speed limit at a stage or at the end of the step
    /// (monitored only; the state is not altered).
    pub speed_exceeded: bool,
}

impl LimitReport {
    /// Either report's flags.
    pub fn merge(self, other: LimitReport) -> LimitReport {
        LimitReport {
            force_saturated: self.force_saturated || other.force_saturated,
            speed_exceeded: self.speed_exceeded || other.speed_exceeded,
        }
    }

    /// Whether any limit was hit.
    pub fn any(&self) -> bool {
        self.force_saturated || self.speed_exceeded
    }
}

/// Acceleration `ṙ = M⁻¹(−D r + f)` (m s⁻²), eq. (12).
pub fn acceleration(p: &UavParams, x: &UavState, f: [f64; 2]) -> [f64; 2] {
    [
        (-p.damping[0] * x.r[0] + f[0]) / p.mass[0],
        (-p.damping[1] * x.r[1] + f[1]) / p.mass[1],
    ]
}

fn speed_exceeded(p: &UavParams, x: &UavState) -> bool {
    p.max_speed.is_some_and(|m| x.r[0].hypot(x.r[1]) > m)
}

/// Closed-loop right-hand side at time `t`: returns `(q̇, ṙ)` packed in a [`UavState`].
pub fn closed_loop_rhs<R: Reference + ?Sized>(
    p: &UavParams,
    x: &UavState,
    reference: &R,
    t: f64,
) -> (UavState, LimitReport) {
    let rf = reference.eval(t);
    let (f, force_saturated) = saturate_force(tracking_force(p, x, &rf), p.max_force);
    let d = UavState {
        q: x.r,
        r: acceleration(p, x, f),
    };
    (
        d,
        LimitReport {
            force_saturated,
            speed_exceeded: speed_exceeded(p, x),
        },
    )
}

fn axpy(x: &UavState, h: f64, d: &UavState) -> UavState {
    UavState {
        q: [x.q[0] + h * d.q[0], x.q[1] + h * d.q[1]],
        r: [x.r[0] + h * d.r[0], x.r[1] + h * d.r[1]],
    }
}

/// One RK4 step of the closed loop (11), (12), (15) from `(t, x)` to `t + dt`.
pub fn step_rk4<R: Reference + ?Sized>(
    p: &UavParams,
    x: &UavState,
    reference: &R,
    t: f64,
    dt: f64,
) -> (UavState, LimitReport) {
    let (k1, l1) = closed_loop_rhs(p, x, reference, t);
    let (k2, l2) = closed_loop_rhs(p, &axpy(x, 0.5 * dt, &k1), reference, t + 0.5 * dt);
    let (k3, l3) = closed_loop_rhs(p, &axpy(x, 0.5 * dt, &k2), reference, t + 0.5 * dt);
    let (k4, l4) = closed_loop_rhs(p, &axpy(x, dt, &k3), reference, t + dt);
    let w = dt / 6.0;
    let mut out = *x;
    for i in 0..2 {
        out.q[i] += w * (k1.q[i] + 2.0 * k2.q[i] + 2.0 * k3.q[i] + k4.q[i]);
        out.r[i] += w * (k1.r[i] + 2.0 * k2.r[i] + 2.0 * k3.r[i] + k4.r[i]);
    }
    let end = LimitReport {
        force_saturated: false,
        speed_exceeded: speed_exceeded(p, &out),
    };
    (out, l1.merge(l2).merge(l3).merge(l4).merge(end))
}
