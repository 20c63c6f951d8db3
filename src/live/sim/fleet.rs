//! `spillsense fly-sim`: the true process (1)–(5) and every UAV stepped together at the
//! observer step `observer.dt`, paced at `speed` times real time; per UAV a UDP link to
//! the address of its `[[live.vehicles]].connection` (the GCS end). Every UAV sends
//! `HEARTBEAT` at 1 Hz, `GLOBAL_POSITION_INT` and the sensor's `NAMED_VALUE_FLOAT` (the
//! point row of (9) applied to `c`, plus the scenario's noise and dropout) every step
//! (10 Hz at `dt = 0.1 s`) and `MISSION_CURRENT` at 1 Hz, all stamped with vehicle time
//! `time_boot_ms = round(1000 t)` (boot at scenario `t = 0`).
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use mavlink::dialects::ardupilotmega::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

use super::autopilot::{MissionReceiver, ReceiverFaults};
use super::vehicle::SimVehicle;
use crate::live::link::{check, decode, Signing, UdpLink, Verdict};
use crate::live::spec::Endpoint;
use crate::process::{integrate, ProcessStepper};
use crate::report::write_atomic;
use crate::scenario::Scenario;
use crate::sensing::{sensor_rows, SensorModel};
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
    pub t_end: f64,
}

/// Run the simulated fleet until `t_stop` or until `stop` is set.
pub fn fly_sim(
    s: &Scenario,
    opts: &FlySimOptions,
    stop: &AtomicBool,
) -> Result<FlySimReport, String> {
    let live = s
        .live
        .as_ref()
        .ok_or("fly-sim needs a [live] section naming the vehicles")?;
    let frame = s
        .geo
        .as_ref()
        .ok_or("fly-sim needs a [geo] section (the vehicles report latitude/longitude)")?
        .frame();
    let speed = if opts.speed > 0.0 { opts.speed } else { 1.0 };
    let model = s.process_model();
    let grid = model.grid;
    let theta = s.theta();
    let n = model.n_states();
    let dt = s.observer.dt;
    let t_stop = opts.t_stop.unwrap_or(s.process.t_end + 3.0);
    let mut c = vec![0.0; n];
    integrate(
        &model,
        &mut c,
        &theta,
        s.process.t_start,
        0.0,
        s.process.dt,
        |_, _| {},
    );

    let mut links = Vec::new();
    for v in &live.vehicles {
        let ep = Endpoint::parse(&v.connection)?;
        // The GCS's address; we send to it from an ephemeral port of our own.
        links.push(UdpLink::open(Endpoint::Out(ep.addr())).map_err(|e| e.to_string())?);
    }
    let sign = |link_id: u8| opts.signing_key.map(|k| Signing::new(k, link_id));
    let signing: Vec<Option<Signing>> = (0..links.len()).map(|i| sign(i as u8)).collect();
    let mut uavs: Vec<SimVehicle> = s
        .uavs
        .iter()
        .map(|u| {
            SimVehicle::new(
                u.params.clone().unwrap_or_else(|| s.vehicle.clone()),
                UavState { q: u.q0, r: u.r0 },
            )
        })
        .collect();
    let mut rx: Vec<MissionReceiver> = live
        .vehicles
        .iter()
        .map(|v| MissionReceiver::new((v.system_id, v.component_id), opts.faults))
        .collect();

    let mut rng = ChaCha8Rng::seed_from_u64(s.sensing.seed);
    let mut drop_rng = ChaCha8Rng::seed_from_u64(opts.seed ^ 0x5eed);
    let mut report = FlySimReport {
        missions_accepted: vec![0; uavs.len()],
        readings_sent: vec![0; uavs.len()],
        readings_dropped: vec![0; uavs.len()],
        ..Default::default()
    };
    let mut truth = String::from("t");
    for i in 0..theta.len() {
        truth.push_str(&format!(",theta_{}", i + 1));
    }
    for i in 0..n {
        truth.push_str(&format!(",c_{i}"));
    }
    truth.push('\n');
    let record_every = ((s.strategies.record_dt / dt).round() as usize).max(1);
    let hb_every = ((1.0 / dt).round() as usize).max(1);

    let mut o0 = model.operators(0.0);
    let mut om = o0.clone();
    let mut o1 = o0.clone();
    // The scenario's scheme (RK4 for `central`, SSP-RK3 for `upwind`/`tvd`), as the
    // closed loop's truth steps.
    let mut rk = ProcessStepper::new(&model);
    let wall0 = Instant::now();
    let mut buf = vec![0u8; 2048];
    let steps = (t_stop / dt).round() as usize;
    let autopilot = if opts.ardupilot_home {
        MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA
    } else {
        MavAutopilot::MAV_AUTOPILOT_PX4
    };
    for k in 0..=steps {
        if stop.load(Ordering::Relaxed) {
            break;
        }
        let t = k as f64 * dt;
        let ms = (t * 1000.0).round() as u32;
        if k % record_every == 0 && t <= s.process.t_end + 1e-9 {
            truth.push_str(&format!("{t}"));
            for v in theta.iter().chain(&c) {
                truth.push_str(&format!(",{v:e}"));
            }
            truth.push('\n');
        }
        // Telemetry at t.
        for (i, u) in uavs.iter().enumerate() {
            if is_silent(opts, i, t) {
                continue;
            }
            let vcfg = &live.vehicles[i];
            let (lat, lon) = frame.to_geodetic(u.state.q);
            let en = frame.velocity_to_east_north(lat, lon, u.state.r);
            let mut out = vec![MavMessage::GLOBAL_POSITION_INT(GLOBAL_POSITION_INT_DATA {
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
            let dropped = s.sensing.dropout > 0.0 && rng.random::<f64>() < s.sensing.dropout;
            let row = sensor_rows(&grid, SensorModel::Point, Some(u.state.q))[0];
            let mut y = row.dot(&c);
            if s.sensing.noise_std > 0.0 || s.sensing.noise_relative > 0.0 {
                // y = C c (1 + ρ ε₂) + σ ε₁ (`sensing.noise_relative`).
                let e: f64 = rng.sample(StandardNormal);
                let mut noise = s.sensing.noise_std * e;
                if s.sensing.noise_relative > 0.0 {
                    let e2: f64 = rng.sample(StandardNormal);
                    noise += s.sensing.noise_relative * y * e2;
                }
                y += noise;
            }
            if !dropped && row.len > 0 {
                out.push(MavMessage::NAMED_VALUE_FLOAT(NAMED_VALUE_FLOAT_DATA {
                    time_boot_ms: ms,
                    value: y as f32,
                    name: vcfg.sensor.as_str().into(),
                }));
            }
            if k % hb_every == 0 {
                out.push(MavMessage::HEARTBEAT(HEARTBEAT_DATA {
                    custom_mode: 0,
                    mavtype: MavType::MAV_TYPE_QUADROTOR,
                    autopilot,
                    base_mode: MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED
                        | MavModeFlag::MAV_MODE_FLAG_AUTO_ENABLED,
                    system_status: MavState::MAV_STATE_ACTIVE,
                    mavlink_version: 3,
                }));
                out.push(MavMessage::MISSION_CURRENT(MISSION_CURRENT_DATA {
                    seq: (u.current_seq(t) + usize::from(opts.ardupilot_home)) as u16,
                    ..Default::default()
                }));
            }
            for m in out {
                let reading = matches!(m, MavMessage::NAMED_VALUE_FLOAT(_));
                let (sent0, dropped0) = (report.packets_sent, report.packets_dropped);
                send(
                    &mut links[i],
                    vcfg.system_id,
                    vcfg.component_id,
                    &m,
                    signing[i].as_ref(),
                    opts.drop,
                    &mut drop_rng,
                    &mut report,
                );
                if reading {
                    report.readings_sent[i] += report.packets_sent - sent0;
                    report.readings_dropped[i] += report.packets_dropped - dropped0;
                }
            }
        }
        if t >= t_stop {
            break;
        }
        // Listen until the wall clock reaches t + dt.
        let deadline = wall0 + Duration::from_secs_f64((t + dt) / speed);
        loop {
            let now_ms = wall0.elapsed().as_millis() as u64;
            for i in 0..links.len() {
                while let Some(len) = links[i].recv(&mut buf) {
                    if is_silent(opts, i, t)
                        || (opts.drop > 0.0 && drop_rng.random::<f64>() < opts.drop)
                    {
                        report.packets_dropped += 1;
                        continue;
                    }
                    let bytes = &buf[..len];
                    if check(bytes, signing[i].as_ref()).0 != Verdict::Ok {
                        continue;
                    }
                    let Some((sys, comp, msg)) = decode(bytes) else {
                        continue;
                    };
                    let vcfg = &live.vehicles[i];
                    let r = rx[i].on_message(now_ms, (sys, comp), &msg);
                    if let Some(items) = r.mission {
                        if uavs[i]
                            .start_mission(t, &items, opts.ardupilot_home, &frame)
                            .is_ok()
                        {
                            report.missions_accepted[i] += 1;
                        }
                    }
                    for m in r.send {
                        send(
                            &mut links[i],
                            vcfg.system_id,
                            vcfg.component_id,
                            &m,
                            signing[i].as_ref(),
                            opts.drop,
                            &mut drop_rng,
                            &mut report,
                        );
                    }
                    if let Some((p, v)) = guided_target(&msg, vcfg.system_id, &frame) {
                        let _ = uavs[i].go_to(t, p, v);
                    }
                }
                let vcfg = &live.vehicles[i];
                for m in rx[i].on_tick(now_ms).send {
                    send(
                        &mut links[i],
                        vcfg.system_id,
                        vcfg.component_id,
                        &m,
                        signing[i].as_ref(),
                        opts.drop,
                        &mut drop_rng,
                        &mut report,
                    );
                }
            }
            let now = Instant::now();
            if now >= deadline {
                break;
            }
            std::thread::sleep((deadline - now).min(Duration::from_millis(1)));
        }
        // Advance the truth and the UAVs over [t, t + dt].
        model.update(t + 0.5 * dt, &mut om);
        model.update(t + dt, &mut o1);
        rk.step(&model, [&mut o0, &mut om, &mut o1], &mut c, &theta, dt);
        std::mem::swap(&mut o0, &mut o1);
        for u in uavs.iter_mut() {
            u.step(t, dt);
        }
        report.t_end = t + dt;
    }
    if let Some(p) = &opts.truth {
        write_atomic(p, truth.as_bytes()).map_err(|e| format!("{}: {e}", p.display()))?;
    }
    Ok(report)
}

fn is_silent(opts: &FlySimOptions, i: usize, t: f64) -> bool {
    opts.silent
        .iter()
        .any(|&(j, t1, t2)| j == i && t >= t1 && t < t2)
}

#[allow(clippy::too_many_arguments)]
fn send(
    link: &mut UdpLink,
    sys: u8,
    comp: u8,
    m: &MavMessage,
    signing: Option<&Signing>,
    drop: f64,
    rng: &mut ChaCha8Rng,
    report: &mut FlySimReport,
) {
    if drop > 0.0 && rng.random::<f64>() < drop {
        report.packets_dropped += 1;
        return;
    }
    if link.send(sys, comp, m, signing) {
        report.packets_sent += 1;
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
