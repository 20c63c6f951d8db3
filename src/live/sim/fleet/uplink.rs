//! The fleet's uplink: the ground station's datagrams answered (missions, fences,
//! guided targets) through each UAV's mission receiver (the module docs of
//! [`super`]).
use mavlink::dialects::ardupilotmega::*;
use rand::Rng;

use super::{is_silent, FlySim};
use crate::live::link::{check, decode, Verdict};
use crate::live::sim::vehicle::DEFAULT_SPEED_M_S;

impl FlySim {
    /// Take every waiting datagram (at wall time `now_ms`, for the mission protocol's
    /// timeouts) and answer it; then the receivers' timed resends. Returns whether
    /// anything arrived.
    pub fn listen(&mut self, now_ms: u64) -> bool {
        let t = self.t();
        let mut any = false;
        for i in 0..self.links.len() {
            while let Some(len) = self.links[i].recv(&mut self.buf) {
                any = true;
                if is_silent(&self.opts, i, t)
                    || (self.opts.drop > 0.0 && self.drop_rng.random::<f64>() < self.opts.drop)
                {
                    self.report.packets_dropped += 1;
                    continue;
                }
                let bytes = &self.buf[..len];
                if check(bytes, self.signing[i].as_ref()).0 != Verdict::Ok {
                    continue;
                }
                let Some((sys, comp, msg)) = decode(bytes) else {
                    continue;
                };
                let me = self.live.vehicles[i].system_id;
                let r = self.rx[i].on_message(now_ms, (sys, comp), &msg);
                let on_deck = self.disarmed(i, t);
                if let Some(items) = r.mission.filter(|_| !on_deck) {
                    if self.uavs[i]
                        .start_mission(t, &items, self.opts.ardupilot_home, &self.frame)
                        .is_ok()
                    {
                        self.report.missions_accepted[i] += 1;
                    }
                }
                if let Some(items) = r.fence {
                    if let Some(poly) = crate::live::fence::polygon_of(&items, &self.frame) {
                        self.uavs[i].fence = Some(poly);
                        self.report.fences_accepted[i] += 1;
                    }
                }
                for m in r.send {
                    self.send(i, &m);
                }
                if let Some((p, v)) = guided_target(&msg, me, &self.frame).filter(|_| !on_deck) {
                    let _ = self.uavs[i].go_to(t, p, v);
                }
            }
            for m in self.rx[i].on_tick(now_ms).send {
                self.send(i, &m);
            }
        }
        any
    }
}

/// A guided target for system `me`: ArduPilot's `SET_POSITION_TARGET_GLOBAL_INT`
/// (speed from `vx, vy` when given), PX4's `MAV_CMD_DO_REPOSITION` (speed in param1)
/// or a `MISSION_ITEM_INT` with `current = 2`.
fn guided_target(
    msg: &MavMessage,
    me: u8,
    frame: &crate::geo::LocalFrame,
) -> Option<([f64; 2], f64)> {
    match msg {
        MavMessage::SET_POSITION_TARGET_GLOBAL_INT(p) if p.target_system == me => {
            let v = (p.vx as f64).hypot(p.vy as f64);
            let v = if v > 0.0 { v } else { DEFAULT_SPEED_M_S };
            Some((
                frame.to_local(p.lat_int as f64 * 1e-7, p.lon_int as f64 * 1e-7),
                v,
            ))
        }
        MavMessage::COMMAND_INT(c)
            if c.target_system == me && c.command == MavCmd::MAV_CMD_DO_REPOSITION =>
        {
            let v = c.param1 as f64;
            let v = if v > 0.0 { v } else { DEFAULT_SPEED_M_S };
            Some((frame.to_local(c.x as f64 * 1e-7, c.y as f64 * 1e-7), v))
        }
        MavMessage::MISSION_ITEM_INT(it) if it.target_system == me && it.current == 2 => Some((
            frame.to_local(it.x as f64 * 1e-7, it.y as f64 * 1e-7),
            DEFAULT_SPEED_M_S,
        )),
        _ => None,
    }
}
