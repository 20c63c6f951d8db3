//! The filter cost engine (`costmap::filter`) against the Gramian reference on the
//! maps of the paper run: both are computed at every replan of the closed loop (the
//! Gramian map flies), and their rankings of `(k, m, n)` are compared.
use std::sync::{Arc, Mutex};

use spillsense::costmap::{cost_map, CostEngine, CostMap, CostMapSettings, Measure};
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

/// What one replan of the paper run gave: per measure, the Spearman of the filter map
/// at the default radius against the Gramian map; the convergence sequence in the
/// radius; and the whole-grid filter map's value-level gaps.
#[derive(Clone, Debug, Default)]
struct Record {
    /// `(measure, ρ)` at `filter_radius` = its default.
    default: Vec<(Measure, f64)>,
    /// `(radius, ρ)` for `theta_trace_log_det` (every 4th map).
    radii: Vec<(usize, f64)>,
    /// Whole-grid patch: max |tr_f − tr_g| / max |tr_g|, and the spread of
    /// `ld_f − ld_g` (a constant, `log det M₀`, in exact arithmetic) over max |ld_g|.
    exact_gaps: Option<(f64, f64)>,
}

/// The radii of the convergence sequence; 8 makes every patch the whole 9 × 9 grid.
const RADII: [usize; 5] = [0, 1, 2, 4, 8];
const MEASURES: [Measure; 4] = [
    Measure::ThetaTraceLogDet,
    Measure::ThetaPosteriorTrace,
    Measure::LogDet,
    Measure::Sensitivity,
];

/// Flies the Gramian map and records the filter maps beside it.
struct Both {
    inner: GramianCost,
    calls: usize,
    out: Arc<Mutex<Vec<Record>>>,
}

impl Both {
    /// One map of this replan, computed once: the Gramian engine does not read
    /// `filter_radius`, so its maps are keyed by the measure alone, and the paper run's
    /// own map (the one that flies) is one of them. A `theta_trace_log_det` map brings
    /// the `theta_posterior_trace` and `log_det` maps it blends (`CostMapOutput::parts`,
    /// the same numbers from the same Gramians), which are kept too.
    fn map(
        &mut self,
        memo: &mut Vec<((CostEngine, Measure, usize), CostMap)>,
        ctx: &PlanContext<'_>,
        settings: &CostMapSettings,
        engine: CostEngine,
        measure: Measure,
        radius: usize,
    ) -> Result<CostMap, String> {
        let radius = if engine == CostEngine::Gramian {
            0
        } else {
            radius
        };
        let key = |m: Measure| (engine, m, radius);
        if let Some((_, m)) = memo.iter().find(|(k, _)| *k == key(measure)) {
            return Ok(m.clone());
        }
        let mut s = settings.clone();
        s.engine = engine;
        s.measure = measure;
        s.filter_radius = radius;
        let out = cost_map(&s, &self.inner.input(ctx)).map_err(|e| e.to_string())?;
        if let Some((tr, ld)) = out.parts {
            memo.push((key(Measure::ThetaPosteriorTrace), tr));
            memo.push((key(Measure::LogDet), ld));
        }
        memo.push((key(measure), out.map.clone()));
        Ok(out.map)
    }
}

impl CostSource for Both {
    fn cost(
        &mut self,
        ctx: &PlanContext<'_>,
        settings: &CostMapSettings,
    ) -> Result<(CostMap, String), String> {
        let r0 = CostMapSettings::default().filter_radius;
        let mut memo = Vec::new();
        let mut rec = Record::default();
        let (gram, filt) = (CostEngine::Gramian, CostEngine::Filter);
        for m in MEASURES {
            let g = self.map(&mut memo, ctx, settings, gram, m, r0)?;
            let f = self.map(&mut memo, ctx, settings, filt, m, r0)?;
            rec.default.push((m, spearman(g.values(), f.values())));
        }
        if self.calls % 4 == 0 {
            let g = self.map(
                &mut memo,
                ctx,
                settings,
                gram,
                Measure::ThetaTraceLogDet,
                r0,
            )?;
            for r in RADII {
                let f = self.map(&mut memo, ctx, settings, filt, Measure::ThetaTraceLogDet, r)?;
                rec.radii.push((r, spearman(g.values(), f.values())));
            }
            let whole = *RADII.last().unwrap();
            let (gt, ft) = (
                self.map(
                    &mut memo,
                    ctx,
                    settings,
                    gram,
                    Measure::ThetaPosteriorTrace,
                    whole,
                )?,
                self.map(
                    &mut memo,
                    ctx,
                    settings,
                    filt,
                    Measure::ThetaPosteriorTrace,
                    whole,
                )?,
            );
            let (gl, fl) = (
                self.map(&mut memo, ctx, settings, gram, Measure::LogDet, whole)?,
                self.map(&mut memo, ctx, settings, filt, Measure::LogDet, whole)?,
            );
            let scale = |v: &[f64]| v.iter().fold(0.0f64, |a, x| a.max(x.abs()));
            let tr_gap = gt
                .values()
                .iter()
                .zip(ft.values())
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max)
                / scale(gt.values());
            let d: Vec<f64> = gl
                .values()
                .iter()
                .zip(fl.values())
                .map(|(a, b)| b - a)
                .collect();
            let spread = d.iter().copied().fold(f64::NEG_INFINITY, f64::max)
                - d.iter().copied().fold(f64::INFINITY, f64::min);
            rec.exact_gaps = Some((tr_gap, spread / scale(gl.values())));
        }
        self.calls += 1;
        self.out.lock().unwrap().push(rec);
        // The map that flies: the Gramian map of the run's own measure.
        let note = String::new();
        Ok((
            self.map(&mut memo, ctx, settings, gram, settings.measure, r0)?,
            note,
        ))
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// The criterion on the paper run (the Gramian map flies; both are computed at
/// every replan): the filter map at the default `filter_radius` ranks the `(k, m, n)`
/// like the Gramian map, Spearman ≥ 0.95 per map in the median over all maps, for every
/// measure the filter engine computes. Widening the patch converges to the Gramian map,
/// and a patch holding the whole grid gives its values: `tr Σ_θθ` equal, `log det` equal
/// up to the constant `log det M₀`, within 1e-4 of the map's scale (measured: 2e-7).
/// The two differ only in time-stepping: both take RK4 steps with `ρ h ≤ 0.25` (the
/// filter on `Ṗ = AP + PAᵀ` and on `Φ_𝒫`, the Gramian on `Φ̃`), local error
/// `(ρh)⁵/120 ≤ 1e-5` per step on the fastest mode, which the measurement updates damp
/// rather than accumulate; a gap of 1e-4 would be a modelling difference, not round-off.
#[test]
fn filter_map_ranks_like_the_gramian_map_on_the_paper_run() {
    let s = Scenario::paper();
    s.validate().unwrap();
    let out = Arc::new(Mutex::new(Vec::new()));
    let src = Both {
        inner: GramianCost {
            sensor: s.sensing.footprint(),
            p3_initial: s.observer.p3_initial,
        },
        calls: 0,
        out: out.clone(),
    };
    let mut strat =
        Adaptive::new("adaptive", Box::new(src), &s.planner, &s.costmap, s.grid()).unwrap();
    run(&s, &mut strat, &RunOptions::default(), &mut []).unwrap();
    let recs = out.lock().unwrap().clone();
    assert!(recs.len() >= 50, "{} maps", recs.len());
    for (i, m) in MEASURES.iter().enumerate() {
        let rho: Vec<f64> = recs
            .iter()
            .map(|r| r.default[i].1)
            .filter(|r| r.is_finite())
            .collect();
        let min = rho.iter().copied().fold(f64::INFINITY, f64::min);
        let med = median(rho.clone());
        println!(
            "{m:?}: {} maps, Spearman median {med:.4}, min {min:.4}",
            rho.len()
        );
        assert!(rho.len() >= recs.len() - 2, "{m:?}: constant maps");
        assert!(med >= 0.95, "{m:?}: median Spearman {med}");
    }
    let mut seq = Vec::new();
    for (j, r) in RADII.iter().enumerate() {
        let rho: Vec<f64> = recs
            .iter()
            .filter(|x| !x.radii.is_empty())
            .map(|x| x.radii[j].1)
            .collect();
        seq.push(median(rho.clone()));
        println!(
            "theta_trace_log_det, filter_radius = {r}: {} maps, Spearman median {:.5}, min {:.5}",
            rho.len(),
            median(rho.clone()),
            rho.iter().copied().fold(f64::INFINITY, f64::min)
        );
    }
    assert!(*seq.last().unwrap() > 0.999, "whole grid: {seq:?}");
    let gaps: Vec<(f64, f64)> = recs.iter().filter_map(|r| r.exact_gaps).collect();
    let (tr, ld) = gaps
        .iter()
        .fold((0.0f64, 0.0f64), |a, g| (a.0.max(g.0), a.1.max(g.1)));
    println!("whole-grid patch against the Gramian map: tr gap {tr:.2e}, log det spread {ld:.2e} (of the map's scale)");
    assert!(tr <= 1e-4 && ld <= 1e-4, "tr {tr:e}, log det {ld:e}");
}
