//! The scenario's `[live]` section: one entry per UAV with its MAVLink connection, and
//! the session's clock, assimilation and mission-protocol settings. Defined with the
//! scenario that holds it ([`crate::scenario::live_spec`]), so that the scenario's
//! imports run downward; re-exported here for the live session.
pub use crate::scenario::live_spec::*;
