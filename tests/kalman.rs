//! The `kalman` θ update (`estimation::two_stage`): against a dense Kalman filter of
//! the augmented state `(c, θ)` built here independently, and invariant to the units.
use faer::linalg::solvers::Solve;
use faer::{Mat, Side};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use spillsense::app::run_one;
use spillsense::estimation::{AdaptiveObserver, ThetaUpdate};
use spillsense::planning::Backend;
use spillsense::process::{integrate, Operators, ProcessModel};
use spillsense::scenario::{Scenario, StrategyKind};
use spillsense::sensing::{Footprint, MeasurementMatrix};
use spillsense::simulation::RunOptions;
use statrs::distribution::{ChiSquared, ContinuousCDF};

/// The paper scenario under `kalman`, with a noisy sensor.
fn kalman_paper(noise_std: f64) -> Scenario {
    let mut s = Scenario::paper();
    s.observer.theta_update = ThetaUpdate::Kalman;
    s.observer.r = None;
    s.observer.theta_prior_std = None;
    s.costmap.prior_theta_variance = 4.0; // σ_θ(0) = 2 g/s, the size of the leak rates
    s.sensing.noise_std = noise_std;
    s.planner.backend = Backend::Exact;
    s.validate().unwrap();
    s
}

/// The augmented filter of `x = (c, θ)`, `ẋ = [[A, B], [0, 0]] x + (g, 0)`, with
/// `Q̃ = blkdiag(q I, 0)`, dense: mean and covariance by RK4 with the operators at
/// `t`, `t + h/2`, `t + h`, and the textbook update at each reading.
struct Augmented {
    x: Vec<f64>,
    p: Mat<f64>,
    n: usize,
}

impl Augmented {
    fn rhs(&self, o: &Operators, x: &[f64], p: &Mat<f64>, q: f64) -> (Vec<f64>, Mat<f64>) {
        let (n, np) = (self.n, x.len());
        let a = o.a.to_dense();
        let mut at = Mat::<f64>::zeros(np, np);
        for i in 0..n {
            for j in 0..n {
                at[(i, j)] = a[(i, j)];
            }
            for j in 0..np - n {
                at[(i, n + j)] = o.b[(i, j)];
            }
        }
        let ax = &at * Mat::from_fn(np, 1, |i, _| x[i]);
        let dx: Vec<f64> = (0..np)
            .map(|i| ax[(i, 0)] + if i < n { o.g[i] } else { 0.0 })
            .collect();
        let ap = &at * p;
        let mut dp = &ap + ap.transpose();
        for i in 0..n {
            dp[(i, i)] += q;
        }
        (dx, dp)
    }

    fn predict(&mut self, ops: [&Operators; 3], q: f64, h: f64) {
        let stage = [ops[0], ops[1], ops[1], ops[2]];
        let c = [0.0, 0.5, 0.5, 1.0];
        let w = [1.0 / 6.0, 1.0 / 3.0, 1.0 / 3.0, 1.0 / 6.0];
        let (mut kx, mut kp): (Vec<Vec<f64>>, Vec<Mat<f64>>) = (Vec::new(), Vec::new());
        for s in 0..4 {
            let (xa, pa) = if s == 0 {
                (self.x.clone(), self.p.clone())
            } else {
                let xa: Vec<f64> = self
                    .x
                    .iter()
                    .zip(&kx[s - 1])
                    .map(|(a, k)| a + c[s] * h * k)
                    .collect();
                (xa, &self.p + (c[s] * h) * &kp[s - 1])
            };
            let (dx, dp) = self.rhs(stage[s], &xa, &pa, q);
            kx.push(dx);
            kp.push(dp);
        }
        for s in 0..4 {
            for (xi, ki) in self.x.iter_mut().zip(&kx[s]) {
                *xi += w[s] * h * ki;
            }
            self.p += (w[s] * h) * &kp[s];
        }
    }

    fn update(&mut self, cm: &MeasurementMatrix, y: &[f64], rvar: f64) {
        let np = self.x.len();
        let rows: Vec<usize> = (0..cm.nrows()).filter(|&k| cm.rows[k].len > 0).collect();
        let m = rows.len();
        if m == 0 {
            return;
        }
        let mut hm = Mat::<f64>::zeros(m, np);
        for (a, &k) in rows.iter().enumerate() {
            for (j, w) in cm.rows[k].iter() {
                hm[(a, j)] = w;
            }
        }
        let pht = &self.p * hm.transpose();
        let mut s = &hm * &pht;
        for a in 0..m {
            s[(a, a)] += rvar;
        }
        let llt = s.llt(Side::Lower).unwrap();
        let kt = llt.solve(pht.transpose());
        let k = kt.transpose().to_owned();
        let hx = &hm * Mat::from_fn(np, 1, |i, _| self.x[i]);
        for i in 0..np {
            self.x[i] += (0..m)
                .map(|a| k[(i, a)] * (y[rows[a]] - hx[(a, 0)]))
                .sum::<f64>();
        }
        self.p = &self.p - &k * pht.transpose();
        let pt = self.p.transpose().to_owned();
        self.p = 0.5 * (&self.p + &pt);
    }
}

/// Four sensors on circles of 120 m about the domain's centre, one lap in 60 s.
fn positions(t: f64) -> Vec<[f64; 2]> {
    (0..4)
        .map(|i| {
            let a = std::f64::consts::TAU * (t / 60.0 + i as f64 / 4.0);
            [250.0 + 120.0 * a.cos(), 250.0 + 120.0 * a.sin()]
        })
        .collect()
}

#[test]
fn kalman_equals_a_dense_filter_of_the_augmented_state() {
    let s = kalman_paper(1e-3);
    let model: ProcessModel = s.process_model();
    let (n, p) = (model.n_states(), model.n_theta());
    let theta = s.theta();
    let dt = s.observer.dt;
    let mut c = vec![0.0; n];
    integrate(
        &model,
        &mut c,
        &theta,
        s.process.t_start,
        0.0,
        s.process.dt,
        |_, _| {},
    );
    let settings = s.observer_settings();
    let mut obs = AdaptiveObserver::new(&settings, n, p, 16, 0.0);
    let prior_std = settings.theta_prior_std.unwrap();
    let mut aug = Augmented {
        x: vec![0.0; n + p],
        p: Mat::from_fn(n + p, n + p, |i, j| match (i == j, i < n) {
            (true, true) => s.observer.p3_initial,
            (true, false) => prior_std * prior_std,
            _ => 0.0,
        }),
        n,
    };
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut read = |t: f64, c: &[f64]| {
        let cm = MeasurementMatrix::new(&model.grid, Footprint::FourRow, &positions(t), None);
        let mut y = vec![0.0; cm.nrows()];
        cm.apply(c, &mut y);
        for v in y.iter_mut() {
            let e: f64 = StandardNormal.sample(&mut rng);
            *v += s.sensing.noise_std * e;
        }
        (cm, y)
    };
    let (r, q) = (settings.r(), settings.q());
    let mut o = [
        model.operators(0.0),
        model.operators(0.0),
        model.operators(0.0),
    ];
    let mut rk = spillsense::process::Rk4Workspace::new(n);
    let mut m0 = read(0.0, &c);
    let steps = 400; // 40 s: several visits of each source's plume
    let mut worst = (0.0f64, 0.0f64, 0.0f64);
    for k in 0..steps {
        let t = k as f64 * dt;
        model.update(t + 0.5 * dt, &mut o[1]);
        model.update(t + dt, &mut o[2]);
        rk.step([&o[0], &o[1], &o[2]], &mut c, &theta, dt);
        let m1 = read(t + dt, &c);
        obs.step([&o[0], &o[1], &o[2]], dt, (&m0.0, &m0.1), (&m1.0, &m1.1))
            .unwrap();
        aug.update(&m0.0, &m0.1, r / (0.5 * dt));
        aug.predict([&o[0], &o[1], &o[2]], q, dt);
        aug.update(&m1.0, &m1.1, r / (0.5 * dt));
        o.swap(0, 2);
        m0 = m1;
        let sigma = obs.theta_filter.as_ref().unwrap().sigma().unwrap();
        for i in 0..p {
            let th_ref = aug.x[n + i];
            let sd_ref = aug.p[(n + i, n + i)].sqrt();
            worst.0 = worst.0.max((obs.theta_hat[i] - th_ref).abs() / sd_ref);
            worst.1 = worst.1.max((sigma[(i, i)].sqrt() - sd_ref).abs() / sd_ref);
        }
        let mut chat = vec![0.0; n];
        obs.c_hat(&mut chat);
        let scale = aug.x[..n].iter().fold(0.0f64, |a, v| a.max(v.abs()));
        for i in 0..n {
            worst.2 = worst.2.max((chat[i] - aug.x[i]).abs() / scale);
        }
    }
    println!(
        "θ̂ − θ̂_ref ≤ {:.2e} σ, |σ − σ_ref|/σ ≤ {:.2e}, ‖ĉ − ĉ_ref‖∞/‖ĉ‖∞ ≤ {:.2e}; θ̂ = {:?}, θ = {theta:?}",
        worst.0, worst.1, worst.2, obs.theta_hat
    );
    // The two filters are the same algebra (Friedland's decoupling is exact for a
    // constant θ with Ψ(0) = 0); they differ only in that RK4 of the joint Lyapunov
    // equation is not the product of RK4 of Ψ with itself: an O((ρh)⁵/120) local error,
    // ρh ≈ 0.02 on this grid, about 3e-11 per step and at most 1e-8 over 400 steps
    // (relative); measured: 3e-11 σ on θ̂, 8e-11 on σ, 1e-10 on ĉ.
    assert!(worst.0 < 1e-8, "θ̂ differs by {:e} σ", worst.0);
    assert!(worst.1 < 1e-8, "σ(θ̂) differs by {:e} relative", worst.1);
    assert!(worst.2 < 1e-8, "ĉ differs by {:e} relative", worst.2);
    // And it learnt something: every θ̂ᵢ within 3σ of the truth.
    let sigma = obs.theta_filter.as_ref().unwrap().sigma().unwrap();
    for i in 0..p {
        let z = (obs.theta_hat[i] - theta[i]) / sigma[(i, i)].sqrt();
        assert!(z.abs() < 3.0, "θ̂_{i} is {z:.2} σ from the truth");
    }
}

/// The relative errors `(θ̂ᵢ − θᵢ)/θᵢ` at the end of a lawnmower run.
fn relative_errors(s: &Scenario) -> Vec<f64> {
    let run = run_one(s, StrategyKind::Lawnmower, &RunOptions::default(), None).unwrap();
    run.summary
        .final_theta_hat
        .iter()
        .zip(s.theta())
        .map(|(a, b)| (a - b) / b)
        .collect()
}

#[test]
fn kalman_is_invariant_to_the_units_of_c_and_theta() {
    let mut s = kalman_paper(1e-3);
    s.process.t_end = 60.0;
    s.process.snapshot_times = vec![0.0, 60.0];
    s.sensing.noise_relative = 0.1;
    s.sensing.dropout = 0.05;
    s.observer.model_error = Some(0.01);
    s.validate().unwrap();
    let base = relative_errors(&s);
    // θ in mg/s instead of g/s: c in mg/m², every variance by 10⁶.
    let k = 1e3;
    let mut t = s.clone();
    for src in t.sources.iter_mut() {
        src.leak_rate *= k;
    }
    t.sensing.noise_std *= k;
    t.observer.p3_initial *= k * k;
    t.observer.model_error = t.observer.model_error.map(|v| v * k);
    // R₃ follows from noise_std; σ_θ(0) from the cost map's prior variance.
    t.costmap.prior_theta_variance *= k * k;
    t.validate().unwrap();
    let scaled = relative_errors(&t);
    println!("relative errors {base:?} and, in mg, {scaled:?}");
    assert!(
        base.iter().any(|e| e.abs() < 0.5),
        "the run learnt nothing: {base:?}"
    );
    for (a, b) in base.iter().zip(&scaled) {
        // Round-off: 600 steps of O(n³) updates at ε ≈ 1e-16, amplified by the
        // condition of S; 1e-9 relative is far below any estimator difference.
        assert!((a - b).abs() < 1e-9 * a.abs().max(1e-3), "{a} vs {b}");
    }
    // The paper's gradient law is not: its gain γ (CΨ)ᵀ(CΨ) does not scale with θ.
    let mut g = s.clone();
    g.observer.theta_update = ThetaUpdate::Gradient;
    let mut gt = t.clone();
    gt.observer.theta_update = ThetaUpdate::Gradient;
    let (a, b) = (relative_errors(&g), relative_errors(&gt));
    println!("gradient: {a:?} and, in mg, {b:?}");
    assert!(
        a.iter().zip(&b).any(|(x, y)| (x - y).abs() > 1e-3),
        "the gradient law came out unit-invariant: {a:?} vs {b:?}"
    );
}

/// The `timeseries.csv` row at `t`, read back from the text.
struct Bars {
    hat: Vec<f64>,
    std: Vec<f64>,
    lambda: Vec<f64>,
    dof: Vec<f64>,
    model_std: Vec<f64>,
}

fn bars_at(csv: &str, t: f64, p: usize) -> Bars {
    let mut lines = csv.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: String| head.iter().position(|h| *h == name).unwrap();
    let row: Vec<&str> = lines
        .map(|l| l.split(',').collect::<Vec<_>>())
        .find(|r| (r[0].parse::<f64>().unwrap() - t).abs() < 1e-6)
        .unwrap_or_else(|| panic!("no row at t = {t}"));
    let get = |stem: &str| -> Vec<f64> {
        (1..=p)
            .map(|i| row[col(format!("{stem}_{i}"))].parse().unwrap())
            .collect()
    };
    Bars {
        hat: get("theta_hat"),
        std: get("theta_std"),
        lambda: get("theta_var_factor"),
        dof: get("theta_var_dof"),
        model_std: get("theta_model_std"),
    }
}

/// The fraction of `i` with `|θ̂ᵢ − θᵢ| ≤ 2 sᵢ`.
fn held(theta: &[f64], hat: &[f64], s: &[f64]) -> f64 {
    let n = theta
        .iter()
        .zip(hat)
        .zip(s)
        .filter(|((t, h), s)| (*h - *t).abs() <= 2.0 * **s)
        .count();
    n as f64 / theta.len() as f64
}

/// `theta_model_coverage_*` is the coverage of the model's own `σᵢ`, and the reported
/// bars are those `σᵢ` widened by `√λᵢ` exactly where the score test rejects the model
/// at `α = 0.05`: recomputed here from the time series' `λᵢ` and `νᵢ` with `statrs`'
/// χ² quantile, they are what the summary says; the widened bars hold at least as
/// often; and `theta_error_bars = "model"` reports the model's bars with the same
/// estimate (the widening moves neither `θ̂` nor `Λ`).
#[test]
fn the_model_coverage_is_the_coverage_of_the_bars_before_widening() {
    let mut s = kalman_paper(0.01);
    s.process.t_end = 610.0;
    s.process.snapshot_times = vec![0.0, 610.0];
    // The observer told the sensor is 100× better than it is (R₃ = σ² dt / 10⁴,
    // settings.rs): its own bars are too narrow, and the scores say so (λ ≫ 1).
    s.observer.r = Some(0.01f64.powi(2) * s.observer.dt / 1e4);
    s.validate().unwrap();
    let theta = s.theta();
    let p = theta.len();
    let cal = run_one(&s, StrategyKind::Lawnmower, &RunOptions::default(), None).unwrap();
    let sm = &cal.summary;
    for (t, reported, model) in [
        (600.0, sm.theta_coverage_t600, sm.theta_model_coverage_t600),
        (610.0, sm.theta_coverage_end, sm.theta_model_coverage_end),
    ] {
        let Bars {
            hat,
            std,
            lambda,
            dof,
            model_std,
        } = bars_at(&cal.collected.csv, t, p);
        println!("t = {t}: θ {theta:?}, θ̂ {hat:?}, σ {std:?}, λ {lambda:?}, ν {dof:?}; coverage {reported:?} / model {model:?}");
        for i in 0..p {
            let rejects = dof[i] > 0.0
                && dof[i] * lambda[i] > ChiSquared::new(dof[i]).unwrap().inverse_cdf(0.95);
            let expected = if rejects {
                model_std[i] * lambda[i].max(1.0).sqrt()
            } else {
                model_std[i]
            };
            // The CSV holds each number to its shortest exact `{:e}` form.
            assert!(
                (std[i] - expected).abs() <= 1e-12 * expected,
                "θ_{}: σ {} against {expected} (λ {}, ν {}, rejects {rejects})",
                i + 1,
                std[i],
                lambda[i],
                dof[i]
            );
        }
        // The CSV's numbers are the summary's: the same test, exactly.
        assert_eq!(reported, Some(held(&theta, &hat, &std)), "reported at {t}");
        assert_eq!(model, Some(held(&theta, &hat, &model_std)), "model at {t}");
        assert!(model.unwrap() <= reported.unwrap());
    }
    // Here the widening is what holds θ₁ (0.50 ± 2·0.28 about 0.05 g/s, λ₁ ≈ 10), so
    // the two figures differ and the test tells them apart.
    assert!(
        sm.theta_model_coverage_end < sm.theta_coverage_end,
        "the widening held no θᵢ the model's bars missed: {:?} vs {:?}",
        sm.theta_model_coverage_end,
        sm.theta_coverage_end
    );
    let mut m = s.clone();
    m.observer.theta_error_bars = spillsense::estimation::ErrorBars::Model;
    m.validate().unwrap();
    let model = run_one(&m, StrategyKind::Lawnmower, &RunOptions::default(), None).unwrap();
    let ms = &model.summary;
    assert_eq!(
        ms.final_theta_hat, sm.final_theta_hat,
        "θ̂ moved with the bars"
    );
    assert_eq!(ms.theta_coverage_end, ms.theta_model_coverage_end);
    assert_eq!(ms.theta_coverage_t600, ms.theta_model_coverage_t600);
    assert_eq!(ms.theta_coverage_end, sm.theta_model_coverage_end);
    assert_eq!(ms.theta_coverage_t600, sm.theta_model_coverage_t600);
}

/// The score test's level is a probability: 0, 1, and what lies outside or is not a
/// number are refused at load, naming the key and why.
#[test]
fn a_score_test_level_outside_zero_to_one_is_refused_naming_the_key() {
    for alpha in [0.0, 1.0, -0.1, 1.5, f64::NAN] {
        let mut s = kalman_paper(0.01);
        s.observer.score_test_alpha = alpha;
        let e = s.validate().unwrap_err().to_string();
        assert!(e.contains("observer.score_test_alpha"), "{alpha}: {e}");
        assert!(e.contains("probability"), "{alpha}: {e}");
    }
    let mut s = kalman_paper(0.01);
    s.observer.score_test_alpha = 0.01;
    s.validate().unwrap();
}
