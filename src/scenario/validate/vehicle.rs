//! `vehicle` and `uavs`: model and controller parameters (shared and per UAV), the
//! stability of the controller and of its RK4 step, and the initial states.
use super::super::field_error::num;
use super::super::Scenario;
use super::{finite, inside_domain, Checked, FieldError};
use crate::vehicle::{UavParams, MAX_SPEED};

/// Closest two UAVs may start, m: two airframes cannot share a point, and a survey UAV
/// spans about a metre.
pub const MIN_START_DISTANCE_M: f64 = 1.0;

impl Scenario {
    pub(super) fn check_vehicles(&self) -> Checked {
        if self.uavs.is_empty() {
            return Err(FieldError::new(
                "uavs",
                "at least one UAV is needed (the static strategy has its own positions)",
            ));
        }
        let dt = self.observer.dt;
        check_params(&self.vehicle, dt).map_err(|e| e.within("vehicle"))?;
        let grid = self.grid();
        for (i, u) in self.uavs.iter().enumerate() {
            if let Some(p) = &u.params {
                check_params(p, dt).map_err(|e| e.within(&format!("uavs[{i}].params")))?;
            }
            let q0 = format!("uavs[{i}].q0");
            inside_domain(&q0, &grid, u.q0, "the start")?;
            for (j, v) in self.uavs[..i].iter().enumerate() {
                let d = (u.q0[0] - v.q0[0]).hypot(u.q0[1] - v.q0[1]);
                if d < MIN_START_DISTANCE_M {
                    return Err(FieldError::new(
                        q0,
                        format!(
                            "starts {d} m from uavs[{j}] at ({}, {}) m: two UAVs cannot start \
                             on one point (at least {MIN_START_DISTANCE_M} m apart)",
                            v.q0[0], v.q0[1]
                        ),
                    ));
                }
            }
            let r0 = format!("uavs[{i}].r0");
            finite(&r0, u.r0[0])?;
            finite(&r0, u.r0[1])?;
            let speed = u.r0[0].hypot(u.r0[1]);
            if speed > MAX_SPEED {
                return Err(FieldError::new(
                    r0,
                    format!(
                        "a speed of {} m/s is above {MAX_SPEED} m/s (the speed of sound; \
                         the model (11)–(12) is a low-speed one)",
                        num(speed)
                    ),
                ));
            }
        }
        Ok(())
    }
}

/// Field ranges and Lyapunov stability ([`UavParams::validate`]), then the stability
/// of the UAVs' RK4 step at the closed loop's step `dt` (`observer.dt`).
fn check_params(p: &UavParams, dt: f64) -> Checked {
    p.validate()?;
    p.check_rk4_step(dt)?;
    Ok(())
}
