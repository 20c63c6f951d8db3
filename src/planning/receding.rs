//! Receding-horizon driver (§8: replan every `D_t`, execute the first step): always
//! returns a flyable plan.
//!
//! On each call the last returned plan, shifted by one step (its step 2 becomes step
//! 1) and completed by one cheapest legal step, is offered to the solver as a warm
//! start. If the solve yields no plan (infeasible, timed out, solver error, refused),
//! the shifted plan is returned instead when it still satisfies every constraint of
//! the new request (`source = PreviousPlan`), else [`fallback_plan`]
//! (`source = Fallback`, or `Hold` when no plan keeps separation and no-fly). The
//! status always records what the solver said.
use super::check::check_plan;
use super::fallback::{complete_plan, fallback_plan};
use super::grid::plan_cost;
use super::outcome::{PlanOutcome, PlanSource};
use super::request::PlanRequest;
use super::settings::PlannerSettings;
use super::{planner_for, Planner};
use crate::costmap::Area;
use crate::field_error::FieldError;

/// Wraps a planner; keeps the last plan it returned.
pub struct RecedingPlanner<P: Planner = Box<dyn Planner + Send>> {
    inner: P,
    settings: PlannerSettings,
    last: Option<Vec<Vec<Area>>>,
}

impl RecedingPlanner {
    /// The planner `settings.backend` selects, wrapped.
    pub fn from_settings(settings: PlannerSettings) -> Result<Self, FieldError> {
        let inner = planner_for(&settings)?;
        Ok(Self::new(inner, settings))
    }
}

impl<P: Planner> RecedingPlanner<P> {
    /// `settings` must be the constraint settings `inner` plans with.
    pub fn new(inner: P, settings: PlannerSettings) -> Self {
        Self {
            inner,
            settings,
            last: None,
        }
    }

    /// The plan returned by the last call.
    pub fn last_plan(&self) -> Option<&[Vec<Area>]> {
        self.last.as_deref()
    }

    /// Forget the last plan (e.g. after the UAVs were repositioned).
    pub fn reset(&mut self) {
        self.last = None;
    }

    /// The last plan shifted to start at the request's current areas and completed to
    /// the horizon, if that is a legal plan for `req`.
    fn shifted(&self, req: &PlanRequest) -> Option<Vec<Vec<Area>>> {
        let last = self.last.as_ref()?;
        if last.len() != req.uavs() || req.validate().is_err() {
            return None;
        }
        let mut remainder = Vec::with_capacity(last.len());
        for (plan, &start) in last.iter().zip(&req.starts) {
            if plan.first() != Some(&start) {
                return None;
            }
            remainder.push(plan[1..].to_vec());
        }
        let plans = complete_plan(req, &self.settings, &remainder)?;
        check_plan(req, &self.settings, &plans).ok().map(|()| plans)
    }
}

impl<P: Planner> Planner for RecedingPlanner<P> {
    fn plan(&mut self, req: &PlanRequest) -> PlanOutcome {
        let shifted = self.shifted(req);
        let mut out = if req.hint.is_none() && shifted.is_some() {
            let mut with_hint = req.clone();
            with_hint.hint = shifted.clone();
            self.inner.plan(&with_hint)
        } else {
            self.inner.plan(req)
        };
        if !(out.status.has_plan() && out.plans.len() == req.uavs()) {
            let (plans, source) = match shifted {
                Some(p) => (p, PlanSource::PreviousPlan),
                None => fallback_plan(req, &self.settings),
            };
            let fits = req.validate().is_ok() && plans.iter().all(|p| p.len() == req.horizon());
            out.objective = fits.then(|| plan_cost(&req.cost.normalized(), &plans));
            out.raw_objective = fits.then(|| plan_cost(&req.cost, &plans));
            out.plans = plans;
            out.source = source;
        }
        self.last = Some(out.plans.clone()).filter(|p| !p.is_empty());
        out
    }
}
