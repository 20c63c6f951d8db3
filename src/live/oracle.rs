//! **Replay and the time budget.** The fleet planner is exact unless its time budget
//! (`planner.time_limit_s`) strikes; then its plan depends on the machine. Every inner
//! solve is recorded ([`PlanRecord`]). Replay re-plans and compares when the recorded
//! solve was not budget-limited (a mismatch is counted as a divergence and the
//! recorded plan is used), and takes the recorded plan when it was.
use std::collections::VecDeque;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use super::log::PlanRecord;
use crate::planning::{
    planner_for, PlanOutcome, PlanRequest, PlanSource, PlanStatus, Planner, PlannerSettings,
};

/// Recorded solves: written in a live run, read in a replay.
pub struct Oracle {
    replay: Option<VecDeque<PlanRecord>>,
    pub index: usize,
    pub records: Vec<PlanRecord>,
    pub diverged: Vec<usize>,
    pub reused: usize,
}

impl Oracle {
    pub fn new(replay: Option<Vec<PlanRecord>>) -> Self {
        Self {
            replay: replay.map(VecDeque::from),
            index: 0,
            records: Vec::new(),
            diverged: Vec::new(),
            reused: 0,
        }
    }
}

/// The scenario's planner, recording (live) or reusing (replay) its outcomes.
pub struct OraclePlanner {
    inner: Box<dyn Planner + Send>,
    oracle: Arc<Mutex<Oracle>>,
}

impl OraclePlanner {
    pub fn new(settings: &PlannerSettings, oracle: Arc<Mutex<Oracle>>) -> Result<Self, String> {
        Ok(Self {
            inner: planner_for(settings).map_err(|e| e.to_string())?,
            oracle,
        })
    }
}

fn status_of(r: &PlanRecord) -> PlanStatus {
    match r.status.as_str() {
        "optimal" => PlanStatus::Optimal,
        "feasible" => PlanStatus::Feasible {
            gap: f64::from_bits(r.gap_bits.unwrap_or(f64::INFINITY.to_bits())),
        },
        "timed_out" => PlanStatus::TimedOut,
        "infeasible" => PlanStatus::Infeasible,
        "invalid" => PlanStatus::Invalid("recorded".into()),
        _ => PlanStatus::Failed("recorded".into()),
    }
}

impl Planner for OraclePlanner {
    fn plan(&mut self, req: &PlanRequest) -> PlanOutcome {
        let mut o = self.oracle.lock().unwrap_or_else(|e| e.into_inner());
        let k = o.index;
        let recorded = o.replay.as_mut().and_then(|q| {
            while q.front().is_some_and(|r| r.k < k) {
                q.pop_front();
            }
            q.front().filter(|r| r.k == k).cloned()
        });
        if let Some(r) = recorded.as_ref().filter(|r| r.budget_limited) {
            o.reused += 1;
            let mut out = PlanOutcome::without_plan(
                status_of(r),
                crate::planning::Backend::Fleet,
                Duration::ZERO,
            );
            out.plans = r.plans.clone();
            out.source = if out.plans.is_empty() {
                PlanSource::None
            } else {
                PlanSource::Solver
            };
            return out;
        }
        let mut out = self.inner.plan(req);
        if let Some(r) = recorded {
            if r.plans != out.plans || r.status != out.status.name() {
                o.diverged.push(k);
                out.status = status_of(&r);
                out.plans = r.plans;
            }
        }
        let rec = PlanRecord {
            k,
            status: out.status.name().to_string(),
            gap_bits: match out.status {
                PlanStatus::Feasible { gap } => Some(gap.to_bits()),
                _ => None,
            },
            budget_limited: matches!(
                out.status,
                PlanStatus::Feasible { .. } | PlanStatus::TimedOut
            ),
            plans: out.plans.clone(),
        };
        o.records.push(rec);
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::costmap::{Area, CostMap};

    fn request() -> PlanRequest {
        let mut cost = CostMap::new(3, 5, 5);
        for k in 1..=3 {
            for n in 1..=5 {
                for m in 1..=5 {
                    cost.set(k, m, n, (m + 2 * n + k) as f64);
                }
            }
        }
        PlanRequest::new(cost, vec![(3, 3)])
    }

    fn record(budget_limited: bool, plans: Vec<Vec<Area>>) -> PlanRecord {
        PlanRecord {
            k: 0,
            status: if budget_limited {
                "feasible"
            } else {
                "optimal"
            }
            .into(),
            gap_bits: budget_limited.then(|| 0.25f64.to_bits()),
            budget_limited,
            plans,
        }
    }

    #[test]
    fn live_records_every_solve() {
        let oracle = Arc::new(Mutex::new(Oracle::new(None)));
        let mut p = OraclePlanner::new(&PlannerSettings::default(), oracle.clone()).unwrap();
        let out = p.plan(&request());
        let o = oracle.lock().unwrap();
        assert_eq!(o.records.len(), 1);
        assert_eq!(o.records[0].plans, out.plans);
        assert_eq!(o.records[0].status, out.status.name());
    }

    #[test]
    fn replay_reuses_a_budget_limited_plan_and_flags_a_diverging_exact_one() {
        // A plan no solver would return for this map: reused as recorded.
        let odd = vec![vec![(2, 2), (1, 1), (2, 1)]];
        let oracle = Arc::new(Mutex::new(Oracle::new(Some(vec![record(
            true,
            odd.clone(),
        )]))));
        let mut p = OraclePlanner::new(&PlannerSettings::default(), oracle.clone()).unwrap();
        let out = p.plan(&request());
        assert_eq!(out.plans, odd);
        assert_eq!(out.status, PlanStatus::Feasible { gap: 0.25 });
        assert_eq!(oracle.lock().unwrap().reused, 1);
        // Not budget-limited: re-planned, found different, counted, recorded one used.
        let oracle = Arc::new(Mutex::new(Oracle::new(Some(vec![record(
            false,
            odd.clone(),
        )]))));
        let mut p = OraclePlanner::new(&PlannerSettings::default(), oracle.clone()).unwrap();
        let out = p.plan(&request());
        assert_eq!(out.plans, odd);
        assert_eq!(oracle.lock().unwrap().diverged, vec![0]);
    }
}
