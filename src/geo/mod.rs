//! Georeferencing: the local grid frame on the WGS84 ellipsoid ([`LocalFrame`]), the
//! scenario epoch ([`Epoch`]) and the scenario's `[geo]` section ([`GeoSpec`]).
//!
//! The grid's `(x, y)` in metres (see [`crate::grid`]) are azimuthal-equidistant
//! coordinates about `origin`, rotated so that x lies `rotation_deg` counter-clockwise
//! from east. Scenario time `t` (s) is seconds since `start_time` (UTC).
mod epoch;
mod frame;
mod settings;

pub use epoch::{days_from_civil, parse_datetime, Epoch};
pub use frame::{wrap180, LocalFrame};
pub use settings::GeoSpec;
