//! An observer that keeps what the outputs of `run` and `compare` need: the time
//! series as CSV text, the series for the figures, and the snapshots.
use crate::io::csv_table::record_line;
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
    /// UAVs of the run (a row each per replan in `plans.csv`).
    pub n_uavs: usize,
    /// With a geographic frame the time series also carries `lat_i, lon_i` per UAV.
    pub frame: Option<crate::geo::LocalFrame>,
    /// What `fields.json` holds (field snapshots every `D_t`, θ̂'s σ, source positions).
    pub fields: crate::rundir::FieldLog,
}

impl Collector {
    /// A collector for scenario `s` (geographic columns when it has a `[geo]` frame).
    pub fn for_scenario(s: &crate::scenario::Scenario) -> Self {
        Self {
            frame: s.geo.as_ref().map(|g| g.frame()),
            fields: crate::rundir::FieldLog::for_scenario(s),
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
        let mut h = vec!["t".to_string()];
        h.extend((1..=info.n_theta).map(|i| format!("theta_hat_{i}")));
        h.extend((1..=info.n_theta).map(|i| format!("theta_err_{i}")));
        h.extend(["theta_error_norm", "chi3_norm", "c_error_norm"].map(String::from));
        for i in 1..=info.n_uavs {
            h.extend([
                format!("x_{i}"),
                format!("y_{i}"),
                format!("x_ref_{i}"),
                format!("y_ref_{i}"),
            ]);
            if self.frame.is_some() {
                h.extend([format!("lat_{i}"), format!("lon_{i}")]);
            }
        }
        h.extend(["planner_status", "plan_seconds", "limit_hit"].map(String::from));
        // σ(θ̂ᵢ), g s⁻¹: θ̂ᵢ ± 2 theta_std_i is the 95 % interval under `kalman`.
        h.extend((1..=info.n_theta).map(|i| format!("theta_std_{i}")));
        // λᵢ: how much the data widened the model's σ (1: not at all).
        h.extend((1..=info.n_theta).map(|i| format!("theta_var_factor_{i}")));
        // νᵢ: the effective number of score blocks behind λᵢ (0: none yet).
        h.extend((1..=info.n_theta).map(|i| format!("theta_var_dof_{i}")));
        // The model's own σ(θ̂ᵢ), g s⁻¹: theta_std_i where the score test kept it.
        h.extend((1..=info.n_theta).map(|i| format!("theta_model_std_{i}")));
        self.csv = record_line(&h);
        self.theta_err = vec![Vec::new(); info.n_theta];
        self.plan_log = crate::rundir::plans_header();
        self.n_uavs = info.n_uavs;
        self.fields.init(info);
    }

    /// A row of `timeseries.csv` (a record without truth leaves its error cells empty).
    fn observe_step(&mut self, r: &StepRecord<'_>) {
        let mut f = vec![r.t.to_string()];
        f.extend(r.theta_hat.iter().map(|v| format!("{v:e}")));
        let truth = r.truth.as_ref();
        for (i, b) in r.theta_hat.iter().enumerate() {
            match truth.and_then(|tr| tr.theta.get(i)) {
                Some(a) => {
                    f.push(format!("{:e}", a - b));
                    self.theta_err[i].push((r.t, a - b));
                }
                None => f.push(String::new()),
            }
        }
        match truth {
            Some(tr) => {
                let e = [tr.theta_error, tr.chi3_error, tr.concentration_error];
                f.extend(e.map(|v| format!("{v:e}")));
                self.chi3.push((r.t, tr.chi3_error));
                self.c_err.push((r.t, tr.concentration_error));
            }
            None => f.extend([String::new(), String::new(), String::new()]),
        }
        let cells = |v: Option<[f64; 2]>| v.map(|p| p.map(|x| format!("{x:.3}")));
        for (p, q) in r.positions.iter().zip(r.references) {
            f.extend(cells(*p).unwrap_or_default());
            f.extend(cells(Some(*q)).unwrap_or_default());
            if let (Some(fr), Some(p)) = (&self.frame, p) {
                let (lat, lon) = fr.to_geodetic(*p);
                f.extend([format!("{lat:.8}"), format!("{lon:.8}")]);
            } else if self.frame.is_some() {
                f.extend([String::new(), String::new()]);
            }
        }
        f.extend([
            status_name(r.plan_status),
            format!("{:.4}", r.plan_seconds),
            (r.limit_hit as u8).to_string(),
        ]);
        f.extend(r.theta_std.iter().map(|v| format!("{v:e}")));
        f.extend(r.theta_variance_factor.iter().map(|v| format!("{v:e}")));
        f.extend(r.theta_variance_dof.iter().map(|v| format!("{v:e}")));
        f.extend(r.theta_model_std.iter().map(|v| format!("{v:e}")));
        self.csv.push_str(&record_line(&f));
        self.fields.step(r);
    }

    fn observe_plan(&mut self, t: f64, ev: &crate::simulation::PlanEvent) {
        if let Some(c) = &ev.cost {
            self.cost_maps.push((t, c.clone()));
        }
        let status = status_name(ev.status.as_ref());
        let row = crate::rundir::PlanRow::of_event(t, ev, status, true);
        self.plan_log
            .push_str(&crate::rundir::plan_lines(&row, self.n_uavs));
    }

    fn observe_snapshot(&mut self, snap: &Snapshot) {
        self.snapshots.push(snap.clone());
    }
}
