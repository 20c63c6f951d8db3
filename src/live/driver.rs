//! The I/O around a [`Session`]: a [`Transport`] per vehicle (several vehicles may
//! share one), a clock, the log and
//! the run directory. Each datagram becomes an [`Event::Packet`] (with the link's
//! signing verdict), every `TICK_MS` an [`Event::Tick`]; each event is logged, then
//! handed to the session, whose messages are sent and whose decisions are logged.
//!
//! [`LiveDriver::poll`] is one pass at a given wall time, so the same driver runs on
//! the wall clock over UDP ([`run_live`]) and on a virtual clock over in-memory links
//! (`sim::lockstep`, for tests that must not depend on the machine's speed).
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use mavlink::dialects::ardupilotmega::*;

use super::link::{check, Link, Signing};
use super::log::{to_hex, Event, Header, Line, LogWriter};
use super::session::Session;
use super::spec::{read_signing_key, Endpoint};
use super::transport::{self, Transport};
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

/// What one [`LiveDriver::poll`] did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Poll {
    /// At least one datagram arrived.
    pub received: bool,
    /// The run directory was rewritten.
    pub wrote: bool,
    /// The session is over: the observer reached `t_end`, or the fleet has been
    /// silent for `idle_stop_s`.
    pub done: bool,
}

/// A session with its links, log and run directory, driven one [`poll`](Self::poll)
/// at a time.
pub struct LiveDriver {
    session: Session,
    links: Vec<Link>,
    signing: Vec<Option<Signing>>,
    log: LogWriter,
    log_path: PathBuf,
    out: PathBuf,
    opts: LiveOptions,
    gcs: u8,
    buf: Vec<u8>,
    last_tick: u64,
    last_hb: Option<u64>,
    last_write: u64,
    last_packet_ms: u64,
}

/// One transport per `[[live.vehicles]]` entry, in order: each distinct `connection`
/// opened once, and shared (told apart by system id) by the vehicles that name it.
pub fn open_links(s: &Scenario) -> Result<Vec<Box<dyn Transport>>, String> {
    let live = s
        .live
        .as_ref()
        .ok_or("the scenario has no [live] section")?;
    let mut links: Vec<Option<Box<dyn Transport>>> = live.vehicles.iter().map(|_| None).collect();
    for g in live.connection_groups() {
        let (i, v) = (g[0], &live.vehicles[g[0]]);
        let ep = Endpoint::parse(&v.connection)?;
        let t = transport::open(ep)
            .map_err(|e| format!("live.vehicles[{i}]: {}: {e}", v.connection))?;
        for (&j, port) in g.iter().zip(transport::share(t, &live.system_ids(&g))) {
            links[j] = Some(port);
        }
    }
    Ok(links.into_iter().flatten().collect())
}

impl LiveDriver {
    /// A session over `links` (one per `[[live.vehicles]]`, in order), logging to
    /// `out/log.jsonl`. `started_unix_s` goes into the log's header.
    pub fn new(
        s: &Scenario,
        out: &Path,
        opts: &LiveOptions,
        links: Vec<Box<dyn Transport>>,
        started_unix_s: u64,
    ) -> Result<Self, String> {
        let live = s.live.clone().ok_or("the scenario has no [live] section")?;
        if links.len() != live.vehicles.len() {
            return Err(format!(
                "{} links for {} [[live.vehicles]]",
                links.len(),
                live.vehicles.len()
            ));
        }
        let session = Session::new(s, None, started_unix_s)?;
        std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
        let mut signing: Vec<Option<Signing>> = Vec::new();
        for (i, v) in live.vehicles.iter().enumerate() {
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
        log.write(&Line::Header {
            header: Header {
                version: env!("CARGO_PKG_VERSION").into(),
                scenario_toml: s.to_toml(),
                started_unix_s,
            },
        })
        .map_err(|e| format!("{}: {e}", log_path.display()))?;
        Ok(Self {
            session,
            links: links.into_iter().map(Link::new).collect(),
            signing,
            log,
            log_path,
            out: out.to_path_buf(),
            opts: opts.clone(),
            gcs: live.gcs_system_id,
            buf: vec![0u8; 2048],
            last_tick: 0,
            last_hb: None,
            last_write: 0,
            last_packet_ms: 0,
        })
    }

    pub fn session(&self) -> &Session {
        &self.session
    }

    /// One pass at wall time `wall_ms` (ms since the start, never decreasing): every
    /// waiting datagram, one link at a time and one datagram per link per round (a
    /// backlog on one link must not run the session clock ahead of the others), then a
    /// tick when one is due, our heartbeat once a wall second, and the run directory
    /// when it changed and `write_every_s` has passed.
    pub fn poll(&mut self, wall_ms: u64) -> Result<Poll, String> {
        let mut p = Poll::default();
        let mut got = true;
        while got {
            got = false;
            for i in 0..self.links.len() {
                let Some(n) = self.links[i].recv(&mut self.buf) else {
                    continue;
                };
                p.received = true;
                got = true;
                self.last_packet_ms = wall_ms;
                let bytes = &self.buf[..n];
                let (verdict, _) = check(bytes, self.signing[i].as_ref());
                let ev = Event::Packet {
                    wall_ms,
                    link: i,
                    verdict,
                    hex: to_hex(bytes),
                };
                self.event(ev)?;
            }
        }
        if wall_ms >= self.last_tick + TICK_MS {
            self.last_tick = wall_ms;
            self.event(Event::Tick { wall_ms })?;
        }
        if self.last_hb.is_none_or(|h| wall_ms >= h + 1000) {
            self.last_hb = Some(wall_ms);
            let heartbeat = MavMessage::HEARTBEAT(HEARTBEAT_DATA {
                custom_mode: 0,
                mavtype: MavType::MAV_TYPE_GCS,
                autopilot: MavAutopilot::MAV_AUTOPILOT_INVALID,
                base_mode: MavModeFlag::empty(),
                system_status: MavState::MAV_STATE_ACTIVE,
                mavlink_version: 3,
            });
            for (l, sg) in self.links.iter_mut().zip(&self.signing) {
                l.send(self.gcs, GCS_COMPONENT, &heartbeat, sg.as_ref());
            }
        }
        let every_ms = (self.opts.write_every_s * 1000.0) as u64;
        if self.session.dirty && wall_ms >= self.last_write + every_ms {
            self.session.write_outputs(&self.out)?;
            self.session.dirty = false;
            self.last_write = wall_ms;
            p.wrote = true;
        }
        let idle = wall_ms.saturating_sub(self.last_packet_ms) as f64 / 1000.0;
        p.done = self.session.finished || idle > self.opts.idle_stop_s;
        Ok(p)
    }

    /// Log an event, hand it to the session, send what it says and log its decisions.
    fn event(&mut self, ev: Event) -> Result<(), String> {
        let e = |err: std::io::Error, p: &Path| format!("{}: {err}", p.display());
        self.log
            .write(&Line::Event(ev.clone()))
            .map_err(|err| e(err, &self.log_path))?;
        self.session.handle(&ev);
        for l in self.session.log.drain(..) {
            self.log.write(&l).map_err(|err| e(err, &self.log_path))?;
        }
        for (i, m) in self.session.send.drain(..) {
            self.links[i].send(self.gcs, GCS_COMPONENT, &m, self.signing[i].as_ref());
        }
        Ok(())
    }

    /// End the run: an [`Event::End`] (the observer takes the nodes the assimilation
    /// lag still held back), the run directory a last time, and the session.
    pub fn finish(mut self) -> Result<Session, String> {
        let wall_ms = self.session.now_ms;
        self.event(Event::End { wall_ms })?;
        self.session.write_final_outputs(&self.out)?;
        Ok(self.session)
    }

    /// Poll on the wall clock until the session is done or `stop` is set.
    pub fn run(mut self, stop: &AtomicBool) -> Result<Session, String> {
        let wall0 = Instant::now();
        loop {
            let p = self.poll(wall0.elapsed().as_millis() as u64)?;
            if p.done || stop.load(Ordering::Relaxed) {
                break;
            }
            if !p.received {
                std::thread::sleep(Duration::from_millis(1));
            }
        }
        self.finish()
    }
}

/// Seconds since the Unix epoch (the log header's `started_unix_s`).
pub fn unix_now_s() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs())
        .unwrap_or(0)
}

/// Run a live session over the scenario's connections until the observer reaches
/// `process.t_end`, `stop` is set or the fleet has been silent for `idle_stop_s`.
/// Returns the session (for its figures).
pub fn run_live(
    s: &Scenario,
    out: &Path,
    opts: &LiveOptions,
    stop: &AtomicBool,
) -> Result<Session, String> {
    s.live
        .as_ref()
        .ok_or("the scenario has no [live] section")?;
    let links = open_links(s)?;
    LiveDriver::new(s, out, opts, links, unix_now_s())?.run(stop)
}
