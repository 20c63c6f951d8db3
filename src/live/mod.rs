//! Live: fly real autopilots over MAVLink (`spillsense live`), a simulated fleet to try
//! it on (`spillsense fly-sim`), and `spillsense replay`.
//!
//! - `spec.rs`: the scenario's `[live]` section (per UAV: connection, system id,
//!   sensor name, command mode, timeout, signing key).
//! - `link.rs`: MAVLink 2 framing, CRC and signing (the `mavlink` crate, dialect
//!   `ardupilotmega`), one UDP socket per vehicle.
//! - `mission.rs`: the upload protocol, ground-station side, sans-IO.
//! - `registry.rs`: per UAV last heard, lost / rejoined, position history, readings,
//!   plans.
//! - `session.rs`: the deterministic loop, event → assimilate / replan / send; the
//!   observer (18)–(24), (33)–(34) on vehicle time with one point row (9) per reading.
//! - `replan.rs`: the cost map (35)–(41) and plan (42) every `D_t`, missions and guided
//!   targets, the recorded planner outcomes.
//! - `outputs.rs`: the run directory, atomically; `log.rs`: the JSON-lines log.
//! - `driver.rs`: sockets and the wall clock around a session; `replay.rs`.
//! - `sim/`: the simulated fleet (autopilot side of the protocol, sans-IO; vehicle
//!   model; the UDP driver).
//!
//! **Determinism.** A session is a function of its ordered event stream: datagrams
//! (wall arrival ms, link, the link's signing verdict, the bytes) and ticks (wall ms).
//! The driver logs each event before the session consumes it; replay feeds the same
//! events to a new session. The one machine-dependent step, a planner solve cut short
//! by its time budget, is recorded in the log and reused by replay (see `replan.rs`).
mod link;
pub mod log;
#[allow(deprecated)] // legacy MISSION_REQUEST is answered on purpose
mod mission;
pub mod sim;
mod spec;

pub use link::{check, decode, encode, name_of, MavMessage, Signing, UdpLink, Verdict};
pub use mission::{Step, Upload, UploadOutcome, UploadTimeouts};
pub use spec::{read_signing_key, Autopilot, CommandMode, Endpoint, LiveSpec, VehicleLink};
mod outputs;
mod registry;
mod replan;
#[allow(deprecated)] // legacy MISSION_REQUEST is answered on purpose
mod session;

pub use registry::{Counters, Fix, SentPlan, UploadKind, Vehicle};
pub use session::Session;
mod driver;
mod replay;

pub use driver::{run_live, LiveOptions, GCS_COMPONENT, TICK_MS};
pub use replay::{replay, ReplayReport};
