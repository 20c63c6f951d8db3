//! The fleet planner against independent optima: the exact joint dynamic programme
//! (N ≤ 2, and N = 3 on small grids), microlp on small instances, and HiGHS with a
//! long time limit (feature `highs`); peaky maps, no-fly corridors, boxed-in UAVs.
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use spillsense::costmap::{Area, CostMap};
use spillsense::planning::{
    check_plan, linf, plan_cost, Backend, ExactPlanner, FleetPlanner, MilpPlanner, PlanOutcome,
    PlanRequest, PlanSource, PlanStatus, Planner, PlannerSettings, RecedingPlanner,
};

/// Objective tolerance on the `[0, 1]`-normalised map. The fleet planner stops at
/// relative gap `1e-6`·J (absolute `1e-9`); the DP is exact up to the rounding of sums
/// of at most `N·N_H = 40` terms (`≈ 1e-14`). A MILP reference adds HiGHS's feasibility
/// tolerance (`1e-7` per term): `2e-6·max(1, J)` covers all three.
fn tol(j: f64) -> f64 {
    2e-6 * j.abs().max(1.0)
}

#[derive(Clone, Copy, Debug)]
enum Shape {
    /// Independent log-uniform costs over nine decades.
    Random,
    /// One cheap peak every UAV wants, moving one area per step.
    Peaky,
    /// A smooth field with near-ties (the hard case for MILP solvers).
    Smooth,
}

fn map(rng: &mut ChaCha8Rng, shape: Shape, steps: usize, nx: usize, ny: usize) -> CostMap {
    let mut c = CostMap::new(steps, nx, ny);
    let (cx, cy) = (
        rng.random_range(1.0..nx as f64),
        rng.random_range(1.0..ny as f64),
    );
    let phase: f64 = rng.random_range(0.0..6.3);
    for k in 1..=steps {
        for n in 1..=ny {
            for m in 1..=nx {
                let v = match shape {
                    Shape::Random => 10f64.powf(rng.random_range(-3.0..6.0)),
                    Shape::Peaky => {
                        let (dx, dy) = (m as f64 - cx - 0.3 * k as f64, n as f64 - cy);
                        1.0 - (-(dx * dx + dy * dy) / 2.0).exp() + 1e-3 * rng.random::<f64>()
                    }
                    Shape::Smooth => {
                        let x = 0.7 * m as f64 + 0.2 * k as f64;
                        2.0 + (x + phase).sin() * (0.5 * n as f64).cos()
                            + 1e-4 * rng.random::<f64>()
                    }
                };
                c.set(k, m, n, v);
            }
        }
    }
    c
}

fn area(rng: &mut ChaCha8Rng, nx: usize, ny: usize) -> Area {
    (rng.random_range(1..=nx), rng.random_range(1..=ny))
}

/// One random instance: starts that keep separation, optional previous areas, no-fly
/// areas (a corridor on every fifth seed) and a mix of the constraint switches.
fn instance(seed: u64) -> (PlanRequest, PlannerSettings) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let uavs = 1 + (seed % 5) as usize;
    let side = |rng: &mut ChaCha8Rng| rng.random_range(5..=12);
    let (nx, ny) = (side(&mut rng), side(&mut rng));
    let horizon = rng.random_range(3..=8);
    let shape = [Shape::Random, Shape::Peaky, Shape::Smooth][(seed % 3) as usize];
    let cost = map(&mut rng, shape, horizon, nx, ny);
    let mut no_fly: Vec<Area> = (0..rng.random_range(0..=4))
        .map(|_| area(&mut rng, nx, ny))
        .collect();
    if seed % 5 == 3 {
        // A wall across the grid with a two-area gap: a tight corridor.
        let wall = nx / 2 + 1;
        let gap = rng.random_range(1..ny);
        no_fly.extend(
            (1..=ny)
                .filter(|&n| n != gap && n != gap + 1)
                .map(|n| (wall, n)),
        );
    }
    let hover = seed % 7 == 6;
    let settings = PlannerSettings {
        backend: Backend::Fleet,
        hover,
        anti_winding: if hover {
            Some(1)
        } else {
            [Some(2), Some(2), None][(seed % 3) as usize]
        },
        terminal_continuation: seed % 4 != 3,
        separation: [2, 2, 2, 1, 3][(seed % 5) as usize],
        no_fly,
        time_limit_s: 60.0,
        ..PlannerSettings::default()
    };
    let mut starts: Vec<Area> = Vec::new();
    let mut tries = 0;
    while starts.len() < uavs && tries < 10_000 {
        tries += 1;
        let a = area(&mut rng, nx, ny);
        if !settings.no_fly.contains(&a)
            && starts
                .iter()
                .all(|&s| linf(s, a) >= settings.separation.max(1))
        {
            starts.push(a);
        }
    }
    let previous = starts
        .iter()
        .map(|&(m, n)| {
            let p = (
                (m as i64 + rng.random_range(-1..=1)).clamp(1, nx as i64) as usize,
                (n as i64 + rng.random_range(-1..=1)).clamp(1, ny as i64) as usize,
            );
            (linf(p, (m, n)) == 1 && rng.random_bool(0.6)).then_some(p)
        })
        .collect();
    (
        PlanRequest::new(cost, starts).with_previous(previous),
        settings,
    )
}

/// The fleet outcome is a checked plan at the objective it reports, with a lower bound
/// below it.
fn assert_sound(req: &PlanRequest, settings: &PlannerSettings, out: &PlanOutcome, label: &str) {
    if out.status.has_plan() {
        check_plan(req, settings, &out.plans).unwrap_or_else(|v| panic!("{label}: {v}"));
        let j = plan_cost(&req.cost.normalized(), &out.plans);
        assert!((out.objective.unwrap() - j).abs() < 1e-12, "{label}");
        let lb = out.lower_bound.expect("fleet reports a bound");
        assert!(lb <= j + 1e-9, "{label}: bound {lb} above J = {j}");
    } else {
        assert!(out.plans.is_empty(), "{label}");
    }
}

/// A reference optimum: the exact DP where its state space fits, else a MILP that
/// proves optimality within its time limit (HiGHS with feature `highs`, else microlp
/// on small instances). `None` when no reference is available.
fn reference(req: &PlanRequest, settings: &PlannerSettings) -> Option<PlanOutcome> {
    let exact = ExactPlanner::new(settings.clone()).plan(req);
    if !matches!(exact.status, PlanStatus::Invalid(_)) {
        return Some(exact);
    }
    let size = req.cost.nx * req.cost.ny * req.horizon() * req.uavs();
    let (backend, limit) = if cfg!(feature = "highs") {
        (Backend::Highs, 20.0)
    } else if size <= 5 * 5 * 4 * 4 {
        (Backend::Microlp, 60.0)
    } else {
        return None;
    };
    let out = MilpPlanner::new(PlannerSettings {
        backend,
        time_limit_s: limit,
        mip_rel_gap: 1e-7,
        ..settings.clone()
    })
    .plan(req);
    matches!(out.status, PlanStatus::Optimal | PlanStatus::Infeasible).then_some(out)
}

#[test]
fn fleet_optimum_equals_independent_optima_on_100_instances() {
    let (mut compared, mut optimal, mut infeasible) = (0, 0, 0);
    let mut by_uavs = [0usize; 6];
    for seed in 0..100u64 {
        let (req, settings) = instance(seed);
        let label = format!(
            "seed {seed} ({} UAVs, {}×{}, N_H {})",
            req.uavs(),
            req.cost.nx,
            req.cost.ny,
            req.horizon()
        );
        let out = FleetPlanner::new(settings.clone()).plan(&req);
        assert_sound(&req, &settings, &out, &label);
        let Some(r) = reference(&req, &settings) else {
            continue;
        };
        compared += 1;
        by_uavs[req.uavs()] += 1;
        match (&r.status, &out.status) {
            (PlanStatus::Optimal, PlanStatus::Optimal) => {
                let (jr, jf) = (r.objective.unwrap(), out.objective.unwrap());
                assert!(
                    (jf - jr).abs() <= tol(jr),
                    "{label}: fleet J = {jf}, reference J* = {jr} ({:?})",
                    r.backend
                );
                optimal += 1;
            }
            (PlanStatus::Infeasible, PlanStatus::Infeasible) => infeasible += 1,
            (a, b) => panic!("{label}: reference {a:?}, fleet {b:?}"),
        }
    }
    eprintln!(
        "compared {compared} (by N: {by_uavs:?}): {optimal} optimal, {infeasible} infeasible"
    );
    // Without HiGHS the references cover N ≤ 2, small N = 3 and small microlp cases.
    assert!(compared >= 40, "only {compared} instances had a reference");
    assert!(optimal >= 30);
}

/// A budget that stops the search still reports a sound bound: below the optimum that
/// the unbounded search proves, and a gap that matches it.
#[test]
fn a_stopped_search_reports_a_sound_bound_and_gap() {
    let mut stopped_early = 0;
    for seed in 0..12u64 {
        let mut rng = ChaCha8Rng::seed_from_u64(1000 + seed);
        let cost = map(&mut rng, Shape::Smooth, 8, 9, 9);
        let starts = vec![(1, 1), (9, 9), (9, 1), (1, 9), (5, 5)];
        let req = PlanRequest::new(cost, starts);
        let full = FleetPlanner::new(PlannerSettings {
            time_limit_s: 60.0,
            ..PlannerSettings::default()
        })
        .plan(&req);
        assert_eq!(full.status, PlanStatus::Optimal, "seed {seed}");
        let j_star = full.objective.unwrap();
        let short = PlannerSettings {
            time_limit_s: 1e-4,
            ..PlannerSettings::default()
        };
        let out = FleetPlanner::new(short.clone()).plan(&req);
        assert_sound(&req, &short, &out, &format!("seed {seed}"));
        let lb = out.lower_bound.unwrap();
        assert!(
            lb <= j_star + 1e-9,
            "seed {seed}: bound {lb} above J* = {j_star}"
        );
        match out.status {
            PlanStatus::Feasible { gap } => {
                stopped_early += 1;
                let j = out.objective.unwrap();
                assert!(j >= j_star - 1e-9);
                assert!((gap - (j - lb) / j).abs() < 1e-12 && gap > 0.0);
                assert_eq!(out.mip_gap, Some(gap));
            }
            PlanStatus::Optimal => assert!((out.objective.unwrap() - j_star).abs() <= tol(j_star)),
            ref s => panic!("seed {seed}: {s:?}"),
        }
    }
    eprintln!("{stopped_early} of 12 searches stopped by the budget");
}

/// UAVs boxed in by no-fly areas: `Infeasible`, never a panic, and the receding
/// planner's fallback keeps separation and no-fly or says that no safe plan exists.
#[test]
fn boxed_in_uavs_are_infeasible_and_fall_back_safely() {
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    // (a) A 2×2 grid: any two areas are adjacent, so no plan separates two UAVs.
    let tiny = PlanRequest::new(map(&mut rng, Shape::Random, 3, 2, 2), vec![(1, 1), (2, 2)]);
    // (b) Two UAVs in one-area pockets walled by no-fly areas, moving forbidden.
    let cost = map(&mut rng, Shape::Random, 4, 7, 7);
    let pocket = PlannerSettings {
        no_fly: [(1, 2), (2, 1), (2, 2), (6, 7), (7, 6), (6, 6)].to_vec(),
        ..PlannerSettings::default()
    };
    let walled = PlanRequest::new(cost, vec![(1, 1), (7, 7)]);
    for (req, settings, safe) in [
        (&tiny, PlannerSettings::default(), false),
        (&walled, pocket, true),
    ] {
        let out = FleetPlanner::new(settings.clone()).plan(req);
        assert_eq!(out.status, PlanStatus::Infeasible);
        assert!(out.plans.is_empty());
        let mut receding = RecedingPlanner::from_settings(settings.clone()).unwrap();
        let fb = receding.plan(req);
        assert_eq!(fb.status, PlanStatus::Infeasible);
        assert_eq!(fb.plans.len(), req.uavs());
        if safe {
            // Holding in the pocket keeps separation and no-fly: a safe fallback.
            assert_eq!(fb.source, PlanSource::Fallback);
            let relaxed = PlannerSettings {
                hover: true,
                anti_winding: None,
                terminal_continuation: false,
                ..settings.clone()
            };
            check_plan(req, &relaxed, &fb.plans).unwrap();
        } else {
            // Nothing keeps separation: every UAV holds its area, and the source says so.
            assert_eq!(fb.source, PlanSource::Hold);
            for (plan, &s) in fb.plans.iter().zip(&req.starts) {
                assert!(plan.iter().all(|&a| a == s));
            }
        }
    }
}

/// On every infeasible random instance the fallback keeps separation and no-fly, or
/// is the declared hold.
#[test]
fn fallbacks_never_collide() {
    let mut checked = 0;
    for seed in 0..100u64 {
        let (req, settings) = instance(seed);
        let mut receding = RecedingPlanner::from_settings(settings.clone()).unwrap();
        let out = receding.plan(&req);
        if out.status != PlanStatus::Infeasible {
            continue;
        }
        checked += 1;
        match out.source {
            PlanSource::Hold => {}
            PlanSource::Fallback => {
                let relaxed = PlannerSettings {
                    hover: true,
                    anti_winding: None,
                    terminal_continuation: false,
                    ..settings.clone()
                };
                check_plan(&req, &relaxed, &out.plans)
                    .unwrap_or_else(|v| panic!("seed {seed}: {v}"));
            }
            s => panic!("seed {seed}: source {s:?}"),
        }
    }
    assert!(checked >= 5, "only {checked} infeasible instances");
}

/// Negative costs are allowed: the planner sees the affinely normalised map, so a
/// constant shift of every cost changes neither the plan nor the normalised objective.
#[test]
fn negative_costs_plan_like_their_shift() {
    for seed in 0..10u64 {
        let (req, settings) = instance(200 + seed * 5 + 2); // three UAVs
        let mut shifted = req.clone();
        for k in 1..=req.horizon() {
            for n in 1..=req.cost.ny {
                for m in 1..=req.cost.nx {
                    shifted.cost.set(k, m, n, req.cost.get(k, m, n) - 1e4);
                }
            }
        }
        let a = FleetPlanner::new(settings.clone()).plan(&req);
        let b = FleetPlanner::new(settings.clone()).plan(&shifted);
        assert_eq!(a.status, b.status, "seed {seed}");
        if let (Some(ja), Some(jb)) = (a.objective, b.objective) {
            assert!((ja - jb).abs() <= tol(ja), "seed {seed}: {ja} vs {jb}");
            let raw = plan_cost(&shifted.cost, &b.plans);
            assert!((b.raw_objective.unwrap() - raw).abs() <= 1e-9 * raw.abs());
            assert!(raw < 0.0);
        }
    }
}

/// The `plan` command's exit codes: 0 for a plan (an infeasible request included, with
/// its fallback), 1 with the error on stderr for a request that cannot be planned.
#[test]
fn plan_command_exit_codes() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("cost.csv");
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    map(&mut rng, Shape::Random, 3, 2, 2)
        .write_csv(std::fs::File::create(&path).unwrap())
        .unwrap();
    let plan = |starts: &[&str]| {
        let mut cmd = std::process::Command::new(env!("CARGO_BIN_EXE_spillsense"));
        cmd.arg("plan").arg("--cost").arg(&path);
        for s in starts {
            cmd.arg("--start").arg(s);
        }
        cmd.output().unwrap()
    };
    // Two UAVs on a 2×2 grid can never be two areas apart: infeasible, exit 0, hold.
    let out = plan(&["1,1", "2,2"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(
        (v["status"].as_str(), v["source"].as_str()),
        (Some("infeasible"), Some("hold"))
    );
    // A start outside the grid, and two UAVs in one area: exit 1, the reason on stderr.
    for (starts, why) in [
        (&["9,9"][..], "outside the 2×2 grid"),
        (&["1,1", "1,1"][..], "both start in area (1, 1)"),
    ] {
        let out = plan(starts);
        assert_eq!(out.status.code(), Some(1), "{starts:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(why), "{starts:?}: {err}");
        assert!(out.stdout.is_empty());
    }
}
