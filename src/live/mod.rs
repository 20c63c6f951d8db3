//! Live: fly real autopilots over MAVLink (`spillsense live`), a simulated fleet to try
//! it on (`spillsense fly-sim`), and `spillsense replay`.
//!
//! - `spec.rs`: the scenario's `[live]` section (per UAV: connection, system id,
//!   sensor name, command mode, timeout, signing key).
//! - `link.rs`: MAVLink 2 framing, CRC and signing (the `mavlink` crate, dialect
//!   `ardupilotmega`) over a `transport.rs` link: UDP, TCP (`tcp.rs`) or an in-memory
//!   pipe, one per vehicle or shared by several (told apart by system id).
//! - `clock.rs`: mission time from `time_boot_ms`, or from each component's
//!   `SYSTEM_TIME` (`[live].clock`).
//! - `fence.rs`: the geofence of the response area, uploaded before the first plan.
//! - `modes.rs`: arming and flight modes from `HEARTBEAT`, per autopilot.
//! - `mission.rs`: the upload protocol, ground-station side, sans-IO.
//! - `registry.rs`: per UAV last heard, lost / rejoined, position history, readings,
//!   plans.
//! - `session.rs`: the deterministic loop, event → assimilate / replan / send; the
//!   observer (18)–(24), (33)–(34) on vehicle time with one point row (9) per reading
//!   (a swath: one per reading across the track).
//! - `replan.rs`: the cost map (35)–(41) and plan (42) every `D_t`, missions and guided
//!   targets, the recorded planner outcomes; `lead.rs`: when a plan takes effect on
//!   board, so its first leg starts where the UAV will be.
//! - `outputs.rs`: the run directory, atomically; `log.rs`: the JSON-lines log.
//! - `driver.rs`: the links and a clock around a session (`poll` at a given wall
//!   time; `run` on the wall clock); `replay.rs`.
//! - `sim/`: the simulated fleet (autopilot side of the protocol, sans-IO; vehicle
//!   model; the UDP driver).
//!
//! **Determinism.** A session is a function of its ordered event stream: datagrams
//! (wall arrival ms, link, the link's signing verdict, the bytes) and ticks (wall ms).
//! The driver logs each event before the session consumes it; replay feeds the same
//! events to a new session. The one machine-dependent step, a planner solve cut short
//! by its time budget, is recorded in the log and reused by replay (see `replan.rs`).
mod clock;
pub mod fence;
mod lead;
mod link;
pub mod log;
#[allow(deprecated)] // legacy MISSION_REQUEST is answered on purpose
mod mission;
pub mod modes;
pub mod sim;
mod spec;
pub mod tcp;
pub mod transport;

pub use clock::{BootClocks, ClockEvent, ClockSource};
pub use link::{check, decode, encode, name_of, Link, MavMessage, Signing, Verdict};
pub use mission::{Step, Upload, UploadOutcome, UploadTimeouts};
pub use spec::{
    live_footprint, read_signing_key, Autopilot, CommandMode, Endpoint, LiveSpec, VehicleLink,
};
mod oracle;
mod outputs;
mod registry;
mod replan;
#[allow(deprecated)] // legacy MISSION_REQUEST is answered on purpose
mod session;

pub use registry::{Counters, FenceState, Fix, SentPlan, UploadKind, Vehicle};
pub use session::{Session, CLOCK_WAIT_MS, HELD_MAX};
mod driver;
mod replay;

pub use driver::{
    open_links, run_live, unix_now_s, LiveDriver, LiveOptions, Poll, GCS_COMPONENT, TICK_MS,
};
pub use replay::{replay, ReplayReport};
