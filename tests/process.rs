//! The process model (5) against independent computations.
use std::sync::Arc;

use spillsense::grid::Grid;
use spillsense::process::{
    integrate, open_loop_psi, spin_up, Advection, Boundary, BoundaryCondition, FixedSource,
    FlowField, PaperFlow, PaperTrack, ProcessModel, SourceScaling, UniformFlow,
};
use spillsense::scenario::Scenario;
use spillsense::sensing::{Footprint, MeasurementMatrix};

fn model(grid: Grid, d: f64, flow: Arc<dyn FlowField>, boundary: Boundary) -> ProcessModel {
    ProcessModel {
        grid,
        diffusion: d,
        flow,
        sources: vec![
            Arc::new(PaperTrack { scale: 1.0 }),
            Arc::new(PaperTrack { scale: 0.5 }),
        ],
        boundary,
        scaling: SourceScaling::Literal,
        advection: Default::default(),
    }
}

/// Fourth-order central differences: the continuous operator of an analytic function,
/// computed independently of the scheme. With δ = 0.5 m and functions varying on
/// ~100 m, truncation (δ⁴ f⁽⁶⁾/90 ≈ 1e-15) and round-off (≈ 1e-14) are far below the
/// scheme's error at the finest grid (≈ 1e-7).
fn d1(f: &dyn Fn(f64) -> f64, x: f64) -> f64 {
    let e = 0.5;
    (-f(x + 2.0 * e) + 8.0 * f(x + e) - 8.0 * f(x - e) + f(x - 2.0 * e)) / (12.0 * e)
}
fn d2(f: &dyn Fn(f64) -> f64, x: f64) -> f64 {
    let e = 0.5;
    (-f(x + 2.0 * e) + 16.0 * f(x + e) - 30.0 * f(x) + 16.0 * f(x - e) - f(x - 2.0 * e))
        / (12.0 * e * e)
}

#[test]
fn spatial_scheme_is_second_order_on_a_manufactured_solution() {
    // c(x, y) = ρ + sin(πx/L) sin(2πy/L) e^{x/L}: equal to ρ on every side, so the
    // Dirichlet affine term g is exercised; current (44) at t = 100 s; d = 100 m²/s so
    // that diffusion and advection are of comparable size.
    let (l, rho, d, t) = (500.0, 0.7, 100.0, 100.0);
    let pi = std::f64::consts::PI;
    let c =
        move |x: f64, y: f64| rho + (pi * x / l).sin() * (2.0 * pi * y / l).sin() * (x / l).exp();
    let flow = PaperFlow;
    let mut errs = Vec::new();
    for nx in [9usize, 19, 39, 79] {
        let h = l / (nx + 1) as f64;
        let grid = Grid::new(nx, nx, h);
        let m = model(
            grid,
            d,
            Arc::new(PaperFlow),
            Boundary::uniform(BoundaryCondition::Dirichlet { value: rho }),
        );
        let ops = m.operators(t);
        let cv: Vec<f64> = (0..grid.n_states())
            .map(|i| {
                let (mm, nn) = grid.node_of(i);
                let p = grid.node(mm, nn);
                c(p[0], p[1])
            })
            .collect();
        let mut ac = vec![0.0; cv.len()];
        ops.a.mul_vec(&cv, &mut ac);
        let mut err: f64 = 0.0;
        for i in 0..cv.len() {
            let (mm, nn) = grid.node_of(i);
            let [x, y] = grid.node(mm, nn);
            // L c = −∂(a_x c)/∂x − ∂(a_y c)/∂y + d (∂²c/∂x² + ∂²c/∂y²)
            let fx = |s: f64| flow.velocity(t, [s, y])[0] * c(s, y);
            let fy = |s: f64| flow.velocity(t, [x, s])[1] * c(x, s);
            let exact = -d1(&fx, x) - d1(&fy, y) + d * (d2(&|s| c(s, y), x) + d2(&|s| c(x, s), y));
            err = err.max((ac[i] + ops.g[i] - exact).abs());
        }
        errs.push(err);
    }
    println!("max truncation errors for h = 50, 25, 12.5, 6.25 m: {errs:?}");
    for w in errs.windows(2) {
        let ratio = w[0] / w[1];
        // Second order: the ratio tends to 4 as h → 0 (accept 3.5..4.5).
        assert!(
            (3.5..4.5).contains(&ratio),
            "error ratio {ratio} per halving of h ({errs:?})"
        );
    }
}

#[test]
fn closed_neumann_box_conserves_mass_exactly() {
    // Zero-flux Neumann on every side, no current: Σ_i (A c)_i = 0 for every c, and the
    // sources' bilinear weights sum to 1 while they stay away from the boundary, so the
    // total Σ c grows by exactly (θ₁ + θ₂) per second. RK4 preserves a linear invariant
    // exactly, so only round-off remains (relative 1e-12).
    let grid = Grid::new(9, 9, 50.0);
    let m = model(
        grid,
        60.0,
        Arc::new(UniformFlow { u: 0.0, v: 0.0 }),
        Boundary::uniform(BoundaryCondition::Neumann { flux: 0.0 }),
    );
    let theta = [0.05, 0.02];
    let mut c = vec![0.0; grid.n_states()];
    let mut worst: f64 = 0.0;
    integrate(&m, &mut c, &theta, -30.0, 300.0, 0.1, |t, c| {
        let mass: f64 = c.iter().sum();
        let expected = (theta[0] + theta[1]) * (t + 30.0);
        worst = worst.max((mass - expected).abs() / expected.max(1e-300));
    });
    assert!(worst < 1e-12, "relative mass error {worst:e}");
    // And the field spread: diffusion moved mass off the source cells.
    assert!(c.iter().filter(|&&v| v > 1e-6).count() > 20);
}

#[test]
fn gaussian_puff_in_uniform_flow_matches_the_analytic_solution() {
    // c(p, t) = M / (4π d τ) exp(−|p − p₀ − u t|² / (4 d τ)), τ = t + τ₀: the exact
    // solution of (1) with constant a = u, no source, on the plane. Here d = 20 m²/s,
    // h = 10 m, τ₀ = 22.5 s (σ = √(2dτ₀) = 30 m = 3h initially, 70 m after 100 s); the
    // puff stays over 3.5σ from the walls, so the Dirichlet 0 boundary is felt at the
    // 1e-3 level only. The central scheme's error is ≈ (h/σ)²/12 ≈ 1 % of the peak.
    let (d, h, tau0, u) = (20.0, 10.0, 22.5, [1.0, 0.5]);
    let grid = Grid::new(49, 49, h);
    let mut m = model(
        grid,
        d,
        Arc::new(UniformFlow { u: u[0], v: u[1] }),
        Boundary::default(),
    );
    m.sources = vec![Arc::new(FixedSource {
        position: [250.0, 250.0],
    })];
    let p0 = [150.0, 200.0];
    let mass = 1000.0;
    let exact = |p: [f64; 2], t: f64| {
        let tau = t + tau0;
        let dx = p[0] - p0[0] - u[0] * t;
        let dy = p[1] - p0[1] - u[1] * t;
        mass / (4.0 * std::f64::consts::PI * d * tau)
            * (-(dx * dx + dy * dy) / (4.0 * d * tau)).exp()
    };
    let node = |i: usize| {
        let (mm, nn) = grid.node_of(i);
        grid.node(mm, nn)
    };
    let mut c: Vec<f64> = (0..grid.n_states()).map(|i| exact(node(i), 0.0)).collect();
    integrate(&m, &mut c, &[0.0], 0.0, 100.0, 0.5, |_, _| {});
    let peak = exact([p0[0] + 100.0 * u[0], p0[1] + 100.0 * u[1]], 100.0);
    let err = (0..grid.n_states())
        .map(|i| (c[i] - exact(node(i), 100.0)).abs())
        .fold(0.0, f64::max);
    println!(
        "Gaussian puff: max error {:.3e} = {:.2} % of the peak {peak:.3e}",
        err,
        100.0 * err / peak
    );
    assert!(err < 0.02 * peak, "max error {err:e} vs peak {peak:e}");
}

/// The swath's readings lie across the track: flying at `v = (3, 4)` m/s (heading
/// (0.6, 0.8)) its normal is (−0.8, 0.6), and reading `j` of 5 across 100 m is at
/// `q + (−50 + 25 j) (−0.8, 0.6)`. On a field linear in x and y, the bilinear
/// interpolation of every reading is exact, so `C c` equals the field at those points,
/// computed here without the grid (tolerance 1e-12: round-off of sums of four terms of
/// order 10³).
#[test]
fn a_swath_reads_a_linear_field_exactly_across_the_track() {
    let grid = Grid::new(19, 19, 50.0);
    let field = |x: f64, y: f64| 3.0 + 0.01 * x - 0.02 * y;
    let c: Vec<f64> = (1..=19)
        .flat_map(|n| (1..=19).map(move |m| field(50.0 * m as f64, 50.0 * n as f64)))
        .collect();
    let fp = Footprint::Swath {
        width_m: 100.0,
        samples: 5,
    };
    let q = [[480.0, 510.0], [300.0, 700.0]];
    let v = [[3.0, 4.0], [0.0, 0.0]];
    let cm = MeasurementMatrix::moving(&grid, fp, &q, Some(&v), None);
    assert_eq!(cm.nrows(), 10, "5 readings per UAV");
    let mut y = vec![0.0; 10];
    cm.apply(&c, &mut y);
    for j in 0..5 {
        let s = -50.0 + 25.0 * j as f64;
        // UAV 1 across its track; UAV 2 at rest reads across +x (normal +y).
        let expect = [
            field(480.0 - 0.8 * s, 510.0 + 0.6 * s),
            field(300.0, 700.0 + s),
        ];
        for (i, e) in expect.into_iter().enumerate() {
            let got = y[5 * i + j];
            assert!((got - e).abs() < 1e-12, "UAV {i} reading {j}: {got} vs {e}");
        }
    }
    // A reading off the domain is a zero row; the others still read.
    let cm = MeasurementMatrix::moving(&grid, fp, &[[20.0, 500.0]], Some(&[[0.0, 1.0]]), None);
    let empty: Vec<bool> = cm.rows.iter().map(|r| r.len == 0).collect();
    assert_eq!(
        empty,
        [false, false, false, true, true],
        "x = 70, 45, 20, -5, -30"
    );
    // A dropped sample drops the whole swath.
    let cm = MeasurementMatrix::moving(&grid, fp, &q, Some(&v), Some(&[true, false]));
    assert!(cm.rows[..5].iter().all(|r| r.len > 0));
    assert!(cm.rows[5..].iter().all(|r| r.len == 0));
}

/// The largest Chebyshev distance (in nodes) between two nodes that one sample's rows
/// touch, by enumerating the rows.
fn sample_reach(grid: &Grid, fp: Footprint, q: [f64; 2], v: [f64; 2]) -> usize {
    let nodes: Vec<(usize, usize)> = spillsense::sensing::moving_rows(grid, fp, Some(q), v)
        .iter()
        .flat_map(|r| r.iter().map(|(j, _)| grid.node_of(j)).collect::<Vec<_>>())
        .collect();
    let mut reach = 0;
    for a in &nodes {
        for b in &nodes {
            reach = reach.max(a.0.abs_diff(b.0)).max(a.1.abs_diff(b.1));
        }
    }
    reach
}

#[test]
fn a_samples_reach_in_nodes_is_what_its_rows_touch() {
    // `Footprint::reach_nodes` against the rows themselves: over 4000 positions and
    // headings (a fixed-seed generator) no sample touches two nodes further apart than
    // the stated reach, and the reach is attained. Integer counts: no tolerance.
    use rand::{Rng, SeedableRng};
    let grid = Grid::new(40, 40, 50.0);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let cases = [
        (Footprint::FourRow, 1),
        (Footprint::Point, 1),
        // 200 m = 4 h: ⌈4⌉ + 1 (the response's scanner).
        (
            Footprint::Swath {
                width_m: 200.0,
                samples: 5,
            },
            5,
        ),
        (
            Footprint::Swath {
                width_m: 150.0,
                samples: 4,
            },
            4,
        ),
        (
            Footprint::Swath {
                width_m: 30.0,
                samples: 2,
            },
            2,
        ),
    ];
    for (fp, expect) in cases {
        assert_eq!(fp.reach_nodes(grid.h), expect, "{fp:?}");
        let mut seen = 0;
        for _ in 0..4000 {
            let q = [
                rng.random_range(400.0..1600.0),
                rng.random_range(400.0..1600.0),
            ];
            let a: f64 = rng.random_range(0.0..std::f64::consts::TAU);
            let r = sample_reach(&grid, fp, q, [a.cos(), a.sin()]);
            assert!(r <= expect, "{fp:?} at {q:?}, heading {a}: {r} > {expect}");
            seen = seen.max(r);
        }
        assert_eq!(seen, expect, "{fp:?}: the reach is attained");
    }
}

#[test]
fn b_and_c_match_hand_computed_entries() {
    let grid = Grid::new(9, 9, 50.0);
    // Inside a cell: q = (60, 120) lies in cell v = 1, w = 2 with s_x = 0.2, s_y = 0.4.
    // (9): rows (1,2)→state 9: 0.8·0.6; (2,2)→10: 0.2·0.6; (1,3)→18: 0.8·0.4; (2,3)→19: 0.2·0.4.
    let cm = MeasurementMatrix::new(&grid, Footprint::FourRow, &[[60.0, 120.0]], None).to_dense();
    let expect = [(0, 9, 0.48), (1, 10, 0.12), (2, 18, 0.32), (3, 19, 0.08)];
    for (r, j, w) in expect {
        assert!(
            (cm[(r, j)] - w).abs() < 1e-14,
            "row {r} col {j}: {} vs {w}",
            cm[(r, j)]
        );
    }
    let total: f64 = (0..4)
        .map(|r| (0..81).map(|j| cm[(r, j)].abs()).sum::<f64>())
        .sum();
    assert!((total - 1.0).abs() < 1e-14);
    // On an edge, q = (75, 100): half each on nodes (1,2) = 9 and (2,2) = 10.
    let cm = MeasurementMatrix::new(&grid, Footprint::Point, &[[75.0, 100.0]], None).to_dense();
    assert!((cm[(0, 9)] - 0.5).abs() < 1e-14 && (cm[(0, 10)] - 0.5).abs() < 1e-14);
    // On a node, q = (100, 150) = node (2, 3), state (3−1)·9 + 1 = 19: weight exactly 1.
    let cm = MeasurementMatrix::new(&grid, Footprint::Point, &[[100.0, 150.0]], None).to_dense();
    assert_eq!(cm[(0, 19)], 1.0);
    assert_eq!((0..81).filter(|&j| cm[(0, j)] != 0.0).count(), 1);
    // Near a boundary, q = (20, 480): cell v = 0, w = 9, s_x = 0.4, s_y = 0.6; only
    // corner (1, 9) = state 72 is interior, weight 0.4·0.4 = 0.16; the other rows are 0.
    let cm = MeasurementMatrix::new(&grid, Footprint::FourRow, &[[20.0, 480.0]], None).to_dense();
    for r in 0..4 {
        let nz: Vec<(usize, f64)> = (0..81)
            .filter(|&j| cm[(r, j)] != 0.0)
            .map(|j| (j, cm[(r, j)]))
            .collect();
        if r == 1 {
            assert_eq!(nz.len(), 1);
            assert_eq!(nz[0].0, 72);
            assert!((nz[0].1 - 0.16).abs() < 1e-14);
        } else {
            assert!(nz.is_empty(), "row {r}: {nz:?}");
        }
    }
    // Outside the domain: no measurement at all.
    let cm = MeasurementMatrix::new(&grid, Footprint::FourRow, &[[-5.0, 100.0]], None);
    assert!(cm.rows.iter().all(|r| r.len == 0));
    // B: a source at (60, 120) has the same weights in its column; per-area divides by h².
    for (scaling, k) in [
        (SourceScaling::Literal, 1.0),
        (SourceScaling::PerArea, 1.0 / 2500.0),
    ] {
        let mut m = model(grid, 0.0, Arc::new(PaperFlow), Boundary::default());
        m.sources = vec![Arc::new(FixedSource {
            position: [60.0, 120.0],
        })];
        m.scaling = scaling;
        let b = m.operators(0.0).b;
        for (_, j, w) in expect {
            assert!((b[(j, 0)] - k * w).abs() < 1e-14);
        }
    }
}

#[test]
fn time_step_is_converged_at_the_default() {
    // Halving the RK4 step from the default 0.1 s changes c(300) by a relative 1e-6 or
    // less. RK4 is fourth order and |λ| dt ≈ 0.02, but B(t) is only piecewise smooth:
    // its bilinear weights have kinks whenever a source crosses a cell edge, which
    // costs RK4 its order at those steps (measured: 3e-8).
    let s = Scenario::paper();
    let m = s.process_model();
    let theta = s.theta();
    let run = |dt: f64| {
        let mut c = vec![0.0; m.n_states()];
        integrate(&m, &mut c, &theta, -30.0, 300.0, dt, |_, _| {});
        c
    };
    let a = run(s.process.dt);
    let b = run(s.process.dt / 2.0);
    let num = a
        .iter()
        .zip(&b)
        .map(|(x, y)| (x - y).powi(2))
        .sum::<f64>()
        .sqrt();
    let den = b.iter().map(|y| y * y).sum::<f64>().sqrt();
    println!("relative change of c(300) when halving dt: {:e}", num / den);
    assert!(den > 0.1, "the plume exists");
    assert!(num / den < 1e-6, "relative change {:e}", num / den);
}

/// `Ψ(0)` of leaks that began at `t_start` is the oil of the truth's spin-up per unit
/// leak rate: `c(0) = Ψ(0) θ` with the paper's zero inflow (`g = 0`). For `central`
/// both are RK4 on the same operators at the same times, so they agree to round-off
/// (1e-12 of the plume's size). For `upwind` the truth steps with SSP-RK3 and `Ψ`
/// with RK4; both are converged at `dt` = 0.1 s (`time_step_is_converged_at_the_default`
/// bounds the step error by 1e-6), so 1e-5 leaves a factor 10 for the two methods'
/// different constants.
#[test]
fn open_loop_psi_reproduces_the_spin_up() {
    for (adv, tol) in [(Advection::Central, 1e-12), (Advection::Upwind, 1e-5)] {
        let mut s = Scenario::paper();
        s.process.advection = adv;
        let m = s.process_model();
        let theta = s.theta();
        let c0 = spin_up(&m, &theta, s.process.t_start, s.process.dt);
        let psi = open_loop_psi(&m, s.process.t_start, s.process.dt);
        let num = (0..m.n_states())
            .map(|i| {
                let v: f64 = (0..theta.len()).map(|j| psi[(i, j)] * theta[j]).sum();
                (v - c0[i]).powi(2)
            })
            .sum::<f64>()
            .sqrt();
        let den = c0.iter().map(|y| y * y).sum::<f64>().sqrt();
        println!("{adv:?}: |Ψ(0)θ − c(0)| / |c(0)| = {:e}", num / den);
        assert!(den > 0.01, "the spin-up leaves oil");
        assert!(num / den < tol, "{adv:?}: relative gap {:e}", num / den);
    }
    // A leak start at or after t = 0 leaves Ψ(0) = 0 (Table III).
    let m = Scenario::paper().process_model();
    let psi = open_loop_psi(&m, 0.0, 0.1);
    assert!((0..psi.nrows()).all(|i| (0..psi.ncols()).all(|j| psi[(i, j)] == 0.0)));
}
