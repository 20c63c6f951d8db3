//! The reference contract: `t ↦ (q_ref(t), r_ref(t), ṙ_ref(t))`.
//!
//! Section III-A assumes `r_ref = q̇_ref` and sufficiently smooth signals; the
//! controller (15) needs all three. Implementations: [`FixedReference`](super::FixedReference),
//! [`CircleReference`](super::CircleReference), [`SplineReference`](super::SplineReference),
//! [`SwitchedReference`](super::SwitchedReference).

use serde::{Deserialize, Serialize};

/// Reference state at one time: position, velocity and acceleration.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct RefState {
    /// `q_ref` (m).
    pub q: [f64; 2],
    /// `r_ref = q̇_ref` (m s⁻¹).
    pub r: [f64; 2],
    /// `ṙ_ref = q̈_ref` (m s⁻²).
    pub r_dot: [f64; 2],
}

/// A reference trajectory for one UAV. Evaluation must not allocate: the integrator
/// calls it four times per step.
pub trait Reference: Send + Sync {
    /// Reference state at time `t` (s).
    fn eval(&self, t: f64) -> RefState;
}

impl<R: Reference + ?Sized> Reference for &R {
    fn eval(&self, t: f64) -> RefState {
        (**self).eval(t)
    }
}

impl<R: Reference + ?Sized> Reference for Box<R> {
    fn eval(&self, t: f64) -> RefState {
        (**self).eval(t)
    }
}

impl<R: Reference + ?Sized> Reference for std::sync::Arc<R> {
    fn eval(&self, t: f64) -> RefState {
        (**self).eval(t)
    }
}
