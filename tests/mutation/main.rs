//! Bad input is refused at load, by name, or it runs with finite outputs.
//!
//! Every numeric key of every section that `run` reads (`grid`, `process`, `sources`,
//! `sensing`, `observer`, `costmap`, `planner`, `vehicle`, `uavs` with their own
//! `params`, `strategies`), each element of an array on its own, is set to −1, 0, NaN,
//! +∞, −∞ and 10³⁰⁰ (an integer key also to `i64::MAX`) in the paper scenario
//! (shortened to 5 s, with a plan every 2.5 s so that a run plans twice), and so are
//! the cases of issue 25: starts outside the domain, two UAVs on one start, a huge
//! time limit, and a planner backend this build lacks. Each case must end in one of two ways:
//!
//! - an error at load that names the key: `ScenarioError::Invalid` whose key is the
//!   mutated key path, or the array that holds the mutated element (`uavs[1].q0` for
//!   `uavs[1].q0[0]`);
//! - or, when it loads, a closed-loop run (`simulation::run`, with the strategy that
//!   reads the key) that returns `Ok` and whose every output is finite: each record,
//!   snapshot and plan the observers receive, and the summary.
//!
//! Values at the stated bounds of `scenario::bounds` (and just inside the step bounds)
//! must load and run finite: the bounds are not looser than what runs.
//!
//! Anything else, and any panic (counted with `catch_unwind`), fails the test. Run with
//! `--nocapture` for the counts, and with `MUTATION_VERBOSE=1` for every case.
mod finite;
mod toml_paths;

use std::collections::HashMap;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::Mutex;

use spillsense::app::build_strategy;
use spillsense::scenario::{Scenario, ScenarioError, StrategyKind};
use spillsense::simulation::{run, Observe, RunOptions};
use toml::Value;

use finite::Finite;
use toml_paths::{floats, get, numeric_paths, segments, set};

/// Vehicle seconds of each run, and the planner step: plans at 0 and 2.5 s.
const T_END: f64 = 5.0;
const DT_PLAN: f64 = 2.5;

/// The values every numeric key is set to.
const VALUES: [f64; 6] = [-1.0, 0.0, f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 1e300];

/// The paper scenario cut to [`T_END`], with the optional keys that `run` reads set to
/// their defaults, so that they are mutated too.
fn base() -> Value {
    let text =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/paper.toml"))
            .unwrap();
    let mut v: Value = toml::from_str(&text).unwrap();
    set(&mut v, "process.t_end", Value::Float(T_END));
    set(&mut v, "process.snapshot_times", floats(&[0.0, T_END]));
    set(&mut v, "costmap.dt_plan", Value::Float(DT_PLAN));
    set(&mut v, "observer.theta_initial", floats(&[0.0, 0.0]));
    set(&mut v, "observer.localization_radius", Value::Integer(4));
    set(&mut v, "costmap.filter_radius", Value::Integer(2));
    // Limits that never bind on the paper's paths (speeds ≈ 20 m/s, forces ≈ 20 N).
    set(&mut v, "vehicle.max_speed", Value::Float(300.0));
    set(&mut v, "vehicle.max_force", Value::Float(1e5));
    // UAV 1 carries its own parameters: Table I, the same as `vehicle`.
    let vehicle = get(&v, "vehicle").clone();
    set(&mut v, "uavs[0].params", vehicle);
    v
}

/// The sections `run` reads (`mission`, `geo` and `live` are not among them).
const SECTIONS: [&str; 10] = [
    "grid",
    "process",
    "sources",
    "sensing",
    "observer",
    "costmap",
    "planner",
    "vehicle",
    "uavs",
    "strategies",
];

/// Values at the bounds the loader states (`scenario::bounds`), or just inside the
/// step bounds: each must load and run with finite outputs.
const AT_BOUNDS: [(&str, f64); 18] = [
    // (p3_initial + q·t_end)·(dt/2)/r ≤ 1e12 (MAX_P3_TAU_OVER_R), q = r = 1, dt = 0.1.
    ("observer.p3_initial", 1.9e13),
    ("observer.q", 3.9e12),
    ("observer.r", 6e-12),
    ("observer.r", 1e100),
    ("observer.gamma", 1e100),
    ("observer.theta_initial[0]", 1e9),
    ("sensing.noise_std", 1e100),
    ("process.boundary.west.value", 1e100),
    ("process.boundary.east.value", -1e100),
    ("sources[0].leak_rate", 1e9),
    ("sources[1].leak_rate", -1e9),
    ("costmap.prior_theta_variance", 1e100),
    ("costmap.prior_theta_variance", 1e-100),
    ("planner.time_limit_s", 1e9),
    // 2·dt·‖A‖_∞ ≈ 16d·dt/h² = 2.24 < 2.6 at h = 50 m, dt = 0.1 s (P₃'s RK4 step).
    ("process.diffusion", 3500.0),
    // The UAVs' RK4 step: (D + K_der)/M·dt = 2.7, inside RK4's −2.79.
    ("vehicle.k_der[0]", 809.0),
    // 2π·radius/period just below the speed bound (340 m/s at period 100 s).
    ("strategies.circular.radius", 5400.0),
    ("strategies.lawnmower.speed", 340.0),
];

struct Case {
    label: String,
    /// The key an error must name.
    key: String,
    doc: Value,
    /// A value inside the bounds: it must load and run.
    must_run: bool,
}

/// `x` for a label: `1e300`, not three hundred digits.
fn show(x: f64) -> String {
    if x != 0.0 && x.is_finite() && !(1e-4..1e9).contains(&x.abs()) {
        format!("{x:e}")
    } else {
        format!("{x}")
    }
}

fn cases() -> Vec<Case> {
    let base = base();
    let mut paths = Vec::new();
    numeric_paths(&base, "", &mut paths);
    paths.retain(|p| SECTIONS.iter().any(|s| segments(p)[0] == *s));
    let mut out = Vec::new();
    // The paper's current has no numbers; a uniform one has two.
    for (key, other) in [("u", "v"), ("v", "u")] {
        for x in VALUES {
            let mut current = toml::Table::new();
            current.insert("kind".into(), Value::String("uniform".into()));
            current.insert(key.into(), Value::Float(x));
            current.insert(other.into(), Value::Float(0.05));
            let mut doc = base.clone();
            set(&mut doc, "process.current", Value::Table(current));
            out.push(Case {
                label: format!("process.current = uniform, {key} = {}", show(x)),
                key: format!("process.current.{key}"),
                doc,
                must_run: false,
            });
        }
    }
    let mut add = |label: String, key: &str, value: Value, must_run: bool| {
        let mut doc = base.clone();
        set(&mut doc, key, value);
        out.push(Case {
            label,
            key: key.into(),
            doc,
            must_run,
        });
    };
    for p in &paths {
        let integer = matches!(get(&base, p), Value::Integer(_));
        for x in VALUES {
            let value = if integer && x.fract() == 0.0 && x.abs() < 1e18 {
                Value::Integer(x as i64)
            } else {
                Value::Float(x)
            };
            add(format!("{p} = {}", show(x)), p, value, false);
        }
        if integer {
            // The largest integer TOML has: a count that overflows what it multiplies.
            let label = format!("{p} = {}", i64::MAX);
            add(label, p, Value::Integer(i64::MAX), false);
        }
    }
    for q in [[-10.0, 25.0], [25.0, 600.0], [501.0, 501.0]] {
        let label = format!("start outside the domain: uavs[0].q0 = {q:?}");
        add(label, "uavs[0].q0", floats(&q), false);
    }
    let q0 = get(&base, "uavs[0].q0").clone();
    add("two UAVs on one start".into(), "uavs[1].q0", q0, false);
    for t in [1e12, 1e19, 1e300] {
        let label = format!("huge time limit: planner.time_limit_s = {t:e}");
        add(label, "planner.time_limit_s", Value::Float(t), false);
    }
    if !cfg!(feature = "highs") {
        let label = "planner.backend = \"highs\" without the feature".to_string();
        add(
            label,
            "planner.backend",
            Value::String("highs".into()),
            false,
        );
    }
    for (p, x) in AT_BOUNDS {
        add(
            format!("at the bound: {p} = {}", show(x)),
            p,
            Value::Float(x),
            true,
        );
    }
    out
}

/// The strategy whose run reads `key`.
fn strategy_for(key: &str) -> StrategyKind {
    let s = segments(key);
    match (s[0].as_str(), s.get(1).map(String::as_str)) {
        ("strategies", Some("static")) => StrategyKind::Static,
        ("strategies", Some("circular")) => StrategyKind::Circular,
        ("strategies", Some("lawnmower")) => StrategyKind::Lawnmower,
        ("strategies", Some("random_cost")) => StrategyKind::RandomCost,
        _ => StrategyKind::Adaptive,
    }
}

/// What loading and running one document gave.
#[derive(Clone)]
enum Raw {
    /// A key error at load.
    Invalid { key: String, reason: String },
    /// Any other error at load.
    Other(String),
    /// Loaded and ran: `Ok` when every output was finite, else what went wrong.
    Ran(Result<(), String>),
}

fn load_and_run(text: &str, kind: StrategyKind) -> Raw {
    let s = match Scenario::from_toml_str(text, "mutated.toml") {
        Err(ScenarioError::Invalid { key, reason, .. }) => return Raw::Invalid { key, reason },
        Err(e) => return Raw::Other(e.to_string()),
        Ok(s) => s,
    };
    let mut strategy = match build_strategy(&s, kind, 0) {
        Ok(st) => st,
        Err(e) => return Raw::Ran(Err(format!("{} cannot start: {e}", kind.name()))),
    };
    let mut fin = Finite::default();
    let mut obs: [&mut dyn Observe; 1] = [&mut fin];
    let r = match run(&s, strategy.as_mut(), &RunOptions::default(), &mut obs) {
        Err(e) => Err(format!("the {} run failed: {e}", kind.name())),
        Ok(_) if fin.bad.is_some() => Err(format!(
            "the {} run wrote {}",
            kind.name(),
            fin.bad.unwrap()
        )),
        Ok(_) if fin.records == 0 => Err("the run recorded nothing".into()),
        Ok(_) => Ok(()),
    };
    Raw::Ran(r)
}

/// Whether an error about `key` names `path` (the key itself or the array holding it).
fn names(key: &str, path: &str) -> bool {
    path.strip_prefix(key)
        .is_some_and(|rest| rest.is_empty() || rest.starts_with('['))
}

enum Verdict {
    Named(String),
    Finite,
    Failed(String),
}

fn judge(case: &Case, raw: &Raw) -> Verdict {
    match raw {
        Raw::Invalid { key, reason } if names(key, &case.key) && !case.must_run => {
            Verdict::Named(format!("`{key}`: {reason}"))
        }
        Raw::Invalid { key, reason } => Verdict::Failed(format!(
            "refused, naming `{key}` ({reason}); expected {}",
            if case.must_run {
                "a run".to_string()
            } else {
                format!("`{}`", case.key)
            }
        )),
        Raw::Other(e) => Verdict::Failed(format!("error without a key: {e}")),
        Raw::Ran(Ok(())) => Verdict::Finite,
        Raw::Ran(Err(e)) => Verdict::Failed(format!("loaded, but {e}")),
    }
}

#[test]
fn every_mutated_key_is_refused_by_name_or_runs_finite() {
    let cases = cases();
    // Cases that give the same document (a key set to the value it has) load and run
    // once; the unmutated base runs first, or every "finite run" would say nothing.
    let base_text = toml::to_string(&base()).unwrap();
    let mut jobs: Vec<(String, StrategyKind)> = vec![(base_text, StrategyKind::Adaptive)];
    let mut job_of = Vec::with_capacity(cases.len());
    let mut seen: HashMap<(String, String), usize> = HashMap::new();
    seen.insert((jobs[0].0.clone(), "adaptive".into()), 0);
    for c in &cases {
        let job = (toml::to_string(&c.doc).unwrap(), strategy_for(&c.key));
        let id = *seen
            .entry((job.0.clone(), job.1.name().into()))
            .or_insert_with(|| {
                jobs.push(job);
                jobs.len() - 1
            });
        job_of.push(id);
    }
    let next = Mutex::new(0usize);
    let raws: Mutex<Vec<Option<Result<Raw, String>>>> = Mutex::new(vec![None; jobs.len()]);
    let workers = std::thread::available_parallelism().map_or(1, |n| n.get().min(4));
    std::thread::scope(|sc| {
        for _ in 0..workers {
            sc.spawn(|| loop {
                let i = {
                    let mut n = next.lock().unwrap();
                    *n += 1;
                    *n - 1
                };
                let Some((text, kind)) = jobs.get(i) else {
                    break;
                };
                let r = catch_unwind(AssertUnwindSafe(|| load_and_run(text, *kind))).map_err(|p| {
                    p.downcast_ref::<String>()
                        .cloned()
                        .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                        .unwrap_or_default()
                });
                raws.lock().unwrap()[i] = Some(r);
            });
        }
    });
    let raws: Vec<Result<Raw, String>> = raws
        .into_inner()
        .unwrap()
        .into_iter()
        .map(Option::unwrap)
        .collect();
    assert!(
        matches!(raws[0], Ok(Raw::Ran(Ok(())))),
        "the base scenario must run with finite outputs"
    );
    let verbose = std::env::var_os("MUTATION_VERBOSE").is_some();
    let (mut named, mut finite, mut failed, mut panics) = (0, 0, Vec::new(), Vec::new());
    for (c, &job) in cases.iter().zip(&job_of) {
        let label = &c.label;
        match &raws[job] {
            Err(msg) => panics.push(format!("{label}: panicked: {msg}")),
            Ok(raw) => match judge(c, raw) {
                Verdict::Named(why) => {
                    named += 1;
                    if verbose {
                        println!("refused  {label}: {why}");
                    }
                }
                Verdict::Finite => {
                    finite += 1;
                    if verbose {
                        println!("finite   {label} ({})", jobs[job].1.name());
                    }
                }
                Verdict::Failed(why) => failed.push(format!("{label}: {why}")),
            },
        }
    }
    println!(
        "{} cases ({} of them at the bounds; {} distinct runs and loads): {named} refused \
         naming the key, {finite} ran with finite outputs, {} failed, {} panicked",
        cases.len(),
        AT_BOUNDS.len(),
        jobs.len(),
        failed.len(),
        panics.len()
    );
    for f in failed.iter().chain(&panics) {
        println!("  {f}");
    }
    assert!(panics.is_empty(), "panics:\n{}", panics.join("\n"));
    assert!(failed.is_empty(), "failures:\n{}", failed.join("\n"));
    assert_eq!(named + finite, cases.len());
}
