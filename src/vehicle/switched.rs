//! Receding-horizon switch: the old reference before `t_s`, the new one from `t_s` on.
//!
//! `ref(t) = old(t)` for `t < t_s`, `new(t)` for `t ≥ t_s`. Built with
//! [`SplineReference::replan_from`](super::SplineReference::replan_from), the new plan
//! starts from `old(t_s)` in `q`, `r` and `ṙ`, so the switch is continuous in all three.

use std::sync::Arc;

use super::reference::{RefState, Reference};

/// Piecewise-in-time composition of two references.
#[derive(Clone)]
pub struct SwitchedReference {
    old: Arc<dyn Reference>,
    new: Arc<dyn Reference>,
    t_switch: f64,
}

impl SwitchedReference {
    /// `old` before `t_switch` (s), `new` from then on.
    pub fn new(old: Arc<dyn Reference>, new: Arc<dyn Reference>, t_switch: f64) -> Self {
        SwitchedReference { old, new, t_switch }
    }

    /// Switch time (s).
    pub fn t_switch(&self) -> f64 {
        self.t_switch
    }
}

impl std::fmt::Debug for SwitchedReference {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SwitchedReference")
            .field("t_switch", &self.t_switch)
            .finish_non_exhaustive()
    }
}

impl Reference for SwitchedReference {
    fn eval(&self, t: f64) -> RefState {
        if t < self.t_switch {
            self.old.eval(t)
        } else {
            self.new.eval(t)
        }
    }
}
