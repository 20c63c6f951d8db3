//! `scenarios/large_area.toml` (issue 16, part 4): it is what `make-large-area` writes,
//! it loads, its NetCDF current is the analytic eddy and tide, and the truth alone
//! integrates the 30 min run non-negative, finite and mass-conserving. (The closed loop
//! needs a scalable covariance: the dense P₃ at n = 10⁴ is 800 MB.)
#![cfg(feature = "netcdf")]
use std::path::{Path, PathBuf};

use spillsense::app::{generate_large_area, EddyTideFlow, LARGE_AREA_SHIPS};
use spillsense::process::{cfl_dt_max_over, integrate, Advection, FlowField};
use spillsense::scenario::Scenario;

fn shipped() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios")
}

/// Regenerates the shipped scenario in place (`cargo test --test large_area -- --ignored`).
#[test]
#[ignore]
fn write_shipped_large_area() {
    generate_large_area(&shipped()).unwrap();
}

#[test]
fn shipped_files_are_what_the_generator_writes_and_small() {
    let dir = tempfile::tempdir().unwrap();
    let files = generate_large_area(dir.path()).unwrap();
    assert_eq!(files.len(), 3);
    for rel in [
        "large_area.toml",
        "large_area/ais.csv",
        "large_area/current.nc",
    ] {
        let a = std::fs::read(dir.path().join(rel)).unwrap();
        let b = std::fs::read(shipped().join(rel)).unwrap();
        assert!(a == b, "{rel} differs from the generator's output");
    }
    let nc = std::fs::metadata(shipped().join("large_area/current.nc")).unwrap();
    assert!(nc.len() < 64 * 1024, "current.nc is {} bytes", nc.len());
}

#[test]
fn large_area_loads_with_the_current_and_tracks_it_was_made_from() {
    let s = Scenario::load(&shipped().join("large_area.toml")).unwrap();
    assert_eq!((s.grid.nx, s.grid.ny, s.grid.h), (100, 100, 50.0));
    assert_eq!(s.process.advection, Advection::Tvd);
    assert_eq!((s.sources.len(), s.uavs.len()), (3, 4));
    assert!(s.process.t_end >= 1800.0);
    let m = s.process_model();
    // The current read from NetCDF against the analytic field at the nodes, over the
    // run. Bilinear interpolation on the ≈ 275 m sampling grid errs by up to
    // Δ²/8 |∂²u| ≈ 275²/8 · 3 U_E/R² ≈ 0.009 m/s near the eddy's core (the tide is
    // linear in time to 0.1 %), f32 by 1e-8: tolerance 0.02 m/s against speeds of 0.5.
    let exact = EddyTideFlow::default();
    let (mut worst, mut fastest) = (0.0f64, 0.0f64);
    for t in [-300.0, 0.0, 700.0, 1800.0] {
        for n in (1..=100).step_by(3) {
            for k in (1..=100).step_by(3) {
                let p = m.grid.node(k, n);
                let a = m.flow.velocity(t, p);
                let b = exact.velocity(t, p);
                worst = worst.max((a[0] - b[0]).hypot(a[1] - b[1]));
                fastest = fastest.max(b[0].hypot(b[1]));
            }
        }
    }
    println!("NetCDF vs analytic current: max |Δa| {worst:.4} m/s; max speed {fastest:.3} m/s");
    assert!(worst < 0.02, "max |Δa| = {worst}");
    assert!((0.4..=0.5).contains(&fastest), "max speed {fastest}");
    // The AIS tracks are the straight lines they were written from (6-decimal degrees:
    // ≤ 0.06 m; linear between 30 s reports of a straight track: exact).
    for (i, (p0, v)) in LARGE_AREA_SHIPS.iter().enumerate() {
        for t in [-300.0, 0.0, 915.0, 1800.0] {
            let x = m.sources[i].position(t);
            let e = [p0[0] + v[0] * (t + 600.0), p0[1] + v[1] * (t + 600.0)];
            let d = (x[0] - e[0]).hypot(x[1] - e[1]);
            assert!(d < 0.1, "ship {i} at t = {t}: {d} m off");
        }
    }
    // The step is inside the TVD positivity bound (the loader checks it too).
    let (dt_max, at) = cfl_dt_max_over(
        Advection::Tvd,
        &m.grid,
        &*m.flow,
        m.diffusion,
        (s.process.t_start, s.process.t_end),
        70,
    );
    println!(
        "tvd CFL bound {dt_max:.2} s (at t = {at} s); dt = {} s",
        s.process.dt
    );
    assert!(s.process.dt <= dt_max && s.observer.dt <= dt_max);
}

#[test]
fn large_area_truth_integrates_thirty_minutes_non_negative_and_conservative() {
    // The truth alone from t_start = −300 s to 1800 s at dt = 1 s (2100 SSP-RK3 steps,
    // n = 10⁴). With per-area scaling Σ c h² is the mass in g; the plumes stay ≥ 1 km
    // from the walls (the ships are inside [1500, 4400] m and drift ≤ 1 km), so the
    // Dirichlet-0 boundary takes out less than 1e-9 of it and the mass must equal
    // Σθ · (t − t_start) to a relative 1e-9 (round-off is 1e-13).
    let s = Scenario::load(&shipped().join("large_area.toml")).unwrap();
    let m = s.process_model();
    let theta = s.theta();
    let h2 = m.grid.h * m.grid.h;
    let mut c = vec![0.0; m.n_states()];
    let (mut lo, mut worst_mass) = (0.0f64, 0.0f64);
    let mut finite = true;
    integrate(
        &m,
        &mut c,
        &theta,
        s.process.t_start,
        s.process.t_end,
        s.process.dt,
        |t, c| {
            if (t - s.process.t_start).rem_euclid(60.0) > 0.5 {
                return;
            }
            finite &= c.iter().all(|v| v.is_finite());
            lo = lo.min(c.iter().cloned().fold(f64::INFINITY, f64::min));
            let mass: f64 = c.iter().sum::<f64>() * h2;
            let expected = theta.iter().sum::<f64>() * (t - s.process.t_start);
            if expected > 0.0 {
                worst_mass = worst_mass.max((mass - expected).abs() / expected);
            }
        },
    );
    let hi = c.iter().cloned().fold(0.0, f64::max);
    println!("30 min: min {lo:e}, max {hi:.4} g/m², worst relative mass error {worst_mass:.2e}");
    assert!(finite);
    assert!(lo >= -1e-13 * hi, "min {lo}, max {hi}");
    assert!(worst_mass < 1e-9, "relative mass error {worst_mass}");
    assert!(hi > 1e-3, "the plumes exist");
}

/// The stretch goal's scale benchmark (`BENCHMARKS.md`): 200 × 200 at h = 50 m, eight
/// UAVs, 40 × 40 planner areas; automatic choices take the localized `P₃` and the filter
/// engine, and every UAV starts inside the domain.
#[test]
fn large_area_200_loads_at_its_scale() {
    let s = Scenario::load(&shipped().join("large_area_200.toml")).unwrap();
    assert_eq!((s.grid.nx, s.grid.ny, s.grid.h), (200, 200, 50.0));
    assert_eq!((s.sources.len(), s.uavs.len()), (3, 8));
    assert_eq!(s.costmap.areas(&s.grid()), (40, 40));
    assert!(s.costmap.uses_filter(s.grid.nx * s.grid.ny));
    let [lx, ly] = s.grid().extent();
    for u in &s.uavs {
        assert!(
            u.q0[0] > 0.0 && u.q0[0] < lx && u.q0[1] > 0.0 && u.q0[1] < ly,
            "{:?}",
            u.q0
        );
    }
}
