//! The advection schemes of `process::advection` (`central`, `upwind`, `tvd`) against
//! independent computations: positivity under the CFL bound, the analytic Gaussian
//! puff, observed orders in space (manufactured solutions) and time, and exact mass
//! conservation in a closed box. The paper scenario with each scheme:
//! `tests/advection_scenario.rs`.
use std::sync::Arc;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use spillsense::grid::Grid;
use spillsense::process::{
    cfl_dt_max_over, integrate, Advection, Boundary, BoundaryCondition, FixedSource, FlowField,
    PaperFlow, ProcessModel, SourceScaling, SourceTrack, UniformFlow,
};

const SCHEMES: [Advection; 3] = [Advection::Central, Advection::Upwind, Advection::Tvd];

fn model(
    grid: Grid,
    d: f64,
    flow: Arc<dyn FlowField>,
    boundary: Boundary,
    advection: Advection,
) -> ProcessModel {
    ProcessModel {
        grid,
        diffusion: d,
        flow,
        sources: Vec::new(),
        boundary,
        scaling: SourceScaling::Literal,
        advection,
    }
}

fn node_positions(grid: &Grid) -> Vec<[f64; 2]> {
    (0..grid.n_states())
        .map(|i| {
            let (m, n) = grid.node_of(i);
            grid.node(m, n)
        })
        .collect()
}

/// The spatial operator `L(c) + g` of the model's scheme at time `t`.
fn operator(m: &ProcessModel, t: f64, c: &[f64]) -> Vec<f64> {
    let mut ops = m.operators(t);
    m.freeze_limiter(&mut ops, c);
    let mut out = vec![0.0; c.len()];
    ProcessModel::rhs(&ops, c, &[], &mut out);
    out
}

/// The smallest value of `c` over a run and the largest.
fn min_max_over_run(m: &ProcessModel, c0: &[f64], t1: f64, dt: f64) -> (f64, f64) {
    let mut c = c0.to_vec();
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    integrate(m, &mut c, &[], 0.0, t1, dt, |_, c| {
        for &v in c {
            lo = lo.min(v);
            hi = hi.max(v);
        }
    });
    (lo, hi)
}

#[test]
fn upwind_and_tvd_stay_non_negative_under_the_cfl_bound_and_central_does_not() {
    // The paper's current (44), rotating and strained, over 300 s on a 39×39 grid
    // (h = 12.5 m), Dirichlet ρ = 0 and a tiny d (Table IV), at 0.9 of the smallest CFL
    // bound over the run. Data: a seeded random field with about half the nodes zero
    // (every node a potential extremum), and a Gaussian puff of σ = 2h. A convex
    // combination of non-negative numbers is non-negative up to round-off of the ~10
    // products per node, so the tolerance is −1e-13 · max c.
    let grid = Grid::new(39, 39, 12.5);
    let flow: Arc<dyn FlowField> = Arc::new(PaperFlow);
    let d = 60e-6;
    let pos = node_positions(&grid);
    let mut rng = ChaCha8Rng::seed_from_u64(16);
    let random: Vec<f64> = pos
        .iter()
        .map(|_| {
            if rng.random::<f64>() < 0.5 {
                0.0
            } else {
                rng.random::<f64>()
            }
        })
        .collect();
    let puff: Vec<f64> = pos
        .iter()
        .map(|p| {
            let r2 = (p[0] - 200.0).powi(2) + (p[1] - 300.0).powi(2);
            (-r2 / (2.0 * 25.0f64.powi(2))).exp()
        })
        .collect();
    let (dt_tvd, at) = cfl_dt_max_over(Advection::Tvd, &grid, &*flow, d, (0.0, 300.0), 300);
    let dt = 0.9 * dt_tvd;
    println!("tvd CFL bound {dt_tvd:.3} s (smallest at t = {at} s); dt = {dt:.3} s");
    assert!(dt_tvd.is_finite() && dt_tvd > 0.05);
    for (name, c0) in [("random", &random), ("puff", &puff)] {
        let mut minima = Vec::new();
        for scheme in SCHEMES {
            let m = model(grid, d, flow.clone(), Boundary::default(), scheme);
            let (lo, hi) = min_max_over_run(&m, c0, 300.0, dt);
            println!("{name}, {}: min {lo:.3e}, max {hi:.3e}", scheme.name());
            assert!(lo.is_finite() && hi.is_finite());
            minima.push(lo / hi);
            if scheme != Advection::Central {
                assert!(
                    lo >= -1e-13 * hi,
                    "{name}: {} went negative: min {lo:e}, max {hi:e}",
                    scheme.name()
                );
                // Positivity and no new maxima: the maximum principle of the limited
                // and the donor-cell scheme (divergence-free flow, up to round-off).
                let c0max = c0.iter().cloned().fold(0.0, f64::max);
                assert!(hi <= c0max * (1.0 + 1e-12), "{name}: max {hi} > {c0max}");
            }
        }
        // Central differences on the same data undershoot by percents of the maximum.
        assert!(
            minima[0] < -0.01,
            "{name}: central min/max {} (expected a clear undershoot)",
            minima[0]
        );
    }
}

#[test]
fn tvd_is_closer_than_upwind_to_the_advected_diffused_gaussian() {
    // c(p, t) = M/(4π d τ) exp(−|p − p₀ − u t|²/(4 d τ)), τ = t + τ₀: a Gaussian carried
    // by the uniform u whose variance grows by 2 d t. d = 20 m²/s, h = 10 m, σ(0) = 30 m,
    // 100 s at dt = 0.5 s (tvd bound: 1/(2·1.5/10 + 4·20/100) = 0.91 s). Upwind adds the
    // numerical diffusion |u_x| h/2 = 5 and |u_y| h/2 = 2.5 m²/s (+25 % and +12 % of d),
    // so its L1 error is of order 10 % of the mass; the limited scheme keeps second
    // order except at the peak. Demand tvd below half of upwind's L1 and L2 errors.
    let (d, h, tau0, u) = (20.0, 10.0, 22.5, [1.0, 0.5]);
    let grid = Grid::new(49, 49, h);
    let p0 = [150.0, 200.0];
    let mass = 1000.0;
    let exact = |p: [f64; 2], t: f64| {
        let tau = t + tau0;
        let dx = p[0] - p0[0] - u[0] * t;
        let dy = p[1] - p0[1] - u[1] * t;
        mass / (4.0 * std::f64::consts::PI * d * tau)
            * (-(dx * dx + dy * dy) / (4.0 * d * tau)).exp()
    };
    let pos = node_positions(&grid);
    let mut errs = Vec::new();
    for scheme in SCHEMES {
        let m = model(
            grid,
            d,
            Arc::new(UniformFlow { u: u[0], v: u[1] }),
            Boundary::default(),
            scheme,
        );
        let mut c: Vec<f64> = pos.iter().map(|&p| exact(p, 0.0)).collect();
        integrate(&m, &mut c, &[], 0.0, 100.0, 0.5, |_, _| {});
        let l1: f64 = (0..c.len())
            .map(|i| (c[i] - exact(pos[i], 100.0)).abs())
            .sum::<f64>()
            * h
            * h;
        let l2: f64 = ((0..c.len())
            .map(|i| (c[i] - exact(pos[i], 100.0)).powi(2))
            .sum::<f64>()
            * h
            * h)
            .sqrt();
        println!(
            "{}: L1 error {l1:.3e} ({:.2} % of the mass), L2 {l2:.3e}",
            scheme.name(),
            100.0 * l1 / mass
        );
        errs.push((l1, l2));
    }
    let (up, tvd) = (errs[1], errs[2]);
    assert!(tvd.0 < 0.5 * up.0, "L1: tvd {} vs upwind {}", tvd.0, up.0);
    assert!(tvd.1 < 0.5 * up.1, "L2: tvd {} vs upwind {}", tvd.1, up.1);
    // Upwind's error is the 5 %–15 % that its numerical diffusion predicts.
    assert!(
        (0.03..0.2).contains(&(up.0 / mass)),
        "upwind L1/M {}",
        up.0 / mass
    );
}

/// Fourth-order central differences of an analytic function, independent of the
/// schemes (δ = 0.25 m: truncation δ⁴ f⁽⁵⁾/30 and round-off ≈ 1e-13, far below the
/// schemes' errors ≥ 1e-7 at h = 3.125 m).
fn d1(f: &dyn Fn(f64) -> f64, x: f64) -> f64 {
    let e = 0.25;
    (-f(x + 2.0 * e) + 8.0 * f(x + e) - 8.0 * f(x - e) + f(x - 2.0 * e)) / (12.0 * e)
}
fn d2(f: &dyn Fn(f64) -> f64, x: f64) -> f64 {
    let e = 0.25;
    (-f(x + 2.0 * e) + 16.0 * f(x + e) - 30.0 * f(x) + 16.0 * f(x - e) - f(x - 2.0 * e))
        / (12.0 * e * e)
}

/// Truncation errors `L_h(c) − L(c)` (max and mean absolute over the nodes at least
/// three nodes from the boundary, where neither the first-order boundary faces nor the
/// boundary value in the limiter enter) for `h = 500/(N+1)`, `N = 39, 79, 159, 319`.
fn truncation_errors(
    scheme: Advection,
    c: &(dyn Fn(f64, f64) -> f64 + Sync),
    d: f64,
    t: f64,
) -> Vec<(f64, f64)> {
    let l = 500.0;
    let flow = PaperFlow;
    let mut out = Vec::new();
    for nx in [39usize, 79, 159, 319] {
        let h = l / (nx + 1) as f64;
        let grid = Grid::new(nx, nx, h);
        let m = model(grid, d, Arc::new(PaperFlow), Boundary::default(), scheme);
        let pos = node_positions(&grid);
        let cv: Vec<f64> = pos.iter().map(|p| c(p[0], p[1])).collect();
        let lh = operator(&m, t, &cv);
        let (mut emax, mut esum, mut cnt) = (0.0f64, 0.0, 0usize);
        for i in 0..cv.len() {
            let (mm, nn) = grid.node_of(i);
            if mm < 4 || nn < 4 || mm + 3 > nx || nn + 3 > nx {
                continue;
            }
            let [x, y] = pos[i];
            let fx = |s: f64| flow.velocity(t, [s, y])[0] * c(s, y);
            let fy = |s: f64| flow.velocity(t, [x, s])[1] * c(x, s);
            let exact = -d1(&fx, x) - d1(&fy, y) + d * (d2(&|s| c(s, y), x) + d2(&|s| c(x, s), y));
            let e = (lh[i] - exact).abs();
            emax = emax.max(e);
            esum += e;
            cnt += 1;
        }
        out.push((emax, esum / cnt as f64));
    }
    out
}

fn orders(e: &[f64]) -> Vec<f64> {
    e.windows(2).map(|w| (w[0] / w[1]).log2()).collect()
}

#[test]
fn schemes_converge_at_their_order_on_a_smooth_monotone_solution() {
    // c = 1 + exp((x + 2y)/L): strictly increasing in x and y, so every ratio r of the
    // limiter is 1 + O(h) and van Leer's φ(r) = 1 + (r − 1)/2 + …: the limited face value
    // is the centred one to O(h²). Current (44) at t = 100 s (it changes sign inside
    // the domain, so both donor directions occur), d = 10 m²/s. Expected orders: upwind
    // 1, tvd and central 2. Bands ±0.2 around them: the observed order of a p-th order
    // error C h^p (1 + O(h)) over one halving is p + O(h/L), measured ≤ 0.1 from h = 12.5 m (upwind is 0.79 on the 25 → 12.5 m pair: pre-asymptotic).
    let l = 500.0;
    let c = move |x: f64, y: f64| 1.0 + ((x + 2.0 * y) / l).exp();
    for (scheme, lo, hi) in [
        (Advection::Central, 1.8, 2.2),
        (Advection::Upwind, 0.8, 1.2),
        (Advection::Tvd, 1.8, 2.2),
    ] {
        let e = truncation_errors(scheme, &c, 10.0, 100.0);
        let emax: Vec<f64> = e.iter().map(|x| x.0).collect();
        let p = orders(&emax);
        println!(
            "{}: max errors {emax:?} for h = 12.5, 6.25, 3.125, 1.5625 m; orders {p:.3?}",
            scheme.name()
        );
        for q in &p {
            assert!(
                (lo..=hi).contains(q),
                "{}: order {q} in {p:?}",
                scheme.name()
            );
        }
    }
}

#[test]
fn tvd_order_with_extrema_is_two_in_the_mean_and_about_one_at_the_extrema() {
    // c = sin(πx/L) sin(2πy/L) e^{x/L} has lines of extrema inside. There r ≤ 0 or far
    // from 1 and the limiter clips to upwind: an O(h) truncation error on strips O(h)
    // wide, so the max error is first order and the mean (L1) about second order (its
    // strips add O(h)·O(h); elsewhere O(h²)). Bands: max in [0.7, 1.5], mean ≥ 1.5.
    let l = 500.0;
    let pi = std::f64::consts::PI;
    let c = move |x: f64, y: f64| (pi * x / l).sin() * (2.0 * pi * y / l).sin() * (x / l).exp();
    let e = truncation_errors(Advection::Tvd, &c, 10.0, 100.0);
    let pmax = orders(&e.iter().map(|x| x.0).collect::<Vec<_>>());
    let pmean = orders(&e.iter().map(|x| x.1).collect::<Vec<_>>());
    println!("tvd with extrema: max-norm orders {pmax:.3?}, mean (L1) orders {pmean:.3?}");
    for q in &pmax {
        assert!((0.7..=1.5).contains(q), "max-norm order {q} ({pmax:?})");
    }
    for q in &pmean {
        assert!(*q >= 1.5, "mean order {q} ({pmean:?})");
    }
}

/// A cellular (divergence-free) flow whose normal component vanishes on the boundary
/// faces `x, y ∈ {h/2, L − h/2}`: stream function `U ℓ/π sin(π(x−h/2)/ℓ) sin(π(y−h/2)/ℓ)`,
/// `ℓ = L − h`, `U` in m s⁻¹.
struct ClosedCells {
    u: f64,
    h: f64,
    l: f64,
}

impl FlowField for ClosedCells {
    fn velocity(&self, _t: f64, p: [f64; 2]) -> [f64; 2] {
        let k = std::f64::consts::PI / (self.l - self.h);
        let (sx, cx) = (k * (p[0] - 0.5 * self.h)).sin_cos();
        let (sy, cy) = (k * (p[1] - 0.5 * self.h)).sin_cos();
        [self.u * sx * cy, -self.u * cx * sy]
    }
}

#[test]
fn flux_form_conserves_mass_in_a_closed_box() {
    // Zero normal velocity on the boundary faces, zero Neumann flux on every side: each
    // face flux leaves one node and enters its neighbour, so Σc h² changes only by the
    // source, θ per second (its bilinear weights sum to 1 away from the walls). SSP-RK3
    // keeps linear invariants; what remains is round-off, relative 1e-12 over 600 steps.
    let grid = Grid::new(29, 29, 20.0);
    let flow = Arc::new(ClosedCells {
        u: 1.0,
        h: 20.0,
        l: 600.0,
    });
    let theta = [0.05];
    for scheme in [Advection::Upwind, Advection::Tvd] {
        let mut m = model(
            grid,
            1.0,
            flow.clone(),
            Boundary::uniform(BoundaryCondition::Neumann { flux: 0.0 }),
            scheme,
        );
        m.sources = vec![Arc::new(FixedSource {
            position: [210.0, 330.0],
        }) as Arc<dyn SourceTrack>];
        let mut c = vec![0.0; grid.n_states()];
        let mut worst: f64 = 0.0;
        integrate(&m, &mut c, &theta, 0.0, 600.0, 1.0, |t, c| {
            let mass: f64 = c.iter().sum();
            let expected = theta[0] * t;
            worst = worst.max((mass - expected).abs() / expected.max(1e-300));
        });
        println!("{}: worst relative mass error {worst:.2e}", scheme.name());
        assert!(
            worst < 1e-12,
            "{}: relative mass error {worst:e}",
            scheme.name()
        );
        assert!(c.iter().all(|&v| v >= 0.0), "{}: negative c", scheme.name());
        // The plume was carried: mass left the source's cell.
        assert!(c.iter().filter(|&&v| v > 1e-6).count() > 20);
    }
}

#[test]
fn ssp_rk3_is_third_order_in_time() {
    // A Gaussian puff (σ = 40 m) in the paper's current (44), upwind on a 39×39 grid,
    // 0 → 120 s, at dt = 2, 1, 0.5 s against dt = 0.0625 s. Upwind is linear and the
    // current smooth in t, so the error of SSP-RK3 is C dt³: each halving should divide it
    // by 8 (observed order in [2.7, 3.3]; the reference's own error is 8⁻³ of the finest
    // step's). For tvd, ψ(c) is Lipschitz but not C¹ (it switches at r = 0), which can
    // cost order where it switches within a step; on this smooth puff it rarely does
    // (measured 3.0), so tvd gets the wider band [2.5, 3.5].
    let grid = Grid::new(39, 39, 12.5);
    let pos = node_positions(&grid);
    let c0: Vec<f64> = pos
        .iter()
        .map(|p| (-((p[0] - 250.0).powi(2) + (p[1] - 250.0).powi(2)) / (2.0 * 1600.0)).exp())
        .collect();
    for (scheme, lo, hi) in [(Advection::Upwind, 2.7, 3.3), (Advection::Tvd, 2.5, 3.5)] {
        let m = model(grid, 1.0, Arc::new(PaperFlow), Boundary::default(), scheme);
        let run = |dt: f64| {
            let mut c = c0.clone();
            integrate(&m, &mut c, &[], 0.0, 120.0, dt, |_, _| {});
            c
        };
        let reference = run(0.0625);
        let errs: Vec<f64> = [2.0, 1.0, 0.5]
            .iter()
            .map(|&dt| {
                run(dt)
                    .iter()
                    .zip(&reference)
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, f64::max)
            })
            .collect();
        let p = orders(&errs);
        println!(
            "{}: max errors {errs:?} at dt = 2, 1, 0.5 s; orders {p:.3?}",
            scheme.name()
        );
        for q in &p {
            assert!(
                (lo..=hi).contains(q),
                "{}: order {q} ({p:?})",
                scheme.name()
            );
        }
    }
}

#[test]
fn the_upwind_cfl_bound_is_sharp() {
    // A unit spike in a uniform current u = 1 m/s along x, d = 0, h = 10 m: upwind's
    // bound is dt_max = h/u = 10 s. One SSP-RK3 step is its stability polynomial
    // 1 + z + z²/2 + z³/6 of z = ν(S − I) (S the shift by one node downstream,
    // ν = u dt/h), so the node two downstream gets ν²/2 − ν³/2 (from z²/2 and z³/6):
    // 0 at ν = 1 and −0.144 at ν = 1.2. The scheme must reproduce that to round-off.
    let grid = Grid::new(21, 5, 10.0);
    let m = model(
        grid,
        0.0,
        Arc::new(UniformFlow { u: 1.0, v: 0.0 }),
        Boundary::default(),
        Advection::Upwind,
    );
    let (dt_max, _) = cfl_dt_max_over(Advection::Upwind, &grid, &*m.flow, 0.0, (0.0, 1.0), 1);
    assert!((dt_max - 10.0).abs() < 1e-12, "dt_max {dt_max}");
    for nu in [1.0, 1.2] {
        let mut c = vec![0.0; grid.n_states()];
        c[grid.index(5, 3)] = 1.0;
        let dt = nu * dt_max;
        integrate(&m, &mut c, &[], 0.0, dt, dt, |_, _| {});
        let two_down = c[grid.index(7, 3)];
        let expected = nu * nu / 2.0 - nu * nu * nu / 2.0;
        println!("ν = {nu}: two nodes downstream {two_down:.6} (polynomial {expected:.6})");
        assert!(
            (two_down - expected).abs() < 1e-12,
            "{two_down} vs {expected}"
        );
        let lo = c.iter().cloned().fold(f64::INFINITY, f64::min);
        if nu <= 1.0 {
            assert!(lo >= -1e-15, "negative {lo} inside the bound");
        } else {
            assert!(lo < -0.1, "no undershoot {lo} above the bound");
        }
    }
}
