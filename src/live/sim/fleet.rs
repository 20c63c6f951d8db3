//! `spillsense fly-sim`: the true process (1)–(5) and every UAV stepped together at the
//! observer step `observer.dt`, paced at `speed` times real time; per UAV a UDP link to
//! the address of its `[[live.vehicles]].connection` (the GCS end). Every UAV sends
//! `HEARTBEAT` at 1 Hz, `GLOBAL_POSITION_INT` and the sensor's `NAMED_VALUE_FLOAT` (the
//! point row of (9) applied to `c`, plus the scenario's noise and dropout) every step
//! (10 Hz at `dt = 0.1 s`) and `MISSION_CURRENT` at 1 Hz, all stamped with vehicle time
//! `time_boot_ms = round(1000 (t + b))`, where `b` is how long before scenario `t = 0`
//! the vehicle booted (`--boot-offset`, default 0). With `[geo].start_time` every
//! component also sends `SYSTEM_TIME` at 1 Hz (UTC against its boot clock), as
//! ArduPilot and PX4 do once they have GPS time.
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use mavlink::dialects::ardupilotmega::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

use super::autopilot::{MissionReceiver, ReceiverFaults};
use super::vehicle::SimVehicle;
use crate::live::link::{check, decode, Link, Signing, Verdict};
use crate::live::spec::Endpoint;
use crate::live::transport::{self, Transport};
use crate::process::{spin_up, ProcessStepper};
use crate::report::write_atomic;
use crate::scenario::Scenario;
use crate::sensing::{sensor_rows, Footprint};
use crate::vehicle::UavState;

/// Command-line switches of `fly-sim`.
#[derive(Clone, Debug, Default)]
pub struct FlySimOptions {
    /// Vehicle seconds per wall second (default 1).
    pub speed: f64,
    /// Fraction of packets dropped, each direction, in [0, 1).
    pub drop: f64,
    pub faults: ReceiverFaults,
    /// ArduPilot conventions: home item at seq 0, `MAV_AUTOPILOT_ARDUPILOTMEGA`.
    pub ardupilot_home: bool,
    /// `(uav index from 0, t₁, t₂)`: that UAV says and hears nothing for t ∈ [t₁, t₂) s.
    pub silent: Vec<(usize, f64, f64)>,
    pub seed: u64,
    /// Write the truth (θ and c every `strategies.record_dt`) here as CSV.
    pub truth: Option<PathBuf>,
    /// Stop at this vehicle time (default `process.t_end + 3 s`).
    pub t_stop: Option<f64>,
    /// Sign outgoing packets with this key (and refuse unsigned ones).
    pub signing_key: Option<[u8; 32]>,
    /// How long before mission t = 0 each UAV's autopilot booted, s: empty for all at
    /// t = 0, one value for all, or one per UAV. Its `time_boot_ms` is
    /// `1000 (t + offset)`.
    pub boot_offset_s: Vec<f64>,
    /// Readings from a second component (a companion computer) with a boot clock of
    /// its own.
    pub sensor_component: Option<SensorComponent>,
    /// `(uav index from 0, t)`: that UAV sits disarmed on deck until t s, then arms in
    /// the mode its `command` needs (`modes.rs`) and holds until a plan arrives.
    pub arm_at: Vec<(usize, f64)>,
}

/// A sensor on its own MAVLink component (`fly-sim --sensor-component ID:S`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SensorComponent {
    /// Its component id (191 is MAV_COMP_ID_ONBOARD_COMPUTER).
    pub component_id: u8,
    /// How long before mission t = 0 it booted, s.
    pub boot_offset_s: f64,
}

/// What a fly-sim run did.
#[derive(Clone, Debug, Default)]
pub struct FlySimReport {
    pub packets_sent: usize,
    pub packets_dropped: usize,
    pub missions_accepted: Vec<usize>,
    /// Per UAV: readings handed to the socket, and readings lost to the drop fault.
    pub readings_sent: Vec<usize>,
    pub readings_dropped: Vec<usize>,
    /// Per UAV: geofences accepted, and steps it held at its fence.
    pub fences_accepted: Vec<usize>,
    pub fence_holds: Vec<usize>,
    pub t_end: f64,
}

/// The simulated fleet, stepped by its driver: [`telemetry`](Self::telemetry) at t,
/// [`listen`](Self::listen) to the ground station (as often as the driver likes),
/// [`advance`](Self::advance) to t + dt. [`fly_sim`] paces it on the wall clock over
/// UDP; `lockstep` runs it against `live` on a virtual clock.
pub struct FlySim {
    opts: FlySimOptions,
    live: crate::live::LiveSpec,
    frame: crate::geo::LocalFrame,
    model: crate::process::ProcessModel,
    theta: Vec<f64>,
    c: Vec<f64>,
    dt: f64,
    t_stop: f64,
    t_end: f64,
    steps: usize,
    k: usize,
    links: Vec<Link>,
    signing: Vec<Option<Signing>>,
    uavs: Vec<SimVehicle>,
    rx: Vec<MissionReceiver>,
    rng: ChaCha8Rng,
    drop_rng: ChaCha8Rng,
    report: FlySimReport,
    truth: String,
    record_every: usize,
    hb_every: usize,
    noise_std: f64,
    noise_relative: f64,
    dropout: f64,
    ops: [crate::process::Operators; 3],
    rk: ProcessStepper,
    buf: Vec<u8>,
    autopilot: MavAutopilot,
    /// Per UAV, s before t = 0 that its autopilot booted.
    boot: Vec<f64>,
    /// `[geo].start_time`, Unix s: `SYSTEM_TIME` is sent when it is known.
    start_unix_s: Option<f64>,
}

/// Per-UAV boot offsets from `opts.boot_offset_s`, checked: finite, ≥ 0, and small
/// enough that `time_boot_ms` fits its u32 until `t_stop`.
fn boot_offsets(opts: &FlySimOptions, n: usize, t_stop: f64) -> Result<Vec<f64>, String> {
    let v = match opts.boot_offset_s.len() {
        0 => vec![0.0; n],
        1 => vec![opts.boot_offset_s[0]; n],
        m if m == n => opts.boot_offset_s.clone(),
        m => {
            return Err(format!(
                "--boot-offset: {m} values for {n} UAVs (give one, or one per UAV)"
            ))
        }
    };
    let sensor = opts.sensor_component.map(|c| c.boot_offset_s);
    let max_s = u32::MAX as f64 / 1000.0 - t_stop;
    for b in v.iter().chain(sensor.iter()) {
        if !(b.is_finite() && *b >= 0.0 && *b <= max_s) {
            return Err(format!(
                "--boot-offset {b}: must be in [0, {max_s:.0}] s (time_boot_ms is a u32 of ms)"
            ));
        }
    }
    Ok(v)
}

/// One transport per `[[live.vehicles]]`, the other end of its `connection`: UDP from
/// an ephemeral port of ours to the ground station's address (also when several
/// vehicles name one connection: each is a radio of its own behind one router), a TCP
/// client of a `tcpin`, a TCP server for a `tcpout` (one vehicle per port).
pub fn open_links(s: &Scenario) -> Result<Vec<Box<dyn Transport>>, String> {
    let live = s
        .live
        .as_ref()
        .ok_or("fly-sim needs a [live] section naming the vehicles")?;
    live.vehicles
        .iter()
        .enumerate()
        .map(|(i, v)| {
            let ep = Endpoint::parse(&v.connection)?;
            let shared = live.vehicles.iter().filter(|o| o.connection == v.connection).count() > 1;
            if shared && matches!(ep, Endpoint::TcpOut(_)) {
                return Err(format!(
                    "live.vehicles[{i}]: {}: fly-sim serves one vehicle per TCP port; give each its own",
                    v.connection
                ));
            }
            transport::open(ep.mirror())
                .map_err(|e| format!("live.vehicles[{i}]: {}: {e}", v.connection))
        })
        .collect()
}

impl FlySim {
    /// The fleet at t = 0 (the truth spun up from `process.t_start`), one link per
    /// `[[live.vehicles]]` in order.
    pub fn new(
        s: &Scenario,
        opts: &FlySimOptions,
        links: Vec<Box<dyn Transport>>,
    ) -> Result<Self, String> {
        let live = s
            .live
            .clone()
            .ok_or("fly-sim needs a [live] section naming the vehicles")?;
        let frame = s
            .geo
            .as_ref()
            .ok_or("fly-sim needs a [geo] section (the vehicles report latitude/longitude)")?
            .frame();
        if links.len() != live.vehicles.len() {
            return Err(format!(
                "{} links for {} [[live.vehicles]]",
                links.len(),
                live.vehicles.len()
            ));
        }
        let model = s.process_model();
        let theta = s.theta();
        let n = model.n_states();
        let dt = s.observer.dt;
        let t_stop = opts.t_stop.unwrap_or(s.process.t_end + 3.0);
        let c = spin_up(&model, &theta, s.process.t_start, s.process.dt);
        let sign = |link_id: u8| opts.signing_key.map(|k| Signing::new(k, link_id));
        let signing: Vec<Option<Signing>> = (0..links.len()).map(|i| sign(i as u8)).collect();
        let uavs: Vec<SimVehicle> = s
            .uavs
            .iter()
            .map(|u| {
                SimVehicle::new(
                    u.params.clone().unwrap_or_else(|| s.vehicle.clone()),
                    UavState { q: u.q0, r: u.r0 },
                )
            })
            .collect();
        let rx: Vec<MissionReceiver> = live
            .vehicles
            .iter()
            .map(|v| MissionReceiver::new((v.system_id, v.component_id), opts.faults))
            .collect();
        let mut truth = String::from("t");
        for i in 0..theta.len() {
            truth.push_str(&format!(",theta_{}", i + 1));
        }
        for i in 0..n {
            truth.push_str(&format!(",c_{i}"));
        }
        truth.push('\n');
        let o0 = model.operators(0.0);
        // The scenario's scheme (RK4 for `central`, SSP-RK3 for `upwind`/`tvd`), as
        // the closed loop's truth steps.
        let rk = ProcessStepper::new(&model);
        let n_uavs = uavs.len();
        let boot = boot_offsets(opts, n_uavs, t_stop)?;
        let start_unix_s = match s.geo.as_ref().and_then(|g| g.epoch()) {
            Some(Ok(e)) => Some(e.unix_seconds),
            Some(Err(e)) => return Err(e.to_string()),
            None => None,
        };
        Ok(Self {
            boot,
            start_unix_s,
            opts: opts.clone(),
            frame,
            theta,
            c,
            dt,
            t_stop,
            t_end: s.process.t_end,
            steps: (t_stop / dt).round() as usize,
            k: 0,
            links: links.into_iter().map(Link::new).collect(),
            signing,
            uavs,
            rx,
            rng: ChaCha8Rng::seed_from_u64(s.sensing.seed),
            drop_rng: ChaCha8Rng::seed_from_u64(opts.seed ^ 0x5eed),
            report: FlySimReport {
                missions_accepted: vec![0; n_uavs],
                readings_sent: vec![0; n_uavs],
                readings_dropped: vec![0; n_uavs],
                fences_accepted: vec![0; n_uavs],
                fence_holds: vec![0; n_uavs],
                ..Default::default()
            },
            truth,
            record_every: ((s.strategies.record_dt / dt).round() as usize).max(1),
            hb_every: ((1.0 / dt).round() as usize).max(1),
            noise_std: s.sensing.noise_std,
            noise_relative: s.sensing.noise_relative,
            dropout: s.sensing.dropout,
            ops: [o0.clone(), o0.clone(), o0],
            rk,
            buf: vec![0u8; 2048],
            autopilot: if opts.ardupilot_home {
                MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA
            } else {
                MavAutopilot::MAV_AUTOPILOT_PX4
            },
            live,
            model,
        })
    }

    /// Vehicle time, s.
    pub fn t(&self) -> f64 {
        self.k as f64 * self.dt
    }

    /// Whether the fleet has reached `t_stop` (its telemetry at `t_stop` is the last).
    pub fn done(&self) -> bool {
        self.k >= self.steps || self.t() >= self.t_stop
    }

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
            let row = sensor_rows(&grid, Footprint::Point, Some(u.state.q))[0];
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
            let autopilot = self.live.vehicles[i].component_id;
            let mut out: Vec<(u8, MavMessage)> = out.into_iter().map(|m| (autopilot, m)).collect();
            if !dropped && row.len > 0 {
                let (comp, ms) = match sensor {
                    Some(c) => (c.component_id, boot_ms(c.boot_offset_s)),
                    None => (autopilot, ms),
                };
                out.push((
                    comp,
                    MavMessage::NAMED_VALUE_FLOAT(NAMED_VALUE_FLOAT_DATA {
                        time_boot_ms: ms,
                        value: y as f32,
                        name: self.live.vehicles[i].sensor.as_str().into(),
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

    /// Whether UAV `i` is still disarmed on deck at `t` (`arm_at`).
    fn disarmed(&self, i: usize, t: f64) -> bool {
        self.opts.arm_at.iter().any(|&(j, ta)| j == i && t < ta)
    }

    /// Send one message from UAV `i`'s autopilot, or lose it to the `drop` fault.
    fn send(&mut self, i: usize, m: &MavMessage) {
        self.send_as(i, self.live.vehicles[i].component_id, m)
    }

    /// Send one message from component `comp` of UAV `i`.
    fn send_as(&mut self, i: usize, comp: u8, m: &MavMessage) {
        if self.opts.drop > 0.0 && self.drop_rng.random::<f64>() < self.opts.drop {
            self.report.packets_dropped += 1;
            return;
        }
        let v = &self.live.vehicles[i];
        if self.links[i].send(v.system_id, comp, m, self.signing[i].as_ref()) {
            self.report.packets_sent += 1;
        }
    }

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

    /// Step the truth and the UAVs over [t, t + dt].
    pub fn advance(&mut self) {
        let (t, dt) = (self.t(), self.dt);
        let [o0, om, o1] = &mut self.ops;
        self.model.update(t + 0.5 * dt, om);
        self.model.update(t + dt, o1);
        self.rk
            .step(&self.model, [o0, om, o1], &mut self.c, &self.theta, dt);
        std::mem::swap(o0, o1);
        for i in 0..self.uavs.len() {
            if self.disarmed(i, t) {
                self.uavs[i].hold(t + dt);
            } else {
                self.uavs[i].step(t, dt);
            }
        }
        self.k += 1;
        self.report.t_end = self.t();
        for (h, u) in self.report.fence_holds.iter_mut().zip(&self.uavs) {
            *h = u.fence_holds;
        }
    }

    /// Write the truth file (when asked for) and hand back the report.
    pub fn finish(self) -> Result<FlySimReport, String> {
        if let Some(p) = &self.opts.truth {
            write_atomic(p, self.truth.as_bytes()).map_err(|e| format!("{}: {e}", p.display()))?;
        }
        Ok(self.report)
    }

    /// Fly on the wall clock at `opts.speed` until `t_stop` or until `stop` is set.
    pub fn run(mut self, stop: &AtomicBool) -> Result<FlySimReport, String> {
        let speed = if self.opts.speed > 0.0 {
            self.opts.speed
        } else {
            1.0
        };
        let wall0 = Instant::now();
        while !stop.load(Ordering::Relaxed) {
            self.telemetry();
            if self.done() {
                break;
            }
            // Listen until the wall clock reaches t + dt.
            let deadline = wall0 + Duration::from_secs_f64((self.t() + self.dt) / speed);
            loop {
                self.listen(wall0.elapsed().as_millis() as u64);
                let now = Instant::now();
                if now >= deadline {
                    break;
                }
                std::thread::sleep((deadline - now).min(Duration::from_millis(1)));
            }
            self.advance();
        }
        self.finish()
    }
}

/// Run the simulated fleet over the scenario's connections until `t_stop` or until `stop` is set.
pub fn fly_sim(
    s: &Scenario,
    opts: &FlySimOptions,
    stop: &AtomicBool,
) -> Result<FlySimReport, String> {
    FlySim::new(s, opts, open_links(s)?)?.run(stop)
}

fn is_silent(opts: &FlySimOptions, i: usize, t: f64) -> bool {
    opts.silent
        .iter()
        .any(|&(j, t1, t2)| j == i && t >= t1 && t < t2)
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
            let v = if v > 0.0 {
                v
            } else {
                super::vehicle::DEFAULT_SPEED_M_S
            };
            Some((
                frame.to_local(p.lat_int as f64 * 1e-7, p.lon_int as f64 * 1e-7),
                v,
            ))
        }
        MavMessage::COMMAND_INT(c)
            if c.target_system == me && c.command == MavCmd::MAV_CMD_DO_REPOSITION =>
        {
            let v = c.param1 as f64;
            let v = if v > 0.0 {
                v
            } else {
                super::vehicle::DEFAULT_SPEED_M_S
            };
            Some((frame.to_local(c.x as f64 * 1e-7, c.y as f64 * 1e-7), v))
        }
        MavMessage::MISSION_ITEM_INT(it) if it.target_system == me && it.current == 2 => Some((
            frame.to_local(it.x as f64 * 1e-7, it.y as f64 * 1e-7),
            super::vehicle::DEFAULT_SPEED_M_S,
        )),
        _ => None,
    }
}
