//! Values a scenario leaves out that follow from others.
use std::sync::Arc;

use super::{Scenario, ScenarioError};
use crate::estimation::{ObserverSettings, ThetaUpdate};
use crate::process::{ForecastFlow, ProcessModel};

impl Scenario {
    /// The observer's settings with what follows from the rest of the scenario filled
    /// in. Under `observer.theta_update = "kalman"`: `R₃` from the sensor when
    /// `observer.r` is left out (`R₃ = sensing.noise_std² · observer.dt`, the intensity
    /// of one reading of standard deviation `noise_std` every observer step, so that
    /// the filter's `R₃/dt` is the reading's variance; the relative part
    /// `sensing.noise_relative` is added per reading by the observer), and `σ_θ(0)`
    /// from `costmap.prior_theta_variance` when `observer.theta_prior_std` is left out.
    pub(crate) fn resolved_observer(&self, file: &str) -> Result<ObserverSettings, ScenarioError> {
        let mut o = self.observer.clone();
        if o.theta_update != ThetaUpdate::Kalman {
            return Ok(o);
        }
        if o.r.is_none() {
            let sd = self.sensing.noise_std;
            if !(sd > 0.0 && sd.is_finite()) {
                return Err(ScenarioError::Invalid {
                    file: file.into(),
                    key: "observer.r".into(),
                    reason: format!(
                        "under theta_update = \"kalman\" R₃ follows from the sensor, but \
                         sensing.noise_std = {sd} is not positive: set sensing.noise_std \
                         (the reading's standard deviation, in the unit of c) or observer.r \
                         (R₃ in the unit of c² · s)"
                    ),
                    cause: None,
                });
            }
            o.r = Some(sd * sd * o.dt);
        }
        if o.theta_prior_std.is_none() {
            o.theta_prior_std = Some(self.costmap.prior_theta_variance.sqrt());
        }
        Ok(o)
    }

    /// [`Self::resolved_observer`] of a validated scenario.
    pub fn observer_settings(&self) -> ObserverSettings {
        self.resolved_observer("scenario").unwrap_or_else(|e| {
            panic!("the scenario changed since it was validated and is no longer valid: {e}")
        })
    }
}

impl Scenario {
    /// The observer's process model: the truth's, with the current of
    /// `observer.forecast` when the scenario states one (the cost map plans on it too).
    pub fn observer_model(&self) -> ProcessModel {
        let mut m = self.process_model();
        if let Some(f) = &self.observer.forecast {
            m.flow = Arc::new(ForecastFlow {
                truth: m.flow.clone(),
                speed_factor: f.speed_factor,
                rotation_rad: f.rotation_deg.to_radians(),
            });
        }
        m
    }
}
