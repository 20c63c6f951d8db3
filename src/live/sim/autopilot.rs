//! The mission upload protocol, autopilot side, sans-IO: answers `MISSION_COUNT` with
//! `MISSION_REQUEST_INT` (or legacy `MISSION_REQUEST`) for every item, re-requests an
//! item after `item_ms` of silence, and acks the upload. The stored mission changes only
//! when every item has arrived (ArduPilot writes items as they come; the session treats
//! an upload as delivered only on an accepted ack either way). Missions and geofences
//! (`mission_type = FENCE`) alike; other types are unsupported. Fault switches: NACK
//! or ignore the first mission upload, refuse fences.
use mavlink::dialects::ardupilotmega::{
    MavMessage, MavMissionResult, MavMissionType, MISSION_ACK_DATA, MISSION_ITEM_INT_DATA,
    MISSION_REQUEST_DATA, MISSION_REQUEST_INT_DATA,
};

/// Deliberate misbehaviour of the simulated autopilot.
#[derive(Clone, Copy, Debug, Default)]
pub struct ReceiverFaults {
    /// Ask with the deprecated `MISSION_REQUEST` instead of `MISSION_REQUEST_INT`.
    pub legacy_request: bool,
    /// Answer the first `MISSION_COUNT` with `MISSION_ACK(MAV_MISSION_ERROR)`.
    pub nack_first: bool,
    /// Say nothing to the first upload: every `MISSION_COUNT` within
    /// [`IGNORE_WINDOW_MS`] of the first one (so the GCS's retries are ignored too).
    pub ignore_first: bool,
    /// Refuse every geofence upload (`MAV_MISSION_UNSUPPORTED`), as an autopilot
    /// without fence support does.
    pub nack_fence: bool,
}

/// How long the `ignore_first` fault stays deaf after the first `MISSION_COUNT`, ms
/// (longer than the GCS's 1500 ms upload timeout).
pub const IGNORE_WINDOW_MS: u64 = 2000;

/// What a call produced.
#[derive(Clone, Debug, Default)]
pub struct RxStep {
    pub send: Vec<MavMessage>,
    /// A completed mission (all items, in `seq` order).
    pub mission: Option<Vec<MISSION_ITEM_INT_DATA>>,
    /// A completed geofence upload (`mission_type = FENCE`).
    pub fence: Option<Vec<MISSION_ITEM_INT_DATA>>,
}

struct Receiving {
    gcs: (u8, u8),
    mission_type: MavMissionType,
    count: u16,
    items: Vec<MISSION_ITEM_INT_DATA>,
    last_ms: u64,
    retries: u32,
}

/// The vehicle end of uploads.
pub struct MissionReceiver {
    me: (u8, u8),
    faults: ReceiverFaults,
    uploads_seen: u32,
    first_count_ms: Option<u64>,
    rx: Option<Receiving>,
    pub item_ms: u64,
    pub retries: u32,
}

impl MissionReceiver {
    pub fn new(me: (u8, u8), faults: ReceiverFaults) -> Self {
        Self {
            me,
            faults,
            uploads_seen: 0,
            first_count_ms: None,
            rx: None,
            item_ms: 250,
            retries: 5,
        }
    }

    fn request(&self, gcs: (u8, u8), seq: u16, mission_type: MavMissionType) -> MavMessage {
        if self.faults.legacy_request {
            MavMessage::MISSION_REQUEST(MISSION_REQUEST_DATA {
                seq,
                target_system: gcs.0,
                target_component: gcs.1,
                mission_type,
            })
        } else {
            MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
                seq,
                target_system: gcs.0,
                target_component: gcs.1,
                mission_type,
            })
        }
    }

    fn ack(gcs: (u8, u8), result: MavMissionResult, mission_type: MavMissionType) -> MavMessage {
        MavMessage::MISSION_ACK(MISSION_ACK_DATA {
            target_system: gcs.0,
            target_component: gcs.1,
            mavtype: result,
            mission_type,
            opaque_id: 0,
        })
    }

    fn reply(msg: MavMessage) -> RxStep {
        RxStep {
            send: vec![msg],
            ..Default::default()
        }
    }

    /// A message from `from` (system, component).
    pub fn on_message(&mut self, now_ms: u64, from: (u8, u8), msg: &MavMessage) -> RxStep {
        match msg {
            MavMessage::MISSION_COUNT(c) if c.target_system == self.me.0 => {
                use MavMissionType::{
                    MAV_MISSION_TYPE_FENCE as FENCE, MAV_MISSION_TYPE_MISSION as MISSION,
                };
                let ty = c.mission_type;
                if ty != MISSION && ty != FENCE {
                    return Self::reply(Self::ack(
                        from,
                        MavMissionResult::MAV_MISSION_UNSUPPORTED,
                        ty,
                    ));
                }
                if ty == FENCE && self.faults.nack_fence {
                    return Self::reply(Self::ack(
                        from,
                        MavMissionResult::MAV_MISSION_UNSUPPORTED,
                        ty,
                    ));
                }
                if ty == MISSION {
                    // A repeated COUNT of the upload under way restarts it. The faults
                    // are about missions.
                    self.uploads_seen += 1;
                    let first = *self.first_count_ms.get_or_insert(now_ms);
                    if self.faults.ignore_first && now_ms.saturating_sub(first) < IGNORE_WINDOW_MS {
                        return RxStep::default();
                    }
                    if self.uploads_seen == 1 && self.faults.nack_first {
                        return Self::reply(Self::ack(
                            from,
                            MavMissionResult::MAV_MISSION_ERROR,
                            ty,
                        ));
                    }
                }
                if c.count == 0 {
                    let mut r =
                        Self::reply(Self::ack(from, MavMissionResult::MAV_MISSION_ACCEPTED, ty));
                    if ty == FENCE {
                        r.fence = Some(Vec::new());
                    } else {
                        r.mission = Some(Vec::new());
                    }
                    return r;
                }
                self.rx = Some(Receiving {
                    gcs: from,
                    mission_type: ty,
                    count: c.count,
                    items: Vec::with_capacity(c.count as usize),
                    last_ms: now_ms,
                    retries: 0,
                });
                Self::reply(self.request(from, 0, ty))
            }
            MavMessage::MISSION_ITEM_INT(it) if it.target_system == self.me.0 => {
                let Some(rx) = self.rx.as_mut() else {
                    return RxStep::default();
                };
                let ty = rx.mission_type;
                if it.mission_type != ty {
                    let gcs = rx.gcs;
                    self.rx = None;
                    return Self::reply(Self::ack(
                        gcs,
                        MavMissionResult::MAV_MISSION_INVALID_SEQUENCE,
                        ty,
                    ));
                }
                let next = rx.items.len() as u16;
                if it.seq != next {
                    // A duplicate or out-of-order item: ask again for the one we need.
                    let gcs = rx.gcs;
                    return Self::reply(self.request(gcs, next, ty));
                }
                rx.items.push(it.clone());
                rx.last_ms = now_ms;
                rx.retries = 0;
                let gcs = rx.gcs;
                if rx.items.len() as u16 == rx.count {
                    let items = std::mem::take(&mut rx.items);
                    self.rx = None;
                    let mut r =
                        Self::reply(Self::ack(gcs, MavMissionResult::MAV_MISSION_ACCEPTED, ty));
                    if ty == MavMissionType::MAV_MISSION_TYPE_FENCE {
                        r.fence = Some(items);
                    } else {
                        r.mission = Some(items);
                    }
                    r
                } else {
                    Self::reply(self.request(gcs, next + 1, ty))
                }
            }
            _ => RxStep::default(),
        }
    }

    /// Re-request the awaited item after `item_ms` of silence; abandon after the retries.
    pub fn on_tick(&mut self, now_ms: u64) -> RxStep {
        let Some(rx) = self.rx.as_mut() else {
            return RxStep::default();
        };
        if now_ms.saturating_sub(rx.last_ms) < self.item_ms {
            return RxStep::default();
        }
        if rx.retries >= self.retries {
            self.rx = None;
            return RxStep::default();
        }
        rx.retries += 1;
        rx.last_ms = now_ms;
        let (gcs, next, ty) = (rx.gcs, rx.items.len() as u16, rx.mission_type);
        Self::reply(self.request(gcs, next, ty))
    }
}
