//! Mission export for ground-control software, from timed waypoints `(t, [x, y])` in
//! grid metres and a [`LocalFrame`].
//!
//! - QGroundControl `.plan` (JSON, `fileType = "Plan"`, `version = 1`): `mission` with
//!   one `SimpleItem` per waypoint, `command = 16` (MAV_CMD_NAV_WAYPOINT), `frame = 3`
//!   (MAV_FRAME_GLOBAL_RELATIVE_ALT), `params = [hold s, acceptance radius m, pass
//!   radius m, yaw (null = unchanged, QGC's encoding of NaN), lat, lon, alt m]`,
//!   `autoContinue = true`, `doJumpId = 1, 2, …`; `plannedHomePosition = [lat, lon, 0]`;
//!   `geoFence` with one inclusion polygon through the domain corners (SW, SE, NE, NW);
//!   empty `rallyPoints`. The waypoint times are not representable in a plan (the
//!   vehicle flies at `cruiseSpeed`); they are kept in the GeoJSON.
//! - `QGC WPL 110` text: header line, then tab-separated lines of 12 fields
//!   `index current frame command p1 p2 p3 p4 lat lon alt autocontinue`; line 0 is
//!   home (`current = 1`, `frame = 0`), waypoints have `frame = 3`, `command = 16`.
//! - GeoJSON `FeatureCollection` of `LineString`s, coordinates `[lon, lat]` (RFC 7946),
//!   properties `uav`, `kind` (`planned` | `flown`), `times` (scenario s) and
//!   `start_time` (ISO 8601, when an epoch is given).
//!
//! Latitudes and longitudes are written with 9 decimals (about 0.1 mm).
use super::atomic::write_bytes;
use crate::geo::{Epoch, LocalFrame};
use crate::grid::Grid;
use serde_json::{json, Value};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// MAV_CMD_NAV_WAYPOINT.
pub const MAV_CMD_NAV_WAYPOINT: u32 = 16;
/// MAV_FRAME_GLOBAL_RELATIVE_ALT.
pub const MAV_FRAME_GLOBAL_RELATIVE_ALT: u32 = 3;
/// MAV_FRAME_GLOBAL (home line of a WPL file).
pub const MAV_FRAME_GLOBAL: u32 = 0;

/// Flight parameters of an exported mission.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MissionSettings {
    /// Altitude above home (m).
    pub altitude_m: f64,
    /// Cruise and hover speed (m s⁻¹).
    pub speed_mps: f64,
    /// Waypoint acceptance radius (m).
    pub acceptance_radius_m: f64,
    /// Hold time at each waypoint (s).
    pub hold_s: f64,
    /// MAV_AUTOPILOT of the vehicle: 12 = PX4, 3 = ArduPilot.
    pub firmware_type: u32,
    /// MAV_TYPE: 2 = quadrotor, 1 = fixed wing.
    pub vehicle_type: u32,
}

impl Default for MissionSettings {
    fn default() -> Self {
        Self {
            altitude_m: 50.0,
            speed_mps: 5.0,
            acceptance_radius_m: 5.0,
            hold_s: 0.0,
            firmware_type: 12,
            vehicle_type: 2,
        }
    }
}

/// One UAV's mission: home and timed waypoints in grid metres.
#[derive(Clone, Debug)]
pub struct UavMission<'a> {
    pub home: [f64; 2],
    pub waypoints: &'a [(f64, [f64; 2])],
}

/// Planned or flown.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PathKind {
    Planned,
    Flown,
}

impl PathKind {
    pub fn as_str(self) -> &'static str {
        match self {
            PathKind::Planned => "planned",
            PathKind::Flown => "flown",
        }
    }
}

/// One path for the GeoJSON.
#[derive(Clone, Debug)]
pub struct UavPath<'a> {
    pub uav: usize,
    pub kind: PathKind,
    pub points: &'a [(f64, [f64; 2])],
}

#[derive(Debug, thiserror::Error)]
pub enum MissionError {
    #[error("cannot write {path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("mission: {0}")]
    Invalid(String),
}

fn check(settings: &MissionSettings, m: &UavMission) -> Result<(), MissionError> {
    if !(settings.altitude_m.is_finite() && settings.speed_mps > 0.0) {
        return Err(MissionError::Invalid(format!(
            "altitude {} m and speed {} m/s must be finite and the speed positive",
            settings.altitude_m, settings.speed_mps
        )));
    }
    if m.waypoints.is_empty() {
        return Err(MissionError::Invalid("no waypoints".into()));
    }
    if let Some((t, p)) = m
        .waypoints
        .iter()
        .find(|(t, p)| !(t.is_finite() && p[0].is_finite() && p[1].is_finite()))
    {
        return Err(MissionError::Invalid(format!(
            "non-finite waypoint t = {t}, p = {p:?}"
        )));
    }
    Ok(())
}

fn round9(v: f64) -> f64 {
    (v * 1e9).round() / 1e9
}

fn lat_lon(frame: &LocalFrame, p: [f64; 2]) -> (f64, f64) {
    let (la, lo) = frame.to_geodetic(p);
    (round9(la), round9(lo))
}

/// The QGroundControl plan (JSON value) of one UAV; `grid` gives the geofence.
pub fn qgc_plan(
    mission: &UavMission,
    frame: &LocalFrame,
    grid: &Grid,
    settings: &MissionSettings,
) -> Result<Value, MissionError> {
    check(settings, mission)?;
    let alt = settings.altitude_m;
    let items: Vec<Value> = mission
        .waypoints
        .iter()
        .enumerate()
        .map(|(i, (_, p))| {
            let (la, lo) = lat_lon(frame, *p);
            json!({
                "type": "SimpleItem",
                "command": MAV_CMD_NAV_WAYPOINT,
                "frame": MAV_FRAME_GLOBAL_RELATIVE_ALT,
                "params": [settings.hold_s, settings.acceptance_radius_m, 0.0, Value::Null, la, lo, alt],
                "autoContinue": true,
                "doJumpId": i + 1,
                "Altitude": alt,
                "AltitudeMode": 1,
                "AMSLAltAboveTerrain": Value::Null,
            })
        })
        .collect();
    let (hla, hlo) = lat_lon(frame, mission.home);
    let [lx, ly] = grid.extent();
    let fence: Vec<Value> = [[0.0, 0.0], [lx, 0.0], [lx, ly], [0.0, ly]]
        .iter()
        .map(|p| {
            let (la, lo) = lat_lon(frame, *p);
            json!([la, lo])
        })
        .collect();
    Ok(json!({
        "fileType": "Plan",
        "version": 1,
        "groundStation": "QGroundControl",
        "mission": {
            "version": 2,
            "firmwareType": settings.firmware_type,
            "vehicleType": settings.vehicle_type,
            "cruiseSpeed": settings.speed_mps,
            "hoverSpeed": settings.speed_mps,
            "plannedHomePosition": [hla, hlo, 0.0],
            "items": items,
        },
        "geoFence": {
            "version": 2,
            "circles": [],
            "polygons": [{ "inclusion": true, "polygon": fence, "version": 1 }],
        },
        "rallyPoints": { "version": 2, "points": [] },
    }))
}

/// The `QGC WPL 110` text of one UAV.
pub fn qgc_wpl(
    mission: &UavMission,
    frame: &LocalFrame,
    settings: &MissionSettings,
) -> Result<String, MissionError> {
    check(settings, mission)?;
    let mut s = String::from("QGC WPL 110\n");
    let (hla, hlo) = lat_lon(frame, mission.home);
    let _ = writeln!(
        s,
        "0\t1\t{MAV_FRAME_GLOBAL}\t{MAV_CMD_NAV_WAYPOINT}\t0\t0\t0\t0\t{hla:.9}\t{hlo:.9}\t0\t1"
    );
    for (i, (_, p)) in mission.waypoints.iter().enumerate() {
        let (la, lo) = lat_lon(frame, *p);
        let _ = writeln!(
            s,
            "{}\t0\t{MAV_FRAME_GLOBAL_RELATIVE_ALT}\t{MAV_CMD_NAV_WAYPOINT}\t{}\t{}\t0\t0\t{la:.9}\t{lo:.9}\t{}\t1",
            i + 1,
            settings.hold_s,
            settings.acceptance_radius_m,
            settings.altitude_m
        );
    }
    Ok(s)
}

/// A GeoJSON FeatureCollection of planned and flown paths.
pub fn paths_geojson(paths: &[UavPath], frame: &LocalFrame, epoch: Option<&Epoch>) -> Value {
    let features: Vec<Value> = paths
        .iter()
        .map(|p| {
            let coords: Vec<Value> = p
                .points
                .iter()
                .map(|(_, q)| {
                    let (la, lo) = lat_lon(frame, *q);
                    json!([lo, la])
                })
                .collect();
            let times: Vec<f64> = p.points.iter().map(|(t, _)| *t).collect();
            let mut props = json!({ "uav": p.uav, "kind": p.kind.as_str(), "times": times });
            if let Some(e) = epoch {
                props["start_time"] = json!(e.to_iso8601());
            }
            json!({
                "type": "Feature",
                "geometry": { "type": "LineString", "coordinates": coords },
                "properties": props,
            })
        })
        .collect();
    json!({
        "type": "FeatureCollection",
        "properties": { "frame": frame.frame_description() },
        "features": features,
    })
}

fn write_text(path: &Path, text: &str) -> Result<(), MissionError> {
    write_bytes(path, text.as_bytes()).map_err(|source| MissionError::Io {
        path: path.into(),
        source,
    })
}

/// Write [`qgc_plan`] to `path`, atomically.
pub fn write_qgc_plan(
    path: &Path,
    mission: &UavMission,
    frame: &LocalFrame,
    grid: &Grid,
    settings: &MissionSettings,
) -> Result<(), MissionError> {
    let v = qgc_plan(mission, frame, grid, settings)?;
    let text = serde_json::to_string_pretty(&v).expect("a JSON value serialises");
    write_text(path, &text)
}

/// Write [`qgc_wpl`] to `path`, atomically.
pub fn write_qgc_wpl(
    path: &Path,
    mission: &UavMission,
    frame: &LocalFrame,
    settings: &MissionSettings,
) -> Result<(), MissionError> {
    write_text(path, &qgc_wpl(mission, frame, settings)?)
}

/// Write [`paths_geojson`] to `path`, atomically.
pub fn write_paths_geojson(
    path: &Path,
    paths: &[UavPath],
    frame: &LocalFrame,
    epoch: Option<&Epoch>,
) -> Result<(), MissionError> {
    let v = paths_geojson(paths, frame, epoch);
    write_text(
        path,
        &serde_json::to_string(&v).expect("a JSON value serialises"),
    )
}
