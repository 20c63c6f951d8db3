//! The vehicle registry: per UAV the last time it was heard (wall ms), lost / rejoined,
//! its autopilot, its position history in the local frame (vehicle time), its readings
//! by observer node, and its plans (the last delivered one, the upload under way).
use std::collections::{BTreeMap, VecDeque};

use super::mission::Upload;
use crate::costmap::Area;

/// Seconds of position history kept.
const HISTORY_S: f64 = 120.0;
/// Longest extrapolation of a position with its reported velocity, s.
pub const MAX_EXTRAPOLATION_S: f64 = 0.5;

/// A position report: vehicle time (s), position and velocity in the local frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Fix {
    pub t: f64,
    pub q: [f64; 2],
    pub r: [f64; 2],
}

/// One sample's readings at an observer node: where the UAV was and how it flew
/// (local m, m s⁻¹, at the reading's vehicle time), and each reading of the sample
/// (`None` until it arrives; one for a point sensor, `samples` across a swath).
#[derive(Clone, Debug, PartialEq)]
pub struct Sample {
    pub q: [f64; 2],
    pub r: [f64; 2],
    pub y: Vec<Option<f64>>,
}

/// Why an upload was started.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum UploadKind {
    /// The plan of replan `k`.
    Plan,
    /// The same plan again after a failure with no good plan to fall back on.
    Retry,
    /// The last delivered plan again, after a failed upload.
    Restore,
}

/// A plan as sent to one UAV.
#[derive(Clone, Debug, PartialEq)]
pub struct SentPlan {
    /// Replan index and time (s).
    pub k: usize,
    pub t: f64,
    pub areas: Vec<Area>,
    /// Timed waypoints (s, local m), for the mission files.
    pub waypoints: Vec<(f64, [f64; 2])>,
    pub items: Vec<mavlink::dialects::ardupilotmega::MISSION_ITEM_INT_DATA>,
    /// Where and when (s, local m) the first leg starts: the UAV's predicted position
    /// at the plan's delivery (`lead.rs`).
    pub leg_start: (f64, [f64; 2]),
}

/// Where a vehicle's geofence stands (`fence.rs`).
#[derive(Default)]
pub enum FenceState {
    /// Not on the vehicle: the next plan starts its upload.
    #[default]
    Needed,
    /// Uploading; `pending` is the newest plan, sent once the fence is accepted.
    Uploading {
        up: Upload,
        pending: Option<SentPlan>,
    },
    Accepted,
}

#[derive(Default)]
pub struct Vehicle {
    pub fence: FenceState,
    pub last_heard_ms: Option<u64>,
    pub lost: bool,
    /// `HEARTBEAT.autopilot == MAV_AUTOPILOT_ARDUPILOTMEGA`.
    pub ardupilot: Option<bool>,
    /// Armed and mode from the last autopilot heartbeat (`modes.rs`); planned for only
    /// when it `follows`.
    pub readiness: Option<super::modes::Readiness>,
    pub fixes: VecDeque<Fix>,
    /// The sample at each observer node index.
    pub readings: BTreeMap<usize, Sample>,
    /// Vehicle time of the last reading (s) and its node.
    pub last_reading: Option<(f64, usize)>,
    /// Vehicle time of the last reading of each index across a swath (s; −∞ before
    /// the first), one entry per reading of a sample (`Session::new` sizes it). A
    /// reading no later than its index's last is out of order.
    pub last_reading_of: Vec<f64>,
    /// Node of the first reading.
    pub first_reading_node: Option<usize>,
    pub mission_seq: Option<u16>,
    /// The last plan the vehicle acknowledged.
    pub good: Option<SentPlan>,
    pub upload: Option<(Upload, UploadKind, SentPlan)>,
    pub previous_start: Option<Area>,
}

impl Vehicle {
    /// Heard, and not lost.
    pub fn present(&self) -> bool {
        !self.lost && self.last_heard_ms.is_some()
    }

    /// Present, armed and in a mode that follows our commands (`modes.rs`): planned
    /// for. A present vehicle that is not ready is *waiting*.
    pub fn ready(&self) -> bool {
        self.present() && self.readiness.as_ref().is_some_and(|r| r.follows)
    }

    /// Add a fix; `false` (and nothing stored) when it is older than the last one.
    pub fn push_fix(&mut self, f: Fix) -> bool {
        if self.fixes.back().is_some_and(|b| f.t <= b.t) {
            return false;
        }
        self.fixes.push_back(f);
        while self.fixes.front().is_some_and(|a| a.t < f.t - HISTORY_S) {
            self.fixes.pop_front();
        }
        true
    }

    /// Position at vehicle time `t`: linear between the two fixes around it, or the last
    /// fix moved on with its velocity for at most [`MAX_EXTRAPOLATION_S`].
    pub fn position_at(&self, t: f64) -> Option<[f64; 2]> {
        self.at(
            t,
            |f| f.q,
            |last, d| [last.q[0] + d * last.r[0], last.q[1] + d * last.r[1]],
        )
    }

    /// Velocity at vehicle time `t` (local m s⁻¹): linear between the two reported
    /// velocities around it, or the last one for at most [`MAX_EXTRAPOLATION_S`] past
    /// it (where [`Self::position_at`] is given).
    pub fn velocity_at(&self, t: f64) -> Option<[f64; 2]> {
        self.at(t, |f| f.r, |last, _| last.r)
    }

    /// `value` of the fixes at vehicle time `t`, linear between the two around it, or
    /// `ahead(last fix, t − its t)` up to [`MAX_EXTRAPOLATION_S`] past the last.
    fn at(
        &self,
        t: f64,
        value: impl Fn(&Fix) -> [f64; 2],
        ahead: impl Fn(&Fix, f64) -> [f64; 2],
    ) -> Option<[f64; 2]> {
        let last = self.fixes.back()?;
        if t >= last.t {
            let d = t - last.t;
            return (d <= MAX_EXTRAPOLATION_S).then(|| ahead(last, d));
        }
        let i = self.fixes.partition_point(|f| f.t <= t);
        if i == 0 {
            return None;
        }
        let (a, b) = (&self.fixes[i - 1], &self.fixes[i]);
        let w = (t - a.t) / (b.t - a.t);
        let (va, vb) = (value(a), value(b));
        Some([va[0] + w * (vb[0] - va[0]), va[1] + w * (vb[1] - va[1])])
    }

    /// Position at vehicle time `t`, extrapolated past the last fix with its velocity for
    /// up to `max_s` (a plan's predicted delivery time, `lead.rs`); else as
    /// [`Self::position_at`].
    pub fn position_ahead(&self, t: f64, max_s: f64) -> Option<[f64; 2]> {
        let last = self.fixes.back()?;
        let d = t - last.t;
        if d > MAX_EXTRAPOLATION_S && d <= max_s {
            return Some([last.q[0] + d * last.r[0], last.q[1] + d * last.r[1]]);
        }
        self.position_at(t)
    }

    /// Latest vehicle time heard from (s).
    pub fn latest_t(&self) -> Option<f64> {
        let a = self.fixes.back().map(|f| f.t);
        let b = self.last_reading.map(|r| r.0);
        match (a, b) {
            (Some(x), Some(y)) => Some(x.max(y)),
            (x, y) => x.or(y),
        }
    }
}

/// Counts of refused input, by kind (`BTreeMap`: a stable order in the outputs).
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct Counters(pub BTreeMap<String, u64>);

impl Counters {
    pub fn add(&mut self, kind: &str, n: u64) {
        *self.0.entry(kind.to_string()).or_insert(0) += n;
    }

    pub fn get(&self, kind: &str) -> u64 {
        self.0.get(kind).copied().unwrap_or(0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fix(t: f64, x: f64) -> Fix {
        Fix {
            t,
            q: [x, 0.0],
            r: [10.0, 0.0],
        }
    }

    #[test]
    fn positions_interpolate_extrapolate_briefly_and_refuse_the_past() {
        let mut v = Vehicle::default();
        assert!(v.push_fix(fix(1.0, 10.0)));
        assert!(v.push_fix(fix(2.0, 20.0)));
        assert!(!v.push_fix(fix(1.5, 0.0)), "out of order");
        assert_eq!(v.position_at(1.25), Some([12.5, 0.0]));
        assert_eq!(v.position_at(2.25), Some([22.5, 0.0]));
        assert_eq!(v.position_at(2.0 + MAX_EXTRAPOLATION_S + 0.01), None);
        assert_eq!(v.position_at(0.5), None, "before the first fix");
    }
}
