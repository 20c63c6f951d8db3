//! A fixed point: `q_ref(t) = p`, `r_ref = ṙ_ref = 0` (the static baseline's sensors
//! at `(150, 300)` and `(450, 300)` m, spec §10).

use serde::{Deserialize, Serialize};

use super::error::{check_finite, VehicleError};
use super::reference::{RefState, Reference};

/// Constant reference at `point` (m).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FixedReference {
    /// The point (m).
    pub point: [f64; 2],
}

impl FixedReference {
    /// A fixed reference; the point must be finite.
    pub fn new(point: [f64; 2]) -> Result<Self, VehicleError> {
        check_finite(&point, || "fixed reference point".into())?;
        Ok(FixedReference { point })
    }
}

impl Reference for FixedReference {
    fn eval(&self, _t: f64) -> RefState {
        RefState {
            q: self.point,
            r: [0.0; 2],
            r_dot: [0.0; 2],
        }
    }
}
