//! The fleet's downlink: every UAV's telemetry at t (position, the sensor's reading
//! with the scenario's noise and dropout, and at 1 Hz `HEARTBEAT`, `MISSION_CURRENT`
//! and `SYSTEM_TIME`), each message sent or lost to the `drop` fault (the module docs
//! of [`super`]).
use mavlink::dialects::ardupilotmega::*;
use rand::Rng;
use rand_distr::StandardNormal;

use super::{is_silent, FlySim};
use crate::sensing::moving_rows;

impl FlySim {
    /// The truth row (every `record_dt`) and every UAV's telemetry at t: position,
    /// the sensor's reading (with the scenario's noise and dropout), and at 1 Hz the
    /// heartbeat and `MISSION_CURRENT`.
    pub fn telemetry(&mut self) {
        let (k, t) = (self.k, self.t());
        let boot_ms = |b: f64| ((t + b) * 1000.0).round() as u32;
        let sensor = self.opts.sensor_component;
        if k % self.record_every == 0 && t <= self.t_end + 1e-9 {
            self.truth.push_str(&format!("{t}"));
            for v in self.theta.iter().chain(&self.c) {
                self.truth.push_str(&format!(",{v:e}"));
            }
            self.truth.push('\n');
        }
        let grid = self.model.grid;
        for i in 0..self.uavs.len() {
            if is_silent(&self.opts, i, t) {
                continue;
            }
            let u = &self.uavs[i];
            let ms = boot_ms(self.boot[i]);
            let (lat, lon) = self.frame.to_geodetic(u.state.q);
            let en = self.frame.velocity_to_east_north(lat, lon, u.state.r);
            let out = vec![MavMessage::GLOBAL_POSITION_INT(GLOBAL_POSITION_INT_DATA {
                time_boot_ms: ms,
                lat: (lat * 1e7).round() as i32,
                lon: (lon * 1e7).round() as i32,
                alt: 50_000,
                relative_alt: 50_000,
                vx: (en[1] * 100.0).round() as i16,
                vy: (en[0] * 100.0).round() as i16,
                vz: 0,
                hdg: u16::MAX,
            })];
            let dropped = self.dropout > 0.0 && self.rng.random::<f64>() < self.dropout;
            // One sample: a point row, or a swath's rows across the UAV's track.
            let rows = moving_rows(&grid, self.sensor, Some(u.state.q), u.state.r);
            let mut ys = Vec::with_capacity(rows.len());
            for row in &rows {
                let mut y = row.dot(&self.c);
                if self.noise_std > 0.0 || self.noise_relative > 0.0 {
                    // y = C c (1 + ρ ε₂) + σ ε₁ (`sensing.noise_relative`).
                    let e: f64 = self.rng.sample(StandardNormal);
                    let mut noise = self.noise_std * e;
                    if self.noise_relative > 0.0 {
                        let e2: f64 = self.rng.sample(StandardNormal);
                        noise += self.noise_relative * y * e2;
                    }
                    y += noise;
                }
                ys.push(y);
            }
            let autopilot = self.live.vehicles[i].component_id;
            let mut out: Vec<(u8, MavMessage)> = out.into_iter().map(|m| (autopilot, m)).collect();
            let (comp, reading_ms) = match sensor {
                Some(c) => (c.component_id, boot_ms(c.boot_offset_s)),
                None => (autopilot, ms),
            };
            for (j, (row, y)) in rows.iter().zip(ys).enumerate() {
                if dropped || row.len == 0 {
                    continue;
                }
                let name = self.live.vehicles[i].reading_name(self.sensor, j);
                out.push((
                    comp,
                    MavMessage::NAMED_VALUE_FLOAT(NAMED_VALUE_FLOAT_DATA {
                        time_boot_ms: reading_ms,
                        value: y as f32,
                        name: name.as_str().into(),
                    }),
                ));
            }
            if let (true, Some(start)) = (k % self.hb_every == 0, self.start_unix_s) {
                // SYSTEM_TIME: UTC (µs) against the component's boot clock.
                let unix_us = ((start + t) * 1e6).round() as u64;
                let mut clocks = vec![(autopilot, ms)];
                if let Some(c) = sensor {
                    clocks.push((c.component_id, boot_ms(c.boot_offset_s)));
                }
                for (comp, ms) in clocks {
                    out.push((
                        comp,
                        MavMessage::SYSTEM_TIME(SYSTEM_TIME_DATA {
                            time_unix_usec: unix_us,
                            time_boot_ms: ms,
                        }),
                    ));
                }
            }
            if k % self.hb_every == 0 {
                let (mut base_mode, custom_mode) = crate::live::modes::mode_for(
                    self.autopilot,
                    MavType::MAV_TYPE_QUADROTOR,
                    self.live.vehicles[i].command,
                );
                if !self.disarmed(i, t) {
                    base_mode |= MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED;
                }
                out.push((
                    autopilot,
                    MavMessage::HEARTBEAT(HEARTBEAT_DATA {
                        custom_mode,
                        mavtype: MavType::MAV_TYPE_QUADROTOR,
                        autopilot: self.autopilot,
                        base_mode,
                        system_status: MavState::MAV_STATE_ACTIVE,
                        mavlink_version: 3,
                    }),
                ));
                out.push((
                    autopilot,
                    MavMessage::MISSION_CURRENT(MISSION_CURRENT_DATA {
                        seq: (u.current_seq(t) + usize::from(self.opts.ardupilot_home)) as u16,
                        ..Default::default()
                    }),
                ));
            }
            for (comp, m) in out {
                let reading = matches!(m, MavMessage::NAMED_VALUE_FLOAT(_));
                let (sent0, dropped0) = (self.report.packets_sent, self.report.packets_dropped);
                self.send_as(i, comp, &m);
                if reading {
                    self.report.readings_sent[i] += self.report.packets_sent - sent0;
                    self.report.readings_dropped[i] += self.report.packets_dropped - dropped0;
                }
            }
        }
    }

    /// Send one message from UAV `i`'s autopilot, or lose it to the `drop` fault.
    pub(super) fn send(&mut self, i: usize, m: &MavMessage) {
        self.send_as(i, self.live.vehicles[i].component_id, m)
    }

    /// Send one message from component `comp` of UAV `i`.
    pub(super) fn send_as(&mut self, i: usize, comp: u8, m: &MavMessage) {
        if self.opts.drop > 0.0 && self.drop_rng.random::<f64>() < self.opts.drop {
            self.report.packets_dropped += 1;
            return;
        }
        let v = &self.live.vehicles[i];
        if self.links[i].send(v.system_id, comp, m, self.signing[i].as_ref()) {
            self.report.packets_sent += 1;
        }
    }
}
