//! The simulated fleet of `spillsense fly-sim`: autopilots that speak MAVLink over UDP,
//! fly the paper's UAV model under the tracking controller (15) and report the true
//! process's point value at their position as `NAMED_VALUE_FLOAT`; and the same fleet
//! against `live` in one thread on a virtual clock (`lockstep.rs`).
#[allow(deprecated)] // legacy MISSION_REQUEST is sent on purpose (fault switch)
pub mod autopilot;
mod fleet;
mod lockstep;
pub mod vehicle;

pub use fleet::{fly_sim, open_links, FlySim, FlySimOptions, FlySimReport, SensorComponent};
pub use lockstep::{lockstep, Lockstep, StepReport};
