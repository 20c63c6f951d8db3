//! The fleet planner on recorded cost maps (issue #14). Run: `cargo bench --bench fleet`
//! (add `--features highs` for the HiGHS comparison at its 2 s limit).
//!
//! Instances: the cost maps of `scenarios/variant_three_uavs.toml` (9×9 areas,
//! `N_H = 8`, recorded with `run … --cost-maps` every 10 s, `benches/data/`) with the
//! UAVs' recorded starts and previous areas; the same maps with 2–8 UAVs from spread
//! starts; maps of `scenarios/variant_large_grid.toml` (19×19 areas); and smooth
//! synthetic maps on 39×39 areas. Before timing, each configuration prints one table
//! row: per-plan time (the fastest of 3 runs of each instance; median and worst over
//! the instances), the share certified optimal, the proven gap, and the search nodes.
use std::collections::BTreeMap;
use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::{criterion_group, criterion_main, Criterion};
use spillsense::costmap::{Area, CostMap};
use spillsense::planning::{
    Backend, FleetPlanner, PlanRequest, PlanStatus, Planner, PlannerSettings,
};

fn data(name: &str) -> String {
    let p = format!("{}/benches/data/{name}", env!("CARGO_MANIFEST_DIR"));
    std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{p}: {e}"))
}

/// `t,k,m,n,U` rows into one map per `t`.
fn maps(name: &str) -> BTreeMap<u32, CostMap> {
    let mut rows: BTreeMap<u32, Vec<(usize, usize, usize, f64)>> = BTreeMap::new();
    for line in data(name).lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        let t: u32 = f[0].parse().unwrap();
        let idx = |i: usize| f[i].parse::<usize>().unwrap();
        rows.entry(t)
            .or_default()
            .push((idx(1), idx(2), idx(3), f[4].parse().unwrap()));
    }
    rows.into_iter()
        .map(|(t, r)| {
            let dim = |g: fn(&(usize, usize, usize, f64)) -> usize| r.iter().map(g).max().unwrap();
            let mut c = CostMap::new(dim(|x| x.0), dim(|x| x.1), dim(|x| x.2));
            for &(k, m, n, u) in &r {
                c.set(k, m, n, u);
            }
            (t, c)
        })
        .collect()
}

/// The recorded requests of the three-UAV run.
fn recorded() -> Vec<PlanRequest> {
    let maps = maps("three_uavs_maps.csv");
    let mut starts: BTreeMap<u32, Vec<(Area, Option<Area>)>> = BTreeMap::new();
    for line in data("three_uavs_starts.csv").lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        let n = |i: usize| f[i].parse::<usize>().ok();
        let prev = n(4).zip(n(5));
        starts
            .entry(f[0].parse().unwrap())
            .or_default()
            .push(((n(2).unwrap(), n(3).unwrap()), prev));
    }
    maps.into_iter()
        .map(|(t, c)| {
            let s = &starts[&t];
            PlanRequest::new(c, s.iter().map(|x| x.0).collect())
                .with_previous(s.iter().map(|x| x.1).collect())
        })
        .collect()
}

/// `n` starts spread over an `nx × ny` grid (corners, then edge midpoints, then the
/// centre), pairwise at least 3 areas apart for `n ≤ 9` on 9×9 and larger.
fn spread(n: usize, nx: usize, ny: usize) -> Vec<Area> {
    let (a, b, c) = (1, nx.div_ceil(2), nx);
    let (d, e, f) = (1, ny.div_ceil(2), ny);
    [
        (a, d),
        (c, f),
        (c, d),
        (a, f),
        (b, d),
        (b, f),
        (a, e),
        (c, e),
        (b, e),
    ][..n]
        .to_vec()
}

/// [`spread`] over the central 9×9 areas of a larger grid, so that the UAVs meet
/// within the horizon (from the corners of 19×19 they never come within `σ`).
fn clustered(n: usize, nx: usize, ny: usize) -> Vec<Area> {
    let (dx, dy) = ((nx - 9) / 2, (ny - 9) / 2);
    spread(n, 9, 9)
        .into_iter()
        .map(|(m, k)| (m + dx, k + dy))
        .collect()
}

fn on_maps(maps: &BTreeMap<u32, CostMap>, n: usize) -> Vec<PlanRequest> {
    maps.values()
        .map(|c| PlanRequest::new(c.clone(), spread(n, c.nx, c.ny)))
        .collect()
}

fn clustered_on_maps(maps: &BTreeMap<u32, CostMap>, n: usize) -> Vec<PlanRequest> {
    maps.values()
        .map(|c| PlanRequest::new(c.clone(), clustered(n, c.nx, c.ny)))
        .collect()
}

/// Smooth synthetic maps with near-ties (no recorded maps at this size).
fn smooth(count: usize, side: usize, n: usize) -> Vec<PlanRequest> {
    (0..count)
        .map(|s| {
            let mut c = CostMap::new(8, side, side);
            for k in 1..=8 {
                for nn in 1..=side {
                    for m in 1..=side {
                        let x = 6.0 * m as f64 / side as f64 + 0.2 * k as f64 + s as f64;
                        let y = 6.0 * nn as f64 / side as f64;
                        c.set(k, m, nn, 2.0 + x.sin() * y.cos());
                    }
                }
            }
            PlanRequest::new(c, spread(n, side, side))
        })
        .collect()
}

fn settings(gap: f64) -> PlannerSettings {
    PlannerSettings {
        backend: Backend::Fleet,
        mip_rel_gap: gap,
        time_limit_s: 2.0,
        ..PlannerSettings::default()
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// One table row for `reqs` at `gap`; returns the objectives.
fn report(label: &str, reqs: &[PlanRequest], gap: f64) -> Vec<Option<f64>> {
    let mut planner = FleetPlanner::new(settings(gap));
    let (mut times, mut gaps, mut nodes, mut objectives) = (vec![], vec![], vec![], vec![]);
    let (mut certified, mut within_1s) = (0, 0);
    for req in reqs {
        let mut best = Duration::MAX;
        let mut out = None;
        for _ in 0..3 {
            let t0 = Instant::now();
            let o = planner.plan(req);
            best = best.min(t0.elapsed());
            out = Some(o);
        }
        let out = out.unwrap();
        let g = out.mip_gap.unwrap_or(f64::INFINITY);
        certified += (out.status == PlanStatus::Optimal && g <= 1e-6) as usize;
        within_1s += (out.status == PlanStatus::Optimal && best.as_secs_f64() <= 1.0) as usize;
        times.push(best.as_secs_f64() * 1e3);
        gaps.push(g);
        nodes.push(out.search.map_or(0, |s| s.nodes) as f64);
        objectives.push(out.objective);
    }
    let worst = times.iter().copied().fold(0.0, f64::max);
    let max_gap = gaps.iter().copied().fold(0.0, f64::max);
    eprintln!(
        "| {label} | {} | {:.1} | {:.1} | {}/{} | {:.1e} | {:.1e} | {:.0} | {:.0} |",
        reqs.len(),
        median(times),
        worst,
        within_1s,
        reqs.len(),
        median(gaps.clone()),
        max_gap,
        median(nodes.clone()),
        nodes.iter().copied().fold(0.0, f64::max),
    );
    let _ = certified;
    objectives
}

#[cfg(feature = "highs")]
fn versus_highs(label: &str, reqs: &[PlanRequest], fleet: &[Option<f64>]) {
    use spillsense::planning::MilpPlanner;
    let mut highs = MilpPlanner::new(PlannerSettings {
        backend: Backend::Highs,
        ..settings(1e-6)
    });
    let (mut no_worse, mut diff, mut optimal, mut times) = (0, 0.0, 0, vec![]);
    for (req, jf) in reqs.iter().zip(fleet) {
        let t0 = Instant::now();
        let out = highs.plan(req);
        times.push(t0.elapsed().as_secs_f64() * 1e3);
        optimal += (out.status == PlanStatus::Optimal) as usize;
        let jh = out.objective.unwrap_or(f64::INFINITY);
        let jf = jf.unwrap_or(f64::INFINITY);
        no_worse += (jf <= jh + 1e-9 * jh.abs().max(1.0)) as usize;
        if jh.is_finite() && jf.is_finite() {
            diff += jh - jf;
        }
    }
    eprintln!(
        "HiGHS (2 s limit) on {label}: optimal {optimal}/{n}, median {:.0} ms; fleet no worse on {no_worse}/{n}, mean J_HiGHS − J_fleet = {:.2e}",
        median(times),
        diff / reqs.len() as f64,
        n = reqs.len()
    );
}

fn fleet(c: &mut Criterion) {
    let three = recorded();
    let nine = maps("three_uavs_maps.csv");
    let large = maps("large_grid_maps.csv");
    eprintln!("| instances | plans | median ms | worst ms | optimal within 1 s | median gap | worst gap | median nodes | worst nodes |");
    eprintln!("|---|---|---|---|---|---|---|---|---|");
    let objectives = report("N = 3, 9×9, recorded starts, gap 1e-6", &three, 1e-6);
    report("N = 3, 9×9, recorded starts, gap 1e-3", &three, 1e-3);
    #[cfg(feature = "highs")]
    versus_highs("N = 3, 9×9, recorded starts", &three, &objectives);
    let _ = objectives;
    for n in [2, 3, 4, 6, 8] {
        report(
            &format!("N = {n}, 9×9, spread starts, gap 1e-2"),
            &on_maps(&nine, n),
            1e-2,
        );
    }
    report(
        "N = 4, 19×19 (large-grid maps), gap 1e-2",
        &on_maps(&large, 4),
        1e-2,
    );
    report(
        "N = 4, 19×19 (large-grid maps), clustered starts, gap 1e-2",
        &clustered_on_maps(&large, 4),
        1e-2,
    );
    report(
        "N = 4, 39×39 (synthetic), gap 1e-2",
        &smooth(5, 39, 4),
        1e-2,
    );
    let synthetic: Vec<PlanRequest> = smooth(5, 39, 4)
        .into_iter()
        .map(|r| PlanRequest::new(r.cost, clustered(4, 39, 39)))
        .collect();
    report(
        "N = 4, 39×39 (synthetic), clustered starts, gap 1e-2",
        &synthetic,
        1e-2,
    );

    let mut group = c.benchmark_group("fleet");
    group.sample_size(10);
    let mut p3 = FleetPlanner::new(settings(1e-6));
    group.bench_function("N = 3, 9×9, 30 recorded maps, gap 1e-6", |b| {
        b.iter(|| three.iter().for_each(|r| drop(black_box(p3.plan(r)))))
    });
    let four = on_maps(&nine, 4);
    let mut p = FleetPlanner::new(settings(1e-2));
    group.bench_function("N = 4, 9×9, 30 recorded maps, gap 1e-2", |b| {
        b.iter(|| four.iter().for_each(|r| drop(black_box(p.plan(r)))))
    });
    group.finish();
}

criterion_group!(benches, fleet);
criterion_main!(benches);
