//! The advection schemes on the paper scenario (`process.advection` overrides of
//! `scenarios/paper.toml`): the truth stays non-negative, the key is validated with the
//! CFL bound, and the observer runs in closed loop with each scheme.
use spillsense::app::run_one;
use spillsense::planning::Backend;
use spillsense::process::{integrate, Advection};
use spillsense::scenario::{Scenario, StrategyKind};
use spillsense::simulation::RunOptions;

const SCHEMES: [Advection; 3] = [Advection::Central, Advection::Upwind, Advection::Tvd];

#[test]
fn paper_scenario_stays_non_negative_with_upwind_and_tvd() {
    // The paper scenario's truth, −30 s to 300 s with the sources (dt = 0.1 s): central
    // reaches −1.58 against a maximum of 3.1 over the run (−1.11 at t = 300 s); the
    // flux-form schemes must not go below −1e-13 · max (round-off, as above).
    let mut results = Vec::new();
    for scheme in SCHEMES {
        let mut s = Scenario::paper();
        s.process.advection = scheme;
        s.validate().unwrap();
        let m = s.process_model();
        let mut c = vec![0.0; m.n_states()];
        let (mut lo, mut hi) = (0.0f64, 0.0f64);
        integrate(
            &m,
            &mut c,
            &s.theta(),
            -30.0,
            300.0,
            s.process.dt,
            |_, c| {
                for &v in c {
                    lo = lo.min(v);
                    hi = hi.max(v);
                }
            },
        );
        let at_end = c.iter().cloned().fold(f64::INFINITY, f64::min);
        println!(
            "{}: min over the run {lo:.4}, max {hi:.4}; min at 300 s {at_end:.4}",
            scheme.name()
        );
        results.push((lo, hi, at_end));
    }
    assert!(results[0].2 < -1.0, "central's undershoot at 300 s");
    for (lo, hi, _) in &results[1..] {
        assert!(*lo >= -1e-13 * hi, "min {lo} max {hi}");
    }
}

fn with(text_edit: &str) -> Result<Scenario, String> {
    let base = include_str!("../scenarios/paper.toml");
    let text = base.replace("dt = 0.1                 # s, RK4 step", text_edit);
    Scenario::from_toml_str(&text, "paper-edit.toml").map_err(|e| e.to_string())
}

#[test]
fn scenario_names_the_field_for_a_bad_scheme_and_a_step_above_the_cfl_bound() {
    let e = with("advection = \"spectral\"\ndt = 0.1 # s, RK4 step").unwrap_err();
    println!("{e}");
    assert!(
        e.contains("process.advection") && e.contains("spectral"),
        "{e}"
    );
    // Uniform (2, 1) m/s, h = 50 m, d = 60e-6 m²/s: each node has outflow 2 + 1 m/s, so
    // dt_max = 1/(k·3/50 + 4·60e-6/2500): 8.333 s for tvd (k = 2), 16.67 s for upwind.
    let current = "current = { kind = \"uniform\", u = 2.0, v = 1.0 }\n";
    let edit = |scheme: &str, dt: f64| format!("advection = \"{scheme}\"\ndt = {dt} # s, RK4 step");
    let load = |scheme: &str, dt: f64| -> Result<Scenario, String> {
        let base = include_str!("../scenarios/paper.toml")
            .replace("current = { kind = \"paper\" }", current.trim_end())
            .replace("dt = 0.1                 # s, RK4 step", &edit(scheme, dt));
        Scenario::from_toml_str(&base, "paper-edit.toml").map_err(|e| e.to_string())
    };
    let e = load("tvd", 10.0).unwrap_err();
    println!("{e}");
    assert!(e.contains("process.dt") && e.contains("8.333"), "{e}");
    assert!(load("tvd", 8.0).is_ok());
    assert!(load("upwind", 10.0).is_ok());
    let e = load("upwind", 17.0).unwrap_err();
    assert!(e.contains("process.dt") && e.contains("16.66"), "{e}");
    // Central has no positivity bound to check.
    assert!(load("central", 17.0).is_ok());
    // The paper scenario is untouched by the new key: its TOML does not mention it.
    let s = Scenario::paper();
    assert_eq!(s.process.advection, Advection::Central);
    assert!(!s.to_toml().contains("advection"));
    let t = with("advection = \"tvd\"\ndt = 0.1 # s, RK4 step").unwrap();
    assert!(t.to_toml().contains("advection = \"tvd\""));
}

#[test]
fn observer_runs_in_closed_loop_with_upwind_and_tvd() {
    // 120 s of the paper scenario, circular strategy (no planner in the loop, CI time).
    // All schemes must run without a non-finite value or a P₃ failure (`unwrap`), and
    // θ̂ must have moved from θ̂(0) = 0 towards θ: ‖θ − θ̂(120)‖ < ‖θ‖. (With the circles
    // ship 1's compact plume is hardly seen in 120 s by upwind and tvd, so no more is
    // asked; the figures for the adaptive strategy over 300 s are in the report.)
    let mut out = Vec::new();
    for scheme in SCHEMES {
        let mut s = Scenario::paper();
        s.process.t_end = 120.0;
        s.process.snapshot_times = vec![0.0, 120.0];
        s.planner.backend = Backend::Exact;
        s.process.advection = scheme;
        s.validate().unwrap();
        let r = run_one(&s, StrategyKind::Circular, &RunOptions::default(), None).unwrap();
        let sm = &r.summary;
        let theta = s.theta();
        let final_err = theta
            .iter()
            .zip(&sm.final_theta_hat)
            .map(|(a, b)| (a - b).powi(2))
            .sum::<f64>()
            .sqrt();
        println!(
            "{}: ∫‖θ−θ̂‖ {:.4}, ∫‖c−ĉ‖ {:.3}, final ‖θ−θ̂‖ {final_err:.4}, θ̂ {:?}",
            scheme.name(),
            sm.theta_error_integral,
            sm.concentration_error_integral,
            sm.final_theta_hat
        );
        assert!(sm.theta_error_integral.is_finite() && sm.concentration_error_integral.is_finite());
        let norm = theta.iter().map(|v| v * v).sum::<f64>().sqrt();
        assert!(
            final_err < norm,
            "{}: final error {final_err}",
            scheme.name()
        );
        out.push(sm.concentration_error_integral);
    }
}
