//! An observer that keeps what the outputs of `run` and `compare` need: the time
//! series as CSV text, the series for the figures, and the snapshots.
use std::fmt::Write as _;

use crate::planning::PlanStatus;
use crate::simulation::{Observe, RunInfo, Snapshot, StepRecord};

#[derive(Default)]
pub struct Collector {
    pub csv: String,
    /// `(t, θ_i − θ̂_i)` per source.
    pub theta_err: Vec<Vec<(f64, f64)>>,
    pub chi3: Vec<(f64, f64)>,
    pub c_err: Vec<(f64, f64)>,
    pub snapshots: Vec<Snapshot>,
    pub plan_log: String,
    /// The raw cost map of every plan, with its time.
    pub cost_maps: Vec<(f64, crate::costmap::CostMap)>,
    /// With a geographic frame the time series also carries `lat_i, lon_i` per UAV.
    pub frame: Option<crate::geo::LocalFrame>,
}

impl Collector {
    /// A collector for scenario `s` (geographic columns when it has a `[geo]` frame).
    pub fn for_scenario(s: &crate::scenario::Scenario) -> Self {
        Self {
            frame: s.geo.as_ref().map(|g| g.frame()),
            ..Self::default()
        }
    }
}

pub fn status_name(s: Option<&PlanStatus>) -> String {
    match s {
        None => String::new(),
        Some(PlanStatus::Optimal) => "optimal".into(),
        Some(PlanStatus::Feasible { gap }) => format!("feasible(gap={gap:.2e})"),
        Some(PlanStatus::TimedOut) => "timed_out".into(),
        Some(PlanStatus::Infeasible) => "infeasible".into(),
        Some(PlanStatus::Invalid(_)) => "invalid".into(),
        Some(PlanStatus::Failed(_)) => "failed".into(),
    }
}

impl Observe for Collector {
    fn observe_init(&mut self, info: &RunInfo) {
        let mut h = String::from("t");
        for i in 1..=info.n_theta {
            let _ = write!(h, ",theta_hat_{i}");
        }
        for i in 1..=info.n_theta {
            let _ = write!(h, ",theta_err_{i}");
        }
        h.push_str(",theta_error_norm,chi3_norm,c_error_norm");
        for i in 1..=info.n_uavs {
            let _ = write!(h, ",x_{i},y_{i},x_ref_{i},y_ref_{i}");
            if self.frame.is_some() {
                let _ = write!(h, ",lat_{i},lon_{i}");
            }
        }
        h.push_str(",planner_status,plan_seconds,limit_hit\n");
        self.csv = h;
        self.theta_err = vec![Vec::new(); info.n_theta];
        self.plan_log = String::from("t,status,cost_seconds,plan_seconds,plans,note\n");
    }

    fn observe_step(&mut self, r: &StepRecord<'_>) {
        let _ = write!(self.csv, "{}", r.t);
        for v in r.theta_hat {
            let _ = write!(self.csv, ",{v:e}");
        }
        for (i, (a, b)) in r.theta.iter().zip(r.theta_hat).enumerate() {
            let _ = write!(self.csv, ",{:e}", a - b);
            self.theta_err[i].push((r.t, a - b));
        }
        let _ = write!(
            self.csv,
            ",{:e},{:e},{:e}",
            r.theta_error, r.chi3_error, r.concentration_error
        );
        for (p, q) in r.positions.iter().zip(r.references) {
            let _ = write!(self.csv, ",{:.3},{:.3},{:.3},{:.3}", p[0], p[1], q[0], q[1]);
            if let Some(f) = &self.frame {
                let (lat, lon) = f.to_geodetic(*p);
                let _ = write!(self.csv, ",{lat:.8},{lon:.8}");
            }
        }
        let _ = writeln!(
            self.csv,
            ",{},{:.4},{}",
            status_name(r.plan_status),
            r.plan_seconds,
            r.limit_hit as u8
        );
        self.chi3.push((r.t, r.chi3_error));
        self.c_err.push((r.t, r.concentration_error));
    }

    fn observe_plan(&mut self, t: f64, ev: &crate::simulation::PlanEvent) {
        if let Some(c) = &ev.cost {
            self.cost_maps.push((t, c.clone()));
        }
        let plans: Vec<String> = ev
            .plans
            .iter()
            .map(|p| {
                p.iter()
                    .map(|a| format!("{}:{}", a.0, a.1))
                    .collect::<Vec<_>>()
                    .join(" ")
            })
            .collect();
        let _ = writeln!(
            self.plan_log,
            "{t},{},{:.4},{:.4},{},\"{}\"",
            status_name(ev.status.as_ref()),
            ev.cost_seconds,
            ev.plan_seconds,
            plans.join(" | "),
            ev.note.replace('"', "'")
        );
    }

    fn observe_snapshot(&mut self, snap: &Snapshot) {
        self.snapshots.push(snap.clone());
    }
}
