//! An observer of the closed loop that records the first non-finite output.
use spillsense::simulation::{Observe, PlanEvent, RunSummary, Snapshot, StepRecord};

/// Records the first non-finite number any output carries.
#[derive(Default)]
pub struct Finite {
    pub bad: Option<String>,
    pub records: usize,
}

impl Finite {
    /// `t`: the time of the output (`NaN` for the summary, which has none).
    fn check(&mut self, what: &str, t: f64, values: impl IntoIterator<Item = f64>) {
        if self.bad.is_none() {
            if let Some(v) = values.into_iter().find(|v| !v.is_finite()) {
                let when = if t.is_nan() {
                    "at the end".to_string()
                } else {
                    format!("at t = {t}")
                };
                self.bad = Some(format!("{what} = {v} {when}"));
            }
        }
    }
}

fn flat(points: &[[f64; 2]]) -> impl Iterator<Item = f64> + '_ {
    points.iter().flatten().copied()
}

impl Observe for Finite {
    fn observe_step(&mut self, r: &StepRecord<'_>) {
        self.records += 1;
        let t = r.t;
        self.check("t", t, [r.t]);
        let Some(truth) = &r.truth else {
            self.bad = Some(format!("a record without truth at t = {t}"));
            return;
        };
        self.check(
            "errors",
            t,
            [
                truth.theta_error,
                truth.concentration_error,
                truth.chi3_error,
                r.plan_seconds,
            ],
        );
        for (what, v) in [
            ("theta_hat", r.theta_hat),
            ("estimate", r.estimate),
            ("variance", r.variance),
            ("concentration", truth.concentration),
            ("chi3", truth.chi3),
            ("theta_std", r.theta_std),
        ] {
            self.check(what, t, v.iter().copied());
        }
        if r.positions.iter().any(Option::is_none) {
            self.bad = Some(format!("a UAV without a position at t = {t}"));
        }
        let positions: Vec<[f64; 2]> = r.positions.iter().flatten().copied().collect();
        self.check("positions", t, flat(&positions));
        self.check("references", t, flat(r.references));
        self.check("sources", t, flat(r.sources));
    }

    fn observe_plan(&mut self, t: f64, e: &PlanEvent) {
        self.check("plan times", t, [e.cost_seconds, e.plan_seconds]);
        if let Some(c) = &e.cost {
            self.check("cost map", t, c.values().iter().copied());
        }
    }

    fn observe_snapshot(&mut self, s: &Snapshot) {
        let t = s.t;
        self.check("snapshot", t, s.chi3_abs.iter().copied());
        self.check("snapshot", t, s.concentration.iter().copied());
        self.check("snapshot", t, s.estimate.iter().copied());
        for p in &s.paths {
            self.check("snapshot paths", t, flat(p));
        }
    }

    fn observe_final(&mut self, s: &RunSummary) {
        let opt = [
            s.theta_error_t100,
            s.theta_error_t300,
            s.concentration_error_t100,
            s.concentration_error_t300,
        ];
        self.check(
            "summary",
            f64::NAN,
            [
                s.theta_error_integral,
                s.concentration_error_integral,
                s.chi3_error_integral,
                s.wall_seconds,
                s.plan_seconds_max,
                s.plan_seconds_mean,
            ]
            .into_iter()
            .chain(opt.into_iter().flatten())
            .chain(s.final_theta_hat.iter().copied()),
        );
    }
}
