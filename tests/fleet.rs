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

/// A reference optimum: the exact DP where its state space fits, else a MILP with a
/// long time limit that proves optimality. `None` when no reference is available.
fn reference(req: &PlanRequest, settings: &PlannerSettings) -> Option<PlanOutcome> {
    let exact = ExactPlanner::new(settings.clone()).plan(req);
    if !matches!(exact.status, PlanStatus::Invalid(_)) {
        return Some(exact);
    }
    let small = req.cost.nx * req.cost.ny * req.horizon() * req.uavs() <= 5 * 5 * 4 * 4;
    let backend = if cfg!(feature = "highs") {
        Backend::Highs
    } else if small {
        Backend::Microlp
    } else {
        return None;
    };
    let out = MilpPlanner::new(PlannerSettings {
        backend,
        time_limit_s: 300.0,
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
