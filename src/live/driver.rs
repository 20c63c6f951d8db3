//! The I/O around a [`Session`]: one UDP link per vehicle, the wall clock, the log and
//! the run directory. Each datagram becomes an [`Event::Packet`] (with the link's
//! signing verdict), every `TICK_MS` an [`Event::Tick`]; each event is logged, then
//! handed to the session, whose messages are sent and whose decisions are logged.
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use mavlink::dialects::ardupilotmega::*;

use super::link::{check, Signing, UdpLink};
use super::log::{to_hex, Event, Header, Line, LogWriter};
use super::session::Session;
use super::spec::{read_signing_key, Endpoint};
use crate::scenario::Scenario;

/// Wall ms between ticks.
pub const TICK_MS: u64 = 20;
/// MAV_COMP_ID_MISSIONPLANNER.
pub const GCS_COMPONENT: u8 = 190;

/// Options of a live run besides the scenario.
#[derive(Clone, Debug)]
pub struct LiveOptions {
    /// Stop when no vehicle has been heard for this long, wall s.
    pub idle_stop_s: f64,
    /// Write the run directory at most this often, wall s (and at the end).
    pub write_every_s: f64,
}

impl Default for LiveOptions {
    fn default() -> Self {
        Self {
            idle_stop_s: 30.0,
            // Twice a second: `live --serve` and `serve` poll every 0.25 s, so the
            // page updates at least once per second of wall time.
            write_every_s: 0.5,
        }
    }
}

/// Run a live session until the observer reaches `process.t_end`, `stop` is set or the
/// fleet has been silent for `idle_stop_s`. Returns the session (for its figures).
pub fn run_live(
    s: &Scenario,
    out: &Path,
    opts: &LiveOptions,
    stop: &AtomicBool,
) -> Result<Session, String> {
    let live = s.live.clone().ok_or("the scenario has no [live] section")?;
    let started_unix_s = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs())
        .unwrap_or(0);
    let mut session = Session::new(s, None, started_unix_s)?;
    std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    let mut links = Vec::new();
    let mut signing: Vec<Option<Signing>> = Vec::new();
    for (i, v) in live.vehicles.iter().enumerate() {
        let ep = Endpoint::parse(&v.connection)?;
        links.push(
            UdpLink::open(ep).map_err(|e| format!("live.vehicles[{i}]: {}: {e}", v.connection))?,
        );
        signing.push(match &v.signing_key_file {
            Some(f) => {
                let p = if f.is_absolute() {
                    f.clone()
                } else {
                    s.base_dir.join(f)
                };
                Some(Signing::new(read_signing_key(&p)?, i as u8))
            }
            None => None,
        });
    }
    let log_path = out.join("log.jsonl");
    let mut log =
        LogWriter::create(&log_path).map_err(|e| format!("{}: {e}", log_path.display()))?;
    let lw = |log: &mut LogWriter, l: &Line| {
        log.write(l)
            .map_err(|e| format!("{}: {e}", log_path.display()))
    };
    lw(
        &mut log,
        &Line::Header {
            header: Header {
                version: env!("CARGO_PKG_VERSION").into(),
                scenario_toml: s.to_toml(),
                started_unix_s,
            },
        },
    )?;
    let wall0 = Instant::now();
    let mut buf = vec![0u8; 2048];
    let mut last_tick = 0;
    let mut last_hb = None;
    let mut last_write = 0u64;
    let mut last_packet_ms = 0u64;
    let gcs = live.gcs_system_id;
    let heartbeat = MavMessage::HEARTBEAT(HEARTBEAT_DATA {
        custom_mode: 0,
        mavtype: MavType::MAV_TYPE_GCS,
        autopilot: MavAutopilot::MAV_AUTOPILOT_INVALID,
        base_mode: MavModeFlag::empty(),
        system_status: MavState::MAV_STATE_ACTIVE,
        mavlink_version: 3,
    });
    loop {
        let mut busy = false;
        // One datagram per link and pass: a backlog on one link must not run the
        // session clock ahead of the others.
        let mut got = true;
        while got {
            got = false;
            for i in 0..links.len() {
                if let Some(n) = links[i].recv(&mut buf) {
                    busy = true;
                    got = true;
                    let wall_ms = wall0.elapsed().as_millis() as u64;
                    last_packet_ms = wall_ms;
                    let bytes = &buf[..n];
                    let (verdict, _) = check(bytes, signing[i].as_ref());
                    let ev = Event::Packet {
                        wall_ms,
                        link: i,
                        verdict,
                        hex: to_hex(bytes),
                    };
                    lw(&mut log, &Line::Event(ev.clone()))?;
                    session.handle(&ev);
                    flush(&mut session, &mut log, &log_path, &mut links, &signing, gcs)?;
                }
            }
        }
        let wall_ms = wall0.elapsed().as_millis() as u64;
        if wall_ms >= last_tick + TICK_MS {
            last_tick = wall_ms;
            let ev = Event::Tick { wall_ms };
            lw(&mut log, &Line::Event(ev.clone()))?;
            session.handle(&ev);
            flush(&mut session, &mut log, &log_path, &mut links, &signing, gcs)?;
        }
        if last_hb.is_none_or(|h| wall_ms >= h + 1000) {
            last_hb = Some(wall_ms);
            for (l, sg) in links.iter_mut().zip(&signing) {
                l.send(gcs, GCS_COMPONENT, &heartbeat, sg.as_ref());
            }
        }
        if session.dirty && wall_ms >= last_write + (opts.write_every_s * 1000.0) as u64 {
            session.write_outputs(out)?;
            session.dirty = false;
            last_write = wall_ms;
        }
        let idle = wall_ms.saturating_sub(last_packet_ms) as f64 / 1000.0;
        if session.finished || stop.load(Ordering::Relaxed) || idle > opts.idle_stop_s {
            break;
        }
        if !busy {
            std::thread::sleep(Duration::from_millis(1));
        }
    }
    session.write_outputs(out)?;
    Ok(session)
}

fn flush(
    session: &mut Session,
    log: &mut LogWriter,
    log_path: &Path,
    links: &mut [UdpLink],
    signing: &[Option<Signing>],
    gcs: u8,
) -> Result<(), String> {
    for l in session.log.drain(..) {
        log.write(&l)
            .map_err(|e| format!("{}: {e}", log_path.display()))?;
    }
    for (i, m) in session.send.drain(..) {
        links[i].send(gcs, GCS_COMPONENT, &m, signing[i].as_ref());
    }
    Ok(())
}
