//! Circular reference (the circular baseline, spec §10).
//!
//! `φ(t) = φ₀ + s ω t`, `ω = 2π / T`, `s = +1` counter-clockwise, `−1` clockwise;
//! `q_ref = c + R (cos φ, sin φ)`, `r_ref = s R ω (−sin φ, cos φ)`,
//! `ṙ_ref = −R ω² (cos φ, sin φ)`. Phase `φ₀ = 0` at `t = 0` is due east of the centre.
//! Baseline: `R = 50 m`, `T = 100 s`, counter-clockwise, `φ₀ = 0`, centres
//! `(150, 300) m` and `(450, 300) m`.

use serde::{Deserialize, Serialize};

use super::error::{check_finite, VehicleError};
use super::reference::{RefState, Reference};

/// Baseline circle radius (m), spec §10.
pub const BASELINE_RADIUS: f64 = 50.0;
/// Baseline circle period (s), spec §10.
pub const BASELINE_PERIOD: f64 = 100.0;
/// Baseline circle centres for UAV 1 and UAV 2 (m), spec §10.
pub const BASELINE_CENTRES: [[f64; 2]; 2] = [[150.0, 300.0], [450.0, 300.0]];

/// Sense of rotation.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Direction {
    /// Counter-clockwise (east → north), `s = +1`.
    CounterClockwise,
    /// Clockwise, `s = −1`.
    Clockwise,
}

/// Uniform motion on a circle. Built through [`CircleReference::new`], which validates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CircleReference {
    centre: [f64; 2],
    radius: f64,
    period: f64,
    direction: Direction,
    phase: f64,
}

impl CircleReference {
    /// Circle around `centre` (m) of `radius` (m, > 0), one revolution per `period`
    /// (s, > 0), starting at angle `phase` (rad from east) at `t = 0`.
    pub fn new(
        centre: [f64; 2],
        radius: f64,
        period: f64,
        direction: Direction,
        phase: f64,
    ) -> Result<Self, VehicleError> {
        check_finite(&centre, || "circle centre".into())?;
        check_finite(&[phase], || "circle phase".into())?;
        for (field, v) in [("radius", radius), ("period", period)] {
            if !v.is_finite() || v <= 0.0 {
                return Err(VehicleError::InvalidParam {
                    field: format!("circle.{field}"),
                    reason: format!("must be finite and > 0, got {v}"),
                });
            }
        }
        Ok(CircleReference {
            centre,
            radius,
            period,
            direction,
            phase,
        })
    }

    /// The paper's circular baseline for UAV `index` (0 or 1): `R = 50 m`, `T = 100 s`,
    /// counter-clockwise, phase 0, centre `(150, 300)` or `(450, 300)` m.
    ///
    /// # Panics
    /// If `index > 1` (programmer error).
    pub fn baseline(index: usize) -> Self {
        CircleReference {
            centre: BASELINE_CENTRES[index],
            radius: BASELINE_RADIUS,
            period: BASELINE_PERIOD,
            direction: Direction::CounterClockwise,
            phase: 0.0,
        }
    }

    /// Angular rate `s ω` (rad s⁻¹), signed by direction.
    pub fn angular_rate(&self) -> f64 {
        let s = match self.direction {
            Direction::CounterClockwise => 1.0,
            Direction::Clockwise => -1.0,
        };
        s * 2.0 * std::f64::consts::PI / self.period
    }

    /// Centre (m).
    pub fn centre(&self) -> [f64; 2] {
        self.centre
    }

    /// Radius (m).
    pub fn radius(&self) -> f64 {
        self.radius
    }
}

impl Reference for CircleReference {
    fn eval(&self, t: f64) -> RefState {
        let w = self.angular_rate();
        let (s, c) = (self.phase + w * t).sin_cos();
        let rr = self.radius;
        RefState {
            q: [self.centre[0] + rr * c, self.centre[1] + rr * s],
            r: [-rr * w * s, rr * w * c],
            r_dot: [-rr * w * w * c, -rr * w * w * s],
        }
    }
}
