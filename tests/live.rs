//! `live` against `fly-sim` on 127.0.0.1, both in this process (threads), at 10× real
//! time: the paper scenario with the point sensor, two UAVs, 300 s of vehicle time.
use std::collections::BTreeMap;
use std::net::UdpSocket;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

use spillsense::app;
use spillsense::live::sim::{fly_sim, FlySimOptions, FlySimReport};
use spillsense::live::{run_live, LiveOptions, Session};
use spillsense::scenario::{Scenario, StrategyKind};
use spillsense::simulation::RunOptions;

/// Vehicle seconds per wall second. Planning takes 0.1–0.3 s of wall time (test
/// profile, shared 2-core machine), i.e. 1–3 s of vehicle time at this speed.
const SPEED: f64 = 10.0;

fn free_port() -> u16 {
    UdpSocket::bind("127.0.0.1:0")
        .and_then(|s| s.local_addr())
        .map(|a| a.port())
        .expect("a free UDP port on 127.0.0.1")
}

/// The shipped live scenario on fresh ports (tests run in parallel).
fn scenario(extra: &str) -> Scenario {
    let text = std::fs::read_to_string("scenarios/live/paper.toml").expect("scenario");
    let text = text
        .replace("127.0.0.1:14551", &format!("127.0.0.1:{}", free_port()))
        .replace("127.0.0.1:14552", &format!("127.0.0.1:{}", free_port()));
    let text = text.replace("[live]\n", &format!("[live]\n{extra}"));
    Scenario::from_toml_str(&text, "live test scenario").expect("valid scenario")
}

/// Run live (this thread) against fly-sim (another thread).
fn fly(s: &Scenario, opts: FlySimOptions, out: &Path) -> (Session, FlySimReport) {
    let stop = AtomicBool::new(false);
    std::thread::scope(|sc| {
        let live = sc.spawn(|| run_live(s, out, &LiveOptions::default(), &AtomicBool::new(false)));
        // Let live bind its sockets first (sends to an unbound port are lost).
        std::thread::sleep(std::time::Duration::from_millis(300));
        let sim = sc.spawn(|| fly_sim(s, &opts, &stop));
        let session = live.join().expect("live thread").expect("live run");
        stop.store(true, std::sync::atomic::Ordering::Relaxed);
        let report = sim.join().expect("sim thread").expect("fly-sim run");
        (session, report)
    })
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
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let truth = dir.path().join("truth.csv");
    let opts = FlySimOptions {
        speed: SPEED,
        truth: Some(truth.clone()),
        ..Default::default()
    };
    let (session, sim) = fly(&s, opts, &out);
    assert!(session.finished, "live reached t_end");
    assert!((session.k_obs_t() - 300.0).abs() < 1e-9);
    // Both UAVs took (nearly) every plan: 61 replans at D_t = 5 s over [0, 300] s.
    eprintln!("missions accepted {:?}", sim.missions_accepted);
    for (i, m) in sim.missions_accepted.iter().enumerate() {
        assert!(*m >= 50, "UAV {i} accepted only {m} missions");
    }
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
    // Within 25 %: the live UAVs receive each plan 1–3 s of vehicle time late (lag and
    // planning time at 10× speed), fly missions timed by DO_CHANGE_SPEED instead of the
    // closed loop's timed splines, and the estimate is sampled at 1 s here.
    assert!(
        (it - rt).abs() <= 0.25 * rt,
        "∫‖θ−θ̂‖: live {it} vs run {rt}"
    );
    assert!(
        (ic - rc).abs() <= 0.25 * rc,
        "∫‖c−ĉ‖: live {ic} vs run {rc}"
    );

    // Replay from the log alone: the same files, byte for byte.
    let out2 = dir.path().join("replay");
    let r = spillsense::live::replay(&out.join("log.jsonl"), &out2).expect("replay");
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
