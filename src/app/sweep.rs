//! `spillsense sweep`: every (strategy, seed) pair of a scenario, in parallel, with the
//! spread of the integrated errors of `PAPER-SCENARIO.md` §11 over the seeds.
//!
//! Seed `s = 0, …, N−1` of a pair is passed as `RunOptions { seed_offset: s }`, which
//! seeds the measurement noise and dropout and the random cost maps. Nothing else of
//! the scenario is randomised, except, when [`SweepOptions::jitter_uav_m`] is positive,
//! the initial UAV positions `q_i(0)`, each coordinate moved by a uniform draw in
//! `[−j, j]` m from a generator seeded with `s` (the static baseline has no initial
//! position and ignores it).
//!
//! For every metric `x` (integrals and the values at t = 100 s and 300 s) and every
//! strategy, `summary.csv` gives the sample mean `x̄`, the sample standard deviation
//! `s_x` (divisor `n − 1`) and the 95 % interval of the mean from Student's
//! t-distribution, `x̄ ± t₀.₉₇₅(n − 1) s_x / √n`.
//!
//! Shards: run `j` of the list of runs sorted by (strategy label, seed) belongs to shard
//! `(j mod N) + 1`, where a seed-independent strategy (no noise, no dropout, no jitter,
//! not `random_cost`) is one run whose row is copied to all its seeds, so no shard
//! repeats another's run; [`merge_shards`] joins the shards' `runs.csv` into exactly the
//! `runs.csv` of the unsharded sweep. Wall-clock times go to `timing.csv`, not
//! `runs.csv`, so `runs.csv` depends only on the scenario and the seeds.
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use plotters::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::sweep_summary::markdown_table;
use super::{build_strategy, ensure_dir, AppError};
use crate::costmap::Measure;
use crate::report::{render_atomic, write_atomic};
use crate::scenario::{Scenario, StrategyKind};
use crate::simulation::{run, Observe, RunOptions, RunSummary};

/// One entry of a sweep: a strategy, and for the adaptive strategy optionally a cost
/// measure that replaces `costmap.measure` of the scenario.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Variant {
    /// Name in the outputs: the strategy name, or `adaptive:<measure>`.
    pub label: String,
    pub kind: StrategyKind,
    pub measure: Option<Measure>,
}

/// Every cost measure, in the order of the `Measure` enum.
pub const ALL_MEASURES: [Measure; 8] = [
    Measure::InverseSigmaMin,
    Measure::InverseSigmaMinPrior,
    Measure::LogDet,
    Measure::TraceInverse,
    Measure::ThetaBlockMinEig,
    Measure::ThetaPosteriorTrace,
    Measure::Sensitivity,
    Measure::ThetaTraceLogDet,
];

/// The snake-case name of a measure, as in scenario files.
pub fn measure_name(m: Measure) -> String {
    serde_json::to_value(m)
        .ok()
        .and_then(|v| v.as_str().map(str::to_string))
        .unwrap_or_else(|| format!("{m:?}"))
}

impl Variant {
    pub fn strategy(kind: StrategyKind) -> Self {
        Self {
            label: kind.name().into(),
            kind,
            measure: None,
        }
    }

    pub fn adaptive_with(m: Measure) -> Self {
        Self {
            label: format!("adaptive:{}", measure_name(m)),
            kind: StrategyKind::Adaptive,
            measure: Some(m),
        }
    }

    /// `adaptive`, `static`, `circular`, `lawnmower`, `random_cost`, or
    /// `adaptive:<measure>` with a measure name of the scenario file (`log_det`, …).
    pub fn parse(text: &str) -> Result<Self, AppError> {
        let text = text.trim();
        let (kind, measure) = match text.split_once(':') {
            Some((k, m)) => (k, Some(m)),
            None => (text, None),
        };
        let kind = StrategyKind::parse(kind).ok_or_else(|| {
            AppError::Invalid(format!(
                "unknown strategy `{kind}` (adaptive, static, circular, lawnmower, random_cost)"
            ))
        })?;
        match measure {
            None => Ok(Self::strategy(kind)),
            Some(m) if kind == StrategyKind::Adaptive => {
                let m: Measure = serde_json::from_value(serde_json::Value::String(m.into()))
                    .map_err(|_| {
                        AppError::Invalid(format!(
                            "unknown measure `{m}` ({})",
                            ALL_MEASURES.map(measure_name).join(", ")
                        ))
                    })?;
                Ok(Self::adaptive_with(m))
            }
            Some(_) => Err(AppError::Invalid(format!(
                "`{text}`: only the adaptive strategy takes a measure"
            ))),
        }
    }

    /// The measure comparison of issue #9: the adaptive strategy with every measure,
    /// the random-cost control and the three baselines.
    pub fn measures_and_baselines() -> Vec<Self> {
        let mut v: Vec<Self> = ALL_MEASURES.into_iter().map(Self::adaptive_with).collect();
        for k in [
            StrategyKind::RandomCost,
            StrategyKind::Static,
            StrategyKind::Circular,
            StrategyKind::Lawnmower,
        ] {
            v.push(Self::strategy(k));
        }
        v
    }
}

/// A comma-separated list of [`Variant::parse`] names; `all` is
/// [`Variant::measures_and_baselines`].
pub fn parse_variants(list: &str) -> Result<Vec<Variant>, AppError> {
    let mut out = Vec::new();
    for item in list.split(',').filter(|t| !t.trim().is_empty()) {
        if item.trim() == "all" {
            out.extend(Variant::measures_and_baselines());
        } else {
            out.push(Variant::parse(item)?);
        }
    }
    Ok(out)
}

/// Parse `I/N` (1-based `I`, `1 ≤ I ≤ N`).
pub fn parse_shard(text: &str) -> Result<(usize, usize), AppError> {
    let bad = || AppError::Invalid(format!("shard `{text}`: expected I/N with 1 <= I <= N"));
    let (i, n) = text.split_once('/').ok_or_else(bad)?;
    let (i, n): (usize, usize) = (
        i.trim().parse().map_err(|_| bad())?,
        n.trim().parse().map_err(|_| bad())?,
    );
    if i == 0 || n == 0 || i > n {
        return Err(bad());
    }
    Ok((i, n))
}

#[derive(Clone, Debug)]
pub struct SweepOptions {
    /// Seeds `0..seeds`.
    pub seeds: usize,
    /// What to run; empty: the scenario's `strategies.run`.
    pub variants: Vec<Variant>,
    /// Run only shard `I` of `N` (1-based).
    pub shard: Option<(usize, usize)>,
    pub out: PathBuf,
    pub show_progress: bool,
    /// Half-width (m) of the uniform per-seed perturbation of each coordinate of the
    /// initial UAV positions; 0 (default): none.
    pub jitter_uav_m: f64,
    /// Run a pair whose outcome cannot depend on the seed (not random_cost, no noise,
    /// no dropout, no jitter) once per process and copy it to its other seeds.
    /// `tests/sweep.rs` checks that this changes nothing in `runs.csv`.
    pub reuse_seed_independent: bool,
}

impl Default for SweepOptions {
    fn default() -> Self {
        Self {
            seeds: 20,
            variants: Vec::new(),
            shard: None,
            out: PathBuf::from("sweep"),
            show_progress: false,
            jitter_uav_m: 0.0,
            reuse_seed_independent: true,
        }
    }
}

/// One row of `runs.csv`: the summary of one (strategy, seed) run.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SweepRow {
    pub strategy: String,
    pub seed: u64,
    pub theta_error_integral: f64,
    pub concentration_error_integral: f64,
    pub chi3_error_integral: f64,
    pub theta_error_t100: Option<f64>,
    pub theta_error_t300: Option<f64>,
    pub concentration_error_t100: Option<f64>,
    pub concentration_error_t300: Option<f64>,
    pub plans: usize,
    pub plans_optimal: usize,
    pub plans_failed: usize,
    pub limit_steps: usize,
    pub final_theta_hat: Vec<f64>,
}

/// One row of `timing.csv` (wall-clock facts, not reproducible).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TimingRow {
    pub strategy: String,
    pub seed: u64,
    pub wall_seconds: f64,
    pub plan_seconds_mean: f64,
    pub plan_seconds_max: f64,
    /// The seed whose run was copied to this one (seed-independent pairs), if any.
    pub copied_from_seed: Option<u64>,
}

/// Mean, spread and 95 % t-interval of one metric of one strategy.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Stat {
    pub n: usize,
    pub mean: f64,
    /// Sample standard deviation (divisor n − 1; 0 for n = 1).
    pub std: f64,
    /// `t₀.₉₇₅(n − 1)` (NaN for n = 1: no interval).
    pub t_quantile: f64,
    pub ci95_low: f64,
    pub ci95_high: f64,
    pub min: f64,
    pub max: f64,
}

/// Per strategy (sorted by label), per metric.
pub type SweepStats = BTreeMap<String, BTreeMap<String, Stat>>;

#[derive(Debug)]
pub struct SweepReport {
    /// Sorted by (strategy, seed).
    pub rows: Vec<SweepRow>,
    pub timing: Vec<TimingRow>,
    /// Empty for a shard (a slice has no meaningful summary: merge first).
    pub stats: SweepStats,
    pub files: Vec<PathBuf>,
}

/// The metrics of `summary.csv` and the box plots, in `runs.csv` column order.
pub const METRICS: [&str; 7] = [
    "theta_error_integral",
    "concentration_error_integral",
    "chi3_error_integral",
    "theta_error_t100",
    "theta_error_t300",
    "concentration_error_t100",
    "concentration_error_t300",
];

/// Metrics with a box plot `box_<metric>.png`.
pub const BOX_METRICS: [&str; 3] = [
    "theta_error_integral",
    "concentration_error_integral",
    "chi3_error_integral",
];

impl SweepRow {
    fn from_summary(strategy: &str, seed: u64, s: &RunSummary) -> Self {
        Self {
            strategy: strategy.into(),
            seed,
            theta_error_integral: s.theta_error_integral,
            concentration_error_integral: s.concentration_error_integral,
            chi3_error_integral: s.chi3_error_integral,
            theta_error_t100: s.theta_error_t100,
            theta_error_t300: s.theta_error_t300,
            concentration_error_t100: s.concentration_error_t100,
            concentration_error_t300: s.concentration_error_t300,
            plans: s.plans,
            plans_optimal: s.plans_optimal,
            plans_failed: s.plans_failed,
            limit_steps: s.limit_steps,
            final_theta_hat: s.final_theta_hat.clone(),
        }
    }

    /// The value of a metric of [`METRICS`].
    pub fn metric(&self, name: &str) -> Option<f64> {
        match name {
            "theta_error_integral" => Some(self.theta_error_integral),
            "concentration_error_integral" => Some(self.concentration_error_integral),
            "chi3_error_integral" => Some(self.chi3_error_integral),
            "theta_error_t100" => self.theta_error_t100,
            "theta_error_t300" => self.theta_error_t300,
            "concentration_error_t100" => self.concentration_error_t100,
            "concentration_error_t300" => self.concentration_error_t300,
            _ => None,
        }
    }
}

/// The scenario a variant and a seed run: the measure override and the UAV jitter.
pub fn variant_scenario(
    s: &Scenario,
    v: &Variant,
    seed: u64,
    jitter_uav_m: f64,
) -> Result<Scenario, AppError> {
    let mut s = s.clone();
    if let Some(m) = v.measure {
        s.costmap.measure = m;
    }
    if jitter_uav_m > 0.0 {
        let g = &s.grid;
        let (hi_x, hi_y) = ((g.nx as f64 + 0.5) * g.h, (g.ny as f64 + 0.5) * g.h);
        let mut rng = ChaCha8Rng::seed_from_u64(0x5EED_0000 ^ seed);
        for u in &mut s.uavs {
            for (c, hi) in u.q0.iter_mut().zip([hi_x, hi_y]) {
                let d: f64 = rng.random_range(-jitter_uav_m..=jitter_uav_m);
                *c = (*c + d).clamp(0.5 * g.h, hi);
            }
        }
        s.validate()?;
    }
    Ok(s)
}

fn seed_independent(s: &Scenario, v: &Variant, opts: &SweepOptions) -> bool {
    opts.reuse_seed_independent
        && v.kind != StrategyKind::RandomCost
        && s.sensing.noise_std == 0.0
        && s.sensing.dropout == 0.0
        && opts.jitter_uav_m == 0.0
}

/// The variants of a sweep, sorted by label, duplicates refused.
fn sorted_variants(s: &Scenario, opts: &SweepOptions) -> Result<Vec<Variant>, AppError> {
    let mut v = if opts.variants.is_empty() {
        s.strategies
            .run
            .iter()
            .map(|k| Variant::strategy(*k))
            .collect()
    } else {
        opts.variants.clone()
    };
    v.sort_by(|a, b| a.label.cmp(&b.label));
    for w in v.windows(2) {
        if w[0].label == w[1].label {
            return Err(AppError::Invalid(format!(
                "strategy `{}` listed twice",
                w[0].label
            )));
        }
    }
    if let Some(bad) = v
        .iter()
        .find(|x| x.label.contains([',', '"', '\n']) || x.label.is_empty())
    {
        return Err(AppError::Invalid(format!("bad label `{}`", bad.label)));
    }
    Ok(v)
}

/// What a sweep folder holds about itself (`sweep.json`); [`merge_shards`] checks the
/// shards against it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
struct SweepMeta {
    scenario: String,
    seeds: usize,
    variants: Vec<Variant>,
    shard: Option<(usize, usize)>,
    jitter_uav_m: f64,
    /// Which statistic the interval is.
    interval: String,
}

const INTERVAL: &str = "95 % interval of the mean, Student t with n - 1 degrees of freedom";

/// Run every (strategy, seed) pair of the sweep (or of its shard) and write `runs.csv`,
/// `timing.csv`, `scenario.toml`, `sweep.json`, and for an unsharded sweep
/// `summary.csv`, `summary.json` and `box_<metric>.png`.
pub fn sweep(s: &Scenario, opts: &SweepOptions) -> Result<SweepReport, AppError> {
    if opts.seeds == 0 {
        return Err(AppError::Invalid("a sweep needs at least one seed".into()));
    }
    if !(opts.jitter_uav_m.is_finite() && opts.jitter_uav_m >= 0.0) {
        return Err(AppError::Invalid(format!(
            "jitter_uav_m must be non-negative, got {}",
            opts.jitter_uav_m
        )));
    }
    let variants = sorted_variants(s, opts)?;
    let (shard_i, shard_n) = match opts.shard {
        Some((i, n)) if i >= 1 && i <= n => (i, n),
        Some((i, n)) => return Err(AppError::Invalid(format!("shard {i}/{n}"))),
        None => (1, 1),
    };
    let all_pairs: Vec<(usize, u64)> = (0..variants.len())
        .flat_map(|v| (0..opts.seeds as u64).map(move |seed| (v, seed)))
        .collect();
    // The runs to do: every pair, except that a seed-independent variant runs once (at
    // its first seed) and its other pairs copy that run.
    let mut first_of: BTreeMap<usize, u64> = BTreeMap::new();
    let all_jobs: Vec<(usize, u64)> = all_pairs
        .iter()
        .copied()
        .filter(|&(v, seed)| {
            if !seed_independent(s, &variants[v], opts) {
                return true;
            }
            match first_of.get(&v) {
                Some(_) => false,
                None => {
                    first_of.insert(v, seed);
                    true
                }
            }
        })
        .collect();
    // Shard i of N takes every N-th run (from the (i−1)-th on) and the pairs those runs
    // give, so no run is repeated across shards.
    let jobs: Vec<(usize, u64)> = all_jobs
        .iter()
        .enumerate()
        .filter(|(j, _)| j % shard_n == shard_i - 1)
        .map(|(_, p)| *p)
        .collect();
    let source = |&(v, seed): &(usize, u64)| first_of.get(&v).map_or((v, seed), |&f| (v, f));
    let pairs: Vec<(usize, u64)> = all_pairs
        .iter()
        .copied()
        .filter(|p| jobs.binary_search(&source(p)).is_ok())
        .collect();
    ensure_dir(&opts.out)?;
    let bar = super::progress_bar(jobs.len() as u64, "sweep");
    if !opts.show_progress {
        bar.set_draw_target(indicatif::ProgressDrawTarget::hidden());
    }
    let done: Vec<Result<((usize, u64), RunSummary), AppError>> = jobs
        .par_iter()
        .map(|&(v, seed)| {
            let var = &variants[v];
            let sv = variant_scenario(s, var, seed, opts.jitter_uav_m)?;
            let mut strategy = build_strategy(&sv, var.kind, seed)?;
            let mut obs: [&mut dyn Observe; 0] = [];
            let r = run(
                &sv,
                strategy.as_mut(),
                &RunOptions { seed_offset: seed },
                &mut obs,
            )
            .map_err(|e| AppError::Invalid(format!("{} seed {seed}: {e}", var.label)))?;
            bar.set_message(format!("{} seed {seed}", var.label));
            bar.inc(1);
            Ok(((v, seed), r))
        })
        .collect();
    bar.finish_and_clear();
    let done: BTreeMap<(usize, u64), RunSummary> = done.into_iter().collect::<Result<_, _>>()?;
    let mut rows = Vec::with_capacity(pairs.len());
    let mut timing = Vec::with_capacity(pairs.len());
    for &(v, seed) in &pairs {
        let (from, copied) = match done.get(&(v, seed)) {
            Some(r) => (r, None),
            None => {
                let f = first_of[&v];
                (&done[&(v, f)], Some(f))
            }
        };
        let label = &variants[v].label;
        rows.push(SweepRow::from_summary(label, seed, from));
        timing.push(TimingRow {
            strategy: label.clone(),
            seed,
            wall_seconds: from.wall_seconds,
            plan_seconds_mean: from.plan_seconds_mean,
            plan_seconds_max: from.plan_seconds_max,
            copied_from_seed: copied,
        });
    }
    let meta = SweepMeta {
        scenario: s.name.clone(),
        seeds: opts.seeds,
        variants,
        shard: opts.shard,
        jitter_uav_m: opts.jitter_uav_m,
        interval: INTERVAL.into(),
    };
    write_all(&opts.out, &meta, &s.to_toml(), rows, timing)
}

/// Join the folders of shards `1/N … N/N` of one sweep into `out`: the same files as the
/// unsharded sweep (byte-identical `runs.csv`). Refuses shards of different sweeps, a
/// missing or repeated shard, and missing or repeated rows.
pub fn merge_shards(dirs: &[PathBuf], out: &Path) -> Result<SweepReport, AppError> {
    let mut metas = Vec::new();
    let mut rows = Vec::new();
    let mut timing = Vec::new();
    let mut toml = None;
    for d in dirs {
        let read = |name: &str| {
            let p = d.join(name);
            std::fs::read_to_string(&p).map_err(AppError::io(&p))
        };
        let meta: SweepMeta = serde_json::from_str(&read("sweep.json")?)
            .map_err(|e| AppError::Invalid(format!("{}: {e}", d.join("sweep.json").display())))?;
        metas.push(meta);
        rows.extend(parse_runs_csv(&read("runs.csv")?, &d.join("runs.csv"))?);
        timing.extend(parse_timing_csv(
            &read("timing.csv")?,
            &d.join("timing.csv"),
        )?);
        let t = read("scenario.toml")?;
        match &toml {
            None => toml = Some(t),
            Some(t0) if *t0 == t => {}
            Some(_) => {
                return Err(AppError::Invalid(format!(
                    "{}: scenario differs from the first shard's",
                    d.display()
                )))
            }
        }
    }
    let first = metas
        .first()
        .ok_or_else(|| AppError::Invalid("merge needs at least one shard".into()))?
        .clone();
    let n = first.shard.map_or(1, |(_, n)| n);
    let mut seen = BTreeSet::new();
    for m in &metas {
        let same = SweepMeta {
            shard: first.shard,
            ..m.clone()
        };
        if same != first {
            return Err(AppError::Invalid(
                "the shards come from different sweeps (sweep.json differs)".into(),
            ));
        }
        let i = m.shard.map_or(1, |(i, _)| i);
        if !seen.insert(i) {
            return Err(AppError::Invalid(format!("shard {i}/{n} given twice")));
        }
    }
    if seen.len() != n {
        let missing: Vec<_> = (1..=n).filter(|i| !seen.contains(i)).collect();
        return Err(AppError::Invalid(format!(
            "shards {missing:?} of {n} missing"
        )));
    }
    rows.sort_by(|a, b| (&a.strategy, a.seed).cmp(&(&b.strategy, b.seed)));
    timing.sort_by(|a, b| (&a.strategy, a.seed).cmp(&(&b.strategy, b.seed)));
    let expected: Vec<(String, u64)> = first
        .variants
        .iter()
        .flat_map(|v| (0..first.seeds as u64).map(move |s| (v.label.clone(), s)))
        .collect();
    let got: Vec<(String, u64)> = rows.iter().map(|r| (r.strategy.clone(), r.seed)).collect();
    if got != expected {
        return Err(AppError::Invalid(format!(
            "the shards hold {} rows, the sweep has {} pairs (or some differ)",
            got.len(),
            expected.len()
        )));
    }
    let meta = SweepMeta {
        shard: None,
        ..first
    };
    write_all(out, &meta, &toml.unwrap_or_default(), rows, timing)
}

fn write_all(
    out: &Path,
    meta: &SweepMeta,
    toml: &str,
    rows: Vec<SweepRow>,
    timing: Vec<TimingRow>,
) -> Result<SweepReport, AppError> {
    ensure_dir(out)?;
    let mut files = Vec::new();
    let mut put = |name: &str, text: &str| -> Result<(), AppError> {
        let p = out.join(name);
        write_atomic(&p, text.as_bytes()).map_err(AppError::io(&p))?;
        files.push(p);
        Ok(())
    };
    put("runs.csv", &runs_csv(&rows))?;
    put("timing.csv", &timing_csv(&timing))?;
    put("scenario.toml", toml)?;
    let js = serde_json::to_string_pretty(meta).map_err(|e| AppError::Output(e.to_string()))?;
    put("sweep.json", &js)?;
    let mut stats = SweepStats::new();
    if meta.shard.is_none() {
        stats = summarise(&rows);
        put("summary.csv", &summary_csv(&stats))?;
        put("summary.md", &markdown_table(&stats))?;
        #[derive(Serialize)]
        struct Doc<'a> {
            scenario: &'a str,
            seeds: usize,
            interval: &'a str,
            strategies: &'a SweepStats,
        }
        let doc = Doc {
            scenario: &meta.scenario,
            seeds: meta.seeds,
            interval: INTERVAL,
            strategies: &stats,
        };
        let js = serde_json::to_string_pretty(&doc).map_err(|e| AppError::Output(e.to_string()))?;
        put("summary.json", &js)?;
        for m in BOX_METRICS {
            let p = out.join(format!("box_{m}.png"));
            box_plot(&meta.scenario, m, &rows, &p).map_err(AppError::Output)?;
            files.push(p);
        }
    }
    Ok(SweepReport {
        rows,
        timing,
        stats,
        files,
    })
}

// ---- CSV -----------------------------------------------------------------------------

const RUNS_HEADER: &str = "strategy,seed,theta_error_integral,concentration_error_integral,chi3_error_integral,theta_error_t100,theta_error_t300,concentration_error_t100,concentration_error_t300,plans,plans_optimal,plans_failed,limit_steps,final_theta_hat";
const TIMING_HEADER: &str =
    "strategy,seed,wall_seconds,plan_seconds_mean,plan_seconds_max,copied_from_seed";

/// Shortest round-trip decimal, so parse-and-print is the identity.
fn opt<T: std::fmt::Display>(v: &Option<T>) -> String {
    v.as_ref().map_or(String::new(), |v| v.to_string())
}

pub fn runs_csv(rows: &[SweepRow]) -> String {
    let mut t = format!("{RUNS_HEADER}\n");
    for r in rows {
        let th: Vec<String> = r.final_theta_hat.iter().map(f64::to_string).collect();
        t.push_str(&format!(
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n",
            r.strategy,
            r.seed,
            r.theta_error_integral,
            r.concentration_error_integral,
            r.chi3_error_integral,
            opt(&r.theta_error_t100),
            opt(&r.theta_error_t300),
            opt(&r.concentration_error_t100),
            opt(&r.concentration_error_t300),
            r.plans,
            r.plans_optimal,
            r.plans_failed,
            r.limit_steps,
            th.join(";"),
        ));
    }
    t
}

fn timing_csv(rows: &[TimingRow]) -> String {
    let mut t = format!("{TIMING_HEADER}\n");
    for r in rows {
        t.push_str(&format!(
            "{},{},{},{},{},{}\n",
            r.strategy,
            r.seed,
            r.wall_seconds,
            r.plan_seconds_mean,
            r.plan_seconds_max,
            opt(&r.copied_from_seed)
        ));
    }
    t
}

fn csv_fields<'a>(
    text: &'a str,
    header: &str,
    path: &Path,
) -> Result<Vec<(usize, Vec<&'a str>)>, AppError> {
    let bad = |line: usize, why: &str| {
        AppError::Invalid(format!("{}: line {line}: {why}", path.display()))
    };
    let mut lines = text.lines().enumerate();
    match lines.next() {
        Some((_, h)) if h == header => {}
        _ => return Err(bad(1, "unexpected header")),
    }
    let cols = header.split(',').count();
    lines
        .filter(|(_, l)| !l.is_empty())
        .map(|(i, l)| {
            let f: Vec<&str> = l.split(',').collect();
            if f.len() == cols {
                Ok((i + 1, f))
            } else {
                Err(bad(i + 1, &format!("{} fields, expected {cols}", f.len())))
            }
        })
        .collect()
}

fn parse_runs_csv(text: &str, path: &Path) -> Result<Vec<SweepRow>, AppError> {
    let bad = |line: usize, what: &str| {
        AppError::Invalid(format!("{}: line {line}: bad {what}", path.display()))
    };
    csv_fields(text, RUNS_HEADER, path)?
        .into_iter()
        .map(|(ln, f)| {
            let num = |i: usize| f[i].parse::<f64>().map_err(|_| bad(ln, RUNS_COLS[i]));
            let int = |i: usize| f[i].parse::<usize>().map_err(|_| bad(ln, RUNS_COLS[i]));
            let on = |i: usize| {
                if f[i].is_empty() {
                    Ok(None)
                } else {
                    num(i).map(Some)
                }
            };
            Ok(SweepRow {
                strategy: f[0].to_string(),
                seed: f[1].parse().map_err(|_| bad(ln, "seed"))?,
                theta_error_integral: num(2)?,
                concentration_error_integral: num(3)?,
                chi3_error_integral: num(4)?,
                theta_error_t100: on(5)?,
                theta_error_t300: on(6)?,
                concentration_error_t100: on(7)?,
                concentration_error_t300: on(8)?,
                plans: int(9)?,
                plans_optimal: int(10)?,
                plans_failed: int(11)?,
                limit_steps: int(12)?,
                final_theta_hat: f[13]
                    .split(';')
                    .filter(|x| !x.is_empty())
                    .map(|x| x.parse::<f64>().map_err(|_| bad(ln, "final_theta_hat")))
                    .collect::<Result<_, _>>()?,
            })
        })
        .collect()
}

const RUNS_COLS: [&str; 14] = [
    "strategy",
    "seed",
    "theta_error_integral",
    "concentration_error_integral",
    "chi3_error_integral",
    "theta_error_t100",
    "theta_error_t300",
    "concentration_error_t100",
    "concentration_error_t300",
    "plans",
    "plans_optimal",
    "plans_failed",
    "limit_steps",
    "final_theta_hat",
];

fn parse_timing_csv(text: &str, path: &Path) -> Result<Vec<TimingRow>, AppError> {
    let bad =
        |line: usize| AppError::Invalid(format!("{}: line {line}: bad number", path.display()));
    csv_fields(text, TIMING_HEADER, path)?
        .into_iter()
        .map(|(ln, f)| {
            let num = |i: usize| f[i].parse::<f64>().map_err(|_| bad(ln));
            Ok(TimingRow {
                strategy: f[0].to_string(),
                seed: f[1].parse().map_err(|_| bad(ln))?,
                wall_seconds: num(2)?,
                plan_seconds_mean: num(3)?,
                plan_seconds_max: num(4)?,
                copied_from_seed: if f[5].is_empty() {
                    None
                } else {
                    Some(f[5].parse().map_err(|_| bad(ln))?)
                },
            })
        })
        .collect()
}

// ---- statistics ----------------------------------------------------------------------

/// `t₀.₉₇₅(ν)`, the two-sided 95 % quantile of Student's t: exact table values (to
/// 3 decimals) for ν ≤ 30, then linear interpolation in `1/ν` between 30, 40, 60, 120
/// and ∞ (error below 0.002).
pub fn t975(dof: usize) -> f64 {
    const T: [f64; 30] = [
        12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160,
        2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056,
        2.052, 2.048, 2.045, 2.042,
    ];
    const TAIL: [(f64, f64); 4] = [(30.0, 2.042), (40.0, 2.021), (60.0, 2.000), (120.0, 1.980)];
    match dof {
        0 => f64::NAN,
        1..=30 => T[dof - 1],
        _ => {
            let x = 1.0 / dof as f64;
            let mut pts: Vec<(f64, f64)> = TAIL.iter().map(|&(d, t)| (1.0 / d, t)).collect();
            pts.push((0.0, 1.960));
            for w in pts.windows(2) {
                let ((x0, t0), (x1, t1)) = (w[0], w[1]);
                if x <= x0 && x >= x1 {
                    return t1 + (t0 - t1) * (x - x1) / (x0 - x1);
                }
            }
            1.960
        }
    }
}

/// Mean, sample standard deviation and t-interval of `xs` (non-empty).
pub fn stat(xs: &[f64]) -> Stat {
    let n = xs.len();
    let (min, max) = xs
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        });
    // Identical values (a seed-independent strategy): exactly that value, no spread.
    let mean = if min == max {
        min
    } else {
        xs.iter().sum::<f64>() / n as f64
    };
    let std = if n > 1 && min < max {
        (xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt()
    } else {
        0.0
    };
    let t = t975(n.saturating_sub(1));
    let half = if n > 1 {
        t * std / (n as f64).sqrt()
    } else {
        f64::NAN
    };
    Stat {
        n,
        mean,
        std,
        t_quantile: t,
        ci95_low: mean - half,
        ci95_high: mean + half,
        min,
        max,
    }
}

pub fn summarise(rows: &[SweepRow]) -> SweepStats {
    let mut by: BTreeMap<&str, Vec<&SweepRow>> = BTreeMap::new();
    for r in rows {
        by.entry(&r.strategy).or_default().push(r);
    }
    by.into_iter()
        .map(|(k, rs)| {
            let m = METRICS
                .iter()
                .filter_map(|&m| {
                    let xs: Vec<f64> = rs.iter().filter_map(|r| r.metric(m)).collect();
                    (!xs.is_empty()).then(|| (m.to_string(), stat(&xs)))
                })
                .collect();
            (k.to_string(), m)
        })
        .collect()
}

fn summary_csv(stats: &SweepStats) -> String {
    let mut t = String::from("strategy,metric,n,mean,std,t_quantile,ci95_low,ci95_high,min,max\n");
    for (k, ms) in stats {
        for m in METRICS {
            if let Some(s) = ms.get(m) {
                t.push_str(&format!(
                    "{k},{m},{},{},{},{},{},{},{},{}\n",
                    s.n, s.mean, s.std, s.t_quantile, s.ci95_low, s.ci95_high, s.min, s.max
                ));
            }
        }
    }
    t
}

// ---- box plots -----------------------------------------------------------------------

/// One horizontal box per strategy: quartiles, whiskers at the 1.5 IQR fences
/// (plotters' `Quartiles`).

fn box_plot(scenario: &str, metric: &str, rows: &[SweepRow], path: &Path) -> Result<(), String> {
    let mut by: BTreeMap<&str, Vec<f64>> = BTreeMap::new();
    for r in rows {
        if let Some(x) = r.metric(metric) {
            by.entry(&r.strategy).or_default().push(x);
        }
    }
    let labels: Vec<String> = by.keys().map(|k| k.to_string()).collect();
    let quart: Vec<Quartiles> = by.values().map(|xs| Quartiles::new(xs)).collect();
    let (lo, hi) = by
        .values()
        .flatten()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        });
    let (lo, hi) = if lo.is_finite() { (lo, hi) } else { (0.0, 1.0) };
    let pad = ((hi - lo) * 0.05).max(hi.abs() * 1e-3).max(1e-12);
    let (x0, x1) = ((lo - pad) as f32, (hi + pad) as f32);
    let height = 120 + 40 * labels.len().max(1) as u32;
    render_atomic(path, |tmp| -> Result<(), String> {
        let root = BitMapBackend::new(tmp, (1000, height)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let mut chart = ChartBuilder::on(&root)
            .caption(
                format!("{scenario}: {metric} over {} runs", rows.len()),
                ("sans-serif", 20),
            )
            .margin(15)
            .x_label_area_size(40)
            .y_label_area_size(260)
            .build_cartesian_2d(x0..x1, labels[..].into_segmented())
            .map_err(|e| e.to_string())?;
        chart
            .configure_mesh()
            .x_desc(metric)
            .y_labels(labels.len().max(1))
            .y_label_formatter(&|v| match v {
                SegmentValue::CenterOf(l) | SegmentValue::Exact(l) => l.to_string(),
                SegmentValue::Last => String::new(),
            })
            .light_line_style(WHITE)
            .draw()
            .map_err(|e| e.to_string())?;
        chart
            .draw_series(labels.iter().zip(&quart).map(|(l, q)| {
                Boxplot::new_horizontal(SegmentValue::CenterOf(l), q)
                    .width(20)
                    .style(RGBColor(31, 119, 180))
            }))
            .map_err(|e| e.to_string())?;
        root.present().map_err(|e| e.to_string())
    })
}
