//! The mission upload protocol, ground-station side, as a sans-IO state machine:
//! `MISSION_COUNT` → the vehicle asks for each item with `MISSION_REQUEST_INT` (or the
//! legacy `MISSION_REQUEST`; both are answered with `MISSION_ITEM_INT`) → `MISSION_ACK`.
//! Repeated requests are answered again. When the vehicle says nothing for
//! `item_timeout_ms` the last message is sent again, up to `retries` times; the whole
//! upload fails after `upload_timeout_ms` without an accepted `MISSION_ACK`. Messages of
//! another system or `mission_type` are ignored.
//!
//! The machine never reads a clock: every call takes `now_ms` (wall milliseconds), so a
//! recorded event stream drives it to the same outcome again.
use mavlink::dialects::ardupilotmega::{
    MavMessage, MavMissionResult, MavMissionType, MISSION_COUNT_DATA, MISSION_ITEM_INT_DATA,
};

/// How an upload ended.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
#[serde(rename_all = "snake_case", tag = "outcome")]
pub enum UploadOutcome {
    /// `MISSION_ACK` with `MAV_MISSION_ACCEPTED`: the plan is on the vehicle.
    Accepted,
    /// `MISSION_ACK` with an error (the vehicle keeps or must be sent its last good plan).
    Rejected { result: String },
    /// No accepted ack in time, or the retries ran out.
    TimedOut { retries: u32, items_sent: usize },
}

/// Settings of the protocol (ms and counts).
#[derive(Clone, Copy, Debug)]
pub struct UploadTimeouts {
    pub upload_ms: u64,
    pub item_ms: u64,
    pub retries: u32,
}

impl Default for UploadTimeouts {
    fn default() -> Self {
        Self {
            upload_ms: 1500,
            item_ms: 250,
            retries: 5,
        }
    }
}

/// One upload in progress.
#[derive(Clone, Debug)]
pub struct Upload {
    target: (u8, u8),
    items: Vec<MISSION_ITEM_INT_DATA>,
    mission_type: MavMissionType,
    t: UploadTimeouts,
    started_ms: u64,
    last_send_ms: u64,
    last_sent: MavMessage,
    retries: u32,
    items_sent: usize,
    done: Option<UploadOutcome>,
}

/// What a call asks the caller to do.
#[derive(Clone, Debug, Default)]
pub struct Step {
    pub send: Vec<MavMessage>,
    pub done: Option<UploadOutcome>,
}

impl Upload {
    /// Start: returns the upload and its `MISSION_COUNT`. Item `seq` fields are set here
    /// (0, 1, …); the caller puts ArduPilot's home item first when it needs one.
    pub fn start(
        target: (u8, u8),
        items: Vec<MISSION_ITEM_INT_DATA>,
        t: UploadTimeouts,
        now_ms: u64,
    ) -> (Self, Step) {
        Self::start_typed(
            target,
            items,
            MavMissionType::MAV_MISSION_TYPE_MISSION,
            t,
            now_ms,
        )
    }

    /// [`Self::start`] for another `mission_type` (a geofence: `FENCE`).
    pub fn start_typed(
        target: (u8, u8),
        mut items: Vec<MISSION_ITEM_INT_DATA>,
        mission_type: MavMissionType,
        t: UploadTimeouts,
        now_ms: u64,
    ) -> (Self, Step) {
        for (i, it) in items.iter_mut().enumerate() {
            it.seq = i as u16;
            it.target_system = target.0;
            it.target_component = target.1;
            it.mission_type = mission_type;
        }
        let count = MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
            count: items.len() as u16,
            target_system: target.0,
            target_component: target.1,
            mission_type,
            opaque_id: 0,
        });
        let up = Self {
            target,
            items,
            mission_type,
            t,
            started_ms: now_ms,
            last_send_ms: now_ms,
            last_sent: count.clone(),
            retries: 0,
            items_sent: 0,
            done: None,
        };
        (
            up,
            Step {
                send: vec![count],
                done: None,
            },
        )
    }

    pub fn is_done(&self) -> bool {
        self.done.is_some()
    }

    /// `ms` of wall time the ground station was busy (planning) and could not answer:
    /// they count neither against the upload nor against its last message.
    pub fn pause(&mut self, ms: u64) {
        self.started_ms = self.started_ms.saturating_add(ms);
        self.last_send_ms = self.last_send_ms.saturating_add(ms);
    }

    pub fn items(&self) -> &[MISSION_ITEM_INT_DATA] {
        &self.items
    }

    /// A message from system `from.0`, component `from.1`.
    pub fn on_message(&mut self, now_ms: u64, from: (u8, u8), msg: &MavMessage) -> Step {
        if self.done.is_some() || from.0 != self.target.0 {
            return Step::default();
        }
        let seq = match msg {
            MavMessage::MISSION_REQUEST_INT(r) if r.mission_type == self.mission_type => r.seq,
            MavMessage::MISSION_REQUEST(r) if r.mission_type == self.mission_type => r.seq,
            MavMessage::MISSION_ACK(a) if a.mission_type == self.mission_type => {
                let out = if a.mavtype == MavMissionResult::MAV_MISSION_ACCEPTED {
                    UploadOutcome::Accepted
                } else {
                    UploadOutcome::Rejected {
                        result: format!("{:?}", a.mavtype),
                    }
                };
                return self.finish(out);
            }
            _ => return Step::default(),
        };
        let Some(item) = self.items.get(seq as usize) else {
            // A request beyond the mission: not ours to answer.
            return Step::default();
        };
        let m = MavMessage::MISSION_ITEM_INT(item.clone());
        self.items_sent = self.items_sent.max(seq as usize + 1);
        self.last_sent = m.clone();
        self.last_send_ms = now_ms;
        self.retries = 0;
        Step {
            send: vec![m],
            done: None,
        }
    }

    /// Time passes: resend after `item_ms` of silence, give up after the retries or the
    /// overall timeout.
    pub fn on_tick(&mut self, now_ms: u64) -> Step {
        if self.done.is_some() {
            return Step::default();
        }
        if now_ms.saturating_sub(self.started_ms) >= self.t.upload_ms {
            return self.timed_out();
        }
        if now_ms.saturating_sub(self.last_send_ms) >= self.t.item_ms {
            if self.retries >= self.t.retries {
                return self.timed_out();
            }
            self.retries += 1;
            self.last_send_ms = now_ms;
            return Step {
                send: vec![self.last_sent.clone()],
                done: None,
            };
        }
        Step::default()
    }

    fn timed_out(&mut self) -> Step {
        let out = UploadOutcome::TimedOut {
            retries: self.retries,
            items_sent: self.items_sent,
        };
        self.finish(out)
    }

    fn finish(&mut self, out: UploadOutcome) -> Step {
        self.done = Some(out.clone());
        Step {
            send: Vec::new(),
            done: Some(out),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::live::sim::autopilot::{MissionReceiver, ReceiverFaults};
    use mavlink::dialects::ardupilotmega::*;

    fn items(n: usize) -> Vec<MISSION_ITEM_INT_DATA> {
        (0..n)
            .map(|i| MISSION_ITEM_INT_DATA {
                x: i as i32,
                command: MavCmd::MAV_CMD_NAV_WAYPOINT,
                ..Default::default()
            })
            .collect()
    }

    /// Run GCS and vehicle against each other, with a lossy link dropping the messages
    /// whose running index is in `drop`; 10 ms per hop.
    fn exchange(
        n: usize,
        faults: ReceiverFaults,
        drop: &[usize],
    ) -> (
        Option<UploadOutcome>,
        Option<Vec<MISSION_ITEM_INT_DATA>>,
        usize,
    ) {
        let mut rx = MissionReceiver::new((1, 1), faults);
        let (mut up, step) = Upload::start((1, 1), items(n), UploadTimeouts::default(), 0);
        let mut to_vehicle = step.send;
        let mut now = 0;
        let mut hop = 0;
        let mut got = None;
        let mut requests = 0;
        while now < 5000 && !up.is_done() {
            now += 10;
            let mut to_gcs = Vec::new();
            for m in to_vehicle.drain(..) {
                hop += 1;
                if drop.contains(&hop) {
                    continue;
                }
                let r = rx.on_message(now, (255, 190), &m);
                to_gcs.extend(r.send);
                if r.mission.is_some() {
                    got = r.mission;
                }
            }
            to_gcs.extend(rx.on_tick(now).send);
            for m in to_gcs {
                hop += 1;
                if drop.contains(&hop) {
                    continue;
                }
                if matches!(
                    m,
                    MavMessage::MISSION_REQUEST(_) | MavMessage::MISSION_REQUEST_INT(_)
                ) {
                    requests += 1;
                }
                let s = up.on_message(now, (1, 1), &m);
                to_vehicle.extend(s.send);
                if s.done.is_some() {
                    return (s.done, got, requests);
                }
            }
            let s = up.on_tick(now);
            to_vehicle.extend(s.send);
            if s.done.is_some() {
                return (s.done, got, requests);
            }
        }
        (up.done.clone(), got, requests)
    }

    #[test]
    fn clean_upload_is_accepted_with_every_item_in_order() {
        let (out, got, req) = exchange(5, ReceiverFaults::default(), &[]);
        assert_eq!(out, Some(UploadOutcome::Accepted));
        let got = got.expect("vehicle stored the mission");
        assert_eq!(got.iter().map(|i| i.x).collect::<Vec<_>>(), [0, 1, 2, 3, 4]);
        assert_eq!(req, 5);
    }

    #[test]
    fn legacy_mission_request_is_answered_too() {
        let f = ReceiverFaults {
            legacy_request: true,
            ..Default::default()
        };
        let (out, got, _) = exchange(4, f, &[]);
        assert_eq!(out, Some(UploadOutcome::Accepted));
        assert_eq!(got.map(|g| g.len()), Some(4));
    }

    #[test]
    fn lost_messages_are_retried() {
        // Drop the MISSION_COUNT, the first request and an item: all recovered.
        let (out, got, req) = exchange(4, ReceiverFaults::default(), &[1, 3, 6]);
        assert_eq!(out, Some(UploadOutcome::Accepted));
        assert_eq!(got.map(|g| g.len()), Some(4));
        assert!(req > 4, "repeated requests expected, got {req}");
    }

    #[test]
    fn nack_is_rejected_and_the_vehicle_keeps_nothing() {
        let f = ReceiverFaults {
            nack_first: true,
            ..Default::default()
        };
        let (out, got, _) = exchange(3, f, &[]);
        assert!(
            matches!(out, Some(UploadOutcome::Rejected { .. })),
            "{out:?}"
        );
        assert!(got.is_none());
    }

    #[test]
    fn an_ignored_upload_times_out_after_the_retries() {
        let f = ReceiverFaults {
            ignore_first: true,
            ..Default::default()
        };
        let (out, got, _) = exchange(3, f, &[]);
        assert_eq!(
            out,
            Some(UploadOutcome::TimedOut {
                retries: 5,
                items_sent: 0
            })
        );
        assert!(got.is_none());
    }

    #[test]
    fn overall_timeout_strikes_even_while_requests_trickle() {
        let (mut up, _) = Upload::start((1, 1), items(100), UploadTimeouts::default(), 0);
        let mut done = None;
        for k in 0..100u16 {
            let now = 200 * (k as u64 + 1);
            let req = MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
                seq: k,
                target_system: 255,
                target_component: 190,
                mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
            });
            assert!(up.on_message(now, (1, 1), &req).done.is_none());
            if let Some(d) = up.on_tick(now).done {
                done = Some((now, d));
                break;
            }
        }
        let (now, d) = done.expect("timed out");
        assert_eq!(now, 1600, "first tick at or past 1500 ms");
        assert!(matches!(d, UploadOutcome::TimedOut { .. }));
    }

    #[test]
    fn other_systems_and_mission_types_are_ignored() {
        let (mut up, _) = Upload::start((1, 1), items(2), UploadTimeouts::default(), 0);
        let fence_req = MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
            seq: 0,
            mission_type: MavMissionType::MAV_MISSION_TYPE_FENCE,
            ..Default::default()
        });
        assert!(up.on_message(10, (1, 1), &fence_req).send.is_empty());
        let fence_ack = MavMessage::MISSION_ACK(MISSION_ACK_DATA {
            mission_type: MavMissionType::MAV_MISSION_TYPE_FENCE,
            ..Default::default()
        });
        assert!(up.on_message(10, (1, 1), &fence_ack).done.is_none());
        let ack = MavMessage::MISSION_ACK(MISSION_ACK_DATA::default());
        assert!(
            up.on_message(10, (2, 1), &ack).done.is_none(),
            "other system"
        );
        assert_eq!(
            up.on_message(10, (1, 1), &ack).done,
            Some(UploadOutcome::Accepted)
        );
    }

    #[test]
    fn mission_type_mismatch_on_the_vehicle_side_is_refused() {
        let mut rx = MissionReceiver::new((1, 1), ReceiverFaults::default());
        let count = MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
            count: 2,
            target_system: 1,
            target_component: 1,
            mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
            opaque_id: 0,
        });
        let r = rx.on_message(0, (255, 190), &count);
        assert_eq!(r.send.len(), 1);
        let mut it = items(1).remove(0);
        it.target_system = 1;
        it.mission_type = MavMissionType::MAV_MISSION_TYPE_RALLY;
        let r = rx.on_message(5, (255, 190), &MavMessage::MISSION_ITEM_INT(it));
        match &r.send[..] {
            [MavMessage::MISSION_ACK(a)] => {
                assert_eq!(a.mavtype, MavMissionResult::MAV_MISSION_INVALID_SEQUENCE)
            }
            other => panic!("expected a NACK, got {other:?}"),
        }
        assert!(r.mission.is_none());
    }
}
