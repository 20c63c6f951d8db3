//! `live` against the simulated fleet. Most tests fly in lockstep (`live::sim::lockstep`:
//! one thread, in-memory links, a virtual wall clock at 10× vehicle time, the accuracy
//! test at 3×), so what they assert does not depend on how loaded the machine is. One
//! test flies the same pair over UDP on 127.0.0.1 on the wall clock, and asserts only
//! what holds at any speed. The paper scenario with the point sensor, two UAVs, 300 s
//! of vehicle time.
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

use spillsense::app;
use spillsense::live::sim::{lockstep, FlySim, FlySimOptions, FlySimReport, Lockstep};
use spillsense::live::transport::{mem_pair, Transport, UdpTransport};
use spillsense::live::{Endpoint, LiveDriver, LiveOptions, Session};
use spillsense::scenario::{Scenario, StrategyKind};
use spillsense::simulation::RunOptions;

/// Vehicle seconds per (virtual) wall second: the `[live]` timeouts (3 s of wall time
/// before a UAV counts as lost) and the mission protocol's resend timers run on it.
const SPEED: f64 = 10.0;

/// The accuracy test's speed, as before lockstep (where it also bounded the plans'
/// latency); in lockstep only the timeouts feel it.
const ACCURACY_SPEED: f64 = 3.0;

/// The shipped live scenario with `extra` lines at the top of `[live]`.
fn scenario(extra: &str) -> Scenario {
    let text = std::fs::read_to_string("scenarios/live/paper.toml").expect("scenario");
    Scenario::from_toml_str(&with_live_lines(&text, extra), "live test scenario")
        .expect("valid scenario")
}

/// `text` with `extra` lines right after its `[live]` header line.
fn with_live_lines(text: &str, extra: &str) -> String {
    let at = text.find("\n[live]").expect("a [live] section") + 1;
    let eol = at + text[at..].find('\n').expect("a line after [live]") + 1;
    format!("{}{extra}{}", &text[..eol], &text[eol..])
}

/// Fly `s` in lockstep, the run directory in `out`.
fn fly(s: &Scenario, opts: FlySimOptions, out: &Path) -> (Session, FlySimReport) {
    lockstep(s, &opts, out).expect("lockstep run")
}

fn csv(path: &Path) -> Vec<Vec<String>> {
    std::fs::read_to_string(path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .lines()
        .map(|l| l.split(',').map(String::from).collect())
        .collect()
}

/// `∫‖θ − θ̂‖ dt` and `∫‖c − ĉ‖ dt` by the trapezoid rule on the 1 s rows that the
/// truth and the estimate share.
fn error_integrals(truth: &Path, run: &Path, n_theta: usize) -> (f64, f64, usize) {
    let t = csv(truth);
    let est = csv(&run.join("live/estimate.csv"));
    let ts = csv(&run.join("live/timeseries.csv"));
    let key = |s: &str| (s.parse::<f64>().unwrap() * 1000.0).round() as i64;
    let truth_rows: BTreeMap<i64, Vec<f64>> = t[1..]
        .iter()
        .map(|r| {
            (
                key(&r[0]),
                r[1..].iter().map(|v| v.parse().unwrap()).collect(),
            )
        })
        .collect();
    let theta_hat: BTreeMap<i64, Vec<f64>> = ts[1..]
        .iter()
        .map(|r| {
            (
                key(&r[0]),
                r[1..=n_theta].iter().map(|v| v.parse().unwrap()).collect(),
            )
        })
        .collect();
    let mut pts = Vec::new();
    for r in &est[1..] {
        let k = key(&r[0]);
        let (Some(tr), Some(th)) = (truth_rows.get(&k), theta_hat.get(&k)) else {
            continue;
        };
        let c_hat: Vec<f64> = r[1..].iter().map(|v| v.parse().unwrap()).collect();
        let te = (0..n_theta)
            .map(|i| (tr[i] - th[i]).powi(2))
            .sum::<f64>()
            .sqrt();
        let ce = c_hat
            .iter()
            .zip(&tr[n_theta..])
            .map(|(a, b)| (a - b).powi(2))
            .sum::<f64>()
            .sqrt();
        pts.push((k as f64 / 1000.0, te, ce));
    }
    let (mut it, mut ic) = (0.0, 0.0);
    for w in pts.windows(2) {
        let h = w[1].0 - w[0].0;
        it += 0.5 * h * (w[0].1 + w[1].1);
        ic += 0.5 * h * (w[0].2 + w[1].2);
    }
    (it, ic, pts.len())
}

/// Fly `s` in lockstep at the accuracy test's speed with the truth written, and check
/// that live reached `t_end`: (the temporary directory, the run directory, the truth
/// file, the session, the fleet's report).
fn fly_with_truth(s: &Scenario) -> (tempfile::TempDir, PathBuf, PathBuf, Session, FlySimReport) {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let truth = dir.path().join("truth.csv");
    let opts = FlySimOptions {
        speed: ACCURACY_SPEED,
        truth: Some(truth.clone()),
        ..Default::default()
    };
    let (session, sim) = fly(s, opts, &out);
    assert!(session.finished, "live reached t_end");
    (dir, out, truth, session, sim)
}

/// Live's `(∫‖θ−θ̂‖, ∫‖c−ĉ‖)` within 5 % of the closed loop's each (the bound's
/// reasons are in the paper scenario's test).
fn assert_within_5_percent((it, ic): (f64, f64), (rt, rc): (f64, f64)) {
    assert!(
        (it - rt).abs() <= 0.05 * rt,
        "∫‖θ−θ̂‖: live {it} vs run {rt}"
    );
    assert!(
        (ic - rc).abs() <= 0.05 * rc,
        "∫‖c−ĉ‖: live {ic} vs run {rc}"
    );
}

fn files_under(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_file() && p.file_name().is_some_and(|n| n != "log.jsonl"))
        .collect();
    v.sort();
    v
}

#[test]
fn paper_scenario_live_matches_the_closed_loop_and_replays_bit_identically() {
    let s = scenario("");
    let (dir, out, truth, session, sim) = fly_with_truth(&s);
    assert!((session.k_obs_t() - 300.0).abs() < 1e-9);
    // Both UAVs flew every plan: 60 replans at D_t = 5 s in [0, 300) s, each
    // uploaded within its step (lockstep), none superseded, and what live counted as
    // accepted is what the fleet accepted.
    eprintln!("missions accepted {:?}", sim.missions_accepted);
    for (i, m) in sim.missions_accepted.iter().enumerate() {
        assert_eq!(*m, 60, "UAV {i} accepted {m} missions");
    }
    assert_eq!(
        session.counters.get("uploads_accepted") as usize,
        sim.missions_accepted.iter().sum::<usize>()
    );
    assert_eq!(
        session.counters.get("uploads_failed"),
        0,
        "{:?}",
        session.counters
    );
    let (it, ic, n) = error_integrals(&truth, &out, 2);
    assert!(n >= 290, "only {n} shared rows");

    // The same scenario in the closed loop, adaptive strategy.
    let run = app::run_one(&s, StrategyKind::Adaptive, &RunOptions::default(), None).unwrap();
    let (rt, rc) = (
        run.summary.theta_error_integral,
        run.summary.concentration_error_integral,
    );
    let trap = |v: &[(f64, f64)]| {
        v.windows(2)
            .map(|w| 0.5 * (w[1].0 - w[0].0) * (w[0].1 + w[1].1))
            .sum::<f64>()
    };
    eprintln!(
        "run at 1 s: ∫‖c−ĉ‖ = {:.2}; missions {:?}",
        trap(&run.collected.c_err),
        sim.missions_accepted
    );
    eprintln!(
        "live: ∫‖θ−θ̂‖ = {it:.4}, ∫‖c−ĉ‖ = {ic:.2}; run: {rt:.4}, {rc:.2}; {:?}",
        session.counters
    );
    // In lockstep a plan reaches its UAVs in the step it is made, so live differs
    // from the closed loop only by what live does differently by design: readings are
    // assimilated `assimilation_lag_s` = 1 s of vehicle time after the boundary, and
    // missions are straight legs timed by DO_CHANGE_SPEED instead of the closed loop's
    // timed splines (the first leg makes up the lag). Measured: 1.9151 and 85.76
    // against 1.9409 and 86.05 (−1.3 %, −0.3 %). The bound is 5 %: four times the
    // larger gap, far inside the 25 %, which held the wall-clock runs (at 10×,
    // plans 1–3 s late, ∫‖c−ĉ‖ fell 10–33 % below).
    assert_within_5_percent((it, ic), (rt, rc));

    assert_replays_bit_identically(&out, &dir.path().join("replay"));
}

/// Replay from the log alone (`out/log.jsonl` into `out2`): the same files, byte for
/// byte, and no re-computed plan that differs from the recorded one.
fn assert_replays_bit_identically(out: &Path, out2: &Path) {
    let r = spillsense::live::replay(&out.join("log.jsonl"), out2).expect("replay");
    assert!(r.diverged.is_empty(), "replans {:?} differed", r.diverged);
    for sub in [PathBuf::new(), PathBuf::from("live")] {
        let a = files_under(&out.join(&sub));
        let b = files_under(&out2.join(&sub));
        let names = |v: &[PathBuf]| {
            v.iter()
                .map(|p| p.file_name().unwrap().to_owned())
                .collect::<Vec<_>>()
        };
        assert_eq!(names(&a), names(&b));
        for (x, y) in a.iter().zip(&b) {
            assert!(
                std::fs::read(x).unwrap() == std::fs::read(y).unwrap(),
                "{} differs",
                x.display()
            );
        }
    }
}

fn log_decisions(out: &Path) -> Vec<serde_json::Value> {
    std::fs::read_to_string(out.join("log.jsonl"))
        .unwrap()
        .lines()
        .filter_map(|l| serde_json::from_str::<serde_json::Value>(l).ok())
        .filter_map(|v| v.get("decision").cloned())
        .collect()
}

#[test]
fn faults_dropped_packets_nacked_upload_and_a_silent_uav() {
    let s = scenario("");
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let opts = FlySimOptions {
        speed: SPEED,
        drop: 0.10,
        faults: spillsense::live::sim::autopilot::ReceiverFaults {
            nack_first: true,
            ..Default::default()
        },
        // UAV 2 silent for 60 s of vehicle time (6 s wall > its 3 s timeout).
        silent: vec![(1, 100.0, 160.0)],
        seed: 3,
        ..Default::default()
    };
    let (session, sim) = fly(&s, opts, &out);
    assert!(session.finished, "live completed: {:?}", session.counters);
    let c = &session.counters;
    eprintln!("{c:?}; sim {sim:?}");
    // Every UAV ends with a delivered plan; the NACKed first uploads were retried.
    for (i, v) in session.vehicles.iter().enumerate() {
        assert!(v.good.is_some(), "UAV {i} has no valid plan");
    }
    // Each UAV NACKs its first MISSION_COUNT; with 10 % loss the COUNT or the NACK may
    // be lost instead, and that upload then times out or is superseded.
    assert!(c.get("uploads_failed") >= 1, "a NACKed upload failed");
    let d = log_decisions(&out);
    // Every upload started has exactly one outcome in the log (at most one per UAV may
    // still run at the end).
    let starts = d.iter().filter(|v| v.get("upload_start").is_some()).count();
    let ends = d.iter().filter(|v| v.get("upload").is_some()).count();
    assert!(
        starts >= ends && starts - ends <= 2,
        "{starts} uploads started, {ends} settled"
    );
    let rejected = d
        .iter()
        .filter(|v| v["upload"]["result"]["outcome"] == "rejected")
        .count();
    assert!(rejected >= 1, "NACKs logged: {rejected}");
    // UAV 2 was lost, planned around, and rejoined.
    let lost = d
        .iter()
        .position(|v| v["lost"] == 1)
        .expect("UAV 2 marked lost");
    let back = d
        .iter()
        .position(|v| v["rejoined"] == 1)
        .expect("UAV 2 rejoined");
    assert!(lost < back);
    let plans_between: Vec<&serde_json::Value> = d[lost..back]
        .iter()
        .filter(|v| v.get("plans").is_some())
        .collect();
    assert!(!plans_between.is_empty(), "replans while UAV 2 was lost");
    for p in &plans_between {
        assert_eq!(
            p["uavs"],
            serde_json::json!([0]),
            "planned without the lost UAV: {p}"
        );
    }
    assert!(
        d[back..]
            .iter()
            .any(|v| v["uavs"] == serde_json::json!([0, 1])),
        "planned with both again after the rejoin"
    );
    // Every reading is accounted for: received + counted missing = the span of nodes,
    // and what live received is what fly-sim put on the wire.
    let span: u64 = session
        .vehicles
        .iter()
        .map(|v| (v.last_reading.unwrap().1 - v.first_reading_node.unwrap() + 1) as u64)
        .sum();
    assert_eq!(c.get("readings") + c.get("missing_readings"), span);
    let sent: usize = sim.readings_sent.iter().sum();
    let dropped: usize = sim.readings_dropped.iter().sum();
    assert!(dropped > 0);
    // Readings sent after live stopped are not received (at most ~3 s of the tail).
    assert!(
        c.get("readings") as usize <= sent && sent - c.get("readings") as usize <= 2 * 40,
        "sent {sent}, received {}",
        c.get("readings")
    );
    assert!(
        c.get("missing_readings") as usize >= dropped * 9 / 10,
        "dropped {dropped}, missing {}",
        c.get("missing_readings")
    );
    // The log of the faulty run replays to the same files too.
    assert_replays_bit_identically(&out, &dir.path().join("replay"));
}

/// Bad input, kind by kind, straight into a session (no sockets): each is counted under
/// its own name, logged with what was wrong, and never assimilated.
#[test]
fn bad_input_is_counted_logged_and_never_assimilated() {
    use mavlink::dialects::ardupilotmega::*;
    use spillsense::live::log::{to_hex, Event, Line};
    use spillsense::live::{encode, MavMessage, Verdict};
    let s = scenario("");
    let frame = s.geo.as_ref().unwrap().frame();
    let mut session = Session::new(&s, None, 0).unwrap();
    let mut wall = 0;
    let mut feed = |session: &mut Session, sys: u8, link: usize, m: &MavMessage| {
        wall += 1;
        let ev = Event::Packet {
            wall_ms: wall,
            link,
            verdict: Verdict::Ok,
            hex: to_hex(&encode(sys, 1, 0, m, None)),
        };
        session.handle(&ev);
    };
    let gpi = |t_ms: u32, q: [f64; 2]| {
        let (lat, lon) = frame.to_geodetic(q);
        MavMessage::GLOBAL_POSITION_INT(GLOBAL_POSITION_INT_DATA {
            time_boot_ms: t_ms,
            lat: (lat * 1e7).round() as i32,
            lon: (lon * 1e7).round() as i32,
            ..Default::default()
        })
    };
    let oil = |t_ms: u32, v: f32, name: &str| {
        MavMessage::NAMED_VALUE_FLOAT(NAMED_VALUE_FLOAT_DATA {
            time_boot_ms: t_ms,
            value: v,
            name: name.into(),
        })
    };
    feed(&mut session, 1, 0, &gpi(0, [100.0, 100.0]));
    feed(&mut session, 1, 0, &gpi(200, [102.0, 100.0]));
    let cases: Vec<(&str, u8, MavMessage)> = vec![
        ("non_finite_reading", 1, oil(100, f32::NAN, "OIL")),
        ("negative_reading", 1, oil(110, -50.0, "OIL")),
        ("unknown_system", 9, oil(120, 1.0, "OIL")),
        ("position_out_of_order", 1, gpi(150, [101.0, 100.0])),
        ("position_outside_domain", 1, gpi(300, [-400.0, 100.0])),
        ("reading_outside_domain", 1, oil(300, 1.0, "OIL")),
        ("no_position", 1, oil(5000, 1.0, "OIL")),
        ("reading_out_of_order", 1, oil(250, 1.0, "OIL")),
    ];
    for (kind, sys, m) in &cases {
        let before = session.counters.get(kind);
        feed(&mut session, *sys, 0, m);
        assert_eq!(
            session.counters.get(kind),
            before + 1,
            "{kind}: {:?}",
            session.counters
        );
    }
    // A name of 10 bytes without a terminator is read whole, and is not our sensor.
    feed(&mut session, 1, 0, &oil(260, 1.0, "OILOILOILO"));
    assert_eq!(session.counters.get("other_named_value"), 1);
    // Malformed datagrams and bad signatures (the link's verdict) are counted too.
    for (verdict, kind, hex) in [
        (Verdict::Malformed, "malformed", "00ff".to_string()),
        (Verdict::Ok, "malformed", "fd0000".to_string()),
        (Verdict::BadSignature, "bad_signature", "fd".to_string()),
    ] {
        let before = session.counters.get(kind);
        session.handle(&Event::Packet {
            wall_ms: 100,
            link: 0,
            verdict,
            hex,
        });
        assert_eq!(session.counters.get(kind), before + 1, "{kind}");
    }
    session.handle(&Event::Packet {
        wall_ms: 100,
        link: 7,
        verdict: Verdict::Ok,
        hex: String::new(),
    });
    assert_eq!(session.counters.get("unknown_link"), 1);
    // Nothing was stored as a reading, and every refusal is in the log with its reason.
    assert!(session.vehicles.iter().all(|v| v.readings.is_empty()));
    let rejects: Vec<String> = session
        .log
        .iter()
        .filter_map(|l| match l {
            Line::Decision { decision } => decision.get("what").map(|w| w.to_string()),
            _ => None,
        })
        .collect();
    assert!(rejects.len() >= cases.len() + 4, "{rejects:?}");
    assert!(rejects.iter().any(|w| w.contains("NaN")), "{rejects:?}");
    assert!(
        rejects.iter().any(|w| w.contains("system id 9")),
        "{rejects:?}"
    );
}

/// With a signing key, unsigned and wrongly signed packets are refused and counted;
/// correctly signed ones are taken. Straight into the driver over an in-memory link.
#[test]
fn signing_refuses_unsigned_and_wrongly_signed_packets() {
    use mavlink::dialects::ardupilotmega::*;
    use spillsense::live::{encode, MavMessage, Signing};
    let dir = tempfile::tempdir().unwrap();
    let key = [0x5au8; 32];
    let key_file = dir.path().join("key.bin");
    std::fs::write(&key_file, key).unwrap();
    let mut s = scenario("");
    s.live.as_mut().unwrap().vehicles[0].signing_key_file = Some(key_file);
    let out = dir.path().join("run");
    let (ours, mut theirs) = mem_pair();
    let links: Vec<Box<dyn Transport>> = vec![Box::new(ours), Box::new(mem_pair().0)];
    let mut driver = LiveDriver::new(&s, &out, &LiveOptions::default(), links, 0).unwrap();
    let hb = MavMessage::HEARTBEAT(HEARTBEAT_DATA::default());
    let good = Signing::new(key, 3);
    let wrong = Signing::new([1u8; 32], 3);
    let (mut n_good, mut n_bad) = (0, 0);
    for i in 0..10u8 {
        let (bytes, ok) = match i % 3 {
            0 => (encode(1, 1, i, &hb, Some(&good)), true),
            1 => (encode(1, 1, i, &hb, Some(&wrong)), false),
            _ => (encode(1, 1, i, &hb, None), false),
        };
        assert!(theirs.send(&bytes));
        if ok {
            n_good += 1
        } else {
            n_bad += 1
        }
    }
    assert!(driver.poll(5).unwrap().received);
    // What came back is our heartbeat, signed with the same key.
    let mut buf = [0u8; 300];
    let n = theirs
        .recv(&mut buf)
        .expect("the ground station's heartbeat");
    let (verdict, _) = spillsense::live::check(&buf[..n], Some(&Signing::new(key, 9)));
    assert_eq!(verdict, spillsense::live::Verdict::Ok);
    let (sys, _, m) = spillsense::live::decode(&buf[..n]).unwrap();
    assert_eq!(sys, s.live.as_ref().unwrap().gcs_system_id);
    assert!(matches!(m, MavMessage::HEARTBEAT(_)));
    assert_eq!(theirs.recv(&mut buf), None);
    let session = driver.finish().unwrap();
    assert_eq!(
        session.counters.get("bad_signature"),
        n_bad as u64,
        "{:?}",
        session.counters
    );
    assert!(
        session.vehicles[0].last_heard_ms.is_some(),
        "signed heartbeats were taken"
    );
    assert_eq!(n_good, 4);
    // Replay needs no key: the verdicts are in the log.
    let r = spillsense::live::replay(&out.join("log.jsonl"), &dir.path().join("replay")).unwrap();
    assert_eq!(r.session.counters, session.counters);
}

/// A short scenario (30 s of vehicle time).
fn short(extra: &str, command: &str) -> Scenario {
    let text = std::fs::read_to_string("scenarios/live/paper.toml").expect("scenario");
    let text = text
        .replace("t_end = 300.0", "t_end = 30.0")
        .replace(
            "snapshot_times = [0.0, 100.0, 300.0]",
            "snapshot_times = [0.0, 30.0]",
        )
        .replace("command = \"mission\"", &format!("command = \"{command}\""));
    Scenario::from_toml_str(&with_live_lines(&text, extra), "short live scenario")
        .expect("valid scenario")
}

#[test]
fn ardupilot_home_item_and_legacy_requests_end_to_end() {
    let s = short("", "mission");
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let opts = FlySimOptions {
        speed: SPEED,
        ardupilot_home: true,
        faults: spillsense::live::sim::autopilot::ReceiverFaults {
            legacy_request: true,
            ..Default::default()
        },
        ..Default::default()
    };
    let (session, sim) = fly(&s, opts, &out);
    assert!(session.finished);
    // 7 replans at D_t = 5 s in [0, 30] s; the UAVs flew (nearly) all of them.
    assert!(
        sim.missions_accepted.iter().all(|&m| m >= 5),
        "{:?}",
        sim.missions_accepted
    );
    // From the heartbeat, live knew the autopilot and put home first: 1 + 2 N_H items.
    for v in &session.vehicles {
        assert_eq!(v.ardupilot, Some(true));
        let g = v.good.as_ref().expect("a delivered plan");
        assert_eq!(g.items.len(), 1 + 2 * s.costmap.steps);
    }
}

#[test]
fn guided_targets_reach_the_vehicles() {
    // PX4 (fly-sim's default heartbeat): MAV_CMD_DO_REPOSITION; ArduPilot:
    // SET_POSITION_TARGET_GLOBAL_INT.
    for ardupilot in [false, true] {
        let s = short("", "guided");
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("run");
        // At the accuracy test's speed: at 10× a plan's wall latency (0.1–0.35 s) is
        // 1–3.5 s of vehicle time, in which a UAV at 13–15 m/s flies its old target
        // and can end 40–55 m from the new one (two full-suite runs here); the
        // assertion below is about following targets, not about that latency.
        let opts = FlySimOptions {
            speed: ACCURACY_SPEED,
            ardupilot_home: ardupilot,
            ..Default::default()
        };
        let (session, _) = fly(&s, opts, &out);
        assert!(session.finished);
        let d = log_decisions(&out);
        assert!(
            d.iter().all(|v| v.get("upload_start").is_none()),
            "no mission uploads in guided mode"
        );
        let guided = d.iter().filter(|v| v.get("guided").is_some()).count();
        assert!(guided >= 2 * 6, "{guided} guided targets");
        // The UAVs followed: each ends within half an area (25 m) of the target of the
        // last plan it got (sent at t = 25 s, to be reached at 30 s, checked at ≈ 31 s;
        // the tracking error of (15) is a few metres); without the targets they would
        // fly straight on at 13–15 m/s and leave the 500 m domain.
        for (i, v) in session.vehicles.iter().enumerate() {
            let g = v.good.as_ref().unwrap();
            let target = g.waypoints[0].1;
            let q = v.fixes.back().unwrap().q;
            let d = ((q[0] - target[0]).powi(2) + (q[1] - target[1]).powi(2)).sqrt();
            assert!(
                d < 25.0,
                "UAV {i} (ArduPilot {ardupilot}) is {d:.0} m from its target"
            );
        }
    }
}

/// `live --serve`: the map of the running mission. The server watches the run
/// directory while live flies the fleet in lockstep at 10×; a client of `/api/events`
/// (what the page listens to) reloads `/api/state` on every `update`, as the page does.
/// After each rewrite of the run directory the test waits until the client has seen
/// it (60 s is a failure bound), so every write is shown, whatever the machine's load.
#[cfg(feature = "serve")]
#[test]
fn the_running_mission_is_served_and_its_markers_move() {
    use std::io::BufRead;
    use std::time::Duration;
    let mut s = scenario("");
    s.process.t_end = 120.0;
    s.process.snapshot_times = vec![0.0, 120.0];
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    std::fs::create_dir_all(&out).unwrap();
    let server = spillsense::serve::spawn(
        out.clone(),
        spillsense::serve::ServeSettings {
            addr: std::net::SocketAddr::from(([127, 0, 0, 1], 0)),
            coastline: None,
        },
    )
    .expect("serve on an empty run directory");
    let url = server.url();
    let agent: ureq::Agent = ureq::Agent::config_builder()
        .http_status_as_error(false)
        .timeout_global(Some(Duration::from_secs(600)))
        .build()
        .into();
    let last_t = |out: &Path| -> f64 {
        let ts = csv(&out.join("live/timeseries.csv"));
        ts.last().unwrap()[0].parse().unwrap()
    };
    // (newest t, UAV positions) per update the client saw; `None` for the stream's
    // `hello`, after which no update can be missed.
    type Seen = (f64, Vec<[f64; 2]>);
    let (tx, rx) = std::sync::mpsc::channel::<Option<Seen>>();
    let mut seen: Vec<Seen> = Vec::new();
    let next = || {
        rx.recv_timeout(Duration::from_secs(60))
            .unwrap_or_else(|e| panic!("no event from the server within 60 s: {e}"))
    };
    let wait_for = |t: f64, seen: &mut Vec<Seen>| loop {
        let Some(u) = next() else { continue };
        let newest = u.0;
        seen.push(u);
        if newest >= t {
            return;
        }
    };
    std::thread::scope(|sc| {
        let client = sc.spawn(|| {
            let events = agent.get(format!("{url}api/events")).call().expect("SSE");
            let lines = std::io::BufReader::new(events.into_body().into_reader()).lines();
            for line in lines {
                let Ok(line) = line else { break };
                if line == "event: hello" {
                    let _ = tx.send(None);
                }
                if line != "event: update" {
                    continue;
                }
                // The server may be going away at the end: then so does the client.
                let Ok(mut r) = agent.get(format!("{url}api/state")).call() else {
                    break;
                };
                if r.status() != 200 {
                    continue; // the first files are still being written
                }
                let Ok(text) = r.body_mut().read_to_string() else {
                    break;
                };
                let v: serde_json::Value = serde_json::from_str(&text).expect("JSON state");
                let pos = v["uavs"]
                    .as_array()
                    .expect("uavs")
                    .iter()
                    .map(|u| {
                        let p = &u["position"];
                        [
                            p[0].as_f64().unwrap_or(f64::NAN),
                            p[1].as_f64().unwrap_or(f64::NAN),
                        ]
                    })
                    .collect();
                if tx.send(Some((v["t"].as_f64().expect("t"), pos))).is_err() {
                    break;
                }
            }
        });
        let opts = FlySimOptions {
            speed: SPEED,
            ..Default::default()
        };
        let mut ls = Lockstep::new(&s, &opts, &LiveOptions::default(), &out).unwrap();
        assert!(next().is_none(), "the stream opens with hello");
        let mut writes = 0;
        loop {
            let r = ls.step().unwrap();
            if r.wrote {
                writes += 1;
                wait_for(last_t(&out), &mut seen);
            }
            if r.done {
                break;
            }
        }
        let (session, _) = ls.finish().unwrap();
        assert!(session.finished);
        wait_for(last_t(&out), &mut seen);
        // 120 s of vehicle time at 10× is 12 s of (virtual) wall time, written every
        // 0.5 s.
        assert!(writes >= 20, "only {writes} writes");
        drop(server); // ends the event stream, and with it the client
        client.join().expect("client thread");
    });
    let newest: Vec<f64> = seen.iter().map(|x| x.0).collect();
    assert!(seen.len() >= 20, "only {} updates: {newest:?}", seen.len());
    assert!(
        newest.windows(2).all(|w| w[1] >= w[0]),
        "the newest state went back in time: {newest:?}"
    );
    assert!(newest.last().copied().unwrap_or(0.0) >= 119.0, "{newest:?}");
    // Both markers are on the map and move between the first and the last update.
    let known = |p: &Vec<[f64; 2]>| p.iter().all(|q| q[0].is_finite() && q[1].is_finite());
    let first = &seen
        .iter()
        .find(|x| known(&x.1))
        .expect("a state with both UAVs")
        .1;
    let last = &seen[seen.len() - 1].1;
    assert_eq!(last.len(), 2);
    for (i, (a, b)) in first.iter().zip(last).enumerate() {
        let d = ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt();
        assert!(d > 20.0, "UAV {} moved only {d} m ({a:?} → {b:?})", i + 1);
    }
}

/// The same pair over real UDP sockets on 127.0.0.1, on the wall clock at 2×: live's
/// ports are bound (the OS picks them) before the fleet starts, so nothing is sent to
/// a port nobody holds. Asserted is only what holds at any machine speed: the
/// mission ends, every UAV flies a delivered plan, readings arrive, and the log
/// replays to the same files.
#[test]
fn udp_links_fly_a_short_mission_on_the_wall_clock() {
    let s = short("", "mission");
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let n = s.live.as_ref().unwrap().vehicles.len();
    let gcs: Vec<UdpTransport> = (0..n)
        .map(|_| UdpTransport::open(Endpoint::In(([127, 0, 0, 1], 0).into())).unwrap())
        .collect();
    let fleet: Vec<Box<dyn Transport>> = gcs
        .iter()
        .map(|g| {
            Box::new(UdpTransport::open(Endpoint::Out(g.local_addr().unwrap())).unwrap())
                as Box<dyn Transport>
        })
        .collect();
    let gcs: Vec<Box<dyn Transport>> = gcs
        .into_iter()
        .map(|g| Box::new(g) as Box<dyn Transport>)
        .collect();
    let driver = LiveDriver::new(&s, &out, &LiveOptions::default(), gcs, 0).unwrap();
    // 2×, not 10×: a replan every 2.5 s of wall time. On the wall clock the session
    // plans in its own loop, so an upload under way when the next plan is ready is
    // superseded; at 10× on a loaded machine (8 tests on 2 cores) every upload of a
    // UAV was superseded in 30 s (seen once). At 2× a plan has 2.5 s of wall time to
    // arrive against 0.1–1 s of planning.
    let opts = FlySimOptions {
        speed: 2.0,
        ..Default::default()
    };
    let sim = FlySim::new(&s, &opts, fleet).unwrap();
    let stop = AtomicBool::new(false);
    let (session, report) = std::thread::scope(|sc| {
        let live = sc.spawn(|| driver.run(&AtomicBool::new(false)));
        let fleet = sc.spawn(|| sim.run(&stop));
        let session = live.join().expect("live thread").expect("live run");
        stop.store(true, std::sync::atomic::Ordering::Relaxed);
        (
            session,
            fleet.join().expect("fleet thread").expect("fly-sim"),
        )
    });
    assert!(session.finished, "{:?}", session.counters);
    for (i, v) in session.vehicles.iter().enumerate() {
        assert!(
            v.good.is_some(),
            "UAV {i} has no delivered plan: {:?}; {report:?}",
            session.counters
        );
        assert!(report.missions_accepted[i] >= 1);
    }
    assert!(session.counters.get("readings") > 0);
    assert_replays_bit_identically(&out, &dir.path().join("replay"));
}

/// The shipped live scenario for `t_end` s of vehicle time, `extra` lines at the top of
/// `[live]`.
fn for_t_end(t_end: f64, extra: &str) -> Scenario {
    let mut s = scenario(extra);
    s.process.t_end = t_end;
    s.process.snapshot_times = vec![0.0, t_end];
    s
}

/// Each "clock" decision of the log: ((system, component), boot_t).
fn clocks_learnt(out: &Path) -> BTreeMap<(u64, u64), f64> {
    log_decisions(out)
        .iter()
        .filter_map(|d| d.get("clock"))
        .map(|c| {
            (
                (
                    c["system"].as_u64().unwrap(),
                    c["component"].as_u64().unwrap(),
                ),
                c["boot_t"].as_f64().unwrap(),
            )
        })
        .collect()
}

/// Autopilots booted 600 s and 3 600 s before t = 0, the sensor on a companion
/// computer (component 191) booted 1 200 s before: under `clock = "system_time"` live
/// learns every component's clock from its SYSTEM_TIME and flies as if they had booted
/// at t = 0; under `boot` the same fleet would be 600–3 600 s in the future.
#[test]
fn boot_clocks_far_from_mission_time_under_system_time() {
    let dir = tempfile::tempdir().unwrap();
    let base_out = dir.path().join("base");
    let truth = dir.path().join("truth.csv");
    let base = for_t_end(60.0, "");
    let opts = FlySimOptions {
        speed: SPEED,
        truth: Some(truth.clone()),
        ..Default::default()
    };
    let (b, _) = fly(&base, opts.clone(), &base_out);
    let (bt, _, _) = error_integrals(&truth, &base_out, 2);

    let s = for_t_end(60.0, "clock = \"system_time\"\n");
    let out = dir.path().join("clocked");
    let truth2 = dir.path().join("truth2.csv");
    let clocked = FlySimOptions {
        truth: Some(truth2.clone()),
        boot_offset_s: vec![600.0, 3600.0],
        sensor_component: Some(spillsense::live::sim::SensorComponent {
            component_id: 191,
            boot_offset_s: 1200.0,
        }),
        ..opts
    };
    let (session, _) = fly(&s, clocked, &out);
    assert!(session.finished, "{:?}", session.counters);
    let c = &session.counters;
    eprintln!(
        "booted at 0: {:?}\nbooted 600/3600 s before: {c:?}",
        b.counters
    );
    // Every component's boot, in mission time, within 20 ms of the truth (fly-sim's
    // SYSTEM_TIME is exact to the µs, so 20 ms is the bound, not jitter).
    let learnt = clocks_learnt(&out);
    let want = [
        ((1, 1), -600.0),
        ((2, 1), -3600.0),
        ((1, 191), -1200.0),
        ((2, 191), -1200.0),
    ];
    assert_eq!(learnt.len(), want.len(), "{learnt:?}");
    for (id, boot_t) in want {
        let got = learnt[&id];
        assert!(
            (got - boot_t).abs() <= 0.020,
            "{id:?}: boot at {got} s, truly {boot_t} s"
        );
    }
    assert_eq!(c.get("clock_unknown"), 0);
    assert_eq!(c.get("clock_jump"), 0);
    // What arrived before a clock was known was held, not lost: every reading of the
    // base run reached the session here too.
    assert!(c.get("held_for_clock") > 0);
    assert_eq!(c.get("readings"), b.counters.get("readings"));
    // The observer waited while the clocks were learnt: none of them was late.
    assert_eq!(c.get("late_reading"), b.counters.get("late_reading"));
    // The same estimate within 25 % (the bound).
    let (it, _, n) = error_integrals(&truth2, &out, 2);
    assert!(n >= 55, "only {n} shared rows");
    eprintln!("∫‖θ−θ̂‖: booted at 0 {bt:.4}, booted before {it:.4}");
    assert!((it - bt).abs() <= 0.25 * bt, "∫‖θ−θ̂‖ {it} vs {bt}");
}

/// `m` from system `sys` (autopilot component 1) on link `sys − 1`, arriving at
/// `wall_ms`, straight into a session (no sockets).
fn feed_from(session: &mut Session, wall_ms: u64, sys: u8, m: &spillsense::live::MavMessage) {
    use spillsense::live::log::{to_hex, Event};
    session.handle(&Event::Packet {
        wall_ms,
        link: sys as usize - 1,
        verdict: spillsense::live::Verdict::Ok,
        hex: to_hex(&spillsense::live::encode(sys, 1, 0, m, None)),
    });
}

/// `GLOBAL_POSITION_INT` stamped `ms` at local `q` (m).
fn position_msg(
    frame: &spillsense::geo::LocalFrame,
    ms: u32,
    q: [f64; 2],
) -> spillsense::live::MavMessage {
    use mavlink::dialects::ardupilotmega::*;
    let (lat, lon) = frame.to_geodetic(q);
    MavMessage::GLOBAL_POSITION_INT(GLOBAL_POSITION_INT_DATA {
        time_boot_ms: ms,
        lat: (lat * 1e7).round() as i32,
        lon: (lon * 1e7).round() as i32,
        ..Default::default()
    })
}

/// `SYSTEM_TIME`: UTC `unix_s` (s) against the boot clock at `boot_ms`.
fn system_time_msg(unix_s: f64, boot_ms: u32) -> spillsense::live::MavMessage {
    use mavlink::dialects::ardupilotmega::*;
    MavMessage::SYSTEM_TIME(SYSTEM_TIME_DATA {
        time_unix_usec: (unix_s * 1e6).round() as u64,
        time_boot_ms: boot_ms,
    })
}

/// Bad clocks straight into a session: a SYSTEM_TIME without GPS time is ignored, a
/// forged jump is refused and counted, a message before its clock is known is held
/// and taken at its true time once the clock is known.
#[test]
fn clock_bad_input_is_counted_and_never_assimilated_at_a_wrong_time() {
    let s = scenario("clock = \"system_time\"\n");
    let start = spillsense::geo::Epoch::parse("2026-12-15T12:00:00Z")
        .unwrap()
        .unix_seconds;
    let frame = s.geo.as_ref().unwrap().frame();
    let mut session = Session::new(&s, None, 0).unwrap();
    let mut wall = 0;
    let mut feed = |session: &mut Session, m: &spillsense::live::MavMessage| {
        wall += 1;
        feed_from(session, wall, 1, m);
    };
    // Booted 100 s before t = 0: at mission t the stamp is 1000 (t + 100) ms.
    let boot_ms = |t: f64| ((t + 100.0) * 1000.0).round() as u32;
    let st = |t: f64, unix: f64| system_time_msg(unix, boot_ms(t));
    let gpi = position_msg(&frame, boot_ms(0.5), [100.0, 100.0]);
    feed(&mut session, &gpi);
    assert_eq!(session.counters.get("held_for_clock"), 1);
    assert!(
        session.vehicles[0].fixes.is_empty(),
        "not placed before its clock"
    );
    feed(&mut session, &st(0.0, 0.0)); // no GPS time yet
    for t in [1.0, 2.0, 3.0] {
        feed(&mut session, &st(t, start + t));
    }
    assert_eq!(session.counters.get("clocks_known"), 1);
    let fix = session.vehicles[0]
        .fixes
        .back()
        .expect("the held fix, taken");
    assert!((fix.t - 0.5).abs() < 1e-6, "held fix at t = {}", fix.t);
    // A forged SYSTEM_TIME an hour off: refused, and the clock does not move.
    feed(&mut session, &st(4.0, start + 4.0 + 3600.0));
    assert_eq!(session.counters.get("clock_jump"), 1);
    assert!((session.clocks.boot_t((1, 1)).unwrap() + 100.0).abs() < 1e-6);
    // A clock of another component of the same vehicle is its own: still unknown.
    assert_eq!(session.clocks.boot_t((1, 191)), None);
}

/// UAV 2 sits disarmed on deck for the first 60 s, then arms in AUTO: it is not
/// planned for before, the other UAV is planned alone, and UAV 2 joins the plans
/// within one `D_t` of arming.
#[test]
fn a_disarmed_uav_waits_and_joins_within_one_replan_of_arming() {
    let s = for_t_end(90.0, "");
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let opts = FlySimOptions {
        speed: SPEED,
        arm_at: vec![(1, 60.0)],
        ..Default::default()
    };
    let (session, sim) = fly(&s, opts, &out);
    assert!(session.finished);
    let d = log_decisions(&out);
    let plans: Vec<(f64, serde_json::Value)> = d
        .iter()
        .filter(|v| v.get("plans").is_some())
        .map(|v| (v["t"].as_f64().unwrap(), v["uavs"].clone()))
        .collect();
    assert!(!plans.is_empty());
    let d_t = s.costmap.dt_plan;
    for (t, uavs) in &plans {
        if *t < 60.0 {
            assert_eq!(
                uavs,
                &serde_json::json!([0]),
                "t = {t}: planned for a disarmed UAV"
            );
        } else if *t >= 60.0 + d_t {
            assert_eq!(
                uavs,
                &serde_json::json!([0, 1]),
                "t = {t}: UAV 2 armed at 60 s"
            );
        }
    }
    assert!(plans
        .iter()
        .any(|(t, u)| *t <= 60.0 + d_t && *u == serde_json::json!([0, 1])));
    // Each replan before the arming counted UAV 2 as waiting; the mode changes were
    // logged (disarmed AUTO → armed AUTO).
    let waits = d.iter().filter(|v| v.get("waiting").is_some()).count();
    assert!(waits >= 11, "{waits} replans with a waiting UAV");
    let modes: Vec<&serde_json::Value> = d.iter().filter_map(|v| v.get("mode")).collect();
    assert!(modes
        .iter()
        .any(|m| m["uav"] == 1 && m["armed"] == false && m["mode"] == "AUTO.MISSION"));
    assert!(modes.iter().any(|m| m["uav"] == 1 && m["follows"] == true));
    // It flew once armed: missions accepted after 60 s only.
    assert!(sim.missions_accepted[1] >= 4, "{:?}", sim.missions_accepted);
}

/// A vehicle whose mode flaps every second: every change counted and logged, no panic,
/// and it is planned for only at replans that find it in AUTO.
#[test]
fn a_flapping_mode_is_counted_and_planned_only_when_it_follows() {
    use mavlink::dialects::ardupilotmega::*;
    use spillsense::live::log::{to_hex, Event};
    use spillsense::live::{encode, MavMessage, Verdict};
    let s = scenario("");
    let mut session = Session::new(&s, None, 0).unwrap();
    for k in 0..10u32 {
        let (base, custom) = spillsense::live::modes::mode_for(
            MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA,
            MavType::MAV_TYPE_QUADROTOR,
            spillsense::live::CommandMode::Mission,
        );
        let hb = MavMessage::HEARTBEAT(HEARTBEAT_DATA {
            custom_mode: if k % 2 == 0 { custom } else { 6 }, // AUTO, RTL
            mavtype: MavType::MAV_TYPE_QUADROTOR,
            autopilot: MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA,
            base_mode: base | MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED,
            system_status: MavState::MAV_STATE_ACTIVE,
            mavlink_version: 3,
        });
        session.handle(&Event::Packet {
            wall_ms: 1000 * k as u64,
            link: 0,
            verdict: Verdict::Ok,
            hex: to_hex(&encode(1, 1, 0, &hb, None)),
        });
        let r = session.vehicles[0].readiness.as_ref().unwrap();
        assert_eq!(r.follows, k % 2 == 0, "k = {k}: {r:?}");
        assert_eq!(r.mode, if k % 2 == 0 { "AUTO" } else { "RTL" });
    }
    assert_eq!(session.counters.get("mode_changes"), 9);
    // A heartbeat from another component of the same system (a camera) is not the
    // autopilot's.
    let cam = MavMessage::HEARTBEAT(HEARTBEAT_DATA {
        mavtype: MavType::MAV_TYPE_CAMERA,
        autopilot: MavAutopilot::MAV_AUTOPILOT_INVALID,
        ..Default::default()
    });
    session.handle(&Event::Packet {
        wall_ms: 20_000,
        link: 0,
        verdict: Verdict::Ok,
        hex: to_hex(&encode(1, 100, 0, &cam, None)),
    });
    assert_eq!(session.counters.get("mode_changes"), 9);
    assert_eq!(session.vehicles[0].readiness.as_ref().unwrap().mode, "RTL");
}

/// A fleet whose data ends exactly at `t_end`: when the link closes, the observer
/// takes the last `assimilation_lag_s` it held back, reaches `t_end`, and
/// `counters.json` says the run finished; the replay agrees.
#[test]
fn data_that_ends_at_t_end_finishes_the_run() {
    let s = short("", "mission");
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let opts = FlySimOptions {
        speed: SPEED,
        t_stop: Some(s.process.t_end),
        ..Default::default()
    };
    let (session, sim) = fly(&s, opts, &out);
    assert!(
        (sim.t_end - s.process.t_end).abs() < 1e-9,
        "fleet flew to {}",
        sim.t_end
    );
    assert!(session.finished, "observer at {}", session.k_obs_t());
    assert!((session.k_obs_t() - s.process.t_end).abs() < 1e-9);
    let c: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("live/counters.json")).unwrap())
            .unwrap();
    assert_eq!(c["finished"], true, "{c}");
    assert_replays_bit_identically(&out, &dir.path().join("replay"));
}

/// The paper scenario for 60 s with `n` UAVs (2 or 4), each on a connection of its
/// own or all on one (one telemetry radio or router for the fleet).
fn fleet_of(n: usize, shared: bool) -> Scenario {
    let mut s = for_t_end(60.0, "");
    let starts = [
        ([25.0, 25.0], [13.0, 13.0]),
        ([100.0, 100.0], [15.0, 15.0]),
        ([450.0, 50.0], [-13.0, 13.0]),
        ([50.0, 450.0], [13.0, -13.0]),
    ];
    let (u0, v0) = (
        s.uavs[0].clone(),
        s.live.as_ref().unwrap().vehicles[0].clone(),
    );
    s.uavs = starts[..n]
        .iter()
        .map(|&(q0, r0)| {
            let mut u = u0.clone();
            (u.q0, u.r0) = (q0, r0);
            u
        })
        .collect();
    s.live.as_mut().unwrap().vehicles = (0..n)
        .map(|i| {
            let mut v = v0.clone();
            v.system_id = i as u8 + 1;
            let port = if shared { 14551 } else { 14551 + i };
            v.connection = format!("udpin:127.0.0.1:{port}");
            v
        })
        .collect();
    Scenario::from_toml_str(&s.to_toml(), "fleet scenario").expect("valid fleet scenario")
}

/// Two and four vehicles on one connection, told apart by system id: the same
/// estimate as with a connection each (the bound is 25 %; in lockstep the
/// messages are the same, so it is the same run), every vehicle planned for, nobody
/// refused.
#[test]
fn vehicles_sharing_one_connection_fly_as_with_one_each() {
    for n in [2, 4] {
        let dir = tempfile::tempdir().unwrap();
        let mut figures = Vec::new();
        for shared in [false, true] {
            let s = fleet_of(n, shared);
            let out = dir.path().join(format!("shared_{shared}"));
            let truth = dir.path().join(format!("truth_{shared}.csv"));
            let opts = FlySimOptions {
                speed: SPEED,
                truth: Some(truth.clone()),
                ..Default::default()
            };
            let (session, sim) = fly(&s, opts, &out);
            assert!(
                session.finished,
                "{n} UAVs, shared {shared}: {:?}",
                session.counters
            );
            assert_eq!(session.counters.get("unknown_system"), 0);
            for (i, v) in session.vehicles.iter().enumerate() {
                assert!(
                    v.good.is_some(),
                    "{n} UAVs, shared {shared}: UAV {i} has no plan"
                );
                assert!(
                    sim.missions_accepted[i] >= 10,
                    "{:?}",
                    sim.missions_accepted
                );
            }
            let (it, ic, _) = error_integrals(&truth, &out, 2);
            eprintln!("{n} UAVs, shared {shared}: ∫‖θ−θ̂‖ = {it:.4}, ∫‖c−ĉ‖ = {ic:.2}");
            figures.push((it, ic));
        }
        let ((a, b), (c, d)) = (figures[0], figures[1]);
        assert!(
            (c - a).abs() <= 0.25 * a,
            "{n} UAVs: ∫‖θ−θ̂‖ {c} shared vs {a}"
        );
        assert!(
            (d - b).abs() <= 0.25 * b,
            "{n} UAVs: ∫‖c−ĉ‖ {d} shared vs {b}"
        );
    }
}

/// Every UAV position in `timeseries.csv`.
fn positions(out: &Path) -> Vec<[f64; 2]> {
    let ts = csv(&out.join("live/timeseries.csv"));
    let h = &ts[0];
    let xs: Vec<usize> = (0..h.len()).filter(|&j| h[j].starts_with("x_")).collect();
    ts[1..]
        .iter()
        .flat_map(|r| {
            xs.iter()
                .filter_map(|&j| Some([r[j].parse().ok()?, r[j + 1].parse().ok()?]))
                .collect::<Vec<[f64; 2]>>()
        })
        .collect()
}

/// The geofence reaches every vehicle, acknowledged, before its first plan, and no
/// vehicle leaves it; the paper estimate is unchanged by it.
#[test]
fn the_geofence_is_accepted_before_the_first_mission_and_holds() {
    let s = for_t_end(60.0, "fence_margin_m = 5.0\n");
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let opts = FlySimOptions {
        speed: SPEED,
        ..Default::default()
    };
    let (session, sim) = fly(&s, opts, &out);
    assert!(session.finished);
    assert_eq!(sim.fences_accepted, vec![1, 1]);
    assert_eq!(session.counters.get("fences_accepted"), 2);
    let d = log_decisions(&out);
    for uav in 0..2 {
        let fence = d
            .iter()
            .position(|v| v["fence"]["uav"] == uav && v["fence"]["result"]["outcome"] == "accepted")
            .expect("a fence accepted");
        let first_upload = d
            .iter()
            .position(|v| v["upload_start"]["uav"] == uav)
            .expect("a mission upload");
        assert!(
            fence < first_upload,
            "UAV {uav}: fence at {fence}, first mission at {first_upload}"
        );
    }
    let poly = spillsense::live::fence::fence_polygon(&s.grid(), 5.0);
    let ps = positions(&out);
    assert!(ps.len() > 100);
    for q in ps {
        assert!(
            spillsense::live::fence::inside(&poly, q),
            "{q:?} outside the fence"
        );
    }
}

/// An autopilot that refuses the fence gets no plan (counted, logged, retried at each
/// replan): nothing flies unfenced unless `[live].fence = false` says so.
#[test]
fn a_refused_fence_keeps_the_plans_on_the_ground() {
    let dir = tempfile::tempdir().unwrap();
    let opts = FlySimOptions {
        speed: SPEED,
        faults: spillsense::live::sim::autopilot::ReceiverFaults {
            nack_fence: true,
            ..Default::default()
        },
        ..Default::default()
    };
    let s = short("", "mission");
    let out = dir.path().join("fenced");
    let (session, sim) = fly(&s, opts.clone(), &out);
    let c = &session.counters;
    assert!(c.get("fences_failed") >= 6, "{c:?}");
    assert_eq!(c.get("uploads_accepted"), 0);
    assert_eq!(sim.missions_accepted, vec![0, 0]);
    let refused = log_decisions(&out)
        .iter()
        .filter(|v| v["fence"]["result"]["outcome"] == "rejected")
        .count();
    assert!(refused >= 6, "{refused}");
    // Without the fence, the same autopilots fly.
    let s = short("fence = false\n", "mission");
    let (session, sim) = fly(&s, opts, &dir.path().join("unfenced"));
    assert_eq!(session.counters.get("fences_failed"), 0);
    assert!(
        sim.missions_accepted.iter().all(|&m| m >= 5),
        "{:?}",
        sim.missions_accepted
    );
}

/// `export-mission` on a live run directory: the executed sequence per UAV and the
/// paths, read from live's own `plans.csv` and time series, beside live's files.
#[test]
fn export_mission_works_on_a_live_run_directory() {
    let s = short("", "mission");
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let (session, _) = fly(
        &s,
        FlySimOptions {
            speed: SPEED,
            ..Default::default()
        },
        &out,
    );
    assert!(session.finished);
    let files = app::export_run_dir(&out).expect("export-mission on a live directory");
    let names: Vec<String> = files
        .iter()
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    for f in ["uav1.plan", "uav2.plan", "uav1.waypoints", "paths.geojson"] {
        assert!(names.iter().any(|n| n == f), "{f} not in {names:?}");
    }
    // live's own last delivered missions are untouched beside them.
    assert!(out.join("live/uav1.last.plan").is_file());
    let gj: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("live/paths.geojson")).unwrap())
            .unwrap();
    let planned = gj["features"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|f| f["properties"]["sequence"] == "executed")
        .count();
    assert_eq!(planned, 2, "one executed sequence per UAV");
}

/// A vehicle that never sends a usable SYSTEM_TIME holds the observer back for at
/// most `CLOCK_WAIT_MS` of wall time; the other vehicle's data then goes on being
/// assimilated, and the silent clock's messages stay held, never placed.
#[test]
fn a_clock_never_learnt_stops_holding_the_observer_after_its_wait() {
    let s = scenario("clock = \"system_time\"\n");
    let start = spillsense::geo::Epoch::parse("2026-12-15T12:00:00Z")
        .unwrap()
        .unix_seconds;
    let frame = s.geo.as_ref().unwrap().frame();
    let mut session = Session::new(&s, None, 0).unwrap();
    let feed = feed_from;
    let gpi = |ms: u32, q: [f64; 2]| position_msg(&frame, ms, q);
    // Vehicle 1 never has GPS time; vehicle 2 booted at t = 0 and says so. One
    // message each per 100 ms of vehicle time, at 2.5× (40 wall ms apart).
    for k in 0..200u32 {
        let (t, wall) = (k as f64 * 0.1, 40 * k as u64);
        feed(&mut session, wall, 1, &gpi(100 * k, [100.0, 100.0 + t]));
        if k % 10 == 0 {
            feed(&mut session, wall, 2, &system_time_msg(start + t, 100 * k));
        }
        feed(&mut session, wall, 2, &gpi(100 * k, [200.0, 100.0 + t]));
        if wall < spillsense::live::CLOCK_WAIT_MS {
            assert_eq!(
                session.k_obs_t(),
                0.0,
                "the observer waited at wall {wall} ms"
            );
        }
    }
    // 3 s of wall time after the wait: the observer followed vehicle 2's clock.
    assert!(
        session.k_obs_t() > 15.0,
        "observer at {} s",
        session.k_obs_t()
    );
    assert!(
        session.vehicles[0].fixes.is_empty(),
        "vehicle 1 was never placed"
    );
    assert!(session.counters.get("held_for_clock") >= 200);
}

/// Live at real size writes what is new, not everything again: the frames (`n` values
/// each, every `D_t`) are appended to `frames.jsonl` a whole line at a time and never
/// rewritten, `fields.json` holds everything but the frames, `estimate.csv` grows by
/// whole appended rows, and both end with exactly what `replay` writes at once (checked
/// byte for byte by the replay). The session's largest single write is one file at one
/// time, less than the run's frames together.
#[test]
fn large_files_are_written_when_they_change_and_rows_appended() {
    let s = short("", "mission");
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let opts = FlySimOptions {
        speed: 1.0, // writes every 0.5 s of vehicle time, frames every D_t = 5 s
        t_stop: Some(s.process.t_end),
        ..Default::default()
    };
    let n = s.grid().n_states();
    let mut ls = Lockstep::new(&s, &opts, &LiveOptions::default(), &out).unwrap();
    let (mut writes, mut frames_seen) = (0, Vec::<String>::new());
    let mut rows_seen = Vec::new();
    let mut header_max = 0;
    loop {
        let r = ls.step().unwrap();
        if r.wrote {
            writes += 1;
            let f = std::fs::read_to_string(out.join("live/frames.jsonl")).unwrap();
            // Appended only: what was there before is a prefix of what is there now.
            if let Some(prev) = frames_seen.last() {
                assert!(f.starts_with(prev.as_str()), "frames.jsonl was rewritten");
            }
            assert!(
                f.is_empty() || f.ends_with('\n'),
                "frames.jsonl ends inside a line"
            );
            if frames_seen.last() != Some(&f) {
                frames_seen.push(f);
            }
            let h = std::fs::read_to_string(out.join("live/fields.json")).unwrap();
            let doc: serde_json::Value = serde_json::from_str(&h).unwrap();
            assert!(doc.get("frames").is_none(), "frames inside fields.json");
            header_max = header_max.max(h.len());
            let e = std::fs::read_to_string(out.join("live/estimate.csv")).unwrap();
            assert!(e.ends_with('\n'), "estimate.csv ends inside a row");
            for (k, line) in e.lines().enumerate() {
                assert_eq!(
                    line.split(',').count(),
                    n + 1,
                    "row {k} of estimate.csv is cut"
                );
            }
            rows_seen.push(e.lines().count());
        }
        if r.done {
            break;
        }
    }
    let (session, _) = ls.finish().unwrap();
    // The last frame (at t_end) comes with the final write, appended as well.
    let f = std::fs::read_to_string(out.join("live/frames.jsonl")).unwrap();
    assert!(
        f.starts_with(frames_seen.last().unwrap().as_str()),
        "frames.jsonl was rewritten"
    );
    frames_seen.push(f);
    let frames: Vec<usize> = frames_seen.iter().map(|f| f.lines().count()).collect();
    let longest_line = frames_seen
        .last()
        .unwrap()
        .lines()
        .map(|l| l.len() + 1)
        .max()
        .unwrap();
    let (largest, largest_file) = session.largest_write();
    println!(
        "{writes} writes; frames.jsonl grew {} times to {frames:?} frames; one frame's line \
         ≤ {longest_line} B, fields.json ≤ {header_max} B; largest write {largest} B ({}); \
         estimate.csv rows {rows_seen:?}",
        frames.len(),
        largest_file
    );
    // A frame every D_t from 0 to t_end.
    let expected = (s.process.t_end / s.costmap.dt_plan).round() as usize + 1;
    assert_eq!(*frames.last().unwrap(), expected, "{frames:?}");
    assert!(frames.windows(2).all(|w| w[1] > w[0]), "{frames:?}");
    assert!(writes > 2 * frames.len(), "{writes} writes");
    // The largest write is one of the run's files at one time, never the frames of the
    // run together: at most a frame's line, the header, or a small file.
    let all_frames = frames_seen.last().unwrap().len();
    assert!(
        largest < all_frames,
        "largest write {largest} B ≥ all frames {all_frames} B"
    );
    assert!(rows_seen.windows(2).all(|w| w[1] >= w[0]), "{rows_seen:?}");
    assert_replays_bit_identically(&out, &dir.path().join("replay"));
}

/// The map shows each vehicle's state now: a UAV kept disarmed on deck for the whole
/// run is "waiting" in `/api/state` with the mode it reports, the other "flying".
#[cfg(feature = "serve")]
#[test]
fn the_map_shows_a_waiting_vehicle() {
    let s = for_t_end(20.0, "");
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let opts = FlySimOptions {
        speed: SPEED,
        arm_at: vec![(1, 1000.0)],
        ..Default::default()
    };
    fly(&s, opts, &out);
    let h = spillsense::serve::spawn(
        out.clone(),
        spillsense::serve::ServeSettings {
            addr: std::net::SocketAddr::from(([127, 0, 0, 1], 0)),
            coastline: None,
        },
    )
    .unwrap();
    let body = ureq::get(format!("{}api/state", h.url()))
        .call()
        .unwrap()
        .body_mut()
        .read_to_string()
        .unwrap();
    let v: serde_json::Value = serde_json::from_str(&body).unwrap();
    let uavs = v["uavs"].as_array().unwrap();
    assert_eq!(uavs[0]["status_now"], "flying", "{body}");
    assert_eq!(uavs[1]["status_now"], "waiting", "{body}");
    assert!(uavs[1]["mode_now"].is_string(), "{body}");
}

/// At `--speed 10` a plan's 100–300 ms of wall latency is 1–3 s of vehicle time. Two
/// guided UAVs at constant velocity fed straight into a session (no sockets), each
/// replan taking 200 ms of wall time (the telemetry of those 2 s of vehicle time read
/// when it ends): from the second replan on, every first leg starts at the session
/// clock plus the lead, ρ · 200 ms = 2 s (ρ = 5 s of vehicle time per 500 wall ms
/// between boundaries), from the UAV's position then. Exact up to the lat/lon
/// rounding of the messages (1e-7° ≈ 1 cm) and the ms rounding of the stamps.
#[test]
fn guided_plans_start_where_the_uav_will_be_when_they_arrive() {
    use mavlink::dialects::ardupilotmega::*;
    let s = short("fence = false\n", "guided");
    let frame = s.geo.as_ref().unwrap().frame();
    let mut session = Session::new(&s, None, 0).unwrap();
    let q0 = [[60.0, 60.0], [300.0, 100.0]];
    let v = [[4.0, 3.0], [-3.0, 4.0]]; // m/s east, north
    let at = |i: usize, t: f64| [q0[i][0] + v[i][0] * t, q0[i][1] + v[i][1] * t];
    let (flags, custom) = spillsense::live::modes::mode_for(
        MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA,
        MavType::MAV_TYPE_QUADROTOR,
        spillsense::live::CommandMode::Guided,
    );
    let heartbeat = MavMessage::HEARTBEAT(HEARTBEAT_DATA {
        custom_mode: custom,
        mavtype: MavType::MAV_TYPE_QUADROTOR,
        autopilot: MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA,
        base_mode: flags | MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED,
        system_status: MavState::MAV_STATE_ACTIVE,
        mavlink_version: 3,
    });
    let fix = |i: usize, t: f64| {
        let (lat, lon) = frame.to_geodetic(at(i, t));
        let en = frame.velocity_to_east_north(lat, lon, v[i]);
        MavMessage::GLOBAL_POSITION_INT(GLOBAL_POSITION_INT_DATA {
            time_boot_ms: (t * 1000.0).round() as u32,
            lat: (lat * 1e7).round() as i32,
            lon: (lon * 1e7).round() as i32,
            vx: (en[1] * 100.0).round() as i16,
            vy: (en[0] * 100.0).round() as i16,
            ..Default::default()
        })
    };
    let mut busy_until = 0u64; // wall ms the last replan ended
    let mut replans: Vec<f64> = Vec::new(); // the session clock at each replan
    let mut checked = 0;
    for step in 0..=250 {
        let t = step as f64 * 0.1;
        let wall = ((t * 100.0).round() as u64).max(busy_until);
        for sys in [1u8, 2] {
            if step % 10 == 0 {
                feed_from(&mut session, wall, sys, &heartbeat);
            }
            feed_from(&mut session, wall, sys, &fix(sys as usize - 1, t));
        }
        if session.latency.len() > replans.len() {
            replans.push(session.clock_t);
            busy_until = wall + 200;
            if replans.len() >= 2 {
                for (i, veh) in session.vehicles.iter().enumerate() {
                    let g = veh.good.as_ref().expect("a guided plan");
                    let (ts, qs) = g.leg_start;
                    let lead = ts - session.clock_t;
                    assert!((lead - 2.0).abs() < 1e-6, "UAV {i}: lead {lead} s");
                    let want = at(i, ts);
                    let d = ((qs[0] - want[0]).powi(2) + (qs[1] - want[1]).powi(2)).sqrt();
                    assert!(
                        d < 0.05,
                        "UAV {i}: leg starts {d} m from where it is at {ts}"
                    );
                }
                checked += 1;
            }
        }
    }
    assert!(checked >= 4, "{checked} replans checked ({replans:?})");
}

/// A swath scanner over MAVLink: fly-sim sends each sample's five readings as `OIL0` …
/// `OIL4` (left to right across the track), live places each across the track at the
/// reported velocity (`live::live_footprint`), and the estimate is the closed loop's
/// with the same sensor, up to what live does differently by design (the test above),
/// and replays bit-identically. Measured over 120 s: ∫‖θ−θ̂‖ 1.3104 and ∫‖c−ĉ‖ 33.63
/// against the closed loop's 1.3308 and 33.80 (−1.5 %, −0.5 %), the point sensor's
/// closed loop 61.82: the 5 % bound of the point test holds the one and refuses the
/// other.
#[test]
fn a_swath_scanner_flies_live_as_in_the_closed_loop() {
    let mut s = for_t_end(120.0, "");
    s.sensing.model = spillsense::sensing::SensorModel::Swath;
    s.sensing.swath_m = Some(100.0);
    s.sensing.swath_samples = Some(5);
    s.validate().expect("a valid swath scenario");
    let (dir, out, truth, session, sim) = fly_with_truth(&s);
    // Every reading the fleet sent is one live took as a swath reading: none is an
    // unknown name, none out of order (five share each sample's time).
    let sent: usize = sim.readings_sent.iter().sum();
    eprintln!("readings sent {sent}; {:?}", session.counters);
    assert_eq!(session.counters.get("readings") as usize, sent);
    assert_eq!(session.counters.get("other_named_value"), 0);
    assert_eq!(session.counters.get("reading_out_of_order"), 0);
    // Two UAVs, 10 samples a second over 123 s of flight (t_stop = t_end + 3 s), five
    // readings each, less those across the domain's edge: at least 4 of the 5 on
    // average.
    assert!(sent >= 2 * 1230 * 4, "{sent} readings");
    let (it, ic, n) = error_integrals(&truth, &out, 2);
    assert!(n >= 110, "only {n} shared rows");
    let run = app::run_one(&s, StrategyKind::Adaptive, &RunOptions::default(), None).unwrap();
    let (rt, rc) = (
        run.summary.theta_error_integral,
        run.summary.concentration_error_integral,
    );
    eprintln!("live swath: ∫‖θ−θ̂‖ = {it:.4}, ∫‖c−ĉ‖ = {ic:.2}; run: {rt:.4}, {rc:.2}");
    assert_within_5_percent((it, ic), (rt, rc));
    // The bound tells the sensors apart: the point sensor's closed loop on the same
    // scenario is outside it (so a live that read one point per UAV would fail).
    let mut point = s.clone();
    point.sensing.model = spillsense::sensing::SensorModel::Point;
    point.sensing.swath_m = None;
    point.sensing.swath_samples = None;
    let p = app::run_one(&point, StrategyKind::Adaptive, &RunOptions::default(), None).unwrap();
    let pc = p.summary.concentration_error_integral;
    eprintln!("point sensor's run: ∫‖c−ĉ‖ = {pc:.2}");
    assert!((ic - pc).abs() > 0.05 * pc, "live {ic} vs point run {pc}");
    assert_replays_bit_identically(&out, &dir.path().join("replay"));
}
