//! The cost approximator (35)–(41) against independent computations: the transition
//! matrix against its defining properties, the Gramian against matrix exponentials and
//! against the Lyapunov equation, and the measures' robustness to the quadrature step.
//! Figures the report quotes are printed; run with `--nocapture`.
use std::sync::Arc;

use faer::linalg::solvers::Solve;
use faer::Mat;
use spillsense::costmap::{
    cost_map, cost_map_with, extended_a, extended_gramians, propagate, write_cost_map_pngs,
    CostMap, CostMapError, CostMapInput, CostMapSettings, CostMapStatus, GramianReference, Measure,
    Transition,
};
use spillsense::grid::Grid;
use spillsense::process::{
    Boundary, FixedSource, ProcessModel, SourceScaling, SourceTrack, UniformFlow,
};
use spillsense::scenario::Scenario;
use spillsense::sensing::{Footprint, MeasurementMatrix};

/// Every measure, as the sweep lists them.
fn all() -> Vec<Measure> {
    spillsense::app::all_measures()
}

fn small_model(
    nx: usize,
    ny: usize,
    diffusion: f64,
    u: f64,
    v: f64,
    sources: &[[f64; 2]],
) -> ProcessModel {
    ProcessModel {
        grid: Grid::new(nx, ny, 50.0),
        diffusion,
        flow: Arc::new(UniformFlow { u, v }),
        sources: sources
            .iter()
            .map(|&p| Arc::new(FixedSource { position: p }) as Arc<dyn SourceTrack>)
            .collect(),
        boundary: Boundary::default(),
        scaling: SourceScaling::Literal,
        advection: Default::default(),
    }
}

/// `e^{a}` by scaling and squaring with a 24-term Taylor series (independent of RK4).
fn expm(a: &Mat<f64>) -> Mat<f64> {
    let n = a.nrows();
    let norm = (0..n)
        .map(|j| (0..n).map(|i| a[(i, j)].abs()).sum::<f64>())
        .fold(0.0, f64::max);
    let s = if norm > 0.5 {
        (norm / 0.5).log2().ceil() as i32
    } else {
        0
    };
    let b = a * faer::Scale(0.5f64.powi(s));
    let mut term = Mat::<f64>::identity(n, n);
    let mut sum = term.clone();
    for k in 1..=24 {
        term = &term * &b * faer::Scale(1.0 / k as f64);
        sum += &term;
    }
    for _ in 0..s {
        sum = &sum * &sum;
    }
    sum
}

fn rel_diff(a: faer::MatRef<'_, f64>, b: faer::MatRef<'_, f64>) -> f64 {
    (a - b).norm_l2() / b.norm_l2().max(f64::MIN_POSITIVE)
}

fn frob(a: faer::MatRef<'_, f64>) -> f64 {
    a.norm_l2()
}

/// `Cᵀ C` (dense) of a measurement matrix.
fn ctc(c: &MeasurementMatrix) -> Mat<f64> {
    let d = c.to_dense();
    d.transpose() * &d
}

/// Extend an `n × n` matrix to `N × N` by zeros (`C̃ᵀ C̃ = blkdiag(CᵀC, 0)`).
fn pad(m: &Mat<f64>, dim: usize) -> Mat<f64> {
    Mat::from_fn(dim, dim, |i, j| {
        if i < m.nrows() && j < m.ncols() {
            m[(i, j)]
        } else {
            0.0
        }
    })
}

// ---------------------------------------------------------------- transition matrix

#[test]
fn transition_is_identity_at_start_and_a_semigroup() {
    let s = Scenario::paper();
    let model = s.process_model();
    let tr = Transition::integrate(&model, 20.0, &[20.0]);
    let eye = Mat::<f64>::identity(83, 83);
    assert_eq!(tr.full(0), eye, "Φ̃(t, t) must be exactly I");

    // Split at a time off the RK4 step grid, so the two routes take different steps.
    let (t0, t1, t2) = (10.0, 33.3, 60.0);
    let direct = Transition::integrate(&model, t0, &[t2]).full(0);
    let first = Transition::integrate(&model, t0, &[t1]).full(0);
    let second = Transition::integrate(&model, t1, &[t2]).full(0);
    let composed = &second * &first;
    let semigroup = rel_diff(composed.as_ref(), direct.as_ref());
    // RK4 error estimate: the same matrix with steps of 0.05 s (requested times every
    // 0.05 s force the smaller step).
    let fine_times: Vec<f64> = (1..=1000).map(|i| t0 + 0.05 * i as f64).collect();
    let fine = Transition::integrate(&model, t0, &fine_times).full(999);
    let rk4 = rel_diff(direct.as_ref(), fine.as_ref());
    println!(
        "transition (paper model, [10, 60] s): semigroup rel. error {semigroup:.2e}, \
         RK4 (0.5 s vs 0.05 s) rel. error {rk4:.2e}, ‖Φ̃‖_F = {:.3}",
        frob(direct.as_ref())
    );
    // Global RK4 error ≲ T h⁴ |λ|⁵ / 120 with |λ| ≲ 0.2 s⁻¹, h = 0.5 s, T = 50 s:
    // at most 8e-6, measured 3e-9 (most modes are slower). 1e-7 still catches a wrong
    // stage weight, which makes the scheme O(h²) or worse (error ~1e-4).
    assert!(semigroup < 1e-7, "semigroup error {semigroup:e}");
    assert!(rk4 < 1e-7, "RK4 error {rk4:e}");
    // The θ block really is integrated: Γ ≠ 0 over 50 s of a moving source.
    let gamma = direct.as_ref().submatrix(0, 81, 81, 2);
    assert!(frob(gamma) > 1.0, "‖Γ‖ = {}", frob(gamma));
}

#[test]
fn transition_matches_matrix_exponential_on_a_time_invariant_system() {
    let model = small_model(3, 3, 20.0, 0.3, -0.2, &[[75.0, 60.0], [120.0, 130.0]]);
    let ops = model.operators(0.0);
    let at = extended_a(&ops);
    for tau in [0.7, 5.0, 23.0] {
        let tr = Transition::integrate(&model, 1.0, &[1.0 + tau]);
        let e = expm(&(&at * faer::Scale(tau)));
        let d = rel_diff(tr.full(0).as_ref(), e.as_ref());
        // RK4 at h ≤ 0.5 s on |λ| ≲ 0.3 s⁻¹: measured ≤ 4e-10; Taylor expm is exact
        // to round-off (1e-15).
        assert!(d < 1e-8, "τ = {tau}: rel. diff {d:e}");
    }
}

// ---------------------------------------------------------------- Gramian vs expm

/// Simpson's rule for `∫ f` on `n` (even) intervals of `[a, b]`, `f(τ, Φ̃(τ, r))`
/// with `Φ̃` stepped by the exact `e^{Ã δ}`.
fn simpson_gramian(
    at: &Mat<f64>,
    r: f64,
    a: f64,
    b: f64,
    n: usize,
    ctc_at: impl Fn(f64) -> Mat<f64>,
) -> Mat<f64> {
    let dim = at.nrows();
    let d = (b - a) / n as f64;
    let step = expm(&(at * faer::Scale(d)));
    let mut phi = expm(&(at * faer::Scale(a - r)));
    let mut sum = Mat::<f64>::zeros(dim, dim);
    for i in 0..=n {
        let tau = a + i as f64 * d;
        let w = if i == 0 || i == n {
            1.0
        } else if i % 2 == 1 {
            4.0
        } else {
            2.0
        };
        let f = phi.transpose() * ctc_at(tau) * &phi;
        sum += f * faer::Scale(w * d / 3.0);
        phi = &step * &phi;
    }
    sum
}

/// Worst relative error `(past, past + future)` over all areas and steps of the
/// approximator's Gramians (quadrature step `hq`) against expm + fine Simpson.
fn gramian_errors(reference: GramianReference, hq: f64) -> (f64, f64) {
    let model = small_model(3, 3, 20.0, 0.3, -0.2, &[[75.0, 60.0], [120.0, 130.0]]);
    let grid = model.grid;
    let at = extended_a(&model.operators(0.0));
    let dim = at.nrows();
    let (t, t_past) = (6.0, 4.0);
    let t0 = t - t_past;
    // A sensor moving on a straight line inside one cell, so C(q(τ)) is smooth.
    let q = |tau: f64| [60.0 + 5.0 * (tau - t0), 70.0 + 3.0 * (tau - t0)];
    let c_of = |tau: f64| MeasurementMatrix::new(&grid, Footprint::FourRow, &[q(tau)], None);
    let ns = (t_past / hq).round() as usize;
    let samples: Vec<(f64, MeasurementMatrix)> = (0..=ns)
        .map(|i| {
            let tau = t0 + hq * i as f64;
            (tau, c_of(tau))
        })
        .collect();
    let settings = CostMapSettings {
        dt_plan: 2.0,
        steps: 3,
        t_past,
        quadrature_dt: hq,
        reference,
        ..Default::default()
    };
    let mut input = CostMapInput::new(&model, t);
    input.samples = &samples;
    let g = extended_gramians(&settings, &input).unwrap();
    assert_eq!(g.t0, t0);
    assert_eq!(g.past_samples, ns + 1);
    let past_ref = simpson_gramian(&at, t0, t0, t, 800, |tau| pad(&ctc(&c_of(tau)), dim));
    let r = match reference {
        GramianReference::PastStart => t0,
        GramianReference::Now => t,
    };
    let past_err = rel_diff(g.past.as_ref(), past_ref.as_ref());
    let mut worst: f64 = 0.0;
    for m in 1..=3 {
        for n in 1..=3 {
            let c = pad(
                &ctc(&MeasurementMatrix::new(
                    &grid,
                    Footprint::FourRow,
                    &[[50.0 * m as f64, 50.0 * n as f64]],
                    None,
                )),
                dim,
            );
            for k in 1..=3 {
                let fut = simpson_gramian(&at, r, t, t + 2.0 * k as f64, 400 * k, |_| c.clone());
                let want = &past_ref + &fut;
                worst = worst.max(rel_diff(g.get(k, m, n), want.as_ref()));
            }
        }
    }
    (past_err, worst)
}

#[test]
fn gramian_matches_matrix_exponentials_and_fine_simpson() {
    for reference in [GramianReference::PastStart, GramianReference::Now] {
        let (p1, w1) = gramian_errors(reference, 0.1);
        let (p2, w2) = gramian_errors(reference, 0.05);
        println!(
            "Gramian vs expm + Simpson ({reference:?}): worst rel. error past / total \
             {p1:.2e} / {w1:.2e} at h = 0.1 s, {p2:.2e} / {w2:.2e} at h = 0.05 s \
             (ratio {:.2})",
            w1 / w2
        );
        // The trapezoid rule is second order: halving h divides the error by 4 (3..5
        // allows the O(h⁴) remainder); RK4 adds < 1e-10 (transition tests), far below.
        // An O(h) mistake (a missing end half-weight) would give a ratio near 2.
        for (a, b) in [(p1, p2), (w1, w2)] {
            assert!(
                (3.0..5.0).contains(&(a / b)),
                "{reference:?}: ratio {}",
                a / b
            );
        }
        // Absolute bound at h = 0.05 s: (h²/12) · max|f''|/|f| ≈ 2e-4 · 0.5.
        assert!(w2 < 2e-4, "{reference:?}: rel. error {w2:e}");
    }
}

// ---------------------------------------------------------------- Lyapunov

#[test]
fn long_horizon_gramian_solves_the_lyapunov_equation() {
    // Diffusion 100 m² s⁻¹ on h = 50 m: A is stable with slowest rate about 0.047 s⁻¹,
    // so over 400 s the tail e^{−2·0.047·400} is ~1e-16.
    let model = small_model(3, 3, 100.0, 0.5, 0.3, &[[80.0, 90.0]]);
    let n = model.n_states();
    let a = model.operators(0.0).a.to_dense();
    let settings = CostMapSettings {
        dt_plan: 50.0,
        steps: 8,
        t_past: 40.0,
        quadrature_dt: 0.05,
        ..Default::default()
    };
    let input = CostMapInput::new(&model, 0.0);
    let g = extended_gramians(&settings, &input).unwrap();
    assert_eq!(g.past_samples, 0);
    // (I ⊗ Aᵀ + Aᵀ ⊗ I) vec W = −vec(CᵀC), column-major vec.
    let mut kron = Mat::<f64>::zeros(n * n, n * n);
    for j in 0..n {
        for i in 0..n {
            for l in 0..n {
                // (I ⊗ Aᵀ): block (j, j) is Aᵀ.
                kron[(j * n + i, j * n + l)] += a[(l, i)];
                // (Aᵀ ⊗ I): block (j, l) is A[l, j] I.
                kron[(j * n + i, l * n + i)] += a[(l, j)];
            }
        }
    }
    let lu = kron.partial_piv_lu();
    let (mut worst8, mut best1) = (0.0f64, f64::INFINITY);
    for m in 1..=3 {
        for nn in 1..=3 {
            let j = model.grid.index(m, nn);
            let mut rhs = Mat::<f64>::zeros(n * n, 1);
            rhs[(j * n + j, 0)] = -1.0;
            let v = lu.solve(&rhs);
            let w = Mat::from_fn(n, n, |i, l| v[(l * n + i, 0)]);
            let cc8 = g.get(8, m, nn).submatrix(0, 0, n, n);
            let cc1 = g.get(1, m, nn).submatrix(0, 0, n, n);
            worst8 = worst8.max(rel_diff(cc8, w.as_ref()));
            best1 = best1.min(rel_diff(cc1, w.as_ref()));
        }
    }
    println!("Lyapunov: rel. error at 400 s {worst8:.2e}, at 50 s (not converged) {best1:.2e}");
    // Trapezoid at 0.05 s: ≈ (h²/12) |f'(0)| / ‖W‖ ~ 1e-5; the tail is negligible.
    assert!(worst8 < 1e-4, "rel. error {worst8:e}");
    // ... and the test can tell: after 50 s the Gramian has not converged.
    assert!(best1 > 20.0 * worst8, "50 s already within {best1:e}?");
}

// ---------------------------------------------------------------- paper scenario

/// The circular baseline of §10: radius 50 m, period 100 s, CCW, phase 0 at t = 0.
fn circle(centre: [f64; 2], tau: f64) -> [f64; 2] {
    let ph = 2.0 * std::f64::consts::PI * tau / 100.0;
    [centre[0] + 50.0 * ph.cos(), centre[1] + 50.0 * ph.sin()]
}

/// The paper scenario's model and grid at `t = 100 s`, with the circle-flight samples of
/// the 40 s before (the cost map's usual past horizon).
fn paper_at_100_s() -> (ProcessModel, Grid, f64, Vec<(f64, MeasurementMatrix)>) {
    let s = Scenario::paper();
    let grid = s.grid();
    let t = 100.0;
    let samples = circle_samples(&grid, &CENTRES, t - 40.0, t, 0.5);
    (s.process_model(), grid, t, samples)
}

fn circle_samples(
    grid: &Grid,
    centres: &[[f64; 2]],
    from: f64,
    to: f64,
    dt: f64,
) -> Vec<(f64, MeasurementMatrix)> {
    let steps = ((to - from) / dt).round() as usize;
    (0..=steps)
        .map(|i| {
            let tau = from + dt * i as f64;
            let q: Vec<[f64; 2]> = centres.iter().map(|&c| circle(c, tau)).collect();
            (
                tau,
                MeasurementMatrix::new(grid, Footprint::FourRow, &q, None),
            )
        })
        .collect()
}

const CENTRES: [[f64; 2]; 2] = [[150.0, 300.0], [450.0, 300.0]];

/// Open-loop `Ψ(t)` from `Ψ(0) = 0` (what the observer's Ψ looks like without gain).
fn open_loop_psi(model: &ProcessModel, t: f64) -> Mat<f64> {
    let z = Mat::zeros(model.n_states(), model.n_theta());
    propagate(model, z.as_ref(), 0.0, &[t]).pop().unwrap()
}

/// Spectrum of the past Gramian of UAV 1 on its circle over [0, 50] s; returns the rank.
fn one_sensor_rank(model: &ProcessModel, grid: &Grid, sensor: Footprint) -> usize {
    let samples: Vec<(f64, MeasurementMatrix)> = (0..=100)
        .map(|i| {
            let tau = 0.5 * i as f64;
            (
                tau,
                MeasurementMatrix::new(grid, sensor, &[circle(CENTRES[0], tau)], None),
            )
        })
        .collect();
    let settings = CostMapSettings {
        t_past: 50.0,
        steps: 1,
        ..Default::default()
    };
    let mut input = CostMapInput::new(model, 50.0);
    input.samples = &samples;
    let g = extended_gramians(&settings, &input).unwrap();
    let eig = g.past.self_adjoint_eigenvalues(faer::Side::Lower).unwrap();
    let smax = eig.iter().fold(0.0f64, |a, l| a.max(l.abs()));
    let smin = eig.iter().fold(f64::INFINITY, |a, l| a.min(l.abs()));
    let tol = 83.0 * f64::EPSILON * smax;
    let rank = eig.iter().filter(|l| l.abs() > tol).count();
    let negative = eig.iter().filter(|l| **l < 0.0).count();
    let above: Vec<String> = [1e-3, 1e-6, 1e-9, 1e-12]
        .iter()
        .map(|rel| {
            let r = eig.iter().filter(|l| l.abs() > rel * smax).count();
            format!("{r} above {rel:.0e} σ_max")
        })
        .collect();
    println!(
        "paper, one UAV ({sensor:?} sensor) on its circle over [0, 50] s (past part only): σ_max = {smax:.3e}, \
         σ_min = {smin:.3e}, numerical rank {rank} of 83 (tol N ε σ_max = {tol:.1e}), \
         {negative} negative round-off eigenvalues; {}",
        above.join(", ")
    );
    assert!(smin < 1e-12 * smax);
    rank
}

#[test]
fn paper_gramian_is_numerically_rank_deficient() {
    let s = Scenario::paper();
    let model = s.process_model();
    let grid = s.grid();

    // One sensor over 50 s (spec §8's figure): the past part alone, both sensor models.
    for sensor in [Footprint::Point, Footprint::FourRow] {
        let rank = one_sensor_rank(&model, &grid, sensor);
        assert!(
            rank < 42,
            "{sensor:?}: rank {rank} of 83, far below expected"
        );
    }

    // Two UAVs, T_H = 40 s, full map (40) at t = 50 and 100.
    for t in [50.0, 100.0] {
        let samples = circle_samples(&grid, &CENTRES, (t - 40.0f64).max(0.0), t, 0.5);
        let settings = CostMapSettings {
            measure: Measure::InverseSigmaMin,
            ..Default::default()
        };
        let mut input = CostMapInput::new(&model, t);
        input.samples = &samples;
        let out = cost_map(&settings, &input).unwrap();
        let sp = out.diagnostics.spectrum.unwrap();
        let (lo, hi) = out.diagnostics.range.unwrap();
        println!(
            "paper, two UAVs on circles, t = {t}, T_H = 40 s, N_H = 8: σ_max in [{:.3e}, {:.3e}], \
             σ_min in [{:.3e}, {:.3e}], numerical rank in [{}, {}] of {}; 1/σ_min in [{lo:.3e}, {hi:.3e}] \
             ({:.0} decades); status {:?}",
            sp.sigma_max.0,
            sp.sigma_max.1,
            sp.sigma_min.0,
            sp.sigma_min.1,
            sp.rank.0,
            sp.rank.1,
            sp.dim,
            (hi / lo).log10(),
            out.status
        );
        assert_eq!(sp.dim, 83);
        // Every area's σ_min lies below its own rank tolerance N ε σ_max (so 1/σ_min
        // is round-off), and at least 10 directions are numerically unobserved.
        assert!(sp.rank.1 <= 73, "rank up to {} of 83", sp.rank.1);
        assert!(sp.sigma_min.1 < 83.0 * f64::EPSILON * sp.sigma_max.0);
    }
}

// ---------------------------------------------------------------- robustness

/// Spearman's rank correlation with average ranks for ties.
fn spearman(a: &[f64], b: &[f64]) -> f64 {
    fn ranks(x: &[f64]) -> Vec<f64> {
        let mut idx: Vec<usize> = (0..x.len()).collect();
        idx.sort_by(|&i, &j| x[i].total_cmp(&x[j]));
        let mut r = vec![0.0; x.len()];
        let mut i = 0;
        while i < idx.len() {
            let mut j = i;
            while j + 1 < idx.len() && x[idx[j + 1]] == x[idx[i]] {
                j += 1;
            }
            for &k in &idx[i..=j] {
                r[k] = 0.5 * (i + j) as f64;
            }
            i = j + 1;
        }
        r
    }
    let (ra, rb) = (ranks(a), ranks(b));
    let n = a.len() as f64;
    let ma = ra.iter().sum::<f64>() / n;
    let mb = rb.iter().sum::<f64>() / n;
    let cov: f64 = ra.iter().zip(&rb).map(|(x, y)| (x - ma) * (y - mb)).sum();
    let va: f64 = ra.iter().map(|x| (x - ma).powi(2)).sum();
    let vb: f64 = rb.iter().map(|y| (y - mb).powi(2)).sum();
    cov / (va * vb).sqrt()
}

#[test]
fn well_posed_measures_rank_areas_the_same_at_two_quadrature_steps() {
    let s = Scenario::paper();
    let model = s.process_model();
    let grid = s.grid();
    let t = 100.0;
    let psi = open_loop_psi(&model, t);
    let mut maps = Vec::new();
    for hq in [0.5, 0.25] {
        let samples = circle_samples(&grid, &CENTRES, t - 40.0, t, hq);
        let mut row = Vec::new();
        for measure in all() {
            let settings = CostMapSettings {
                measure,
                quadrature_dt: hq,
                ..Default::default()
            };
            let mut input = CostMapInput::new(&model, t);
            input.samples = &samples;
            input.psi = Some(psi.as_ref());
            row.push(cost_map(&settings, &input).unwrap().map);
        }
        maps.push(row);
    }
    for (i, measure) in all().iter().enumerate() {
        let rho = spearman(maps[0][i].values(), maps[1][i].values());
        let v = maps[0][i].values();
        let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        println!(
            "Spearman ρ over all (k, m, n), quadrature 0.5 s vs 0.25 s, {measure:?}: {rho:.4} \
             (U in [{lo:.6e}, {hi:.6e}])"
        );
        match measure {
            // (40): round-off, expected to rank poorly; reported, not asserted.
            Measure::InverseSigmaMin => {}
            // λ_min(W̃ + Π) is the prior's 1/p3_initial wherever W̃ has a null space in
            // the c block (here: every area), so the map is flat and its ranking is
            // round-off. Assert the flatness instead.
            Measure::InverseSigmaMinPrior => {
                assert!(
                    (hi - lo) / hi < 1e-9,
                    "{measure:?} is not flat: [{lo}, {hi}]"
                )
            }
            _ => assert!(rho > 0.99, "{measure:?}: ρ = {rho}"),
        }
    }
}

#[test]
fn blend_is_the_weighted_sum_of_the_normalised_trace_and_log_det_maps() {
    let (model, grid, t, samples) = paper_at_100_s();
    let map_of = |measure, blend_weight| {
        let settings = CostMapSettings {
            measure,
            blend_weight,
            ..Default::default()
        };
        let mut input = CostMapInput::new(&model, t);
        input.samples = &samples;
        cost_map(&settings, &input).unwrap().map
    };
    // The two parts, each computed by its own measure and normalised by hand.
    let norm = |m: &CostMap| {
        let v = m.values();
        let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        assert!(hi > lo, "a flat part would make the blend meaningless");
        v.iter().map(|x| (x - lo) / (hi - lo)).collect::<Vec<_>>()
    };
    let tr = norm(&map_of(Measure::ThetaPosteriorTrace, 0.5));
    let ld = norm(&map_of(Measure::LogDet, 0.5));
    for beta in [0.0, 0.3, 1.0] {
        let b = map_of(Measure::ThetaTraceLogDet, beta);
        // Same factorisations in the same order; 1e-12 allows the different summation
        // order of the normalisation on values in [0, 1].
        for (i, &u) in b.values().iter().enumerate() {
            let want = (1.0 - beta) * tr[i] + beta * ld[i];
            assert!(
                (u - want).abs() < 1e-12,
                "β = {beta}, entry {i}: {u} vs {want}"
            );
        }
    }
    // The two parts disagree somewhere, or the blend would be a renaming.
    let worst = tr
        .iter()
        .zip(&ld)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(worst > 0.1, "trace and log det maps agree to {worst}");
    // β outside [0, 1] is refused by validation, naming the field.
    let bad = CostMapSettings {
        blend_weight: 1.5,
        ..Default::default()
    };
    assert_eq!(bad.validate(&grid).unwrap_err().path, "blend_weight");
}

/// A cost measure defined here, outside the crate, in one `impl`: `U = −log det(W̃ + Π)`
/// from the eigenvalues of `W̃ + Π` (faer's symmetric eigensolver), where the crate's
/// `log_det` takes the Cholesky factor. Adding a measure to the crate is this `impl`
/// in a file of `src/costmap/measure/` and an arm of `Measure`.
struct LogDetByEigenvalues;

impl spillsense::costmap::CostMeasure for LogDetByEigenvalues {
    fn about(&self) -> spillsense::costmap::About {
        spillsense::costmap::About::of_posterior("log_det_by_eigenvalues")
    }

    fn value(&self, g: spillsense::costmap::Gramian<'_>) -> Result<f64, String> {
        let (w, prior) = (g.w, g.prior);
        // The crate's prior is stored in its lower triangle (as is W̃): mirror both.
        let m = Mat::from_fn(w.nrows(), w.ncols(), |i, j| {
            let (i, j) = if i >= j { (i, j) } else { (j, i) };
            w[(i, j)] + prior[(i, j)]
        });
        let eig = m
            .self_adjoint_eigenvalues(faer::Side::Lower)
            .map_err(|e| format!("{e:?}"))?;
        if eig[0] <= 0.0 {
            return Err(format!(
                "W̃ + Π is not positive definite: λ_min = {}",
                eig[0]
            ));
        }
        Ok(-eig.iter().map(|l| l.ln()).sum::<f64>())
    }
}

#[test]
fn a_measure_defined_outside_the_crate_builds_the_same_map_as_its_builtin_twin() {
    let (model, _, t, samples) = paper_at_100_s();
    let settings = CostMapSettings {
        measure: Measure::LogDet,
        ..Default::default()
    };
    let mut input = CostMapInput::new(&model, t);
    input.samples = &samples;
    let builtin = cost_map(&settings, &input).unwrap().map;
    let ours = cost_map_with(&settings, &input, &LogDetByEigenvalues)
        .unwrap()
        .map;
    // log det of a 162 × 162 matrix with eigenvalues spread over many decades: the
    // Cholesky and eigenvalue routes agree to round-off of the sum of 162 logarithms,
    // 1e-9 relative to the map's spread (the planner only compares entries).
    let v = builtin.values();
    let spread = v.iter().copied().fold(f64::NEG_INFINITY, f64::max)
        - v.iter().copied().fold(f64::INFINITY, f64::min);
    assert!(spread > 0.0);
    for (i, (a, b)) in v.iter().zip(ours.values()).enumerate() {
        assert!((a - b).abs() <= 1e-9 * spread, "entry {i}: {a} vs {b}");
    }
    // The filter engine has no form for it, and says so by name.
    let filter = CostMapSettings {
        engine: spillsense::costmap::CostEngine::Filter,
        ..settings
    };
    let e = cost_map_with(&filter, &input, &LogDetByEigenvalues).unwrap_err();
    assert!(e.to_string().contains("log_det_by_eigenvalues"), "{e}");
    // The crate's own rules carry the names of their enum arms.
    for m in all() {
        let name = serde_json::to_value(m).unwrap();
        assert_eq!(name.as_str(), Some(m.rule().about().name), "{m:?}");
    }
}

// ---------------------------------------------------------------- statuses, errors, output

#[test]
fn exactly_singular_gramian_is_reported_not_a_panic() {
    // No current, no diffusion: Φ = I, and one static sensor sees one node only.
    let model = small_model(3, 3, 0.0, 0.0, 0.0, &[]);
    let settings = CostMapSettings {
        measure: Measure::InverseSigmaMin,
        ..Default::default()
    };
    let out = cost_map(&settings, &CostMapInput::new(&model, 0.0)).unwrap();
    assert_eq!(out.status, CostMapStatus::NonFinite { count: 8 * 9 });
    assert!(out.map.normalized().values().iter().all(|&v| v == 1.0));
    assert_eq!(out.diagnostics.spectrum.unwrap().rank, (1, 1));
    // The prior makes it well-posed: λ_min(W̃ + Π) = 1/p3_initial for the unseen nodes.
    let settings = CostMapSettings {
        measure: Measure::InverseSigmaMinPrior,
        ..Default::default()
    };
    let out = cost_map(&settings, &CostMapInput::new(&model, 0.0)).unwrap();
    assert_eq!(out.status, CostMapStatus::Finite);
    for &v in out.map.values() {
        assert!((v - 100.0).abs() < 1e-9, "{v}");
    }
}

#[test]
fn bad_inputs_are_errors() {
    let s = Scenario::paper();
    let model = s.process_model();
    let settings = CostMapSettings {
        measure: Measure::Sensitivity,
        ..Default::default()
    };
    let e = cost_map(&settings, &CostMapInput::new(&model, 10.0)).unwrap_err();
    assert!(
        matches!(e, CostMapError::Input(_)) && e.to_string().contains("Ψ"),
        "{e}"
    );
    let p3 = Mat::<f64>::identity(81, 81) * faer::Scale(-1.0);
    let mut input = CostMapInput::new(&model, 10.0);
    input.p3 = Some(p3.as_ref());
    let settings = CostMapSettings::default();
    let e = cost_map(&settings, &input).unwrap_err();
    assert!(e.to_string().contains("P₃"), "{e}");
    let settings = CostMapSettings {
        quadrature_dt: -1.0,
        ..Default::default()
    };
    let e = cost_map(&settings, &CostMapInput::new(&model, 10.0)).unwrap_err();
    assert!(e.to_string().contains("quadrature_dt"), "{e}");
}

#[test]
fn writes_csv_and_pngs_atomically() {
    let s = Scenario::paper();
    let model = s.process_model();
    let grid = s.grid();
    let samples = circle_samples(&grid, &CENTRES, 10.0, 50.0, 0.5);
    let mut input = CostMapInput::new(&model, 50.0);
    input.samples = &samples;
    let settings = CostMapSettings::default();
    let out = cost_map(&settings, &input).unwrap();
    // To look at the pictures: SPILLSENSE_PLOT_DIR=/some/dir.
    if let Some(d) = std::env::var_os("SPILLSENSE_PLOT_DIR") {
        write_cost_map_pngs(&out.map, 50.0, 50.0, std::path::Path::new(&d), "U").unwrap();
    }
    let dir = tempfile::tempdir().unwrap();
    let files = write_cost_map_pngs(&out.map, 50.0, 50.0, dir.path(), "U").unwrap();
    assert_eq!(files.len(), 8);
    for f in &files {
        let bytes = std::fs::read(f).unwrap();
        assert!(
            bytes.len() > 1000 && bytes.starts_with(b"\x89PNG"),
            "{}",
            f.display()
        );
    }
    let names: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names.len(), 8, "left-over files: {names:?}");
    let mut csv = Vec::new();
    out.map.write_csv_with_centres(&mut csv, 50.0).unwrap();
    let text = String::from_utf8(csv).unwrap();
    assert!(text.starts_with("k,m,n,x,y,U\n1,1,1,50,50,"));
    assert_eq!(text.lines().count(), 1 + 8 * 81);
    // A folder that cannot be created is an error, not a panic.
    let blocker = dir.path().join("file");
    std::fs::write(&blocker, b"x").unwrap();
    assert!(write_cost_map_pngs(&out.map, 50.0, 50.0, &blocker.join("sub"), "U").is_err());
}

// ---------------------------------------------------------------- timing

#[test]
#[ignore = "timing; run with --ignored --nocapture"]
fn timing_of_a_paper_size_cost_map() {
    let (model, _, t, samples) = paper_at_100_s();
    let psi = open_loop_psi(&model, t);
    println!("rayon threads: {}", rayon::current_num_threads());
    for spectrum in [false, true] {
        for measure in all() {
            let settings = CostMapSettings {
                measure,
                ..Default::default()
            };
            let mut input = CostMapInput::new(&model, t);
            input.samples = &samples;
            input.psi = Some(psi.as_ref());
            input.spectrum = spectrum;
            let _ = cost_map(&settings, &input).unwrap();
            let reps = 5;
            let start = std::time::Instant::now();
            for _ in 0..reps {
                std::hint::black_box(cost_map(&settings, &input).unwrap());
            }
            let dt = start.elapsed().as_secs_f64() / reps as f64;
            println!(
                "cost map 81 areas × 8 steps, {measure:?}, spectrum diagnostics {spectrum}: {:.1} ms",
                dt * 1e3
            );
        }
    }
}

#[test]
#[ignore = "timing; run with --ignored --nocapture"]
fn timing_of_the_transition_matrix() {
    let s = Scenario::paper();
    let model = s.process_model();
    let times: Vec<f64> = (0..=160).map(|i| 60.0 + 0.5 * i as f64).collect();
    let start = std::time::Instant::now();
    let tr = Transition::integrate(&model, 60.0, &times);
    println!(
        "Φ̃ over 80 s at 161 nodes: {:.1} ms",
        start.elapsed().as_secs_f64() * 1e3
    );
    std::hint::black_box(tr);
    let mut ops = model.operators(0.0);
    let start = std::time::Instant::now();
    for i in 0..1000 {
        model.update(i as f64 * 0.1, &mut ops);
    }
    println!(
        "1000 operator updates: {:.1} ms",
        start.elapsed().as_secs_f64() * 1e3
    );
    let x = Mat::<f64>::zeros(81, 83);
    let mut y = Mat::<f64>::zeros(81, 83);
    let start = std::time::Instant::now();
    for _ in 0..1000 {
        ops.a.mul_mat(x.as_ref(), y.as_mut());
    }
    println!(
        "1000 Csr::mul_mat 81×83: {:.1} ms",
        start.elapsed().as_secs_f64() * 1e3
    );
}

#[test]
fn open_loop_sensitivity_is_the_gamma_block() {
    // Ψ(τ) = Φ(τ, t) Ψ(t) + Γ(τ, t): `propagate` from Ψ(t) against the transition.
    let s = Scenario::paper();
    let model = s.process_model();
    let (t, tau) = (40.0, 75.0);
    let psi_t = open_loop_psi(&model, t);
    let psi = propagate(&model, psi_t.as_ref(), t, &[tau]).pop().unwrap();
    let tr = Transition::integrate(&model, t, &[tau]);
    let x = &tr.top[0];
    let want = x.as_ref().submatrix(0, 0, 81, 81) * &psi_t + x.as_ref().submatrix(0, 81, 81, 2);
    let d = rel_diff(psi.as_ref(), want.as_ref());
    // Same RK4 steps on a linear system: equal up to round-off.
    assert!(d < 1e-12, "rel. diff {d:e}");
    assert!(frob(psi_t.as_ref()) > 1.0);
}
