//! The adaptive observer (18)–(24), (33)–(34): against an independent fine-step
//! solution of the unsplit ODEs on a small plant, and on the paper scenario.
use faer::Mat;
use spillsense::estimation::{AdaptiveObserver, ObserverSettings};
use spillsense::process::{integrate, Operators, ProcessModel, Rk4Workspace};
use spillsense::scenario::Scenario;
use spillsense::sensing::{Footprint, MeasurementMatrix, SensorRow};
use spillsense::sparse::Csr;

// ---------------------------------------------------------------- small plant

/// Two states, one unknown constant input, one measurement of state 0.
/// `A = [[−0.3, 0.8], [−0.5, −0.1]]`, `B = (0.2, 1.0)ᵀ`, `C = (1, 0)`, θ = 0.7.
fn small_ops() -> Operators {
    let a = Csr::from_rows(2, &[vec![(0, -0.3), (1, 0.8)], vec![(0, -0.5), (1, -0.1)]]);
    let mut b = Mat::zeros(2, 1);
    b[(0, 0)] = 0.2;
    b[(1, 0)] = 1.0;
    Operators {
        t: 0.0,
        a,
        g: vec![0.0; 2],
        b,
        faces: Default::default(),
    }
}
const THETA: f64 = 0.7;

fn small_c() -> MeasurementMatrix {
    let mut row = SensorRow::default();
    row.len = 1;
    row.entries[0] = (0, 1.0);
    MeasurementMatrix {
        ncols: 2,
        rows: vec![row],
    }
}

/// The unsplit ODE of (c, ẑ, Ψ, θ̂, P₃), one flat vector, with the settings' q, r, γ.
fn full_rhs(s: &ObserverSettings, x: &[f64], out: &mut [f64]) {
    let a = [[-0.3, 0.8], [-0.5, -0.1]];
    let b = [0.2, 1.0];
    let (c, z, psi, th) = ([x[0], x[1]], [x[2], x[3]], [x[4], x[5]], x[6]);
    let p = [[x[7], x[8]], [x[9], x[10]]];
    let y = c[0];
    // L = P Cᵀ / r, C = e₀ᵀ
    let l = [p[0][0] / s.r(), p[1][0] / s.r()];
    let acl = |v: [f64; 2]| -> [f64; 2] {
        let av = [
            a[0][0] * v[0] + a[0][1] * v[1],
            a[1][0] * v[0] + a[1][1] * v[1],
        ];
        [av[0] - l[0] * v[0], av[1] - l[1] * v[0]]
    };
    out[0] = a[0][0] * c[0] + a[0][1] * c[1] + b[0] * THETA;
    out[1] = a[1][0] * c[0] + a[1][1] * c[1] + b[1] * THETA;
    let dz = acl(z);
    out[2] = dz[0] + l[0] * y;
    out[3] = dz[1] + l[1] * y;
    let dpsi = acl(psi);
    out[4] = dpsi[0] + b[0];
    out[5] = dpsi[1] + b[1];
    out[6] = s.gamma * psi[0] * (y - z[0] - psi[0] * th);
    for i in 0..2 {
        for j in 0..2 {
            let ap = a[i][0] * p[0][j] + a[i][1] * p[1][j];
            let pa = p[i][0] * a[j][0] + p[i][1] * a[j][1];
            let q = if i == j { s.q } else { 0.0 };
            out[7 + 2 * i + j] = ap + pa + q - p[i][0] * p[0][j] / s.r();
        }
    }
}

fn reference_solution(s: &ObserverSettings, t_end: f64, dt: f64) -> Vec<f64> {
    let mut x = vec![0.0; 11];
    x[0] = 1.0; // c(0) = (1, −0.5): the observer starts at ẑ = 0, so errors are nonzero.
    x[1] = -0.5;
    x[6] = s.theta_initial.first().copied().unwrap_or(0.0);
    x[7] = s.p3_initial;
    x[10] = s.p3_initial;
    let mut k = vec![vec![0.0; 11]; 4];
    let mut tmp = vec![0.0; 11];
    let steps = (t_end / dt).round() as usize;
    for _ in 0..steps {
        full_rhs(s, &x, &mut k[0]);
        for (i, t) in tmp.iter_mut().enumerate() {
            *t = x[i] + 0.5 * dt * k[0][i];
        }
        full_rhs(s, &tmp, &mut k[1]);
        for (i, t) in tmp.iter_mut().enumerate() {
            *t = x[i] + 0.5 * dt * k[1][i];
        }
        full_rhs(s, &tmp, &mut k[2]);
        for (i, t) in tmp.iter_mut().enumerate() {
            *t = x[i] + dt * k[2][i];
        }
        full_rhs(s, &tmp, &mut k[3]);
        for i in 0..11 {
            x[i] += dt / 6.0 * (k[0][i] + 2.0 * k[1][i] + 2.0 * k[2][i] + k[3][i]);
        }
    }
    x
}

/// Observer on the small plant with step `h`; returns (θ̂, ĉ, P₃) at `t_end`.
fn split_solution(s: &ObserverSettings, t_end: f64, h: f64) -> (f64, [f64; 2], [f64; 4]) {
    let ops = small_ops();
    let cm = small_c();
    let mut obs = AdaptiveObserver::new(s, 2, 1, 1, 0.0);
    let mut c = vec![1.0, -0.5];
    let mut rk = Rk4Workspace::new(2);
    let steps = (t_end / h).round() as usize;
    for _ in 0..steps {
        let y0 = [c[0]];
        rk.step([&ops, &ops, &ops], &mut c, &[THETA], h);
        let y1 = [c[0]];
        obs.step([&ops, &ops, &ops], h, (&cm, &y0), (&cm, &y1))
            .unwrap();
    }
    let mut chat = [0.0; 2];
    obs.c_hat(&mut chat);
    let p3 = obs.p3.to_dense();
    (
        obs.theta_hat[0],
        chat,
        [p3[(0, 0)], p3[(0, 1)], p3[(1, 0)], p3[(1, 1)]],
    )
}

#[test]
fn small_plant_matches_an_unsplit_fine_step_solution() {
    let s = ObserverSettings::default(); // P₃(0) = 100 I, Q = R = γ = 1: stiff at the start.
    let t_end = 20.0;
    // RK4 at 1e-4 s on the unsplit system: |λ| dt ≤ 100·1e-4 = 0.01, its error (~1e-14)
    // is far below the splitting error being measured.
    let x = reference_solution(&s, t_end, 1e-4);
    let (th_ref, chat_ref) = (x[6], [x[2] + x[4] * x[6], x[3] + x[5] * x[6]]);
    let err = |h: f64| {
        let (th, chat, p) = split_solution(&s, t_end, h);
        let e_th = (th - th_ref).abs();
        let e_c = ((chat[0] - chat_ref[0]).powi(2) + (chat[1] - chat_ref[1]).powi(2)).sqrt();
        let e_p = (p[0] - x[7])
            .abs()
            .max((p[1] - x[8]).abs())
            .max((p[3] - x[10]).abs());
        (e_th, e_c, e_p)
    };
    let (t1, c1, p1) = err(0.02);
    let (t2, c2, p2) = err(0.01);
    println!("h=0.02: |Δθ̂|={t1:e} |Δĉ|={c1:e} |ΔP|={p1:e}; h=0.01: {t2:e} {c2:e} {p2:e}");
    // The estimate converged: θ̂ is close to θ itself after 20 s on this observable plant.
    assert!((th_ref - THETA).abs() < 1e-2, "reference θ̂(20) = {th_ref}");
    // At h = 0.01 s the split scheme agrees with the reference to 1e-4 (relative to
    // θ = 0.7 and |c| ≈ 1): a second-order scheme with error constant O(1) gives ~1e-4.
    assert!(
        t2 < 1e-4 && c2 < 1e-4 && p2 < 1e-4 * 1.0f64.max(x[7]),
        "errors {t2:e} {c2:e} {p2:e}"
    );
    // Second order: halving h divides the error by about 4 (accept 3..5.5).
    for (a, b, what) in [(t1, t2, "θ̂"), (c1, c2, "ĉ")] {
        let ratio = a / b;
        assert!(
            (3.0..5.5).contains(&ratio),
            "{what}: error ratio {ratio} per halving of h"
        );
    }
}

// ---------------------------------------------------------------- paper scenario

struct Record {
    t: f64,
    theta_err: f64,
    c_err: f64,
    chi3: f64,
}

/// Run truth and observer on the paper scenario with static sensors at `sensors` (m),
/// observer and process step `dt`. Returns records every 10 s, the final θ̂ and ĉ, and
/// the smallest eigenvalue of P₃ seen at 10 s intervals.
fn run_static(
    s: &Scenario,
    sensors: &[[f64; 2]],
    dt: f64,
) -> (Vec<Record>, Vec<f64>, Vec<f64>, f64) {
    let model: ProcessModel = s.process_model();
    let theta = s.theta();
    let n = model.n_states();
    let mut c = vec![0.0; n];
    integrate(
        &model,
        &mut c,
        &theta,
        s.process.t_start,
        0.0,
        dt,
        |_, _| {},
    );
    let cm = MeasurementMatrix::new(&model.grid, Footprint::FourRow, sensors, None);
    let mut obs_settings = s.observer.clone();
    obs_settings.dt = dt;
    let mut obs = AdaptiveObserver::new(&obs_settings, n, theta.len(), cm.nrows(), 0.0);
    let mut o0 = model.operators(0.0);
    let mut om = o0.clone();
    let mut o1 = o0.clone();
    let mut rk = Rk4Workspace::new(n);
    let mut y0 = vec![0.0; cm.nrows()];
    let mut y1 = y0.clone();
    let mut chat = vec![0.0; n];
    let mut recs = Vec::new();
    let mut lmin = f64::INFINITY;
    let steps = (s.process.t_end / dt).round() as usize;
    let every = (10.0 / dt).round() as usize;
    for k in 0..steps {
        let t = k as f64 * dt;
        model.update(t + 0.5 * dt, &mut om);
        model.update(t + dt, &mut o1);
        cm.apply(&c, &mut y0);
        rk.step([&o0, &om, &o1], &mut c, &theta, dt);
        cm.apply(&c, &mut y1);
        obs.step([&o0, &om, &o1], dt, (&cm, &y0), (&cm, &y1))
            .unwrap();
        std::mem::swap(&mut o0, &mut o1);
        if (k + 1) % every == 0 {
            obs.c_hat(&mut chat);
            let theta_err = theta
                .iter()
                .zip(&obs.theta_hat)
                .map(|(a, b)| (a - b).powi(2))
                .sum::<f64>()
                .sqrt();
            let c_err = c
                .iter()
                .zip(&chat)
                .map(|(a, b)| (a - b).powi(2))
                .sum::<f64>()
                .sqrt();
            // χ₃ = z − ẑ with z = c − Ψ θ.
            let chi3 = (0..n)
                .map(|i| {
                    let z = c[i]
                        - (0..theta.len())
                            .map(|j| obs.psi[(i, j)] * theta[j])
                            .sum::<f64>();
                    (z - obs.z_hat[i]).powi(2)
                })
                .sum::<f64>()
                .sqrt();
            recs.push(Record {
                t: t + dt,
                theta_err,
                c_err,
                chi3,
            });
            lmin = lmin.min(obs.check_p3().expect("P₃ stays positive definite"));
        }
    }
    obs.c_hat(&mut chat);
    (recs, obs.theta_hat.clone(), chat, lmin)
}

/// Static sensors on every other interior node: 25 sensors.
fn lattice() -> Vec<[f64; 2]> {
    let mut v = Vec::new();
    for n in (1..=9).step_by(2) {
        for m in (1..=9).step_by(2) {
            v.push([50.0 * m as f64, 50.0 * n as f64]);
        }
    }
    v
}

#[test]
fn errors_converge_on_the_paper_scenario_with_an_observable_sensor_set() {
    let s = Scenario::paper();
    let (recs, theta_hat, _, lmin) = run_static(&s, &lattice(), 0.1);
    for r in &recs {
        println!(
            "t={:5.0} |θ−θ̂|={:.3e} ‖c−ĉ‖={:.3e} ‖χ₃‖={:.3e}",
            r.t, r.theta_err, r.c_err, r.chi3
        );
    }
    println!("θ̂(300) = {theta_hat:?}, min λ(P₃) = {lmin:e}");
    let first = &recs[0];
    let last = recs.last().unwrap();
    let peak_c = recs.iter().map(|r| r.c_err).fold(0.0, f64::max);
    let peak_chi = recs.iter().map(|r| r.chi3).fold(0.0, f64::max);
    // The leak rates are identified: |θ − θ̂| falls below 2 % of |θ| = 0.0707 g/s.
    assert!(
        last.theta_err < 0.02 * 0.0707,
        "θ error {} → {}",
        first.theta_err,
        last.theta_err
    );
    // The field errors fall well below their peak. They fall more slowly than θ's: the
    // unmeasured nodes (56 of 81) are corrected only through the slow model dynamics.
    assert!(
        last.c_err < 0.35 * peak_c,
        "‖c − ĉ‖ peak {peak_c} → {}",
        last.c_err
    );
    assert!(
        last.chi3 < 0.35 * peak_chi,
        "‖χ₃‖ peak {peak_chi} → {}",
        last.chi3
    );
    // …and keep falling over the last 100 s.
    let r200 = recs.iter().find(|r| (r.t - 200.0).abs() < 1e-6).unwrap();
    assert!(last.c_err < 0.8 * r200.c_err && last.chi3 < 0.8 * r200.chi3);
    assert!(lmin > 0.0);
}

#[test]
fn halving_the_observer_step_leaves_the_final_estimates_unchanged() {
    let s = Scenario::paper();
    let (_, th1, c1, _) = run_static(&s, &lattice(), 0.1);
    let (_, th2, c2, _) = run_static(&s, &lattice(), 0.05);
    let rel = |a: &[f64], b: &[f64]| {
        let d = a
            .iter()
            .zip(b)
            .map(|(x, y)| (x - y).powi(2))
            .sum::<f64>()
            .sqrt();
        d / b.iter().map(|y| y * y).sum::<f64>().sqrt().max(1e-300)
    };
    let (r_th, r_c) = (rel(&th1, &th2), rel(&c1, &c2));
    println!("step 0.1 vs 0.05: relative change θ̂(300) {r_th:e}, ĉ(300) {r_c:e}");
    // Second-order scheme with a slow process: the default 0.1 s is converged to 1e-3.
    assert!(r_th < 1e-3 && r_c < 1e-3, "θ̂ {r_th:e}, ĉ {r_c:e}");
}
