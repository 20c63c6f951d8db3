//! The session's intake: a received datagram decoded and checked, its vehicle's
//! arming, mode and clock learned, and its positions and readings put at their mission
//! time, or held while their component's clock is unknown (the module docs of
//! [`super`]).
use mavlink::dialects::ardupilotmega::{MavAutopilot, MavMessage};
use serde_json::json;

use super::{Session, HELD_MAX};
use crate::live::clock::{ClockEvent, ClockSource};
use crate::live::link::{decode, name_of, Verdict};
use crate::live::log::from_hex;
use crate::live::modes;
use crate::live::registry::{FenceState, Fix, Sample};

impl Session {
    pub(super) fn packet(&mut self, link: usize, verdict: Verdict, hex: &str) {
        if link >= self.vehicles.len() {
            return self.reject(
                "unknown_link",
                link,
                format!("link {link} is not configured"),
            );
        }
        match verdict {
            Verdict::Malformed => {
                return self.reject(
                    "malformed",
                    link,
                    format!("no valid MAVLink frame in {} bytes", hex.len() / 2),
                )
            }
            Verdict::BadSignature => {
                return self.reject(
                    "bad_signature",
                    link,
                    "unsigned or wrongly signed frame".into(),
                )
            }
            Verdict::Ok => {}
        }
        let Some((sys, comp, msg)) = from_hex(hex).as_deref().and_then(decode) else {
            return self.reject("malformed", link, "frame does not decode".into());
        };
        let want = self.live.vehicles[link].system_id;
        if sys != want {
            return self.reject(
                "unknown_system",
                link,
                format!("system id {sys} on the link of system {want}"),
            );
        }
        let v = &mut self.vehicles[link];
        v.last_heard_ms = Some(self.now_ms);
        if v.lost {
            v.lost = false;
            self.counters.add("rejoined", 1);
            let (now, t) = (self.now_ms, self.clock_t);
            self.decision(json!({"rejoined": link, "wall_ms": now, "t": t}));
        }
        match &msg {
            // The autopilot's heartbeat; a camera's or a companion computer's (other
            // components of the same system) says nothing about flying.
            MavMessage::HEARTBEAT(h) if comp == self.live.vehicles[link].component_id => {
                self.vehicles[link].ardupilot =
                    Some(h.autopilot == MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA);
                self.heartbeat(link, h);
            }
            MavMessage::SYSTEM_TIME(st) => self.system_time(link, (sys, comp), st),
            MavMessage::GLOBAL_POSITION_INT(_) | MavMessage::NAMED_VALUE_FLOAT(_) => {
                self.timed(link, (sys, comp), msg.clone())
            }
            MavMessage::MISSION_CURRENT(c) => self.vehicles[link].mission_seq = Some(c.seq),
            // Each upload (the fence's, the plan's) takes what is of its mission type.
            MavMessage::MISSION_ACK(_)
            | MavMessage::MISSION_REQUEST_INT(_)
            | MavMessage::MISSION_REQUEST(_) => {
                let now = self.now_ms;
                if let FenceState::Uploading { up, .. } = &mut self.vehicles[link].fence {
                    let step = up.on_message(now, (sys, comp), &msg);
                    self.fence_step(link, step);
                }
                let step = match self.vehicles[link].upload.as_mut() {
                    Some((up, _, _)) => up.on_message(now, (sys, comp), &msg),
                    None => return,
                };
                self.upload_step(link, step);
            }
            _ => {}
        }
    }

    /// Arming and mode: log each change (and count those after the first).
    pub(super) fn heartbeat(
        &mut self,
        link: usize,
        h: &mavlink::dialects::ardupilotmega::HEARTBEAT_DATA,
    ) {
        let r = modes::readiness(h, self.live.vehicles[link].command);
        let old = self.vehicles[link].readiness.replace(r.clone());
        if old.as_ref() != Some(&r) {
            if old.is_some() {
                self.counters.add("mode_changes", 1);
            }
            let (now, t) = (self.now_ms, self.clock_t);
            self.decision(
                json!({"mode": {"uav": link, "armed": r.armed, "mode": r.mode,
                "follows": r.follows}, "wall_ms": now, "t": t}),
            );
        }
    }

    /// A `SYSTEM_TIME`: learn the component's clock; once it is known, take what was
    /// held for it.
    pub(super) fn system_time(
        &mut self,
        link: usize,
        id: (u8, u8),
        st: &mavlink::dialects::ardupilotmega::SYSTEM_TIME_DATA,
    ) {
        if self.clocks.source() == ClockSource::Boot {
            return;
        }
        match self.clocks.observe(id, st.time_unix_usec, st.time_boot_ms) {
            ClockEvent::Learning | ClockEvent::Tracking => {}
            ClockEvent::Known {
                boot_unix_s,
                samples,
            } => {
                let boot_t = self.clocks.boot_t(id);
                self.counters.add("clocks_known", 1);
                self.decision(
                    json!({"clock": {"link": link, "system": id.0, "component": id.1,
                    "boot_unix_s": boot_unix_s, "boot_t": boot_t, "samples": samples}}),
                );
                let (mine, rest): (Vec<_>, Vec<_>) = std::mem::take(&mut self.held)
                    .into_iter()
                    .partition(|h| h.1 == id);
                self.held = rest;
                self.held_since.remove(&id);
                for (l, id, m) in mine {
                    self.timed(l, id, m);
                }
            }
            ClockEvent::Jump { by_s } => self.reject(
                "clock_jump",
                link,
                format!(
                    "SYSTEM_TIME of ({}, {}) {by_s:+.3} s from its clock; not used",
                    id.0, id.1
                ),
            ),
            ClockEvent::Reset {
                from_unix_s,
                to_unix_s,
            } => {
                self.counters.add("clock_reset", 1);
                self.decision(json!({"clock_reset": {"link": link, "system": id.0,
                    "component": id.1, "from_unix_s": from_unix_s, "to_unix_s": to_unix_s}}));
            }
        }
    }

    /// A position or reading: at its mission time, or held until its clock is known.
    pub(super) fn timed(&mut self, link: usize, id: (u8, u8), msg: MavMessage) {
        let ms = match &msg {
            MavMessage::GLOBAL_POSITION_INT(p) => p.time_boot_ms,
            MavMessage::NAMED_VALUE_FLOAT(r) => r.time_boot_ms,
            _ => return,
        };
        let Some(t) = self.clocks.mission_t(id, ms) else {
            if self.held.iter().filter(|h| h.1 == id).count() < HELD_MAX {
                self.counters.add("held_for_clock", 1);
                self.held.push((link, id, msg));
                self.held_since.entry(id).or_insert(self.now_ms);
            } else {
                self.reject(
                    "clock_unknown",
                    link,
                    format!(
                        "({}, {}) has sent no usable SYSTEM_TIME; {HELD_MAX} messages held",
                        id.0, id.1
                    ),
                );
            }
            return;
        };
        match &msg {
            MavMessage::GLOBAL_POSITION_INT(p) => self.position(link, p, t),
            MavMessage::NAMED_VALUE_FLOAT(r) => self.reading(link, r, t),
            _ => {}
        }
    }

    pub(super) fn see_time(&mut self, t: f64) {
        if t > self.clock_t {
            self.clock_t = t;
        }
    }

    pub(super) fn position(
        &mut self,
        link: usize,
        p: &mavlink::dialects::ardupilotmega::GLOBAL_POSITION_INT_DATA,
        t: f64,
    ) {
        let (lat, lon) = (p.lat as f64 * 1e-7, p.lon as f64 * 1e-7);
        if !(-90.0..=90.0).contains(&lat) || !(-180.0..=180.0).contains(&lon) {
            return self.reject(
                "bad_position",
                link,
                format!("lat {lat}, lon {lon} at t = {t} s"),
            );
        }
        let q = self.frame.to_local(lat, lon);
        // GLOBAL_POSITION_INT: vx north, vy east, cm/s.
        let r = self
            .frame
            .velocity_to_local(lat, lon, [p.vy as f64 / 100.0, p.vx as f64 / 100.0]);
        if !self.grid.contains(q) {
            self.reject(
                "position_outside_domain",
                link,
                format!("({:.1}, {:.1}) m at t = {t} s", q[0], q[1]),
            );
        }
        if !self.vehicles[link].push_fix(Fix { t, q, r }) {
            return self.reject(
                "position_out_of_order",
                link,
                format!("t = {t} s after a later fix"),
            );
        }
        self.see_time(t);
    }

    pub(super) fn reading(
        &mut self,
        link: usize,
        r: &mavlink::dialects::ardupilotmega::NAMED_VALUE_FLOAT_DATA,
        t: f64,
    ) {
        let name = name_of(&r.name[..]);
        let Some(j) = self.live.vehicles[link].reading_index(self.sensor, &name) else {
            self.counters.add("other_named_value", 1);
            return;
        };
        let y = r.value as f64;
        self.counters.add("readings", 1);
        self.see_time(t);
        if !y.is_finite() {
            return self.reject("non_finite_reading", link, format!("{y} at t = {t} s"));
        }
        if y < self.live.min_reading {
            return self.reject("negative_reading", link, format!("{y} at t = {t} s"));
        }
        let node = (t / self.dt).round() as usize;
        let samples = self.sensor.rows_per_sensor();
        let v = &mut self.vehicles[link];
        let tj = v.last_reading_of[j];
        if t <= tj {
            return self.reject(
                "reading_out_of_order",
                link,
                format!("t = {t} s after t = {tj} s"),
            );
        }
        v.last_reading_of[j] = t;
        if let Some((tl, nl)) = v.last_reading.filter(|l| t > l.0) {
            if node > nl + 1 {
                let missing = (node - nl - 1) as u64;
                self.counters.add("missing_readings", missing);
                let wall = self.now_ms;
                self.decision(json!({"missing_readings": missing, "link": link, "from_t": tl, "to_t": t, "wall_ms": wall}));
            }
        }
        let v = &mut self.vehicles[link];
        if v.last_reading.is_none_or(|l| t > l.0) {
            v.last_reading = Some((t, node));
        }
        v.first_reading_node.get_or_insert(node);
        if node <= self.asm.k() && self.asm.k() > 0 {
            return self.reject(
                "late_reading",
                link,
                format!("t = {t} s, observer at {} s", self.asm.t()),
            );
        }
        let Some(q) = self.vehicles[link].position_at(t) else {
            return self.reject("no_position", link, format!("no fix near t = {t} s"));
        };
        if self.grid.cell(q).is_none() {
            return self.reject(
                "reading_outside_domain",
                link,
                format!("({:.1}, {:.1}) m at t = {t} s", q[0], q[1]),
            );
        }
        let v = &mut self.vehicles[link];
        let r = v.velocity_at(t).unwrap_or([0.0; 2]);
        let sample = v.readings.entry(node).or_insert_with(|| Sample {
            q,
            r,
            y: vec![None; samples],
        });
        // The latest reading's position, as for a point sensor one reading per node.
        sample.q = q;
        sample.r = r;
        sample.y[j] = Some(y);
    }
}
