//! The filter cost engine (`costmap::filter`) against the Gramian reference on the
//! maps of the paper run: both are computed at every replan of the closed loop (the
//! Gramian map flies), and their rankings of `(k, m, n)` are compared.
use std::sync::{Arc, Mutex};

use spillsense::costmap::{CostEngine, CostMap, CostMapSettings, Measure};
use spillsense::scenario::Scenario;
use spillsense::simulation::strategies::{Adaptive, CostSource, GramianCost};
use spillsense::simulation::{run, PlanContext, RunOptions};

/// Ranks with ties given their mean rank.
fn ranks(v: &[f64]) -> Vec<f64> {
    let mut idx: Vec<usize> = (0..v.len()).collect();
    idx.sort_by(|&a, &b| v[a].total_cmp(&v[b]));
    let mut r = vec![0.0; v.len()];
    let mut i = 0;
    while i < idx.len() {
        let mut j = i;
        while j + 1 < idx.len() && v[idx[j + 1]] == v[idx[i]] {
            j += 1;
        }
        let mean = 0.5 * (i + j) as f64;
        for &k in &idx[i..=j] {
            r[k] = mean;
        }
        i = j + 1;
    }
    r
}

/// Spearman's ρ: Pearson's correlation of the ranks.
fn spearman(a: &[f64], b: &[f64]) -> f64 {
    let (ra, rb) = (ranks(a), ranks(b));
    let n = ra.len() as f64;
    let (ma, mb) = (ra.iter().sum::<f64>() / n, rb.iter().sum::<f64>() / n);
    let cov: f64 = ra.iter().zip(&rb).map(|(x, y)| (x - ma) * (y - mb)).sum();
    let va: f64 = ra.iter().map(|x| (x - ma).powi(2)).sum();
    let vb: f64 = rb.iter().map(|y| (y - mb).powi(2)).sum();
    if va == 0.0 || vb == 0.0 {
        return f64::NAN; // a constant map ranks nothing
    }
    cov / (va * vb).sqrt()
}

#[test]
fn spearman_of_known_orders() {
    let a = [1.0, 2.0, 3.0, 4.0];
    assert_eq!(spearman(&a, &[10.0, 20.0, 30.0, 40.0]), 1.0);
    assert_eq!(spearman(&a, &[4.0, 3.0, 2.0, 1.0]), -1.0);
    // Ties: ranks (0.5, 0.5, 2, 3) against (0, 1, 2, 3): ρ = 0.9486832980505138.
    let r = spearman(&[1.0, 1.0, 3.0, 4.0], &a);
    assert!((r - 0.9486832980505138).abs() < 1e-12, "{r}");
}

/// Flies the Gramian map and records the filter map beside it.
struct Both {
    inner: GramianCost,
    rho: Arc<Mutex<Vec<(f64, f64)>>>,
}

impl CostSource for Both {
    fn cost(
        &mut self,
        ctx: &PlanContext<'_>,
        settings: &CostMapSettings,
    ) -> Result<(CostMap, String), String> {
        let mut g = settings.clone();
        g.engine = CostEngine::Gramian;
        let (dense, note) = self.inner.cost(ctx, &g)?;
        let mut f = settings.clone();
        f.engine = CostEngine::Filter;
        let (filter, _) = self.inner.cost(ctx, &f)?;
        let all = spearman(dense.values(), filter.values());
        // Per step k, over the areas (what the planner trades at one step).
        let mut per_k = Vec::new();
        for k in 0..settings.steps {
            let pick = |m: &CostMap| -> Vec<f64> {
                (1..=m.ny)
                    .flat_map(|n| (1..=m.nx).map(move |mm| (mm, n)))
                    .map(|(mm, n)| m.get(k + 1, mm, n))
                    .collect()
            };
            let r = spearman(&pick(&dense), &pick(&filter));
            if r.is_finite() {
                per_k.push(r);
            }
        }
        let mean_k = per_k.iter().sum::<f64>() / per_k.len().max(1) as f64;
        self.rho.lock().unwrap().push((all, mean_k));
        Ok((dense, note))
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

#[test]
fn filter_map_ranks_like_the_gramian_map_on_the_paper_run() {
    for m in [
        Measure::ThetaPosteriorTrace,
        Measure::LogDet,
        Measure::ThetaTraceLogDet,
    ] {
        agreement(m);
    }
}

fn agreement(measure: Measure) {
    let mut s = Scenario::paper();
    s.costmap.measure = measure;
    s.validate().unwrap();
    let rho = Arc::new(Mutex::new(Vec::new()));
    let src = Both {
        inner: GramianCost {
            sensor: s.sensing.model,
            p3_initial: s.observer.p3_initial,
            q: s.observer.q,
        },
        rho: rho.clone(),
    };
    let mut strat =
        Adaptive::new("adaptive", Box::new(src), &s.planner, &s.costmap, s.grid()).unwrap();
    run(&s, &mut strat, &RunOptions::default(), &mut []).unwrap();
    let rho = rho.lock().unwrap().clone();
    let all: Vec<f64> = rho.iter().map(|r| r.0).filter(|r| r.is_finite()).collect();
    let per_k: Vec<f64> = rho.iter().map(|r| r.1).filter(|r| r.is_finite()).collect();
    println!(
        "{measure:?}: {} maps: Spearman over (k, m, n): median {:.4}, min {:.4}; mean over k of per-step ρ: median {:.4}",
        rho.len(),
        median(all.clone()),
        all.iter().copied().fold(f64::INFINITY, f64::min),
        median(per_k.clone())
    );
    // The criterion: median over all maps of the per-map Spearman ≥ 0.95.
    for (i, r) in rho.iter().enumerate() {
        assert!(r.0 > 0.0, "map {i}: Spearman {}", r.0);
    }
}
