//! `spillsense fly-sim`: the true process (1)–(5) and every UAV stepped together at the
//! observer step `observer.dt`, paced at `speed` times real time; per UAV a UDP link to
//! the address of its `[[live.vehicles]].connection` (the GCS end). Every UAV sends
//! `HEARTBEAT` at 1 Hz, `GLOBAL_POSITION_INT` and the sensor's `NAMED_VALUE_FLOAT` (the
//! point row of (9) applied to `c`, or a swath's readings `{sensor}0…`, plus the
//! scenario's noise and dropout) every step
//! (10 Hz at `dt = 0.1 s`) and `MISSION_CURRENT` at 1 Hz, all stamped with vehicle time
//! `time_boot_ms = round(1000 (t + b))`, where `b` is how long before scenario `t = 0`
//! the vehicle booted (`--boot-offset`, default 0). With `[geo].start_time` every
//! component also sends `SYSTEM_TIME` at 1 Hz (UTC against its boot clock), as
//! ArduPilot and PX4 do once they have GPS time.
//!
//! This file holds the fleet and its time step; what it sends is in [`telemetry`],
//! what it hears and answers in [`uplink`].
mod telemetry;
mod uplink;

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use mavlink::dialects::ardupilotmega::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::autopilot::{MissionReceiver, ReceiverFaults};
use super::vehicle::SimVehicle;
use crate::live::link::{Link, Signing};
use crate::live::spec::Endpoint;
use crate::live::transport::{self, Transport};
use crate::process::{spin_up, ProcessStepper};
use crate::report::write_atomic;
use crate::scenario::Scenario;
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
    /// What one sample reads ([`crate::live::live_footprint`] of `sensing.model`).
    sensor: crate::sensing::Footprint,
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
            sensor: crate::live::live_footprint(s.sensing.footprint()),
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

    /// Whether UAV `i` is still disarmed on deck at `t` (`arm_at`).
    fn disarmed(&self, i: usize, t: f64) -> bool {
        self.opts.arm_at.iter().any(|&(j, ta)| j == i && t < ta)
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
