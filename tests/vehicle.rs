//! Vehicle layer: UAV model (11)–(12), controller (15), error dynamics (17), (28),
//! Lyapunov function (46), and the references. Every check compares against an
//! independent computation (closed-form matrix exponential, quadratic formula,
//! tridiagonal spline solve, finite differences) with a tolerance whose origin is stated.

#![allow(clippy::needless_range_loop)] // per-axis index loops mirror the maths

use spillsense::vehicle::*;

const DT: f64 = 0.1; // s, integration step used throughout

/// Per-axis `A₁` entries `[[0, 1], [a, b]]` straight from (28) by hand, Table I.
fn a1_axis_by_hand() -> (f64, f64) {
    let (m, d, kp, kd, l) = (30.0, 1.0, 1.3159, 6.2835, 0.001);
    (-((d + kd) * l + kp) / m, -l - (d + kd) / m)
}

/// `e^{A t} χ₀` for one axis, closed form for a complex pair `α ± iω`:
/// `e^{αt}[cos ωt I + sin ωt / ω (A − αI)]`.
fn expm_axis(t: f64, q0: f64, r0: f64) -> (f64, f64) {
    let (a, b) = a1_axis_by_hand();
    let alpha = 0.5 * b;
    let omega = (-a - alpha * alpha).sqrt();
    let (s, c) = (omega * t).sin_cos();
    let e = (alpha * t).exp();
    let k = s / omega;
    // (A − αI) = [[−α, 1], [a, b − α]]
    let q = e * (c * q0 + k * (-alpha * q0 + r0));
    let r = e * (c * r0 + k * (a * q0 + (b - alpha) * r0));
    (q, r)
}

fn expm_chi(t: f64, chi0: &[f64; 4]) -> [f64; 4] {
    let (q0, r0) = expm_axis(t, chi0[0], chi0[2]);
    let (q1, r1) = expm_axis(t, chi0[1], chi0[3]);
    [q0, q1, r0, r1]
}

fn norm4(v: &[f64; 4]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// Simulate one UAV and return `(t, χ₁)` at every step.
fn simulate<R: Reference + ?Sized>(
    p: &UavParams,
    x0: UavState,
    reference: &R,
    t_end: f64,
    dt: f64,
) -> Vec<(f64, [f64; 4])> {
    let n = (t_end / dt).round() as usize;
    let mut x = x0;
    let mut out = Vec::with_capacity(n + 1);
    out.push((0.0, chi1(&x, &reference.eval(0.0))));
    for k in 0..n {
        let t = k as f64 * dt;
        let (next, _) = step_rk4(p, &x, reference, t, dt);
        x = next;
        let t1 = (k + 1) as f64 * dt;
        out.push((t1, chi1(&x, &reference.eval(t1))));
    }
    out
}

// ---------------------------------------------------------------------------------
// Error dynamics and A₁
// ---------------------------------------------------------------------------------

#[test]
fn a1_eigenvalues_match_the_quadratic_formula() {
    let p = UavParams::default();
    let (a, b) = a1_axis_by_hand();
    // s² − b s − a = 0 ⇒ s = b/2 ± i sqrt(−a − b²/4)
    let (re, im) = (0.5 * b, (-a - 0.25 * b * b).sqrt());
    println!("A1 eigenvalues (Table I): {re:.8} ± {im:.8} i  s^-1");
    let ev = a1_eigenvalues(&p).unwrap();
    assert_eq!(ev.len(), 4);
    for z in &ev {
        // faer's Hessenberg-QR: backward stable, ~1e-15 · ‖A₁‖; 1e-12 leaves margin.
        assert!((z.re - re).abs() < 1e-12, "{z:?}");
        assert!((z.im.abs() - im).abs() < 1e-12, "{z:?}");
    }
    assert!((slowest_decay_rate(&p).unwrap() - re).abs() < 1e-12);
    // Paper-level sanity: the printed gains give a stable, underdamped loop.
    assert!(re < -0.12 && re > -0.123 && im > 0.17 && im < 0.172);
}

#[test]
fn closed_loop_rhs_reduces_to_a1_chi() {
    // (15) in (11)–(12) must give χ̇₁ = A₁χ₁ exactly, for any state and reference.
    let p = UavParams {
        mass: [30.0, 12.0],
        damping: [1.0, 0.3],
        k_pro: [1.3, 2.0],
        k_der: [6.0, 3.0],
        lambda: [0.001, 0.2],
        ..UavParams::default()
    };
    let a = a1(&p);
    let circle = CircleReference::new([10.0, -5.0], 40.0, 60.0, Direction::Clockwise, 0.7).unwrap();
    for (k, &(t, q, r)) in [
        (0.0, [1.0, 2.0], [3.0, -4.0]),
        (13.7, [-50.0, 80.0], [0.5, 9.0]),
        (99.0, [200.0, 300.0], [-7.0, 0.0]),
    ]
    .iter()
    .enumerate()
    {
        let x = UavState { q, r };
        let rf = circle.eval(t);
        let chi = chi1(&x, &rf);
        let (dx, lim) = closed_loop_rhs(&p, &x, &circle, t);
        assert!(!lim.any());
        let chi_dot = [
            dx.q[0] - rf.r[0],
            dx.q[1] - rf.r[1],
            dx.r[0] - rf.r_dot[0],
            dx.r[1] - rf.r_dot[1],
        ];
        for i in 0..4 {
            let expect: f64 = (0..4).map(|j| a[(i, j)] * chi[j]).sum();
            // Same arithmetic in a different order: ~1e-13 absolute for |χ| ≤ 300.
            assert!(
                (chi_dot[i] - expect).abs() < 1e-10,
                "case {k} row {i}: {} vs {expect}",
                chi_dot[i]
            );
        }
    }
}

#[test]
fn simulated_error_matches_matrix_exponential() {
    // The error dynamics are LTI (17), so χ₁(t) = e^{A₁t} χ₁(0) whatever the reference.
    let p = UavParams::default();
    let circle = CircleReference::baseline(0);
    let x0 = TABLE_I_INITIAL_STATES[0];
    let chi0 = chi1(&x0, &circle.eval(0.0));
    let max_dev = |dt: f64| {
        simulate(&p, x0, &circle, 100.0, dt)
            .iter()
            .map(|(t, chi)| {
                let e = expm_chi(*t, &chi0);
                norm4(&[chi[0] - e[0], chi[1] - e[1], chi[2] - e[2], chi[3] - e[3]])
            })
            .fold(0.0, f64::max)
    };
    let (e1, e2) = (max_dev(DT), max_dev(DT / 2.0));
    println!(
        "max |chi_RK4 - expm| over [0,100] s: dt=0.1: {e1:.3e}, dt=0.05: {e2:.3e}, ratio {:.2}",
        e1 / e2
    );
    // RK4 global error ≤ N · (|λ| dt)^5 / 120 · ‖χ₀‖: |λ| = 0.21 s⁻¹, N = 1000,
    // ‖χ₀‖ ≈ 326 ⇒ ≈ 1.1e-5 (an over-estimate: early local errors decay with e^{αt}).
    assert!(e1 < 1.1e-5, "RK4 deviates from e^(A1 t) chi0 by {e1}");
    // Fourth order: halving dt divides the error by ≈ 16 (12..20 allows for the
    // reference's own quadrature error, which is far smaller).
    assert!(e1 / e2 > 12.0 && e1 / e2 < 20.0, "order ratio {}", e1 / e2);
}

#[test]
fn decay_rate_matches_slowest_eigenvalue() {
    let p = UavParams::default();
    let alpha = slowest_decay_rate(&p).unwrap();
    let omega = a1_eigenvalues(&p).unwrap()[0].im.abs();
    let circle = CircleReference::baseline(1);
    let traj = simulate(&p, TABLE_I_INITIAL_STATES[1], &circle, 120.0, DT);
    // (a) Model-free: least-squares slope of ln‖χ₁‖ over [10, 100] s.
    let pts: Vec<(f64, f64)> = traj
        .iter()
        .filter(|(t, _)| *t >= 10.0 && *t <= 100.0)
        .map(|(t, c)| (*t, norm4(c).ln()))
        .collect();
    let n = pts.len() as f64;
    let (mt, my) = (
        pts.iter().map(|p| p.0).sum::<f64>() / n,
        pts.iter().map(|p| p.1).sum::<f64>() / n,
    );
    let slope = pts.iter().map(|p| (p.0 - mt) * (p.1 - my)).sum::<f64>()
        / pts.iter().map(|p| (p.0 - mt).powi(2)).sum::<f64>();
    // (b) Over whole half-periods π/ω, ‖χ₁‖e^{−αt} repeats exactly (complex pair shared
    // by both axes), so the ratio gives α up to RK4 error.
    let half = std::f64::consts::PI / omega;
    let n_half = 4.0;
    // Interpolate ln‖χ‖ linearly in t for the non-grid end point.
    let lnn = |t: f64| {
        let k = (t / DT).floor() as usize;
        let w = t / DT - k as f64;
        (1.0 - w) * norm4(&traj[k].1).ln() + w * norm4(&traj[k + 1].1).ln()
    };
    let rate_periodic = (lnn(10.0 + n_half * half) - lnn(10.0)) / (n_half * half);
    println!("decay rate: eigenvalue Re = {alpha:.6} s^-1, LSQ fit over [10,100] s = {slope:.6}, over 4 half-periods = {rate_periodic:.6}");
    // (a) The periodic factor ln g(t) has bounded range; spread over 90 s it biases the
    // slope by a few percent at most: 5 %.
    assert!(
        (slope / alpha - 1.0).abs() < 0.05,
        "LSQ slope {slope} vs {alpha}"
    );
    // (b) Linear interpolation of ln‖χ‖ between 0.1 s samples: error ≤ dt²/8 · |d²/dt² ln‖χ‖|
    // ≈ 1e-3 · O(0.1) over a 73 s window ⇒ < 1e-4 relative; allow 1e-3.
    assert!(
        (rate_periodic / alpha - 1.0).abs() < 1e-3,
        "periodic-window rate {rate_periodic} vs {alpha}"
    );
}

#[test]
fn lyapunov_v1_decreases_along_trajectories() {
    let p = UavParams::default();
    // S₁ = sym(P₁A₁) must be negative definite for V̇₁ = χᵀS₁χ < 0.
    let s1 = lyapunov_rate_matrix(&p);
    let eig = s1.self_adjoint_eigenvalues(faer::Side::Lower).unwrap();
    println!("eigenvalues of S1 = sym(P1 A1): {eig:?}");
    assert!(
        eig.iter().all(|&e| e < 0.0),
        "S1 not negative definite: {eig:?}"
    );
    // P₁ positive definite (V₁ is a Lyapunov function).
    let ep = p1(&p).self_adjoint_eigenvalues(faer::Side::Lower).unwrap();
    assert!(ep.iter().all(|&e| e > 0.0));

    let q1m = q1(&p);
    let quad = |m: &faer::Mat<f64>, c: &[f64; 4]| -> f64 {
        (0..4)
            .map(|i| (0..4).map(|j| c[i] * m[(i, j)] * c[j]).sum::<f64>())
            .sum()
    };
    let spline = SplineReference::new(
        &[
            Waypoint {
                t: 0.0,
                q: [150.0, 300.0],
            },
            Waypoint {
                t: 20.0,
                q: [200.0, 250.0],
            },
            Waypoint {
                t: 45.0,
                q: [250.0, 350.0],
            },
            Waypoint {
                t: 70.0,
                q: [150.0, 400.0],
            },
            Waypoint {
                t: 150.0,
                q: [100.0, 100.0],
            },
        ],
        SplineStart::Natural,
    )
    .unwrap();
    let circle = CircleReference::baseline(0);
    let refs: [(&str, &dyn Reference); 2] = [("circle", &circle), ("spline", &spline)];
    for (name, r) in refs {
        for (u, x0) in TABLE_I_INITIAL_STATES.iter().enumerate() {
            let traj = simulate(&p, *x0, r, 150.0, DT);
            let mut paper_bound_violations = 0;
            for w in traj.windows(2) {
                let (v0, v1n) = (v1(&p, &w[0].1), v1(&p, &w[1].1));
                // Strict decrease at every step: V̇₁ ≤ λ_max(S₁)/λ_max(P₁)·2V₁ < 0 and by
                // t = 150 s ‖χ₁‖ ≈ 1e-5 m, far above round-off in χ₁ = x − x_ref (≈1e-13).
                assert!(
                    v1n < v0,
                    "{name} UAV{}: V1 rose at t = {}: {v0} -> {v1n}",
                    u + 1,
                    w[1].0
                );
                // Paper's claim (47): ΔV₁ ≤ −∫χᵀQ₁χ dt (trapezoid).
                let bound = -0.5 * DT * (quad(&q1m, &w[0].1) + quad(&q1m, &w[1].1));
                if v1n - v0 > bound {
                    paper_bound_violations += 1;
                }
            }
            println!("{name} UAV{}: V1 {:.4e} -> {:.4e} (150 s), steps where V1 fell less than the (47) bound: {paper_bound_violations}/{}", u + 1, v1(&p, &traj[0].1), v1(&p, &traj.last().unwrap().1), traj.len() - 1);
        }
    }
}

#[test]
fn paper_q1_bound_fails_but_backstepping_pair_is_exact() {
    let p = UavParams::default();
    let s1 = lyapunov_rate_matrix(&p);
    let q1m = q1(&p);
    // At χ = (1, 0, 0, 0): V̇₁ = S₁[0,0] = −Λ(K_pro + Λ(D+K_der)) ≈ −1.32e-3,
    // while (47) claims ≤ −Q₁[0,0] = −(K_pro + Λ²(D+K_der)) ≈ −1.316.
    let by_hand = -0.001 * (1.3159 + 0.001 * 7.2835);
    assert!((s1[(0, 0)] - by_hand).abs() < 1e-15);
    assert!(s1[(0, 0)] > -q1m[(0, 0)], "the printed bound would hold");
    // Backstepping pair: sym(P A₁) = −Q exactly.
    let pb = p1_backstepping(&p);
    let pa = &pb * a1(&p);
    let qb = q1_backstepping(&p);
    for i in 0..4 {
        for j in 0..4 {
            let s = 0.5 * (pa[(i, j)] + pa[(j, i)]);
            assert!(
                (s + qb[(i, j)]).abs() < 1e-13,
                "({i},{j}): {s} vs {}",
                -qb[(i, j)]
            );
        }
    }
    // The two P's differ only by ΛMΛ = 3e-5 in the q̃ block.
    assert!((pb[(0, 0)] - p1(&p)[(0, 0)] - 3e-5).abs() < 1e-15);
}

#[test]
fn table_i_uavs_converge_onto_their_circles_within_100_s() {
    let p = UavParams::default();
    let (a, b) = a1_axis_by_hand();
    let alpha = 0.5 * b;
    let omega = (-a - alpha * alpha).sqrt();
    // ‖e^{A₁t}‖₂ ≤ e^{αt}(1 + ‖A − αI‖₂/ω), ‖A − αI‖₂ ≤ Frobenius norm.
    let frob = (alpha * alpha + 1.0 + a * a + (b - alpha).powi(2)).sqrt();
    for (i, x0) in TABLE_I_INITIAL_STATES.iter().enumerate() {
        let circle = CircleReference::baseline(i);
        let chi0 = chi1(x0, &circle.eval(0.0));
        let traj = simulate(&p, *x0, &circle, 100.0, DT);
        let chi = traj.last().unwrap().1;
        let bound = (alpha * 100.0).exp() * (1.0 + frob / omega) * norm4(&chi0) + 1e-4; // + RK4 allowance (see the expm test)
        let q_err = chi[0].hypot(chi[1]);
        let r_err = chi[2].hypot(chi[3]);
        println!(
            "UAV{}: |chi1(0)| = {:.3}, at t = 100 s: |chi1| = {:.4e}, |q~| = {:.4e} m, |r~| = {:.4e} m/s (bound {:.4e})",
            i + 1,
            norm4(&chi0),
            norm4(&chi),
            q_err,
            r_err,
            bound
        );
        assert!(
            norm4(&chi) < bound,
            "UAV{} error {} above bound {bound}",
            i + 1,
            norm4(&chi)
        );
        // And in absolute terms: within 1 cm of the circle (bound is ≈ 1e-2 for these ICs).
        assert!(q_err < 1e-2);
    }
}

#[test]
fn fixed_reference_is_reached() {
    let p = UavParams::default();
    let target = FixedReference::new([150.0, 300.0]).unwrap();
    let traj = simulate(&p, TABLE_I_INITIAL_STATES[0], &target, 200.0, DT);
    let chi = traj.last().unwrap().1;
    // e^{−0.122·200} ≈ 2.6e-11 times a few hundred: well below 1e-6.
    assert!(norm4(&chi) < 1e-6, "{chi:?}");
}

// ---------------------------------------------------------------------------------
// Limits
// ---------------------------------------------------------------------------------

#[test]
fn force_limit_saturates_and_is_reported() {
    let p = UavParams {
        max_force: Some(50.0),
        max_speed: Some(20.0),
        ..UavParams::default()
    };
    let circle = CircleReference::baseline(1);
    let x0 = TABLE_I_INITIAL_STATES[1];
    // Unsaturated (15) at t = 0 is far above 50 N for these ICs.
    let f = tracking_force(&p, &x0, &circle.eval(0.0));
    assert!(f[0].hypot(f[1]) > 100.0);
    let (dx, lim) = closed_loop_rhs(&p, &x0, &circle, 0.0);
    assert!(lim.force_saturated && lim.speed_exceeded); // ‖r₂(0)‖ = 21.2 m/s > 20
                                                        // Applied force recovered from (12): f = M ṙ + D r.
    let fa = [30.0 * dx.r[0] + x0.r[0], 30.0 * dx.r[1] + x0.r[1]];
    assert!((fa[0].hypot(fa[1]) - 50.0).abs() < 1e-9);
    // Direction preserved (norm-wise saturation).
    assert!((fa[0] * f[1] - fa[1] * f[0]).abs() < 1e-9 * f[0].hypot(f[1]) * 50.0);
    let (_, lim) = step_rk4(&p, &x0, &circle, 0.0, DT);
    assert!(lim.force_saturated && lim.speed_exceeded);
    // Without limits nothing is reported.
    let (_, lim) = step_rk4(&UavParams::default(), &x0, &circle, 0.0, DT);
    assert_eq!(lim, LimitReport::default());
    // Saturated loop still converges (force limit only slows the approach); after
    // 300 s the limit no longer binds.
    let mut x = x0;
    let mut saturated_steps = 0;
    let mut last = LimitReport::default();
    for k in 0..3000 {
        let (n, l) = step_rk4(&p, &x, &circle, k as f64 * DT, DT);
        saturated_steps += l.force_saturated as usize;
        x = n;
        last = l;
    }
    println!("force limit 50 N: saturated in {saturated_steps} of 3000 steps");
    assert!(saturated_steps > 0 && !last.force_saturated);
    assert!(norm4(&chi1(&x, &circle.eval(300.0))) < 1e-3);
}

// ---------------------------------------------------------------------------------
// Splines
// ---------------------------------------------------------------------------------

fn planner_like_waypoints() -> Vec<Waypoint> {
    // Grid nodes (50 m spacing) every 5 s, irregular turns, one longer gap.
    let pts = [
        [50.0, 50.0],
        [100.0, 50.0],
        [150.0, 100.0],
        [150.0, 150.0],
        [200.0, 200.0],
        [250.0, 200.0],
        [300.0, 150.0],
        [300.0, 100.0],
        [350.0, 100.0],
    ];
    let times = [0.0, 5.0, 10.0, 15.0, 20.0, 25.0, 33.0, 38.0, 43.0];
    pts.iter()
        .zip(times)
        .map(|(&q, t)| Waypoint { t, q })
        .collect()
}

/// Value, 1st and 2nd derivative at `x = 0` of the cubic through `(x_k, y_k)`, k=1..4
/// (Newton form). Exact for cubics up to round-off.
fn cubic_at_zero(xs: [f64; 4], ys: [f64; 4]) -> (f64, f64, f64) {
    let mut c = ys;
    for j in 1..4 {
        for i in (j..4).rev() {
            c[i] = (c[i] - c[i - 1]) / (xs[i] - xs[i - j]);
        }
    }
    // p(x) = c0 + c1 (x−x0) + c2 (x−x0)(x−x1) + c3 (x−x0)(x−x1)(x−x2); evaluate at 0
    // with derivatives by Horner on (value, d1, d2).
    let (mut p, mut d1, mut d2) = (c[3], 0.0, 0.0);
    for i in (0..3).rev() {
        let z = -xs[i];
        d2 = d2 * z + 2.0 * d1;
        d1 = d1 * z + p;
        p = p * z + c[i];
    }
    (p, d1, d2)
}

/// Check that `s` is C² at `tau` from both sides, using samples only.
#[allow(clippy::needless_range_loop)]
fn assert_c2_at<R: Reference + ?Sized>(s: &R, tau: f64, delta: f64, label: &str) {
    for k in 0..2 {
        let side = |sgn: f64| {
            let xs = [
                sgn * delta,
                sgn * 2.0 * delta,
                sgn * 3.0 * delta,
                sgn * 4.0 * delta,
            ];
            let ys = xs.map(|x| s.eval(tau + x).q[k]);
            cubic_at_zero(xs, ys)
        };
        let (l, r) = (side(-1.0), side(1.0));
        // On a cubic side the fit is exact; round-off ≈ 30ε·|q|/δ^m, |q| ≤ 500 m:
        // δ = 0.05 s ⇒ 3e-12 (value), 7e-11 (slope), 1e-9 (curvature); δ = 0.01 s ⇒
        // 3e-8 (curvature). On the circle side add the fit's truncation
        // ≈ δ^{4−m}·Rω⁴ (Rω⁴ = 7.8e-4 m s⁻⁴): 1e-10 (slope), 1e-7 (curvature) at δ = 0.01.
        assert!((l.0 - r.0).abs() < 1e-8, "{label} C0 at {tau}: {l:?} {r:?}");
        assert!((l.1 - r.1).abs() < 1e-7, "{label} C1 at {tau}: {l:?} {r:?}");
        assert!((l.2 - r.2).abs() < 1e-5, "{label} C2 at {tau}: {l:?} {r:?}");
        // The analytic derivatives at the knot agree with the samples.
        let e = s.eval(tau);
        assert!(
            (e.r[k] - r.1).abs() < 1e-7 && (e.r_dot[k] - r.2).abs() < 1e-5,
            "{label} derivs at {tau}"
        );
    }
}

/// Independent natural/clamped cubic spline (second-derivative form, Thomas solve).
fn textbook_spline(t: &[f64], y: &[f64], start_slope: Option<f64>) -> impl Fn(f64) -> f64 {
    let n = t.len() - 1;
    let h: Vec<f64> = (0..n).map(|i| t[i + 1] - t[i]).collect();
    // Unknowns m_0..m_n (second derivatives). Rows: start condition, interior, natural end.
    let (mut lo, mut di, mut up, mut rhs) = (
        vec![0.0; n + 1],
        vec![0.0; n + 1],
        vec![0.0; n + 1],
        vec![0.0; n + 1],
    );
    match start_slope {
        None => di[0] = 1.0,
        Some(v) => {
            di[0] = h[0] / 3.0;
            up[0] = h[0] / 6.0;
            rhs[0] = (y[1] - y[0]) / h[0] - v;
        }
    }
    for i in 1..n {
        lo[i] = h[i - 1] / 6.0;
        di[i] = (h[i - 1] + h[i]) / 3.0;
        up[i] = h[i] / 6.0;
        rhs[i] = (y[i + 1] - y[i]) / h[i] - (y[i] - y[i - 1]) / h[i - 1];
    }
    di[n] = 1.0;
    for i in 1..=n {
        let w = lo[i] / di[i - 1];
        di[i] -= w * up[i - 1];
        rhs[i] -= w * rhs[i - 1];
    }
    let mut m = vec![0.0; n + 1];
    m[n] = rhs[n] / di[n];
    for i in (0..n).rev() {
        m[i] = (rhs[i] - up[i] * m[i + 1]) / di[i];
    }
    let (t, y) = (t.to_vec(), y.to_vec());
    move |x: f64| {
        let i = (t.partition_point(|&k| k <= x).max(1) - 1).min(n - 1);
        let (a, b) = (t[i + 1] - x, x - t[i]);
        let hi = h[i];
        m[i] * a.powi(3) / (6.0 * hi)
            + m[i + 1] * b.powi(3) / (6.0 * hi)
            + (y[i] / hi - m[i] * hi / 6.0) * a
            + (y[i + 1] / hi - m[i + 1] * hi / 6.0) * b
    }
}

#[test]
fn spline_matches_textbook_natural_and_clamped_splines() {
    let wps = planner_like_waypoints();
    let t: Vec<f64> = wps.iter().map(|w| w.t).collect();
    for (start, slope) in [
        (SplineStart::Natural, [None, None]),
        (
            SplineStart::Velocity([13.0, -4.0]),
            [Some(13.0), Some(-4.0)],
        ),
    ] {
        let s = SplineReference::new(&wps, start).unwrap();
        for k in 0..2 {
            let y: Vec<f64> = wps.iter().map(|w| w.q[k]).collect();
            let tb = textbook_spline(&t, &y, slope[k]);
            for i in 0..=430 {
                let x = i as f64 * 0.1;
                // Two well-conditioned solves of the same problem: agree to ~1e-12 m.
                assert!(
                    (s.eval(x).q[k] - tb(x)).abs() < 1e-9,
                    "{start:?} axis {k} t={x}: {} vs {}",
                    s.eval(x).q[k],
                    tb(x)
                );
            }
        }
        if let SplineStart::Velocity(v) = start {
            assert!(
                (s.eval(0.0).r[0] - v[0]).abs() < 1e-10 && (s.eval(0.0).r[1] - v[1]).abs() < 1e-10
            );
        }
    }
}

#[test]
fn spline_interpolates_and_is_c2_with_consistent_derivatives() {
    let wps = planner_like_waypoints();
    let starts = [
        SplineStart::Natural,
        SplineStart::Velocity([10.0, 0.0]),
        SplineStart::State {
            r: [10.0, 2.0],
            r_dot: [-1.5, 0.8],
        },
    ];
    for start in starts {
        let s = SplineReference::new(&wps, start).unwrap();
        for w in &wps {
            let e = s.eval(w.t);
            // LU on an O(1)-scaled system with |q| ≤ 350 m: ~1e-13 m.
            assert!(
                (e.q[0] - w.q[0]).abs() < 1e-9 && (e.q[1] - w.q[1]).abs() < 1e-9,
                "{start:?} misses {w:?}: {e:?}"
            );
        }
        for &tau in &s.knots()[1..s.knots().len() - 1] {
            assert_c2_at(&s, tau, 0.05, &format!("{start:?}"));
        }
        // Derivatives vs central differences of the evaluated value, away from knots.
        let d = 1e-3;
        for i in 0..400 {
            let t = 0.013 + i as f64 * 0.107;
            if s.knots().iter().any(|&k| (k - t).abs() < 2.0 * d) || t > 43.0 - 2.0 * d {
                continue;
            }
            let (a, b, c) = (s.eval(t - d), s.eval(t), s.eval(t + d));
            for k in 0..2 {
                let fd1 = (c.q[k] - a.q[k]) / (2.0 * d);
                let fd2 = (c.q[k] - 2.0 * b.q[k] + a.q[k]) / (d * d);
                let fd_r = (c.r[k] - a.r[k]) / (2.0 * d);
                // fd1 truncation δ²/6·|q'''| ≤ 1e-6·O(10); round-off ε·350/δ ≈ 1e-10.
                assert!((fd1 - b.r[k]).abs() < 1e-5, "r at {t}: {fd1} vs {}", b.r[k]);
                // fd2 exact for cubics; round-off 4ε·350/δ² ≈ 3e-7.
                assert!(
                    (fd2 - b.r_dot[k]).abs() < 1e-5,
                    "r_dot at {t}: {fd2} vs {}",
                    b.r_dot[k]
                );
                // r's central difference is exact for its quadratic; round-off ≈ 1e-11.
                assert!((fd_r - b.r_dot[k]).abs() < 1e-6);
            }
        }
        // Natural end, then a C² straight-line extension.
        let end = s.eval(43.0);
        assert!(
            end.r_dot[0].abs() < 1e-9 && end.r_dot[1].abs() < 1e-9,
            "{end:?}"
        );
        assert_c2_at(&s, 43.0, 0.05, "end");
        let after = s.eval(53.0);
        assert!(
            (after.q[0] - (end.q[0] + 10.0 * end.r[0])).abs() < 1e-9
                && after.r == end.r
                && after.r_dot == [0.0; 2]
        );
        // Before the first knot: the first knot's state.
        assert_eq!(s.eval(-3.0), s.eval(0.0));
    }
}

#[test]
fn state_start_is_honoured_and_long_splines_stay_accurate() {
    // 40 waypoints (161×161 system): the global solve does not amplify errors the way
    // an initial-value spline (×3.7 per knot ⇒ 1e22) would.
    let mut rng_state = 12345_u64;
    let mut next = || {
        rng_state = rng_state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (rng_state >> 11) as f64 / (1u64 << 53) as f64
    };
    let wps: Vec<Waypoint> = (0..40)
        .map(|i| Waypoint {
            t: 5.0 * i as f64,
            q: [
                50.0 * (1.0 + (9.0 * next()).floor()),
                50.0 * (1.0 + (9.0 * next()).floor()),
            ],
        })
        .collect();
    let (r0, a0) = ([12.0, -3.0], [0.4, -0.9]);
    let s = SplineReference::new(&wps, SplineStart::State { r: r0, r_dot: a0 }).unwrap();
    let e = s.eval(0.0);
    for k in 0..2 {
        assert!(
            (e.q[k] - wps[0].q[k]).abs() < 1e-9
                && (e.r[k] - r0[k]).abs() < 1e-9
                && (e.r_dot[k] - a0[k]).abs() < 1e-9,
            "{e:?}"
        );
    }
    for w in &wps {
        let e = s.eval(w.t);
        assert!((e.q[0] - w.q[0]).abs() < 1e-8 && (e.q[1] - w.q[1]).abs() < 1e-8);
    }
    assert_eq!(s.knots().len(), 41); // one inserted free knot
    assert!((s.knots()[1] - 2.5).abs() < 1e-15);
    for &tau in &s.knots()[1..40] {
        assert_c2_at(&s, tau, 0.05, "long");
    }
    // Natural spline stays bounded: no blow-up far from the start.
    let max_q = (0..2000)
        .map(|i| s.eval(i as f64 * 0.1))
        .map(|e| e.q[0].abs().max(e.q[1].abs()))
        .fold(0.0, f64::max);
    assert!(max_q < 600.0, "spline overshoots to {max_q}");
}

#[test]
fn receding_horizon_switch_is_continuous_in_q_r_rdot() {
    // Start on the circle, replan every D_t = 5 s onto new grid waypoints.
    let p = UavParams::default();
    let circle = CircleReference::baseline(0);
    let mut current: std::sync::Arc<dyn Reference> = std::sync::Arc::new(circle);
    let mut x = TABLE_I_INITIAL_STATES[0];
    let mut t = 0.0;
    let mut seed = 7_u64;
    let mut rnd = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 33) as f64 / (1u64 << 31) as f64
    };
    let mut switch_times = vec![];
    let mut v_prev = v1(&p, &chi1(&x, &current.eval(0.0)));
    for plan in 0..20 {
        let t_s = 5.0 * plan as f64 + 5.0;
        while t < t_s - 1e-9 {
            let (n, _) = step_rk4(&p, &x, &*current, t, DT);
            x = n;
            t += DT;
            // V₁ decreases monotonically across switches too (the error dynamics are
            // unaffected by a switch that is continuous in q, r, ṙ).
            let v = v1(&p, &chi1(&x, &current.eval(t)));
            assert!(v < v_prev, "V1 rose at t = {t}");
            v_prev = v;
        }
        // Planner output: current node then nodes every 5 s, horizon 30 s; includes a
        // waypoint at t_s that must be ignored.
        let wps: Vec<Waypoint> = (0..7)
            .map(|k| Waypoint {
                t: t_s + 5.0 * k as f64,
                q: [
                    50.0 * (1.0 + (9.0 * rnd()).floor()),
                    50.0 * (1.0 + (9.0 * rnd()).floor()),
                ],
            })
            .collect();
        let old = current.eval(t_s);
        let new = SplineReference::replan_from(&*current, t_s, &wps).unwrap();
        let e = new.eval(t_s);
        for k in 0..2 {
            // Imposed exactly by the first three rows of the system: round-off only.
            assert!(
                (e.q[k] - old.q[k]).abs() < 1e-9
                    && (e.r[k] - old.r[k]).abs() < 1e-9
                    && (e.r_dot[k] - old.r_dot[k]).abs() < 1e-9,
                "switch {plan}: {old:?} vs {e:?}"
            );
        }
        let switched = SwitchedReference::new(current.clone(), std::sync::Arc::new(new), t_s);
        // Sampled across the switch: both sides are cubics (or the circle) so the
        // one-sided fits agree iff q, r, ṙ are continuous. δ = 0.01 s keeps the
        // circle's non-cubic truncation below the tolerances.
        assert_c2_at(&switched, t_s, 0.01, &format!("switch {plan}"));
        assert!((switched.eval(t_s + 10.0).q[0] - wps[2].q[0]).abs() < 1e-9);
        current = std::sync::Arc::new(switched);
        switch_times.push(t_s);
    }
    // The old history is preserved by the chain.
    assert_eq!(current.eval(2.0), circle.eval(2.0));
}

// ---------------------------------------------------------------------------------
// Bad input and settings
// ---------------------------------------------------------------------------------

#[test]
fn bad_spline_input_is_an_error_not_a_panic() {
    let w = |t: f64, x: f64| Waypoint { t, q: [x, 0.0] };
    assert!(matches!(
        SplineReference::new(&[w(0.0, 1.0)], SplineStart::Natural),
        Err(VehicleError::TooFewWaypoints { got: 1, need: 2 })
    ));
    assert!(matches!(
        SplineReference::new(&[], SplineStart::Natural),
        Err(VehicleError::TooFewWaypoints { got: 0, .. })
    ));
    assert!(matches!(
        SplineReference::new(
            &[w(0.0, 1.0), w(5.0, 2.0), w(5.0, 3.0)],
            SplineStart::Natural
        ),
        Err(VehicleError::NonIncreasingTimes {
            index: 2,
            prev_index: 1,
            ..
        })
    ));
    assert!(matches!(
        SplineReference::new(&[w(0.0, 1.0), w(-1.0, 2.0)], SplineStart::Natural),
        Err(VehicleError::NonIncreasingTimes { index: 1, .. })
    ));
    assert!(matches!(
        SplineReference::new(&[w(0.0, 1.0), w(1.0, f64::NAN)], SplineStart::Natural),
        Err(VehicleError::NonFinite { .. })
    ));
    assert!(matches!(
        SplineReference::new(&[w(0.0, 1.0), w(f64::NAN, 1.0)], SplineStart::Natural),
        Err(VehicleError::NonFinite { .. })
    ));
    assert!(matches!(
        SplineReference::new(&[w(0.0, 1.0), w(f64::INFINITY, 1.0)], SplineStart::Natural),
        Err(VehicleError::NonFinite { .. })
    ));
    assert!(matches!(
        SplineReference::new(
            &[w(0.0, 1.0), w(1.0, 1.0)],
            SplineStart::Velocity([f64::NAN, 0.0])
        ),
        Err(VehicleError::NonFinite { .. })
    ));
    assert!(matches!(
        SplineReference::new(
            &[w(0.0, 1.0), w(1.0, 1.0)],
            SplineStart::State {
                r: [0.0; 2],
                r_dot: [0.0, f64::INFINITY]
            }
        ),
        Err(VehicleError::NonFinite { .. })
    ));
    let fixed = FixedReference::new([0.0, 0.0]).unwrap();
    assert!(matches!(
        SplineReference::replan_from(&fixed, 10.0, &[w(5.0, 1.0), w(10.0, 2.0)]),
        Err(VehicleError::TooFewWaypoints { got: 0, need: 1 })
    ));
    assert!(matches!(
        SplineReference::replan_from(&fixed, 10.0, &[w(f64::NAN, 1.0), w(20.0, 2.0)]),
        Err(VehicleError::NonFinite { .. })
    ));
    assert!(SplineReference::replan_from(&fixed, 10.0, &[w(15.0, 1.0)]).is_ok());
    assert!(FixedReference::new([f64::NAN, 0.0]).is_err());
    assert!(CircleReference::new([0.0; 2], 0.0, 100.0, Direction::Clockwise, 0.0).is_err());
    assert!(CircleReference::new([0.0; 2], 50.0, -1.0, Direction::Clockwise, 0.0).is_err());
    assert!(CircleReference::new([0.0; 2], 50.0, 100.0, Direction::Clockwise, f64::NAN).is_err());
    // Messages are readable.
    let e = SplineReference::new(&[w(0.0, 1.0), w(0.0, 2.0)], SplineStart::Natural).unwrap_err();
    assert!(e.to_string().contains("strictly increasing"), "{e}");
}

#[test]
fn bad_params_name_the_field() {
    assert!(UavParams::default().validate().is_ok());
    let field_of = |p: UavParams| match p.validate() {
        Err(e) => e.path,
        Ok(()) => panic!("expected a field error"),
    };
    assert_eq!(
        field_of(UavParams {
            mass: [30.0, 0.0],
            ..UavParams::default()
        }),
        "mass[1]"
    );
    assert_eq!(
        field_of(UavParams {
            mass: [-30.0, 30.0],
            ..UavParams::default()
        }),
        "mass[0]"
    );
    assert_eq!(
        field_of(UavParams {
            damping: [-1.0, 1.0],
            ..UavParams::default()
        }),
        "damping[0]"
    );
    assert_eq!(
        field_of(UavParams {
            k_pro: [f64::NAN, 1.0],
            ..UavParams::default()
        }),
        "k_pro[0]"
    );
    assert_eq!(
        field_of(UavParams {
            k_der: [1.0, 0.0],
            ..UavParams::default()
        }),
        "k_der[1]"
    );
    assert_eq!(
        field_of(UavParams {
            lambda: [0.0, 0.001],
            ..UavParams::default()
        }),
        "lambda[0]"
    );
    assert_eq!(
        field_of(UavParams {
            max_force: Some(0.0),
            ..UavParams::default()
        }),
        "max_force"
    );
    assert_eq!(
        field_of(UavParams {
            max_speed: Some(f64::NAN),
            ..UavParams::default()
        }),
        "max_speed"
    );
    // Zero damping is physical (no drag) and allowed.
    assert!(UavParams {
        damping: [0.0, 0.0],
        ..UavParams::default()
    }
    .validate()
    .is_ok());
}

#[test]
fn params_serde_defaults_and_unknown_keys() {
    let p: UavParams = toml::from_str("mass = [20.0, 20.0]\nmax_force = 80.0\n").unwrap();
    assert_eq!(p.mass, [20.0, 20.0]);
    assert_eq!(p.max_force, Some(80.0));
    assert_eq!(p.k_pro, [TABLE_I_K_PRO; 2]);
    assert_eq!(p.max_speed, None);
    assert!(toml::from_str::<UavParams>("mas = [20.0, 20.0]\n").is_err());
    let back: UavParams = serde_json::from_str(&serde_json::to_string(&p).unwrap()).unwrap();
    assert_eq!(back, p);
    let d = UavParams::default();
    assert_eq!(
        (d.mass, d.damping, d.k_pro, d.k_der, d.lambda),
        ([30.0; 2], [1.0; 2], [1.3159; 2], [6.2835; 2], [0.001; 2])
    );
}

#[test]
fn circle_is_analytic_and_follows_the_baseline_convention() {
    let c = CircleReference::baseline(0);
    // Phase 0 at t = 0: due east of the centre, moving north (CCW).
    let e = c.eval(0.0);
    assert!((e.q[0] - 200.0).abs() < 1e-12 && (e.q[1] - 300.0).abs() < 1e-12);
    let v = 2.0 * std::f64::consts::PI * 50.0 / 100.0;
    assert!(e.r[0].abs() < 1e-12 && (e.r[1] - v).abs() < 1e-12);
    // Quarter period later: due north.
    let n = c.eval(25.0);
    assert!((n.q[0] - 150.0).abs() < 1e-9 && (n.q[1] - 350.0).abs() < 1e-9);
    let cw = CircleReference::new([0.0; 2], 50.0, 100.0, Direction::Clockwise, 0.0).unwrap();
    assert!((cw.eval(25.0).q[1] + 50.0).abs() < 1e-9);
    // Derivatives vs central differences (truncation δ²/6·Rω³ ≈ 2e-10).
    for t in [3.0, 41.7, 88.8] {
        let d = 1e-3;
        let (a, b, cc) = (c.eval(t - d), c.eval(t), c.eval(t + d));
        for k in 0..2 {
            assert!(((cc.q[k] - a.q[k]) / (2.0 * d) - b.r[k]).abs() < 1e-7);
            assert!(((cc.r[k] - a.r[k]) / (2.0 * d) - b.r_dot[k]).abs() < 1e-8);
        }
    }
}
