//! Live: fly real autopilots over MAVLink (`spillsense live`), a simulated fleet to try
//! it on (`spillsense fly-sim`), and `spillsense replay`.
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
