//! Trajectory planner (42): the MILP against the exact planner and a brute force,
//! every plan through the independent checker, infeasible and invalid input, the
//! receding-horizon fallbacks, settings and the CLI function.
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use spillsense::costmap::{Area, CostMap};
use spillsense::planning::{
    check_plan, linf, plan_cost, run_plan_cli, Backend, ExactPlanner, FleetPlanner, MilpPlanner,
    PlanOutcome, PlanRequest, PlanSource, PlanStatus, Planner, PlannerSettings, RecedingPlanner,
    Violation,
};

/// Objective tolerance on the `[0, 1]`-normalised map: the MILP stops at relative gap
/// `1e-6` (absolute gap 0), and HiGHS's dual feasibility tolerance (`1e-7`) hides cost
/// differences below that per term, at most `N·N_H ≤ 15` terms here: `2e-6·max(1, J)`.
fn tol(j: f64) -> f64 {
    2e-6 * j.abs().max(1.0)
}

fn random_map(rng: &mut ChaCha8Rng, steps: usize, nx: usize, ny: usize) -> CostMap {
    let mut c = CostMap::new(steps, nx, ny);
    for k in 1..=steps {
        for n in 1..=ny {
            for m in 1..=nx {
                // Spread over many orders of magnitude, like 1/σ_min (§8).
                c.set(k, m, n, 10f64.powf(rng.random_range(-3.0..6.0)));
            }
        }
    }
    c
}

fn milp_backends() -> Vec<Backend> {
    if cfg!(feature = "highs") {
        vec![Backend::Highs, Backend::Microlp]
    } else {
        vec![Backend::Microlp]
    }
}

fn milp(settings: &PlannerSettings, backend: Backend) -> MilpPlanner {
    MilpPlanner::new(PlannerSettings {
        backend,
        time_limit_s: 30.0,
        ..settings.clone()
    })
}

/// Compare one instance across the exact planner and the MILP backends.
/// Returns the exact optimum (`None` if infeasible).
fn compare(req: &PlanRequest, settings: &PlannerSettings, label: &str) -> Option<f64> {
    let exact = ExactPlanner::new(settings.clone()).plan(req);
    for backend in milp_backends() {
        let out = milp(settings, backend).plan(req);
        match (&exact.status, &out.status) {
            (PlanStatus::Optimal, PlanStatus::Optimal) => {
                let (je, jm) = (exact.objective.unwrap(), out.objective.unwrap());
                assert!(
                    (jm - je).abs() <= tol(je),
                    "{label} {backend:?}: MILP J = {jm}, exact J* = {je}"
                );
                check_plan(req, settings, &out.plans)
                    .unwrap_or_else(|v| panic!("{label} {backend:?}: {v}"));
            }
            (PlanStatus::Infeasible, PlanStatus::Infeasible) => assert!(out.plans.is_empty()),
            (e, m) => panic!("{label} {backend:?}: exact {e:?}, MILP {m:?}"),
        }
    }
    if exact.status == PlanStatus::Optimal {
        check_plan(req, settings, &exact.plans).unwrap_or_else(|v| panic!("{label} exact: {v}"));
        assert!(
            (exact.objective.unwrap() - plan_cost(&req.cost.normalized(), &exact.plans)).abs()
                < 1e-12
        );
    }
    exact.objective
}

fn random_area(rng: &mut ChaCha8Rng, nx: usize, ny: usize) -> Area {
    (rng.random_range(1..=nx), rng.random_range(1..=ny))
}

/// A random neighbour of `a` inside the grid, as a step −1 area.
fn random_previous(rng: &mut ChaCha8Rng, a: Area, nx: usize, ny: usize) -> Area {
    loop {
        let p = (
            (a.0 as i64 + rng.random_range(-1..=1)).clamp(1, nx as i64) as usize,
            (a.1 as i64 + rng.random_range(-1..=1)).clamp(1, ny as i64) as usize,
        );
        if linf(p, a) == 1 {
            return p;
        }
    }
}

#[test]
fn milp_optimum_equals_exact_optimum_on_random_maps() {
    let (mut feasible, mut infeasible, mut with_previous, mut hovering, mut no_fly_cases) =
        (0, 0, 0, 0, 0);
    for seed in 0..60u64 {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let uavs = 1 + (seed % 3) as usize;
        let (nx, ny) = if uavs == 3 {
            (rng.random_range(4..=5), rng.random_range(4..=5))
        } else {
            (rng.random_range(4..=6), rng.random_range(4..=6))
        };
        let horizon = if uavs == 3 {
            rng.random_range(3..=4)
        } else {
            rng.random_range(3..=5)
        };
        let cost = random_map(&mut rng, horizon, nx, ny);
        let hover = seed % 5 == 4;
        let anti_winding = match (hover, seed % 4) {
            (true, 0 | 1) => None,
            (true, _) => Some(1),
            (false, 3) => None,
            (false, _) => Some(2),
        };
        let no_fly: Vec<Area> = (0..rng.random_range(0..=3))
            .map(|_| random_area(&mut rng, nx, ny))
            .collect();
        let mut starts = Vec::new();
        while starts.len() < uavs {
            let a = random_area(&mut rng, nx, ny);
            if !no_fly.contains(&a) && !starts.contains(&a) {
                starts.push(a);
            }
        }
        let previous: Vec<Option<Area>> = starts
            .iter()
            .map(|&s| {
                rng.random_bool(0.6)
                    .then(|| random_previous(&mut rng, s, nx, ny))
            })
            .collect();
        with_previous += previous.iter().flatten().count();
        hovering += hover as usize;
        no_fly_cases += !no_fly.is_empty() as usize;
        let terminal_continuation = seed % 3 != 2;
        let settings = PlannerSettings {
            hover,
            anti_winding,
            no_fly,
            terminal_continuation,
            ..PlannerSettings::default()
        };
        let req = PlanRequest::new(cost, starts).with_previous(previous);
        match compare(
            &req,
            &settings,
            &format!("seed {seed} ({uavs} UAVs, {nx}×{ny}, N_H = {horizon})"),
        ) {
            Some(_) => feasible += 1,
            None => infeasible += 1,
        }
    }
    // The sample must exercise what it claims to.
    assert!(
        feasible >= 45,
        "only {feasible} feasible instances ({infeasible} infeasible)"
    );
    assert!(with_previous >= 20 && hovering >= 10 && no_fly_cases >= 30);
}

/// All joint plans by enumeration, filtered by the checker: an oracle for the oracle.
fn brute_force(req: &PlanRequest, settings: &PlannerSettings) -> Option<f64> {
    let cost = req.cost.normalized();
    let (nx, ny, h) = (req.cost.nx, req.cost.ny, req.horizon());
    let paths = |s: Area| {
        let mut all = vec![vec![]];
        for _ in 0..h {
            let mut next = Vec::new();
            for p in &all {
                let here = *p.last().unwrap_or(&s);
                for m in here.0.saturating_sub(1).max(1)..=(here.0 + 1).min(nx) {
                    for n in here.1.saturating_sub(1).max(1)..=(here.1 + 1).min(ny) {
                        let mut q: Vec<Area> = p.clone();
                        q.push((m, n));
                        next.push(q);
                    }
                }
            }
            all = next;
        }
        all
    };
    let per_uav: Vec<Vec<Vec<Area>>> = req.starts.iter().map(|&s| paths(s)).collect();
    let mut best: Option<f64> = None;
    let mut pick = vec![0usize; per_uav.len()];
    loop {
        let plans: Vec<Vec<Area>> = pick
            .iter()
            .zip(&per_uav)
            .map(|(&j, p)| p[j].clone())
            .collect();
        if check_plan(req, settings, &plans).is_ok() {
            let j = plan_cost(&cost, &plans);
            best = Some(best.map_or(j, |b: f64| b.min(j)));
        }
        let mut i = pick.len();
        loop {
            if i == 0 {
                return best;
            }
            i -= 1;
            pick[i] += 1;
            if pick[i] < per_uav[i].len() {
                break;
            }
            pick[i] = 0;
        }
    }
}

#[test]
fn exact_planner_equals_brute_force() {
    for seed in 0..12u64 {
        let mut rng = ChaCha8Rng::seed_from_u64(1000 + seed);
        let uavs = 1 + (seed % 2) as usize;
        let (nx, ny, h) = (rng.random_range(3..=4), rng.random_range(3..=4), 3);
        let cost = random_map(&mut rng, h, nx, ny);
        let starts: Vec<Area> = if uavs == 1 {
            vec![(1, 1)]
        } else {
            vec![(1, 1), (nx, ny)]
        };
        let previous = vec![Some((2, 2)).filter(|_| seed % 3 == 0); uavs];
        let settings = PlannerSettings {
            hover: seed % 4 == 1,
            anti_winding: [Some(2), None, Some(1)][(seed % 3) as usize],
            no_fly: if seed % 2 == 0 { vec![(2, 3)] } else { vec![] },
            terminal_continuation: seed % 4 < 2,
            ..PlannerSettings::default()
        };
        let req = PlanRequest::new(cost, starts).with_previous(previous);
        let exact = ExactPlanner::new(settings.clone()).plan(&req);
        let brute = brute_force(&req, &settings);
        match (exact.objective, brute) {
            (Some(e), Some(b)) => assert!(
                (e - b).abs() < 1e-12,
                "seed {seed}: exact {e}, brute force {b}"
            ),
            (None, None) => assert_eq!(exact.status, PlanStatus::Infeasible),
            (e, b) => panic!("seed {seed}: exact {e:?}, brute force {b:?}"),
        }
    }
}

#[test]
fn anti_winding_holds_across_replans() {
    // Cheapest areas right next to where the UAV came from: without the cross-replan
    // rule the plan would turn straight back.
    let mut cost = CostMap::new(3, 5, 5);
    for k in 1..=3 {
        for n in 1..=5 {
            for m in 1..=5 {
                cost.set(k, m, n, if m <= 2 { 0.0 } else { 1.0 });
            }
        }
    }
    let settings = PlannerSettings::default();
    let free = PlanRequest::new(cost.clone(), vec![(3, 3)]);
    let bound = free.clone().with_previous(vec![Some((2, 3))]);
    let j_free = compare(&free, &settings, "free").unwrap();
    let j_bound = compare(&bound, &settings, "bound").unwrap();
    assert!(
        j_bound > j_free + 0.5,
        "the step −1 area must constrain step 1: {j_bound} vs {j_free}"
    );
    let plan = ExactPlanner::new(settings.clone()).plan(&bound).plans;
    assert!(linf(plan[0][0], (2, 3)) >= 2 && linf(plan[0][1], (3, 3)) >= 2);
}

#[test]
fn hovering_only_when_allowed() {
    // One cheap area at the start: a hovering UAV stays there.
    let mut cost = CostMap::new(4, 4, 4);
    for k in 1..=4 {
        for n in 1..=4 {
            for m in 1..=4 {
                cost.set(k, m, n, if (m, n) == (2, 2) { 0.0 } else { 1.0 });
            }
        }
    }
    let req = PlanRequest::new(cost, vec![(2, 2)]);
    let hover = PlannerSettings {
        hover: true,
        anti_winding: None,
        ..PlannerSettings::default()
    };
    let no_hover = PlannerSettings {
        anti_winding: None,
        ..PlannerSettings::default()
    };
    assert_eq!(compare(&req, &hover, "hover"), Some(0.0));
    assert_eq!(compare(&req, &no_hover, "no hover"), Some(2.0));
    let out = MilpPlanner::new(hover.clone()).plan(&req);
    assert_eq!(out.plans, vec![vec![(2, 2); 4]]);
    assert!(matches!(
        check_plan(&req, &no_hover, &out.plans),
        Err(Violation::Move { .. })
    ));
}

/// Two UAVs in a one-area-wide corridor (rows 1 and 3 no-fly), facing each other:
/// anti-winding forbids turning back, so they must meet.
fn corridor() -> (PlanRequest, PlannerSettings) {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let cost = random_map(&mut rng, 3, 5, 3);
    let no_fly = (1..=5).flat_map(|m| [(m, 1), (m, 3)]).collect();
    let settings = PlannerSettings {
        no_fly,
        ..PlannerSettings::default()
    };
    (PlanRequest::new(cost, vec![(1, 2), (5, 2)]), settings)
}

#[test]
fn infeasible_corridor_is_reported_and_falls_back() {
    let (req, settings) = corridor();
    assert_eq!(
        ExactPlanner::new(settings.clone()).plan(&req).status,
        PlanStatus::Infeasible
    );
    for backend in milp_backends() {
        let out = milp(&settings, backend).plan(&req);
        assert_eq!(out.status, PlanStatus::Infeasible, "{backend:?}");
        let mut receding = RecedingPlanner::new(milp(&settings, backend), settings.clone());
        let out = receding.plan(&req);
        assert_eq!(out.status, PlanStatus::Infeasible);
        assert_eq!(out.source, PlanSource::Fallback);
        assert_flyable(&req, &out);
    }
    // Without anti-winding they can dodge by oscillating: feasible.
    let relaxed = PlannerSettings {
        anti_winding: None,
        ..settings
    };
    assert!(compare(&req, &relaxed, "corridor without anti-winding").is_some());
}

fn assert_flyable(req: &PlanRequest, out: &PlanOutcome) {
    assert_eq!(out.plans.len(), req.uavs());
    for (plan, &s) in out.plans.iter().zip(&req.starts) {
        assert_eq!(plan.len(), req.horizon());
        let mut here = s;
        for &a in plan {
            assert!(
                linf(here, a) <= 1
                    && (1..=req.cost.nx).contains(&a.0)
                    && (1..=req.cost.ny).contains(&a.1)
            );
            here = a;
        }
    }
}

#[test]
fn invalid_input_is_a_status_not_a_panic() {
    let cost = CostMap::new(3, 4, 4);
    let settings = PlannerSettings::default();
    let bad = [
        PlanRequest::new(cost.clone(), vec![]),
        PlanRequest::new(cost.clone(), vec![(0, 1)]),
        PlanRequest::new(cost.clone(), vec![(5, 1)]),
        PlanRequest::new(cost.clone(), vec![(1, 1)]).with_previous(vec![None, None]),
        PlanRequest::new(CostMap::new(0, 4, 4), vec![(1, 1)]),
    ];
    for req in &bad {
        for mut p in [
            Box::new(ExactPlanner::new(settings.clone())) as Box<dyn Planner>,
            Box::new(MilpPlanner::new(settings.clone())),
            Box::new(FleetPlanner::new(settings.clone())),
        ] {
            assert!(
                matches!(p.plan(req).status, PlanStatus::Invalid(_)),
                "{req:?}"
            );
        }
    }
    // The receding planner still flies a start outside the grid (clamped).
    let out = RecedingPlanner::from_settings(settings.clone())
        .unwrap()
        .plan(&bad[2]);
    assert_eq!(out.source, PlanSource::Fallback);
    assert_eq!(out.plans.len(), 1);
    assert_eq!(out.plans[0].len(), 3);
    // Bad settings reach the planner as a status, too.
    let broken = PlannerSettings {
        mip_rel_gap: -1.0,
        ..settings
    };
    let st = MilpPlanner::new(broken)
        .plan(&PlanRequest::new(cost, vec![(1, 1)]))
        .status;
    assert!(
        matches!(&st, PlanStatus::Invalid(m) if m.contains("mip_rel_gap")),
        "{st:?}"
    );
}

#[test]
fn exact_planner_refuses_large_joint_spaces() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let req = PlanRequest::new(random_map(&mut rng, 8, 9, 9), vec![(1, 1), (5, 5), (9, 9)]);
    let out = ExactPlanner::new(PlannerSettings::default()).plan(&req);
    assert!(
        matches!(&out.status, PlanStatus::Invalid(m) if m.contains("MILP")),
        "{:?}",
        out.status
    );
}

/// A planner that fails on every call after the first.
struct FailsAfterFirst(ExactPlanner, usize);

impl Planner for FailsAfterFirst {
    fn plan(&mut self, req: &PlanRequest) -> PlanOutcome {
        self.1 += 1;
        let out = self.0.plan(req);
        if self.1 == 1 {
            out
        } else {
            PlanOutcome::without_plan(
                PlanStatus::Failed("test double".into()),
                out.backend,
                out.solve_time,
            )
        }
    }
}

#[test]
fn receding_planner_flies_the_shifted_plan_on_failure() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let settings = PlannerSettings::default();
    let mut receding = RecedingPlanner::new(
        FailsAfterFirst(ExactPlanner::new(settings.clone()), 0),
        settings.clone(),
    );
    let req = PlanRequest::new(random_map(&mut rng, 5, 6, 6), vec![(1, 1), (4, 4)]);
    let first = receding.plan(&req);
    assert_eq!(
        (first.status.clone(), first.source),
        (PlanStatus::Optimal, PlanSource::Solver)
    );
    // Execute step 1 and replan.
    let mut replanned = PlanRequest::new(
        random_map(&mut rng, 5, 6, 6),
        first.plans.iter().map(|p| p[0]).collect(),
    );
    replanned.previous = req.starts.iter().map(|&s| Some(s)).collect();
    let second = receding.plan(&replanned);
    assert!(matches!(second.status, PlanStatus::Failed(_)));
    assert_eq!(second.source, PlanSource::PreviousPlan);
    for (new, old) in second.plans.iter().zip(&first.plans) {
        assert_eq!(new[..4], old[1..]);
    }
    check_plan(&replanned, &settings, &second.plans).unwrap();
    // A request the shifted plan does not fit gets the fallback.
    let elsewhere = PlanRequest::new(random_map(&mut rng, 5, 6, 6), vec![(6, 1), (1, 6)]);
    let third = receding.plan(&elsewhere);
    assert_eq!(third.source, PlanSource::Fallback);
    check_plan(&elsewhere, &settings, &third.plans).unwrap();
}

#[test]
fn warm_started_replans_stay_optimal() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let settings = PlannerSettings::default();
    for backend in milp_backends() {
        let mut receding = RecedingPlanner::new(milp(&settings, backend), settings.clone());
        let (mut starts, mut previous) = (vec![(1, 1), (2, 4)], vec![None, None]);
        for step in 0..4 {
            let req = PlanRequest::new(random_map(&mut rng, 4, 6, 6), starts.clone())
                .with_previous(previous.clone());
            let out = receding.plan(&req);
            assert_eq!(out.status, PlanStatus::Optimal, "{backend:?} step {step}");
            let exact = ExactPlanner::new(settings.clone()).plan(&req);
            assert!(
                (out.objective.unwrap() - exact.objective.unwrap()).abs()
                    <= tol(exact.objective.unwrap())
            );
            previous = starts.iter().map(|&s| Some(s)).collect();
            starts = out.plans.iter().map(|p| p[0]).collect();
        }
    }
}

#[test]
fn checker_finds_each_violation() {
    let cost = CostMap::new(3, 5, 5);
    let s = PlannerSettings {
        no_fly: vec![(1, 1)],
        ..PlannerSettings::default()
    };
    let req = PlanRequest::new(cost, vec![(2, 2), (2, 5)]).with_previous(vec![Some((1, 2)), None]);
    let ok = vec![vec![(3, 1), (4, 1), (5, 2)], vec![(3, 5), (4, 5), (5, 4)]];
    check_plan(&req, &s, &ok).unwrap();
    let with = |i: usize, j: usize, a: Area| {
        let mut p = ok.clone();
        p[i][j] = a;
        check_plan(&req, &s, &p).unwrap_err()
    };
    assert!(matches!(
        check_plan(&req, &s, &ok[..1]),
        Err(Violation::UavCount { .. })
    ));
    assert!(matches!(
        check_plan(&req, &s, &[ok[0][..2].to_vec(), ok[1].clone()]),
        Err(Violation::Length { .. })
    ));
    assert!(matches!(with(1, 2, (6, 4)), Violation::Outside { .. }));
    assert!(matches!(with(0, 2, (1, 1)), Violation::NoFly { .. }));
    assert!(matches!(with(0, 2, (5, 4)), Violation::Move { .. }));
    assert!(matches!(
        with(0, 2, (3, 2)),
        Violation::Winding { step: 3, .. }
    ));
    assert!(
        matches!(with(0, 0, (2, 1)), Violation::Winding { step: 1, .. }),
        "step 1 against step −1"
    );
    assert!(
        matches!(with(0, 1, (3, 2)), Violation::Winding { step: 2, .. }),
        "step 2 against the start"
    );
    assert!(
        matches!(with(1, 2, (5, 5)), Violation::DeadEnd { uav: 1, .. }),
        "straight into the corner"
    );
    // Collision: only steps 1..N_H count (these starts are adjacent).
    let two = PlanRequest::new(CostMap::new(1, 5, 5), vec![(1, 1), (2, 2)]);
    check_plan(&two, &s, &[vec![(2, 1)], vec![(3, 3)]]).unwrap();
    let hit = check_plan(&two, &s, &[vec![(2, 1)], vec![(3, 2)]]);
    assert!(
        matches!(hit, Err(Violation::Collision { step: 1, .. })),
        "{hit:?}"
    );
    let wide = PlannerSettings {
        separation: 3,
        ..s.clone()
    };
    assert!(check_plan(&two, &wide, &[vec![(2, 1)], vec![(3, 3)]]).is_err());
}

#[test]
fn huge_costs_are_normalised() {
    // 1/σ_min spans ~70 orders of magnitude (§8); the MILP must still agree with DP.
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let mut cost = CostMap::new(4, 5, 5);
    for k in 1..=4 {
        for n in 1..=5 {
            for m in 1..=5 {
                cost.set(k, m, n, 10f64.powf(rng.random_range(8.0..78.0)));
            }
        }
    }
    cost.set(2, 3, 3, f64::INFINITY);
    let req = PlanRequest::new(cost, vec![(1, 1), (5, 5)]);
    compare(&req, &PlannerSettings::default(), "huge").unwrap();
}

#[test]
fn settings_serde_defaults_and_validation() {
    let d = PlannerSettings::default();
    assert_eq!(
        (d.backend, d.hover, d.anti_winding, d.separation),
        (Backend::Fleet, false, Some(2), 2)
    );
    let s: PlannerSettings =
        serde_json::from_str(r#"{"backend": "exact", "no_fly": [[2, 3]]}"#).unwrap();
    assert_eq!(
        (s.backend, s.no_fly.clone()),
        (Backend::Exact, vec![(2, 3)])
    );
    assert_eq!(
        serde_json::from_value::<PlannerSettings>(serde_json::to_value(&s).unwrap()).unwrap(),
        s
    );
    assert!(serde_json::from_str::<PlannerSettings>(r#"{"hovering": true}"#).is_err());
    for (bad, field) in [
        (
            PlannerSettings {
                time_limit_s: 0.0,
                ..d.clone()
            },
            "time_limit_s",
        ),
        (
            PlannerSettings {
                mip_rel_gap: f64::NAN,
                ..d.clone()
            },
            "mip_rel_gap",
        ),
        (
            PlannerSettings {
                anti_winding: Some(3),
                ..d.clone()
            },
            "anti_winding",
        ),
        (
            PlannerSettings {
                no_fly: vec![(1, 1), (0, 2)],
                ..d.clone()
            },
            "no_fly[1]",
        ),
    ] {
        assert_eq!(bad.validate().unwrap_err().path, field);
    }
}

#[test]
fn cli_function_writes_plans_as_json() {
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("cost.csv");
    random_map(&mut rng, 4, 6, 6)
        .write_csv(std::fs::File::create(&path).unwrap())
        .unwrap();
    let settings = PlannerSettings {
        backend: Backend::Exact,
        ..PlannerSettings::default()
    };
    let v = run_plan_cli(&path, &[(1, 1), (2, 2)], &[], &settings).unwrap();
    assert_eq!(v["status"], "optimal");
    assert_eq!(v["source"], "solver");
    let plans = v["plans"].as_array().unwrap();
    assert_eq!(plans.len(), 2);
    assert_eq!(plans[0].as_array().unwrap().len(), 4);
    assert_eq!(plans[0][0].as_array().unwrap().len(), 2);
    // `objective` is J of (42) on the map as given; the normalised one is kept apart.
    let cost =
        CostMap::read_csv(std::io::BufReader::new(std::fs::File::open(&path).unwrap())).unwrap();
    let areas: Vec<Vec<Area>> = plans
        .iter()
        .map(|p| {
            p.as_array()
                .unwrap()
                .iter()
                .map(|a| {
                    (
                        a[0].as_u64().unwrap() as usize,
                        a[1].as_u64().unwrap() as usize,
                    )
                })
                .collect()
        })
        .collect();
    let raw = plan_cost(&cost, &areas);
    assert!((v["objective"].as_f64().unwrap() - raw).abs() <= 1e-9 * raw.abs());
    let norm = plan_cost(&cost.normalized(), &areas);
    assert!((v["normalized_objective"].as_f64().unwrap() - norm).abs() <= 1e-12);
    assert!(run_plan_cli(&dir.path().join("missing.csv"), &[(1, 1)], &[], &settings).is_err());
    // Requests that cannot be planned are errors, not statuses.
    let outside = run_plan_cli(&path, &[(9, 9)], &[], &settings).unwrap_err();
    assert!(
        outside.to_string().contains("outside the 6×6 grid"),
        "{outside}"
    );
    let shared = run_plan_cli(&path, &[(1, 1), (1, 1)], &[], &settings).unwrap_err();
    assert!(
        shared
            .to_string()
            .contains("UAVs 0 and 1 both start in area (1, 1)"),
        "{shared}"
    );
    assert!(run_plan_cli(&path, &[(1, 1), (4, 4)], &[(1, 2)], &settings).is_err());
    // --previous carries anti-winding across the replan: step 1 keeps 2 from it.
    let fleet = PlannerSettings::default();
    let v = run_plan_cli(&path, &[(3, 3)], &[(4, 3)], &fleet).unwrap();
    let first = &v["plans"][0][0];
    let step1 = (
        first[0].as_u64().unwrap() as usize,
        first[1].as_u64().unwrap() as usize,
    );
    assert!(
        linf(step1, (4, 3)) >= 2,
        "step 1 {step1:?} winds back to (4, 3)"
    );
    // The fleet planner's bound, in input units, lies below the objective.
    let (j, lb) = (
        v["objective"].as_f64().unwrap(),
        v["lower_bound"].as_f64().unwrap(),
    );
    assert!(lb <= j * (1.0 + 1e-9) && v["status"] == "optimal" && v["backend"] == "fleet");
}

/// The paper's size (2 UAVs, 9×9, N_H = 8, starts (1,1) and (2,2)). Run with
/// `cargo test --test planning -- --ignored --nocapture paper_size` (test profile,
/// opt-level 2).
#[test]
#[ignore]
fn paper_size_timings() {
    let mut rng = ChaCha8Rng::seed_from_u64(42);
    for round in 0..4 {
        // Rounds 0, 1: U uniform on [0, 1]; rounds 2, 3: log-uniform over 9 decades.
        let mut map = random_map(&mut rng, 8, 9, 9);
        if round < 2 {
            let v: Vec<f64> = map
                .values()
                .iter()
                .map(|u| (u.log10() + 3.0) / 9.0)
                .collect();
            for (j, u) in v.into_iter().enumerate() {
                map.set(j / 81 + 1, j % 9 + 1, (j / 9) % 9 + 1, u);
            }
        }
        let req = PlanRequest::new(map, vec![(1, 1), (2, 2)]);
        let mut js = Vec::new();
        for backend in milp_backends().into_iter().chain([Backend::Exact]) {
            let settings = PlannerSettings {
                backend,
                time_limit_s: 60.0,
                ..PlannerSettings::default()
            };
            let out = spillsense::planning::planner_for(&settings)
                .unwrap()
                .plan(&req);
            println!(
                "round {round} {:?}: {:?} J = {:?} gap = {:?} in {:.3} s",
                out.backend,
                out.status,
                out.objective,
                out.mip_gap,
                out.solve_time.as_secs_f64()
            );
            js.push(out.objective);
        }
        println!("  objectives {js:?}");
    }
}
