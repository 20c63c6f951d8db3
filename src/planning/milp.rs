//! The MILP (42) in time-expanded network-flow form, written with `good_lp` and solved
//! by HiGHS or microlp.
//!
//! Sets: UAVs `i = 1..N`, steps `k = 0..N_H`, `L_k^i` the areas UAV `i` can occupy at
//! step `k` on some legal path ([`super::grid`]: free, reachable, and with a legal
//! continuation), `s_i` its start (`L_0^i = {s_i}`), `p_i` its step −1 area. Arcs
//! `A_k^i = {(a, b) : a ∈ L_{k−1}^i, b ∈ L_k^i, L∞(a, b) = 1}` (or `≤ 1` with hovering).
//!
//! Variables: binary `x_{ik,ab}` (UAV `i` flies `a → b` from step `k−1` to `k`) and
//! `Γ_{ikb} ∈ [0, 1]`, the occupancy of (42), integral because the arcs are.
//!
//! ```text
//! min  J = Σ_i Σ_k Σ_b U_kb Γ_ikb                                    (42), U normalised to [0, 1]
//! s.t. Σ_b x_{i1,s_i b} = 1                                            start (step 0 = s_i)
//!      Γ_ikb = Σ_a x_{ik,ab}                 k = 1..N_H                  occupancy = inflow
//!      Γ_ikb = Σ_c x_{i(k+1),bc}             k = 1..N_H−1                flow conservation
//!      Σ_b Γ_ikb = 1                                                   one area per step (implied)
//!      x_{ik,ab} + Σ_{c : L∞(a,c) < d} x_{i(k+1),bc} ≤ Γ_ikb            anti-winding, k = 1..N_H−1
//!      Σ_i Σ_{b ∈ W} Γ_ikb ≤ 1               every σ×σ window W           collision, separation σ
//! ```
//!
//! Anti-winding is stated per arc pair: the unit of flow entering `b` from `a` must
//! leave `b` to an area `c` at least `d` from `a`. It is valid (a path through `b`
//! uses exactly one arc in and one out) and at least as tight as the aggregated
//! `Γ_{i(k−1)a} + Σ_{c near a} Γ_{i(k+1)c} ≤ 1`, which it implies after summing over `b`.
//! Across replans the same rule fixes variables instead: areas within `d` of `p_i` are
//! removed from `L_1^i` and areas within `d` of `s_i` from `L_2^i`.
//!
//! Collision: two areas closer than σ (L∞ ≤ σ−1) always lie in a common σ×σ window,
//! and any two areas of one window are closer than σ, so the window sums are clique
//! inequalities of the conflict graph (for σ = 2: 2×2 windows, "not the same or an
//! adjacent area"). One UAV's terms in a window are already ≤ 1 by one area per step.
//!
//! Terminal continuation (option, on by default): arcs `(a, b)` into step `N_H` are
//! dropped when `b` has no legal next move after `a`, so the next replan can keep
//! anti-winding.
//!
//! Warm start: a hint (a checked plan, usually the last plan shifted by one step) is
//! passed as a MIP start: to HiGHS with `Highs_setSolution`, to microlp as its
//! `warm_start`.
use std::collections::{BTreeMap, HashMap};
use std::time::Instant;

use good_lp::{
    constraint, variable, Constraint, Expression, ProblemVariables, Solution, SolverModel, Variable,
};

use super::check::check_plan;
use super::grid::{has_continuation, linf, plan_cost, request_layers, Grid};
use super::outcome::{PlanOutcome, PlanSource, PlanStatus};
use super::request::PlanRequest;
use super::settings::{Backend, PlannerSettings};
use super::Planner;
use crate::costmap::{Area, CostMap};

/// MILP planner for (42); the solver is `settings.backend` ([`Self::backend`]; use
/// [`super::planner_for`] to get the fleet or the exact planner).
#[derive(Clone, Debug)]
pub struct MilpPlanner {
    settings: PlannerSettings,
}

impl MilpPlanner {
    pub fn new(settings: PlannerSettings) -> Self {
        Self { settings }
    }

    /// The solver that runs. `Microlp` and `Highs` are taken as asked: a build without
    /// the `highs` feature refuses `Highs` (settings validation fails, and [`Planner::plan`]
    /// answers [`PlanStatus::Invalid`] naming the feature), it never substitutes
    /// microlp. `Fleet` and `Exact` are not MILP solvers; for them this planner uses
    /// its default solver, HiGHS when compiled in and microlp otherwise.
    pub fn backend(&self) -> Backend {
        match self.settings.backend {
            Backend::Microlp => Backend::Microlp,
            Backend::Highs => Backend::Highs,
            _ if cfg!(feature = "highs") => Backend::Highs,
            _ => Backend::Microlp,
        }
    }
}

/// The assembled model: variables in column order, the families above, objective.
struct Model {
    vars: ProblemVariables,
    columns: Vec<Variable>,
    /// `gamma[i][k−1][b]`
    gamma: Vec<Vec<BTreeMap<Area, Variable>>>,
    /// `arcs[i][k−1][(a, b)]`
    arcs: Vec<Vec<BTreeMap<(Area, Area), Variable>>>,
    constraints: Vec<Constraint>,
    objective: Expression,
}

impl Model {
    /// Column number of each variable (HiGHS and microlp number them in creation order).
    fn column_index(&self) -> HashMap<Variable, usize> {
        self.columns
            .iter()
            .enumerate()
            .map(|(c, &v)| (v, c))
            .collect()
    }
}

fn build(
    req: &PlanRequest,
    settings: &PlannerSettings,
    grid: &Grid,
    layers: &[Vec<Vec<Area>>],
    cost: &CostMap,
) -> Model {
    let horizon = req.horizon();
    let mut vars = ProblemVariables::new();
    let mut columns = Vec::new();
    let mut add = |vars: &mut ProblemVariables, def| {
        let v = vars.add(def);
        columns.push(v);
        v
    };
    let (mut gamma, mut arcs) = (Vec::new(), Vec::new());
    for lay in layers {
        let mut g_i = Vec::new();
        let mut x_i = Vec::new();
        for k in 1..=horizon {
            let g: BTreeMap<Area, Variable> = lay[k]
                .iter()
                .map(|&b| (b, add(&mut vars, variable().min(0.0).max(1.0))))
                .collect();
            let mut x = BTreeMap::new();
            for &a in &lay[k - 1] {
                let terminal = k == horizon && settings.terminal_continuation;
                for b in grid.moves(a).filter(|b| g.contains_key(b)) {
                    if terminal && !has_continuation(grid, Some(a), b, settings.winding()) {
                        continue;
                    }
                    x.insert((a, b), add(&mut vars, variable().binary()));
                }
            }
            g_i.push(g);
            x_i.push(x);
        }
        gamma.push(g_i);
        arcs.push(x_i);
    }

    let mut constraints = Vec::new();
    for (i, (g_i, x_i)) in gamma.iter().zip(&arcs).enumerate() {
        let s = req.starts[i];
        // Start: one unit of flow leaves s_i.
        let out_of_start: Expression = x_i[0]
            .iter()
            .filter(|((a, _), _)| *a == s)
            .map(|(_, &v)| v)
            .sum();
        constraints.push(constraint!(out_of_start == 1));
        for k in 1..=horizon {
            for (&b, &g) in &g_i[k - 1] {
                // Occupancy = inflow.
                let inflow: Expression = x_i[k - 1]
                    .iter()
                    .filter(|((_, bb), _)| *bb == b)
                    .map(|(_, &v)| v)
                    .sum();
                constraints.push(constraint!(g == inflow));
                if k < horizon {
                    // Flow conservation: what enters b at step k leaves it at step k+1.
                    let outflow: Expression = x_i[k]
                        .range((b, (0, 0))..=(b, (usize::MAX, usize::MAX)))
                        .map(|(_, &v)| v)
                        .sum();
                    constraints.push(constraint!(g == outflow));
                }
            }
            // One area per step (implied by the flow, stated for the reader).
            let total: Expression = g_i[k - 1].values().copied().sum();
            constraints.push(constraint!(total == 1));
        }
        // Anti-winding per arc pair a → b → c with L∞(a, c) < d.
        if let Some(d) = settings.winding() {
            for k in 1..horizon {
                for (&(a, b), &x_ab) in &x_i[k - 1] {
                    let near: Vec<Variable> = x_i[k]
                        .range((b, (0, 0))..=(b, (usize::MAX, usize::MAX)))
                        .filter(|((_, c), _)| linf(a, *c) < d)
                        .map(|(_, &v)| v)
                        .collect();
                    if !near.is_empty() {
                        let g = g_i[k - 1][&b];
                        let near: Expression = near.into_iter().sum();
                        constraints.push(constraint!(x_ab + near <= g));
                    }
                }
            }
        }
    }
    // Collision avoidance: clique inequality per σ×σ window and step.
    let sep = settings.separation;
    if sep > 0 && req.uavs() > 1 {
        let corners = |len: usize| 1..=len.saturating_sub(sep - 1).max(1);
        for k in 1..=horizon {
            for m0 in corners(grid.nx) {
                for n0 in corners(grid.ny) {
                    let in_window =
                        |&(m, n): &Area| (m0..m0 + sep).contains(&m) && (n0..n0 + sep).contains(&n);
                    let terms: Vec<(usize, Variable)> = gamma
                        .iter()
                        .enumerate()
                        .flat_map(|(i, g_i)| {
                            g_i[k - 1]
                                .iter()
                                .filter(|(b, _)| in_window(b))
                                .map(move |(_, &v)| (i, v))
                        })
                        .collect();
                    let first = terms.first().map(|t| t.0);
                    if terms.iter().any(|t| Some(t.0) != first) {
                        let sum: Expression = terms.into_iter().map(|t| t.1).sum();
                        constraints.push(constraint!(sum <= 1));
                    }
                }
            }
        }
    }
    let objective: Expression = gamma
        .iter()
        .flat_map(|g_i| g_i.iter().enumerate())
        .flat_map(|(j, g)| g.iter().map(move |(&(m, n), &v)| cost.get(j + 1, m, n) * v))
        .sum();
    Model {
        vars,
        columns,
        gamma,
        arcs,
        constraints,
        objective,
    }
}

/// Column values of a MIP start that follows `hint`; `None` if the hint does not fit.
fn warm_values(model: &Model, req: &PlanRequest, hint: &[Vec<Area>]) -> Option<Vec<f64>> {
    let mut on = Vec::new();
    for (i, plan) in hint.iter().enumerate() {
        let mut from = req.starts[i];
        for (j, &b) in plan.iter().enumerate() {
            on.push(*model.gamma[i][j].get(&b)?);
            on.push(*model.arcs[i][j].get(&(from, b))?);
            from = b;
        }
    }
    let index = model.column_index();
    let mut values = vec![0.0; model.columns.len()];
    for v in on {
        values[index[&v]] = 1.0;
    }
    Some(values)
}

/// What a backend returned: status, and column values when it has a solution.
struct RawSolve {
    status: PlanStatus,
    values: Option<Vec<f64>>,
    gap: Option<f64>,
}

fn solve_microlp(model: Model, settings: &PlannerSettings, warm: Option<Vec<f64>>) -> RawSolve {
    use good_lp::solvers::{SolutionStatus, WithMipGap, WithTimeLimit};
    use good_lp::{ResolutionError, WithInitialSolution};
    let Model {
        vars,
        columns,
        constraints,
        objective,
        ..
    } = model;
    let mut problem = vars
        .minimise(objective)
        .using(good_lp::microlp)
        .with_time_limit(settings.time_limit_s);
    problem = match problem.with_mip_gap(settings.mip_rel_gap as f32) {
        Ok(p) => p,
        Err(e) => {
            return RawSolve {
                status: PlanStatus::Failed(format!("microlp: {e}")),
                values: None,
                gap: None,
            }
        }
    };
    if let Some(w) = warm {
        problem = problem.with_initial_solution(columns.iter().copied().zip(w));
    }
    for c in constraints {
        problem.add_constraint(c);
    }
    match problem.solve() {
        Ok(sol) => {
            let values = Some(columns.iter().map(|&v| sol.value(v)).collect());
            let (status, gap) = match sol.status() {
                SolutionStatus::Optimal | SolutionStatus::GapLimit => (PlanStatus::Optimal, None),
                SolutionStatus::TimeLimit => (PlanStatus::Feasible { gap: f64::INFINITY }, None),
            };
            RawSolve {
                status,
                values,
                gap,
            }
        }
        Err(ResolutionError::Infeasible) => RawSolve {
            status: PlanStatus::Infeasible,
            values: None,
            gap: None,
        },
        Err(ResolutionError::Other(msg)) if msg.contains("Time limit") => RawSolve {
            status: PlanStatus::TimedOut,
            values: None,
            gap: None,
        },
        Err(e) => RawSolve {
            status: PlanStatus::Failed(format!("microlp: {e}")),
            values: None,
            gap: None,
        },
    }
}

#[cfg(feature = "highs")]
fn solve_highs(model: Model, settings: &PlannerSettings, warm: Option<Vec<f64>>) -> RawSolve {
    let failed = |msg: String| RawSolve {
        status: PlanStatus::Failed(msg),
        values: None,
        gap: None,
    };
    let Model {
        vars,
        constraints,
        objective,
        ..
    } = model;
    let mut problem = vars
        .minimise(objective)
        .using(good_lp::solvers::highs::highs);
    for c in constraints {
        problem.add_constraint(c);
    }
    // Work on the HiGHS model itself: good_lp's solve() hides the gap reached.
    let mut model = match problem.try_into_inner() {
        Ok(m) => m,
        Err(e) => return failed(format!("HiGHS: {e}")),
    };
    // mip_abs_gap = 0: on the normalised map J can be ~1e-5, where HiGHS's default
    // absolute gap (1e-6) accepts visibly suboptimal plans.
    let options = [
        ("time_limit", settings.time_limit_s),
        ("mip_rel_gap", settings.mip_rel_gap),
        ("mip_abs_gap", 0.0),
    ];
    for (key, value) in options {
        if model.try_set_option(key, value).is_err() {
            return failed(format!("HiGHS rejected option {key} = {value}"));
        }
    }
    // HiGHS's MIP presolve spends 5–9 s on the paper-size model (2 UAVs, 9×9, N_H = 8)
    // for a root LP that then takes 0.1 s; without it the whole solve takes 0.1–0.3 s.
    if !settings.highs_presolve && model.try_set_option("presolve", "off").is_err() {
        return failed("HiGHS rejected option presolve = off".into());
    }
    if let Some(w) = warm {
        // A rejected start only costs the warm start.
        let _ = model.try_set_solution(Some(&w), None, None, None);
    }
    let solved = match model.try_solve() {
        Ok(s) => s,
        Err(e) => return failed(format!("HiGHS error while solving: {e:?}")),
    };
    let model_status = format!("{:?}", solved.status());
    let has_solution = format!("{:?}", solved.primal_solution_status()) == "Feasible";
    let gap = solved.mip_gap();
    let gap = gap.is_finite().then_some(gap);
    let values = has_solution.then(|| solved.get_solution().columns().to_vec());
    let status = match (model_status.as_str(), has_solution) {
        ("Optimal" | "ObjectiveBound" | "ObjectiveTarget", true) => PlanStatus::Optimal,
        ("Infeasible" | "UnboundedOrInfeasible", _) => PlanStatus::Infeasible,
        (s, true) if s.starts_with("Reached") => PlanStatus::Feasible {
            gap: gap.unwrap_or(f64::INFINITY),
        },
        (s, false) if s.starts_with("Reached") => PlanStatus::TimedOut,
        (s, _) => PlanStatus::Failed(format!("HiGHS model status {s}")),
    };
    RawSolve {
        status,
        values,
        gap,
    }
}

impl Planner for MilpPlanner {
    fn plan(&mut self, req: &PlanRequest) -> PlanOutcome {
        let t0 = Instant::now();
        let backend = self.backend();
        if let Err(e) = self.settings.validate() {
            return PlanOutcome::without_plan(
                PlanStatus::Invalid(e.within("planner").to_string()),
                backend,
                t0.elapsed(),
            );
        }
        if let Err(e) = req.validate_for(&self.settings) {
            return PlanOutcome::without_plan(
                PlanStatus::Invalid(e.to_string()),
                backend,
                t0.elapsed(),
            );
        }
        let grid = Grid::new(req.cost.nx, req.cost.ny, &self.settings);
        let layers = request_layers(&grid, req, &self.settings);
        if layers.iter().any(|l| l.iter().any(Vec::is_empty)) {
            return PlanOutcome::without_plan(PlanStatus::Infeasible, backend, t0.elapsed());
        }
        let cost = req.cost.normalized();
        let model = build(req, &self.settings, &grid, &layers, &cost);
        let warm = req
            .hint
            .as_deref()
            .filter(|h| check_plan(req, &self.settings, h).is_ok())
            .and_then(|h| warm_values(&model, req, h));
        let gamma = model.gamma.clone();
        let column = model.column_index();
        let raw = match backend {
            #[cfg(feature = "highs")]
            Backend::Highs => solve_highs(model, &self.settings, warm),
            Backend::Microlp => solve_microlp(model, &self.settings, warm),
            // `backend()` returns only MILP solvers, and validation above refuses one
            // that is not compiled in; answer rather than substitute if that changes.
            other => {
                let msg = format!("backend {} is not available in this build", other.name());
                return PlanOutcome::without_plan(PlanStatus::Invalid(msg), other, t0.elapsed());
            }
        };
        let mut out = PlanOutcome::without_plan(raw.status, backend, t0.elapsed());
        out.mip_gap = raw.gap;
        let Some(values) = raw.values.filter(|_| out.status.has_plan()) else {
            return out;
        };
        let plans: Vec<Vec<Area>> = gamma
            .iter()
            .map(|g_i| {
                g_i.iter()
                    .map(|g| {
                        g.iter()
                            .max_by(|x, y| values[column[x.1]].total_cmp(&values[column[y.1]]))
                            .map(|(&b, _)| b)
                            .unwrap_or((0, 0))
                    })
                    .collect()
            })
            .collect();
        if let Err(v) = check_plan(req, &self.settings, &plans) {
            out.status = PlanStatus::Failed(format!(
                "solver returned a plan that breaks a constraint: {v}"
            ));
            return out;
        }
        out.objective = Some(plan_cost(&cost, &plans));
        out.raw_objective = Some(plan_cost(&req.cost, &plans));
        out.plans = plans;
        out.source = PlanSource::Solver;
        out.solve_time = t0.elapsed();
        out
    }
}
