//! The simulated fleet of `spillsense fly-sim`: autopilots that speak MAVLink over UDP,
//! fly the paper's UAV model under the tracking controller (15) and report the true
//! process's point value at their position as `NAMED_VALUE_FLOAT`.
#[allow(deprecated)] // legacy MISSION_REQUEST is sent on purpose (fault switch)
pub mod autopilot;
mod fleet;
pub mod vehicle;

pub use fleet::{fly_sim, FlySimOptions, FlySimReport};
