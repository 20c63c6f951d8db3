//! `spillsense serve` without a browser: the server on 127.0.0.1:0 over a short
//! simulated `compare` (adaptive and static, 10 s of the paper scenario), checked
//! against the run's files read independently (csv, serde_json), the 4xx answers to
//! bad requests, path traversal in every spelling, a symlink out of the run
//! directory, live reload with Server-Sent Events, and shutdown on drop.
#![cfg(feature = "serve")]
use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

use serde_json::Value;
use spillsense::app;
use spillsense::scenario::{Scenario, StrategyKind};
use spillsense::serve::{spawn, ServeSettings};

const T_END: f64 = 10.0;

/// How long a test waits for something the server does on its own (an event, a
/// reload, a shutdown) before it fails. A wait ends as soon as the condition holds, so
/// this is generous on purpose: a loaded machine (a build beside the tests) must not
/// fail a test that would pass given time.
const PATIENCE: Duration = Duration::from_secs(60);

fn scenario() -> Scenario {
    let mut s = Scenario::paper();
    s.process.t_end = T_END;
    s.process.snapshot_times = vec![0.0, T_END];
    s
}

/// One run for every test: `<tmp>/run` (the run directory) beside `<tmp>/secret.txt`.
fn run_dir() -> &'static Path {
    static DIR: OnceLock<(tempfile::TempDir, PathBuf)> = OnceLock::new();
    let (_, p) = DIR.get_or_init(|| {
        let tmp = tempfile::tempdir().unwrap();
        let out = tmp.path().join("run");
        app::compare(
            &scenario(),
            &out,
            &[StrategyKind::Adaptive, StrategyKind::Static],
            false,
        )
        .unwrap();
        std::fs::write(tmp.path().join("secret.txt"), "TOP-SECRET-OUTSIDE-DIR").unwrap();
        (tmp, out)
    });
    p
}

fn settings() -> ServeSettings {
    ServeSettings {
        addr: SocketAddr::from(([127, 0, 0, 1], 0)),
        coastline: None,
    }
}

fn agent() -> ureq::Agent {
    ureq::Agent::config_builder()
        .http_status_as_error(false)
        .timeout_global(Some(Duration::from_secs(20)))
        .build()
        .into()
}

/// `(status, JSON body)` of `GET url`.
fn get(url: &str) -> (u16, Value) {
    let mut r = agent().get(url).call().unwrap();
    let status = r.status().as_u16();
    let text = r.body_mut().read_to_string().unwrap();
    let v = serde_json::from_str(&text).unwrap_or_else(|e| panic!("{url}: {e}: {text}"));
    (status, v)
}

/// Send `request` in one write and return every byte the server answers until it
/// closes the connection. The server may answer a bad request before it has read all
/// of it and then close, so a `Broken pipe` or `Connection reset` on the write or the
/// read is part of the exchange, not a failure: the caller asserts on the bytes
/// received (bytes that arrived before a reset are still read).
fn exchange(s: &mut TcpStream, request: &str) -> Vec<u8> {
    let _ = s.write_all(request.as_bytes());
    let mut out = Vec::new();
    // `read_to_end` keeps what it read before an error (a reset, or the read timeout).
    let _ = s.read_to_end(&mut out);
    out
}

/// The raw response to a hand-written request (clients normalise paths; this does not).
fn raw(addr: SocketAddr, request_line: &str) -> String {
    let mut s = TcpStream::connect(addr).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(30))).unwrap();
    let request = format!("{request_line}\r\nHost: {addr}\r\nConnection: close\r\n\r\n");
    String::from_utf8_lossy(&exchange(&mut s, &request)).into_owned()
}

fn status_of(response: &str) -> u16 {
    response
        .split_whitespace()
        .nth(1)
        .and_then(|c| c.parse().ok())
        .unwrap_or_else(|| panic!("no status line in {response:?}"))
}

/// A strategy's `timeseries.csv` by column name, read with the csv crate.
fn csv_columns(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let mut rd = csv::Reader::from_path(path).unwrap();
    let h: Vec<String> = rd.headers().unwrap().iter().map(String::from).collect();
    let rows = rd
        .records()
        .map(|r| r.unwrap().iter().map(String::from).collect())
        .collect();
    (h, rows)
}

fn col(h: &[String], rows: &[Vec<String>], name: &str) -> Vec<f64> {
    let c = h.iter().position(|x| x == name).unwrap();
    rows.iter().map(|r| r[c].parse().unwrap()).collect()
}

fn f64s(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap_or_else(|| panic!("not an array: {v}"))
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

#[test]
fn meta_state_and_series_serve_what_the_run_wrote() {
    let dir = run_dir();
    let s = scenario();
    let h = spawn(dir.to_path_buf(), settings()).unwrap();
    let base = h.url();
    assert!(h.addr().ip().is_loopback());

    let (st, meta) = get(&format!("{base}api/meta"));
    assert_eq!(st, 200, "{meta}");
    let names: Vec<&str> = meta["strategies"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x["name"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["adaptive", "static"]);
    assert_eq!(meta["n_uavs"], s.uavs.len());
    assert_eq!(meta["grid"]["nx"], s.grid.nx);
    assert_eq!(meta["grid"]["ny"], s.grid.ny);
    assert_eq!(meta["grid"]["h"], s.grid.h);
    assert_eq!(meta["horizon_steps"], s.costmap.steps);
    assert_eq!(meta["truth_known"], true);
    let (hd, rows) = csv_columns(&dir.join("adaptive/timeseries.csv"));
    let t_csv = col(&hd, &rows, "t");
    assert_eq!(f64s(&meta["strategies"][0]["times"]), t_csv);
    // Fields every D_t from 0 to T_END.
    let d_t = s.costmap.dt_plan;
    let ft = f64s(&meta["strategies"][0]["field_times"]);
    assert_eq!(ft.len(), (T_END / d_t).round() as usize + 1, "{ft:?}");
    for (k, t) in ft.iter().enumerate() {
        // The clock sums steps of 0.1 s; the files keep whole ns.
        assert!((t - k as f64 * d_t).abs() < 1e-6, "{ft:?}");
    }

    // The state at t = 5 s, against fields.json, timeseries.csv and plans.csv.
    let fields = spillsense::rundir::read_fields(&dir.join("adaptive")).unwrap();
    // On disk the frames are in frames.jsonl, one per line, none in fields.json.
    let header: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("adaptive/fields.json")).unwrap())
            .unwrap();
    assert!(header.get("frames").is_none(), "frames inside fields.json");
    let lines = std::fs::read_to_string(dir.join("adaptive/frames.jsonl")).unwrap();
    assert_eq!(lines.lines().count(), ft.len());
    let (st, state) = get(&format!("{base}api/state?strategy=adaptive&t=5"));
    assert_eq!(st, 200, "{state}");
    assert_eq!(state["t_requested"], 5.0);
    let k = t_csv.iter().position(|&t| (t - 5.0).abs() < 1e-6).unwrap();
    assert_eq!(state["t"].as_f64().unwrap(), t_csv[k]);
    let frame = serde_json::to_value(
        fields
            .frames
            .iter()
            .find(|f| (f.t - 5.0).abs() < 1e-6)
            .unwrap(),
    )
    .unwrap();
    assert_eq!(state["field_t"], frame["t"]);
    for name in ["estimate", "std_error", "concentration", "chi3"] {
        assert_eq!(
            f64s(&state["fields"][name]),
            f64s(&frame[name]),
            "field {name}"
        );
        assert_eq!(f64s(&frame[name]).len(), s.grid.nx * s.grid.ny);
    }
    let uavs = state["uavs"].as_array().unwrap();
    assert_eq!(uavs.len(), s.uavs.len());
    for (i, u) in uavs.iter().enumerate() {
        let x = col(&hd, &rows, &format!("x_{}", i + 1));
        let y = col(&hd, &rows, &format!("y_{}", i + 1));
        assert_eq!(f64s(&u["position"]), [x[k], y[k]]);
        assert_eq!(u["trail"].as_array().unwrap().len(), k + 1);
    }
    let plans = app::read_plans(&dir.join("adaptive/plans.csv")).unwrap();
    let (tp, areas) = plans.iter().rev().find(|(t, _)| *t <= 5.0 + 1e-9).unwrap();
    assert_eq!(state["plan"]["t"].as_f64().unwrap(), *tp);
    let served: Vec<Vec<(usize, usize)>> =
        serde_json::from_value(state["plan"]["areas"].clone()).unwrap();
    assert_eq!(&served, areas);
    assert_eq!(served[0].len(), s.costmap.steps, "N_H areas per UAV");
    let sources = state["sources"].as_array().unwrap();
    assert_eq!(sources.len(), s.sources.len());
    for (src, spec) in sources.iter().zip(&s.sources) {
        assert_eq!(src["name"], spec.name.as_str());
    }

    // A time between records serves the record before it; no time, the newest.
    let (_, between) = get(&format!("{base}api/state?strategy=adaptive&t=7.3"));
    let k7 = t_csv.iter().position(|&t| (t - 7.0).abs() < 1e-6).unwrap();
    assert_eq!(between["t"].as_f64().unwrap(), t_csv[k7]);
    assert_eq!(between["t_requested"], 7.3);
    let (_, newest) = get(&format!("{base}api/state?strategy=static"));
    assert_eq!(newest["t"].as_f64().unwrap(), *t_csv.last().unwrap());
    assert!(newest["t_requested"].is_null());
    assert!(newest["plan"].is_null(), "static sensors make no plans");

    // The series, against timeseries.csv.
    let (st, series) = get(&format!("{base}api/series?strategy=adaptive"));
    assert_eq!(st, 200);
    assert_eq!(f64s(&series["t"]), t_csv);
    for i in 0..s.sources.len() {
        let name = format!("theta_hat_{}", i + 1);
        assert_eq!(f64s(&series["theta_hat"][i]), col(&hd, &rows, &name));
        let sd = f64s(&series["theta_std"][i]);
        assert_eq!(sd.len(), t_csv.len());
        // σ starts at the prior and can only shrink as information accumulates.
        let prior = s.costmap.prior_theta_variance.sqrt();
        assert!((sd[0] - prior).abs() < 1e-12, "{sd:?}");
        assert!(sd.windows(2).all(|w| w[1] <= w[0] + 1e-12), "{sd:?}");
    }
    assert_eq!(
        f64s(&series["c_error_norm"]),
        col(&hd, &rows, "c_error_norm")
    );
    assert_eq!(series["plans"].as_array().unwrap().len(), plans.len());

    // The page and its assets.
    let r = raw(h.addr(), "GET / HTTP/1.1");
    assert_eq!(status_of(&r), 200);
    assert!(r.contains("<canvas id=\"heatmap\""));
    for a in ["/app.js", "/charts.js", "/style.css"] {
        assert_eq!(
            status_of(&raw(h.addr(), &format!("GET {a} HTTP/1.1"))),
            200,
            "{a}"
        );
    }
}

/// `GET /api/snapshot.png`: a PNG of the figures' heat-map size (760 × 640) that shows
/// the field (many colours), and another picture at another time.
#[test]
fn a_snapshot_is_a_png_of_the_view_at_its_time() {
    let h = spawn(run_dir().to_path_buf(), settings()).unwrap();
    let png = |q: &str| {
        let mut r = agent()
            .get(format!("{}api/snapshot.png?{q}", h.url()))
            .call()
            .unwrap();
        assert_eq!(r.status().as_u16(), 200, "{q}");
        let ct = r
            .headers()
            .get("content-type")
            .unwrap()
            .to_str()
            .unwrap()
            .to_string();
        assert_eq!(ct, "image/png", "{q}");
        let bytes = r.body_mut().read_to_vec().unwrap();
        image::load_from_memory_with_format(&bytes, image::ImageFormat::Png)
            .unwrap_or_else(|e| panic!("{q}: not a PNG: {e}"))
            .to_rgb8()
    };
    let end = png("strategy=adaptive&field=estimate");
    assert_eq!(end.dimensions(), (760, 640));
    let colours: std::collections::HashSet<[u8; 3]> = end.pixels().map(|p| p.0).collect();
    assert!(
        colours.len() > 50,
        "{} colours: a flat picture",
        colours.len()
    );
    let early = png(&format!(
        "strategy=adaptive&field=estimate&t={}",
        T_END / 2.0
    ));
    assert_ne!(
        early.as_raw(),
        end.as_raw(),
        "the picture does not follow t"
    );
    // The truth's fields of a simulated run are there too.
    png("strategy=static&field=chi3");
}

#[test]
fn bad_requests_get_4xx_with_a_message() {
    let h = spawn(run_dir().to_path_buf(), settings()).unwrap();
    let base = h.url();
    for (q, want, says) in [
        ("api/state?t=1e9", 404, "unknown time"),
        ("api/state?t=-1", 404, "unknown time"),
        ("api/state?t=abc", 400, "malformed query"),
        ("api/state?t=NaN", 400, "not a finite time"),
        ("api/state?t=5&t=6", 400, "malformed query"),
        ("api/state?when=5", 400, "unknown field"),
        ("api/state?strategy=nope", 404, "unknown strategy `nope`"),
        ("api/series?strategy=../static", 404, "unknown strategy"),
        ("api/meta?strategy=", 404, "unknown strategy"),
        ("api/coastline", 404, "no coastline"),
        ("api/snapshot.png?field=nope", 400, "unknown field `nope`"),
        ("api/snapshot.png?t=1e9", 404, "unknown time"),
        ("api/snapshot.png?strategy=nope", 404, "unknown strategy"),
        ("api/nothing", 404, "no such page"),
    ] {
        let (st, body) = get(&format!("{base}{q}"));
        assert_eq!(st, want, "{q}: {body}");
        let msg = body["error"]
            .as_str()
            .unwrap_or_else(|| panic!("{q}: {body}"));
        assert!(msg.contains(says), "{q}: {msg}");
    }
}

#[test]
fn nothing_outside_the_run_directory_is_ever_served() {
    let dir = run_dir();
    let h = spawn(dir.to_path_buf(), settings()).unwrap();
    for target in [
        "/../../etc/passwd",
        "/../secret.txt",
        "/%2e%2e/secret.txt",
        "/%2e%2e%2fsecret.txt",
        "/..%2fsecret.txt",
        "/..%2f..%2f..%2fetc%2fpasswd",
        "/%252e%252e%252fsecret.txt",
        "/..\\secret.txt",
        "/adaptive/../../secret.txt",
        "/adaptive/fields.json",
        "/etc/passwd",
        "//etc/passwd",
        "/api/../../secret.txt",
        "/api/state/../../../secret.txt",
        "http://127.0.0.1/../secret.txt",
        "/api/series?strategy=..%2f..%2fsecret.txt",
        "/api/series?strategy=%2Fetc%2Fpasswd",
    ] {
        let r = raw(h.addr(), &format!("GET {target} HTTP/1.1"));
        let code = status_of(&r);
        assert!((400..500).contains(&code), "{target}: {code}\n{r}");
        assert!(
            !r.contains("TOP-SECRET") && !r.contains("root:"),
            "{target}: {r}"
        );
    }
    // Not HTTP at all: no panic, a 400 or a closed connection, and the server lives on.
    let r = raw(h.addr(), "GARBAGE / \u{1}\u{2}");
    assert!(r.is_empty() || (400..500).contains(&status_of(&r)), "{r}");
    assert_eq!(get(&format!("{}api/meta", h.url())).0, 200);

    // A strategy folder that is a symlink out of the run directory is refused.
    #[cfg(unix)]
    {
        let tmp = tempfile::tempdir().unwrap();
        let outside = tmp.path().join("outside");
        std::fs::create_dir(&outside).unwrap();
        std::fs::copy(
            dir.join("static/timeseries.csv"),
            outside.join("timeseries.csv"),
        )
        .unwrap();
        let run = tmp.path().join("run");
        std::fs::create_dir(&run).unwrap();
        std::os::unix::fs::symlink(&outside, run.join("evil")).unwrap();
        let e = spawn(run.clone(), settings())
            .err()
            .expect("a symlink out of DIR");
        assert!(e.to_string().contains("outside the run directory"), "{e}");
        // So is one file of a strategy folder that links out.
        std::fs::remove_file(run.join("evil")).unwrap();
        std::fs::create_dir(run.join("static")).unwrap();
        for f in ["timeseries.csv", "plans.csv", "frames.jsonl"] {
            std::fs::copy(dir.join("static").join(f), run.join("static").join(f)).unwrap();
        }
        std::fs::copy(dir.join("static/fields.json"), outside.join("fields.json")).unwrap();
        std::os::unix::fs::symlink(outside.join("fields.json"), run.join("static/fields.json"))
            .unwrap();
        let e = spawn(run, settings())
            .err()
            .expect("a file symlink out of DIR");
        assert!(
            e.to_string()
                .contains("fields.json leads outside the run directory"),
            "{e}"
        );
    }
}

/// Read from `s` until `needle` appears (or fail after `timeout`).
fn read_until(s: &mut TcpStream, buf: &mut String, needle: &str, timeout: Duration) {
    let t0 = Instant::now();
    let mut chunk = [0u8; 4096];
    while !buf.contains(needle) {
        assert!(
            t0.elapsed() < timeout,
            "no `{needle}` within {timeout:?}: {buf}"
        );
        match s.read(&mut chunk) {
            Ok(0) => panic!("the stream closed before `{needle}`: {buf}"),
            Ok(n) => buf.push_str(&String::from_utf8_lossy(&chunk[..n])),
            Err(e)
                if e.kind() == std::io::ErrorKind::WouldBlock
                    || e.kind() == std::io::ErrorKind::TimedOut => {}
            Err(e) => panic!("{e}"),
        }
    }
}

#[test]
fn a_writer_in_the_run_directory_drives_server_sent_events_and_drop_stops() {
    // A copy of the run directory, which this test writes into.
    let tmp = tempfile::tempdir().unwrap();
    let run = tmp.path().join("live");
    std::fs::create_dir_all(run.join("static")).unwrap();
    for f in ["timeseries.csv", "fields.json", "frames.jsonl", "plans.csv"] {
        std::fs::copy(run_dir().join("static").join(f), run.join("static").join(f)).unwrap();
    }
    let h = spawn(run.clone(), settings()).unwrap();
    let addr = h.addr();
    let mut s = TcpStream::connect(addr).unwrap();
    s.set_read_timeout(Some(Duration::from_millis(200)))
        .unwrap();
    // One write: the request is whole in the server's buffer before it answers.
    s.write_all(format!("GET /api/events HTTP/1.1\r\nHost: {addr}\r\n\r\n").as_bytes())
        .unwrap();
    let mut buf = String::new();
    read_until(&mut s, &mut buf, "event: hello", PATIENCE);
    assert!(buf.contains("text/event-stream"), "{buf}");

    // Another strategy appears, written atomically (a folder renamed into place).
    let staging = tmp.path().join(".staging");
    std::fs::create_dir(&staging).unwrap();
    for f in ["timeseries.csv", "fields.json", "frames.jsonl", "plans.csv"] {
        std::fs::copy(run_dir().join("adaptive").join(f), staging.join(f)).unwrap();
    }
    std::fs::rename(&staging, run.join("adaptive")).unwrap();
    // The server polls every 250 ms; the wait ends as soon as the event is there.
    read_until(&mut s, &mut buf, "event: update", PATIENCE);
    let (_, meta) = get(&format!("{}api/meta", h.url()));
    assert_eq!(meta["strategies"].as_array().unwrap().len(), 2, "{meta}");
    assert_eq!(meta["version"], 1);

    // A broken file keeps the last good state and says why.
    std::fs::write(run.join("adaptive/fields.json"), "{ not json").unwrap();
    let t0 = Instant::now();
    loop {
        let (_, meta) = get(&format!("{}api/meta", h.url()));
        if let Some(e) = meta["reload_error"].as_str() {
            assert!(e.contains("fields.json"), "{e}");
            assert_eq!(meta["strategies"].as_array().unwrap().len(), 2);
            break;
        }
        assert!(t0.elapsed() < PATIENCE, "no reload error: {meta}");
        std::thread::sleep(Duration::from_millis(100));
    }

    // Dropping the handle stops the server, even with the event stream open: the drop
    // returns (it joins the server's thread, so its listener is gone), and the server
    // ends the open stream. (Connecting to the old port again would prove nothing: by
    // then another test may have been given that port.)
    let (done_tx, done_rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        drop(h);
        let _ = done_tx.send(());
    });
    assert!(
        done_rx.recv_timeout(PATIENCE).is_ok(),
        "dropping the handle did not stop the server within {PATIENCE:?} (its grace is 2 s)"
    );
    assert!(
        stream_ends(&mut s, PATIENCE),
        "the event stream stayed open"
    );
}

/// Whether the server closes `s` (end of stream or a reset) within `timeout`; bytes
/// still in flight are read and dropped.
fn stream_ends(s: &mut TcpStream, timeout: Duration) -> bool {
    let t0 = Instant::now();
    let mut chunk = [0u8; 4096];
    while t0.elapsed() < timeout {
        match s.read(&mut chunk) {
            Ok(0) => return true,
            Ok(_) => {}
            Err(e)
                if e.kind() == std::io::ErrorKind::WouldBlock
                    || e.kind() == std::io::ErrorKind::TimedOut
                    || e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(_) => return true,
        }
    }
    false
}

#[test]
fn a_directory_that_is_not_a_run_is_refused_with_its_name() {
    let tmp = tempfile::tempdir().unwrap();
    let e = spillsense::serve::serve_blocking(tmp.path().to_path_buf(), settings(), |_| {})
        .unwrap_err()
        .to_string();
    assert!(e.contains("no <strategy>/timeseries.csv"), "{e}");
    // `spawn` (the door of `live`) takes an empty directory: 404 until a run appears.
    let h = spawn(tmp.path().to_path_buf(), settings()).unwrap();
    let (st, body) = get(&format!("{}api/meta", h.url()));
    assert_eq!(st, 404, "{body}");
    assert!(body["error"].as_str().unwrap().contains("no strategy yet"));
    drop(h);
    let missing = tmp.path().join("missing");
    let e = spawn(missing, settings()).err().unwrap().to_string();
    assert!(e.contains("missing"), "{e}");
    let e = spawn(
        run_dir().to_path_buf(),
        ServeSettings {
            coastline: Some(tmp.path().join("coast.geojson")),
            ..settings()
        },
    )
    .err()
    .unwrap()
    .to_string();
    assert!(e.contains("not georeferenced"), "{e}");
}
