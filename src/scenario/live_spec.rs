//! The scenario's `[live]` section: one entry per UAV with its MAVLink connection, and
//! the session's clock, assimilation and mission-protocol settings.
//!
//! ```toml
//! [live]
//! gcs_system_id = 255        # our MAVLink system id
//! assimilation_lag_s = 1.0   # s of vehicle time a reading may arrive late
//! clock = "boot"             # or "system_time": t from SYSTEM_TIME and [geo].start_time
//! fence = true               # an inclusion geofence before the first plan
//! fence_margin_m = 0.0       # m inside the domain's edge
//! [[live.vehicles]]
//! connection = "udpin:127.0.0.1:14551"   # or udpout:, tcpin:, tcpout:IP:PORT
//! system_id = 1
//! sensor = "OIL"            # NAMED_VALUE_FLOAT name, ≤ 10 bytes (a swath: OIL0, OIL1, …)
//! command = "mission"       # or "guided"
//! timeout_s = 3.0           # wall s of silence before the UAV counts as lost
//! # signing_key_file = "key.hex"   # 32 bytes, raw or 64 hex digits
//! ```
//!
//! Defined with the scenario that holds it, so that the scenario's imports run downward;
//! `crate::live` re-exports it (`live::spec`).
use crate::field_error::FieldError;
use crate::sensing::Footprint;
use std::net::SocketAddr;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

/// Where mission time comes from (`[live].clock`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ClockSource {
    /// `t = time_boot_ms / 1000`: vehicles booted at mission `t = 0` (fly-sim).
    #[default]
    Boot,
    /// Each component's `SYSTEM_TIME` against `[geo].start_time`.
    SystemTime,
}

/// Bytes from hex digits (two per byte, either case); `None` on an odd length or a
/// character that is not a hex digit (a signing key file, a logged packet).
pub fn from_hex(s: &str) -> Option<Vec<u8>> {
    if s.len() % 2 != 0 {
        return None;
    }
    (0..s.len())
        .step_by(2)
        .map(|i| u8::from_str_radix(s.get(i..i + 2)?, 16).ok())
        .collect()
}

/// How plans reach a UAV.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CommandMode {
    /// A mission upload (`MISSION_COUNT` … `MISSION_ACK`) of the whole plan.
    #[default]
    Mission,
    /// The plan's next area as a guided target (`SET_POSITION_TARGET_GLOBAL_INT`).
    Guided,
}

/// Which autopilot's mission conventions to use.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Autopilot {
    /// From the vehicle's `HEARTBEAT.autopilot` (ArduPilot: home item at seq 0).
    #[default]
    Auto,
    Ardupilot,
    Px4,
}

/// One UAV of `[[live.vehicles]]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VehicleLink {
    /// `udpin:ADDR:PORT` (bind and answer whoever spoke last), `udpout:ADDR:PORT`,
    /// `tcpin:ADDR:PORT` or `tcpout:ADDR:PORT`. Several vehicles may name the same
    /// connection (one telemetry radio or router for the fleet): their packets are
    /// told apart by system id.
    pub connection: String,
    /// The vehicle's MAVLink system id (1–255).
    pub system_id: u8,
    /// Autopilot component id (1 = MAV_COMP_ID_AUTOPILOT1).
    #[serde(default = "one")]
    pub component_id: u8,
    /// `NAMED_VALUE_FLOAT.name` of the oil sensor (≤ 10 bytes).
    #[serde(default = "oil")]
    pub sensor: String,
    #[serde(default)]
    pub command: CommandMode,
    #[serde(default)]
    pub autopilot: Autopilot,
    /// Wall seconds without any message before the UAV is marked lost.
    #[serde(default = "three")]
    pub timeout_s: f64,
    /// MAVLink 2 signing key (32 bytes raw, or 64 hex digits); relative to the scenario.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub signing_key_file: Option<PathBuf>,
}

fn one() -> u8 {
    1
}
fn oil() -> String {
    "OIL".into()
}
fn three() -> f64 {
    3.0
}

/// The `[live]` section.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LiveSpec {
    #[serde(default = "gcs")]
    pub gcs_system_id: u8,
    /// Vehicle seconds a reading may arrive after the session clock passed its time
    /// and still be assimilated; later ones are counted as `late`.
    #[serde(default = "lag")]
    pub assimilation_lag_s: f64,
    /// Readings below this are refused as sensor faults (units of `c`). A physical oil
    /// sensor reads ≥ 0, hence the default 0; the paper's discretised process
    /// undershoots ahead of the front (to ≈ −1.6 on the paper grid, against a peak of
    /// 3.1), so a simulated fleet reporting that truth needs a lower bound.
    #[serde(default = "min_reading")]
    pub min_reading: f64,
    /// Mission upload: overall timeout (ms), per-item timeout (ms) and retries.
    #[serde(default = "t1500")]
    pub upload_timeout_ms: u64,
    #[serde(default = "t250")]
    pub item_timeout_ms: u64,
    #[serde(default = "five")]
    pub retries: u32,
    /// Where mission time comes from: `boot` (`time_boot_ms`, fly-sim) or
    /// `system_time` (each component's `SYSTEM_TIME` against `[geo].start_time`; see
    /// `clock.rs`).
    #[serde(default)]
    pub clock: ClockSource,
    /// Upload an inclusion geofence of the response area to every vehicle before its
    /// first plan, and send no plan until the vehicle has accepted it (`fence.rs`).
    #[serde(default = "yes")]
    pub fence: bool,
    /// How far inside the domain's edge the fence runs, m.
    #[serde(default)]
    pub fence_margin_m: f64,
    pub vehicles: Vec<VehicleLink>,
}

fn yes() -> bool {
    true
}
fn gcs() -> u8 {
    255
}
fn lag() -> f64 {
    1.0
}
fn min_reading() -> f64 {
    0.0
}
fn t1500() -> u64 {
    1500
}
fn t250() -> u64 {
    250
}
fn five() -> u32 {
    5
}

/// A parsed connection string.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Endpoint {
    /// `udpin:ADDR:PORT`: bind here; reply to the last sender.
    In(SocketAddr),
    /// `udpout:ADDR:PORT`: bind an ephemeral port (on 127.0.0.1 for a loopback peer)
    /// and send here.
    Out(SocketAddr),
    /// `tcpin:ADDR:PORT`: listen here; reply to the client that spoke last.
    TcpIn(SocketAddr),
    /// `tcpout:ADDR:PORT`: connect here (ArduPilot SITL serves TCP 5760).
    TcpOut(SocketAddr),
}

impl Endpoint {
    pub fn parse(s: &str) -> Result<Self, String> {
        let forms = "udpin:ADDR:PORT, udpout:ADDR:PORT, tcpin:ADDR:PORT or tcpout:ADDR:PORT";
        let (kind, addr) = s
            .split_once(':')
            .ok_or_else(|| format!("`{s}`: expected {forms}"))?;
        let a: SocketAddr = addr
            .parse()
            .map_err(|e| format!("`{s}`: `{addr}` is not ADDR:PORT, ADDR an IP address ({e})"))?;
        match kind {
            "udpin" => Ok(Endpoint::In(a)),
            "udpout" => Ok(Endpoint::Out(a)),
            "tcpin" => Ok(Endpoint::TcpIn(a)),
            "tcpout" => Ok(Endpoint::TcpOut(a)),
            k => Err(format!("`{s}`: unknown transport `{k}` ({forms})")),
        }
    }

    pub fn addr(&self) -> SocketAddr {
        match self {
            Endpoint::In(a) | Endpoint::Out(a) | Endpoint::TcpIn(a) | Endpoint::TcpOut(a) => *a,
        }
    }

    /// The other end's endpoint (fly-sim's, for a ground station at `self`): it sends
    /// to a `udpin`, listens for a `tcpout`, connects to a `tcpin`.
    pub fn mirror(&self) -> Endpoint {
        match *self {
            Endpoint::In(a) | Endpoint::Out(a) => Endpoint::Out(a),
            Endpoint::TcpIn(a) => Endpoint::TcpOut(a),
            Endpoint::TcpOut(a) => Endpoint::TcpIn(a),
        }
    }
}

/// What `live` reads for the scenario's sensor `fp`: a swath as it is, one
/// `NAMED_VALUE_FLOAT` per reading across the track; any other sensor as the point
/// row of (9), one scalar per sample (a physical sensor reports one value, not the
/// four corner values of the four-row model).
pub fn live_footprint(fp: Footprint) -> Footprint {
    match fp {
        Footprint::Swath { .. } => fp,
        Footprint::FourRow | Footprint::Point => Footprint::Point,
    }
}

impl VehicleLink {
    /// `NAMED_VALUE_FLOAT.name` of reading `j` of one sample of `fp`: the sensor's
    /// name for a single reading, `{sensor}{j}` for a swath's readings, `j = 0` at the
    /// left end of the line across the track (`sensing::Footprint::Swath`).
    pub fn reading_name(&self, fp: Footprint, j: usize) -> String {
        match fp {
            Footprint::Swath { .. } => format!("{}{j}", self.sensor),
            _ => self.sensor.clone(),
        }
    }

    /// Which reading of a sample of `fp` the name `name` is, if it is one.
    pub fn reading_index(&self, fp: Footprint, name: &str) -> Option<usize> {
        match fp {
            Footprint::Swath { samples, .. } => {
                let digits = name.strip_prefix(self.sensor.as_str())?;
                let j: usize = digits.parse().ok()?;
                (j < samples && digits == j.to_string()).then_some(j)
            }
            _ => (name == self.sensor).then_some(0),
        }
    }
}

impl LiveSpec {
    /// The vehicles by `connection`: one group (indices into `vehicles`, in order) per
    /// distinct connection, in order of first appearance. A group of more than one is
    /// a link the vehicles share, told apart by system id.
    pub fn connection_groups(&self) -> Vec<Vec<usize>> {
        let mut groups: Vec<Vec<usize>> = Vec::new();
        for (i, v) in self.vehicles.iter().enumerate() {
            match groups
                .iter_mut()
                .find(|g| self.vehicles[g[0]].connection == v.connection)
            {
                Some(g) => g.push(i),
                None => groups.push(vec![i]),
            }
        }
        groups
    }

    /// The system ids of a group of [`Self::connection_groups`].
    pub fn system_ids(&self, group: &[usize]) -> Vec<u8> {
        group.iter().map(|&j| self.vehicles[j].system_id).collect()
    }

    /// The first bad field, its key relative to `[live]` (e.g. `vehicles[1].sensor`).
    /// `fp` is what live reads ([`live_footprint`]): a swath's reading names must fit
    /// `NAMED_VALUE_FLOAT.name`.
    pub fn validate(&self, n_uavs: usize, fp: Footprint) -> Result<(), FieldError> {
        if self.vehicles.len() != n_uavs {
            return Err(FieldError::new(
                "vehicles",
                format!(
                    "{} vehicles for {n_uavs} UAVs in [[uavs]]",
                    self.vehicles.len()
                ),
            ));
        }
        if !(self.assimilation_lag_s.is_finite() && self.assimilation_lag_s >= 0.0) {
            return Err(FieldError::new(
                "assimilation_lag_s",
                format!("must be finite and ≥ 0, got {}", self.assimilation_lag_s),
            ));
        }
        if !(self.fence_margin_m.is_finite() && self.fence_margin_m >= 0.0) {
            return Err(FieldError::new(
                "fence_margin_m",
                format!("must be finite and ≥ 0 m, got {}", self.fence_margin_m),
            ));
        }
        for (i, v) in self.vehicles.iter().enumerate() {
            let bad = |k: &str, reason: String| {
                Err(FieldError::new(format!("vehicles[{i}].{k}"), reason))
            };
            if let Err(e) = Endpoint::parse(&v.connection) {
                return bad("connection", e.to_string());
            }
            if v.system_id == 0 {
                return bad("system_id", "0 is the broadcast id".into());
            }
            if v.sensor.is_empty() || v.sensor.len() > 10 {
                return bad("sensor", format!("`{}` must have 1 to 10 bytes", v.sensor));
            }
            if let Footprint::Swath { samples, .. } = fp {
                let last = v.reading_name(fp, samples - 1);
                if last.len() > 10 {
                    return bad(
                        "sensor",
                        format!(
                            "`{}`: a swath of {samples} readings names them `{}` … `{last}`, \
                             {} bytes, and NAMED_VALUE_FLOAT.name has 10",
                            v.sensor,
                            v.reading_name(fp, 0),
                            last.len()
                        ),
                    );
                }
            }
            if !(v.timeout_s.is_finite() && v.timeout_s > 0.0) {
                return bad(
                    "timeout_s",
                    format!("must be positive, got {}", v.timeout_s),
                );
            }
            if self.vehicles[..i]
                .iter()
                .any(|o| o.system_id == v.system_id)
            {
                return bad("system_id", format!("{} is used twice", v.system_id));
            }
        }
        Ok(())
    }
}

/// Read a 32-byte signing key: 32 raw bytes, or 64 hex digits (whitespace ignored).
pub fn read_signing_key(path: &Path) -> Result<[u8; 32], String> {
    let bytes = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
    if bytes.len() == 32 {
        let mut k = [0u8; 32];
        k.copy_from_slice(&bytes);
        return Ok(k);
    }
    let text: String = String::from_utf8_lossy(&bytes)
        .chars()
        .filter(|c| !c.is_whitespace())
        .collect();
    let raw = from_hex(&text).ok_or_else(|| {
        format!(
            "{}: a signing key is 32 raw bytes or 64 hex digits",
            path.display()
        )
    })?;
    raw.try_into().map_err(|_| {
        format!(
            "{}: a signing key is 32 raw bytes or 64 hex digits",
            path.display()
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn oil() -> VehicleLink {
        toml::from_str("connection = \"udpin:127.0.0.1:14551\"\nsystem_id = 1\nsensor = \"OIL\"")
            .unwrap()
    }

    #[test]
    fn a_swath_names_its_readings_and_reads_back_only_those() {
        let v = oil();
        let swath = Footprint::Swath {
            width_m: 100.0,
            samples: 5,
        };
        let names: Vec<String> = (0..5).map(|j| v.reading_name(swath, j)).collect();
        assert_eq!(names, ["OIL0", "OIL1", "OIL2", "OIL3", "OIL4"]);
        for (j, n) in names.iter().enumerate() {
            assert_eq!(v.reading_index(swath, n), Some(j));
        }
        // Past the last reading, a leading zero, the bare name, another sensor.
        for n in ["OIL5", "OIL01", "OIL", "OIL-1", "FUEL0", "OIL0x"] {
            assert_eq!(v.reading_index(swath, n), None, "{n}");
        }
        // A point sensor reads its own name only.
        assert_eq!(v.reading_name(Footprint::Point, 0), "OIL");
        assert_eq!(v.reading_index(Footprint::Point, "OIL"), Some(0));
        assert_eq!(v.reading_index(Footprint::Point, "OIL0"), None);
        assert_eq!(live_footprint(Footprint::FourRow), Footprint::Point);
        assert_eq!(live_footprint(swath), swath);
    }

    #[test]
    fn a_swath_whose_names_do_not_fit_is_refused_by_key() {
        let mut v = oil();
        v.sensor = "SCANNER_A".into();
        let spec: LiveSpec =
            toml::from_str("[[vehicles]]\nconnection = \"udpin:127.0.0.1:14551\"\nsystem_id = 1")
                .unwrap();
        let spec = LiveSpec {
            vehicles: vec![v],
            ..spec
        };
        let fp = |samples| Footprint::Swath {
            width_m: 100.0,
            samples,
        };
        // 9 bytes + one digit fits; + two digits ("SCANNER_A11") does not.
        assert!(spec.validate(1, fp(10)).is_ok());
        let e = spec.validate(1, fp(12)).unwrap_err();
        assert_eq!(e.path, "vehicles[0].sensor", "{e:?}");
        assert!(e.reason.contains("SCANNER_A11"), "{}", e.reason);
        assert!(spec.validate(1, Footprint::Point).is_ok());
    }
}
