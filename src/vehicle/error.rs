//! Errors of the vehicle layer: bad parameters, bad waypoints, a singular spline system.
//!
//! Numerical or input problems are reported, never panicked on (STYLE §9); a programmer
//! error such as a shape mismatch inside this module is an assertion.

use crate::field_error::FieldError;

/// Everything that can go wrong while building UAV parameters or references.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum VehicleError {
    /// A parameter is out of range; `field` is its key in the scenario file.
    #[error("vehicle parameter `{field}`: {reason}")]
    InvalidParam {
        /// Key path of the offending field, e.g. `uav.mass[1]`.
        field: String,
        /// What is wrong with it.
        reason: String,
    },
    /// Too few waypoints for a spline.
    #[error("spline needs at least {need} waypoint(s), got {got}")]
    TooFewWaypoints {
        /// How many were given.
        got: usize,
        /// How many are needed.
        need: usize,
    },
    /// Waypoint times must be strictly increasing.
    #[error("waypoint times must be strictly increasing: t[{index}] = {next} s follows t[{prev_index}] = {prev} s")]
    NonIncreasingTimes {
        /// Index of the later waypoint.
        index: usize,
        /// Index of the earlier waypoint.
        prev_index: usize,
        /// Earlier time (s).
        prev: f64,
        /// Later time (s).
        next: f64,
    },
    /// A NaN or infinite number where a finite one is needed.
    #[error("{what} is not finite")]
    NonFinite {
        /// Description of the value, e.g. `waypoint 3 position`.
        what: String,
    },
    /// The eigenvalue solver did not converge.
    #[error("eigenvalues of A1 did not converge: {0}")]
    Eigen(String),
    /// The spline's linear system could not be solved to a finite solution.
    #[error("spline system is singular or ill-conditioned (size {size})")]
    SingularSpline {
        /// Dimension of the dense system.
        size: usize,
    },
}

/// A settings check's [`FieldError`] (from [`super::UavParams::validate`]) as the
/// vehicle layer's own error, for code that builds vehicles.
impl From<FieldError> for VehicleError {
    fn from(e: FieldError) -> Self {
        VehicleError::InvalidParam {
            field: e.path,
            reason: e.reason,
        }
    }
}

/// Error unless every entry of `v` is finite.
pub(crate) fn check_finite(v: &[f64], what: impl FnOnce() -> String) -> Result<(), VehicleError> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(VehicleError::NonFinite { what: what() })
    }
}
