//! The paper's adaptive strategy (Fig. 1): at every planner tick a cost map `U_kmn`,
//! a receding-horizon plan over `N_H` steps, and a C² spline through the planned area
//! centres that starts from the reference in force (no jump in `q_ref`, `r_ref`,
//! `ṙ_ref`). The same machinery with random costs is the control of §11.
use std::sync::Arc;
use std::time::Instant;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::costmap::{cost_map, Area, CostMap, CostMapInput, CostMapSettings, CostMapStatus};
use crate::grid::Grid;
use crate::planning::{PlanRequest, PlanSource, Planner, PlannerSettings, RecedingPlanner};
use crate::sensing::Footprint;
use crate::simulation::strategy::{Motion, PlanContext, PlanEvent, Strategy, StrategyError};
use crate::vehicle::{
    Reference, SplineReference, SplineStart, SwitchedReference, UavState, Waypoint,
};

/// Where the costs come from.
pub trait CostSource: Send {
    /// The raw cost map for steps `1..=steps` over `areas`, and a one-line diagnostic.
    fn cost(
        &mut self,
        ctx: &PlanContext<'_>,
        settings: &CostMapSettings,
    ) -> Result<(CostMap, String), String>;
}

/// Uniformly random costs in `[0, 1)`, seeded: the control strategy `random_cost`.
pub struct RandomCost {
    rng: ChaCha8Rng,
    areas: (usize, usize),
}

impl RandomCost {
    pub fn new(seed: u64, areas: (usize, usize)) -> Self {
        Self {
            rng: ChaCha8Rng::seed_from_u64(seed),
            areas,
        }
    }
}

impl CostSource for RandomCost {
    fn cost(
        &mut self,
        _ctx: &PlanContext<'_>,
        settings: &CostMapSettings,
    ) -> Result<(CostMap, String), String> {
        let (ax, ay) = self.areas;
        let mut map = CostMap::new(settings.steps, ax, ay);
        for k in 1..=settings.steps {
            for n in 1..=ay {
                for m in 1..=ax {
                    map.set(k, m, n, self.rng.random::<f64>());
                }
            }
        }
        Ok((map, String::new()))
    }
}

/// The cost approximator (35)–(41) with the scenario's measure.
pub struct GramianCost {
    pub sensor: Footprint,
    /// `P₃(0)` scale, the prior when the observer's `P₃` at `t₀` is not available.
    pub p3_initial: f64,
}

impl GramianCost {
    /// The cost map's input at a replan: the model, the past samples, the observer's
    /// `P₃(t₀)` and `Ψ`, and `Σ_θ(t₀)⁻¹` (35)–(41).
    pub fn input<'a>(&self, ctx: &PlanContext<'a>) -> CostMapInput<'a> {
        let mut input = CostMapInput::new(ctx.model, ctx.t);
        input.sensor = self.sensor;
        input.samples = ctx.past;
        input.p3 = ctx.prior_p3.map(|m| m.as_ref());
        input.p3_initial = self.p3_initial;
        input.psi = Some(ctx.psi.as_ref());
        input.p3_start = ctx.prior_cov;
        input.theta_information = ctx.prior_theta_information.map(|m| m.as_ref());
        input
    }
}

impl CostSource for GramianCost {
    fn cost(
        &mut self,
        ctx: &PlanContext<'_>,
        settings: &CostMapSettings,
    ) -> Result<(CostMap, String), String> {
        let out = cost_map(settings, &self.input(ctx)).map_err(|e| e.to_string())?;
        let note = match (out.status, out.diagnostics.range) {
            (CostMapStatus::Finite, Some((lo, hi))) => format!("U in [{lo:.3e}, {hi:.3e}]"),
            (CostMapStatus::NonFinite { count }, _) => format!("{count} non-finite costs"),
            _ => String::new(),
        };
        Ok((out.map, note))
    }
}

pub struct Adaptive {
    name: String,
    cost: Box<dyn CostSource>,
    planner: RecedingPlanner,
    settings: CostMapSettings,
    grid: Grid,
    last_start: Vec<Option<Area>>,
}

impl Adaptive {
    pub fn new(
        name: &str,
        cost: Box<dyn CostSource>,
        planner: &PlannerSettings,
        settings: &CostMapSettings,
        grid: Grid,
    ) -> Result<Self, StrategyError> {
        let planner =
            RecedingPlanner::from_settings(planner.clone()).map_err(|e| StrategyError::Setup {
                strategy: name.into(),
                reason: e.within("planner").to_string(),
            })?;
        Ok(Self {
            name: name.into(),
            cost,
            planner,
            settings: settings.clone(),
            grid,
            last_start: Vec::new(),
        })
    }

    /// Side of an area, `D_xy = γ_xy h` (m).
    fn d_xy(&self) -> f64 {
        self.settings.gamma_xy as f64 * self.grid.h
    }

    /// The area whose `D_xy` square contains `q`, indices clamped to the grid (§9).
    pub fn area_of(&self, q: [f64; 2]) -> Area {
        let (ax, ay) = self.settings.areas(&self.grid);
        let d = self.d_xy();
        let idx = |v: f64, max: usize| ((v / d + 0.5).floor().max(1.0) as usize).min(max);
        (idx(q[0], ax), idx(q[1], ay))
    }

    /// Area centre `Q_mn = (D_xy m, D_xy n)`.
    pub fn centre(&self, a: Area) -> [f64; 2] {
        [self.d_xy() * a.0 as f64, self.d_xy() * a.1 as f64]
    }
}

impl Strategy for Adaptive {
    fn name(&self) -> &str {
        &self.name
    }

    fn motion(&self) -> Motion {
        Motion::Tracking
    }

    fn initial_references(
        &mut self,
        uavs: &[UavState],
    ) -> Result<Vec<Arc<dyn Reference>>, StrategyError> {
        // Until the first plan (at t = 0) the reference is the UAV's own straight line,
        // q_ref = q(0) + r(0) t, so χ₁(0) = 0 and the first plan starts from the state.
        uavs.iter()
            .map(|u| {
                let wps = [
                    Waypoint { t: 0.0, q: u.q },
                    Waypoint {
                        t: 1.0,
                        q: [u.q[0] + u.r[0], u.q[1] + u.r[1]],
                    },
                ];
                SplineReference::new(&wps, SplineStart::Velocity(u.r))
                    .map(|s| Arc::new(s) as Arc<dyn Reference>)
                    .map_err(|e| StrategyError::Setup {
                        strategy: self.name.clone(),
                        reason: e.to_string(),
                    })
            })
            .collect()
    }

    fn replan(
        &mut self,
        ctx: &PlanContext<'_>,
        refs: &mut Vec<Arc<dyn Reference>>,
    ) -> Option<PlanEvent> {
        let t = ctx.t;
        let starts: Vec<Area> = refs.iter().map(|r| self.area_of(r.eval(t).q)).collect();
        let previous = if self.last_start.len() == starts.len() {
            self.last_start.clone()
        } else {
            vec![None; starts.len()]
        };
        let t0 = Instant::now();
        let (cost, note) = match self.cost.cost(ctx, &self.settings) {
            Ok(c) => c,
            Err(e) => {
                // No cost map: keep flying the last plan.
                return Some(PlanEvent {
                    note: format!("cost map failed: {e}"),
                    ..Default::default()
                });
            }
        };
        let cost_seconds = t0.elapsed().as_secs_f64();
        let t1 = Instant::now();
        let raw = cost.clone();
        let req = PlanRequest::new(cost, starts.clone()).with_previous(previous);
        let outcome = self.planner.plan(&req);
        let plan_seconds = t1.elapsed().as_secs_f64();
        self.last_start = starts.into_iter().map(Some).collect();
        let dt = self.settings.dt_plan;
        let mut note = note;
        if outcome.source != PlanSource::Solver {
            // Which receding-horizon fallback flies (the status says why).
            note = format!(
                "{note}; flying the {}",
                match outcome.source {
                    PlanSource::PreviousPlan => "shifted previous plan",
                    PlanSource::Fallback => "safe fallback plan",
                    PlanSource::Hold => "hold: no plan keeps separation and no-fly",
                    PlanSource::Solver | PlanSource::None => "last plan",
                }
            );
        }
        if outcome.plans.len() == refs.len() {
            for (i, plan) in outcome.plans.iter().enumerate() {
                let wps: Vec<Waypoint> = plan
                    .iter()
                    .enumerate()
                    .map(|(k, &a)| Waypoint {
                        t: t + dt * (k + 1) as f64,
                        q: self.centre(a),
                    })
                    .collect();
                match SplineReference::replan_from(&*refs[i], t, &wps) {
                    Ok(s) => {
                        refs[i] = Arc::new(SwitchedReference::new(refs[i].clone(), Arc::new(s), t))
                    }
                    Err(e) => note = format!("{note}; UAV {i} keeps its reference: {e}"),
                }
            }
        }
        Some(PlanEvent {
            status: Some(outcome.status.clone()),
            cost_seconds,
            plan_seconds,
            source: Some(outcome.source),
            plans: outcome.plans.clone(),
            note,
            cost: Some(raw),
        })
    }
}
