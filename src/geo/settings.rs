//! The scenario's `[geo]` section:
//!
//! ```toml
//! [geo]
//! origin = [60.0, 5.0]              # [lat, lon] of the grid's (0, 0), degrees, WGS84
//! rotation_deg = 0.0                # grid x axis, degrees counter-clockwise from east
//! start_time = "2026-12-14T10:00:00Z"   # optional: UTC time of scenario t = 0
//! ```
//!
//! Latitude must lie in [−90, 90], longitude in [−180, 360), the rotation be finite,
//! and `start_time` (when given) parse as ISO 8601 ([`super::Epoch`]).
use super::{Epoch, LocalFrame};
use crate::field_error::FieldError;
use serde::{Deserialize, Serialize};

/// The `[geo]` section of a scenario.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GeoSpec {
    /// `[lat, lon]` of the grid origin (degrees).
    pub origin: [f64; 2],
    /// Angle of the grid's x axis counter-clockwise from east (degrees).
    #[serde(default)]
    pub rotation_deg: f64,
    /// UTC date-time of scenario `t = 0`, ISO 8601.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub start_time: Option<String>,
}

impl GeoSpec {
    /// The first bad field, its key relative to `[geo]`.
    pub fn validate(&self) -> Result<(), FieldError> {
        let fail = |key: &str, reason: String| Err(FieldError::new(key, reason));
        let [lat, lon] = self.origin;
        if !(-90.0..=90.0).contains(&lat) {
            return fail("origin[0]", format!("latitude {lat} is not in [-90, 90]"));
        }
        if !(-180.0..360.0).contains(&lon) {
            return fail(
                "origin[1]",
                format!("longitude {lon} is not in [-180, 360)"),
            );
        }
        if !self.rotation_deg.is_finite() {
            return fail(
                "rotation_deg",
                format!("{} is not finite", self.rotation_deg),
            );
        }
        if let Some(t) = &self.start_time {
            if let Err(e) = Epoch::parse(t) {
                return fail("start_time", e);
            }
        }
        Ok(())
    }

    pub fn frame(&self) -> LocalFrame {
        LocalFrame::new(self.origin[0], self.origin[1], self.rotation_deg)
    }

    /// The epoch, when `start_time` is given (call after [`Self::validate`]); an
    /// error names the whole key, `geo.start_time`.
    pub fn epoch(&self) -> Option<Result<Epoch, FieldError>> {
        self.start_time
            .as_ref()
            .map(|t| Epoch::parse(t).map_err(|reason| FieldError::new("geo.start_time", reason)))
    }
}
