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

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::sweep_csv::{parse_runs_csv, parse_timing_csv, runs_csv, summary_csv, timing_csv};
use super::sweep_plot::box_plot;
use super::sweep_rows::{SweepRow, TimingRow};
use super::sweep_stats::{summarise, SweepStats};
use super::sweep_summary::markdown_table;
use super::sweep_variant::Variant;
use super::{build_strategy, ensure_dir, AppError};
use crate::report::write_atomic;
use crate::scenario::{Scenario, StrategyKind};
use crate::simulation::{run, Metric, Observe, RunOptions, RunSummary};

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

#[derive(Debug)]
pub struct SweepReport {
    /// Sorted by (strategy, seed).
    pub rows: Vec<SweepRow>,
    pub timing: Vec<TimingRow>,
    /// Empty for a shard (a slice has no meaningful summary: merge first).
    pub stats: SweepStats,
    pub files: Vec<PathBuf>,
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
            .map_err(|source| AppError::SweepRun {
                label: var.label.clone(),
                seed,
                source,
            })?;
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
        let meta: SweepMeta =
            serde_json::from_str(&read("sweep.json")?).map_err(|source| AppError::Json {
                path: d.join("sweep.json"),
                source,
            })?;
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
    let js = serde_json::to_string_pretty(meta).map_err(AppError::write)?;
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
        let js = serde_json::to_string_pretty(&doc).map_err(AppError::write)?;
        put("summary.json", &js)?;
        for &m in Metric::all().iter().filter(|m| m.box_plot()) {
            let p = out.join(format!("box_{}.png", m.name()));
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
