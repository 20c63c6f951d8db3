//! Hooks on the closed loop (after argmin's `Observe`): CSV writers, progress bars and
//! snapshot plots attach here, so the loop itself never prints or writes.
use super::record::{RunInfo, RunSummary, Snapshot, StepRecord};
use super::strategy::PlanEvent;

pub trait Observe {
    fn observe_init(&mut self, _info: &RunInfo) {}
    /// Every `record_dt` (and at `t = 0`).
    fn observe_step(&mut self, _rec: &StepRecord<'_>) {}
    fn observe_plan(&mut self, _t: f64, _event: &PlanEvent) {}
    fn observe_snapshot(&mut self, _snap: &Snapshot) {}
    fn observe_final(&mut self, _summary: &RunSummary) {}
}

/// Advances a progress bar by simulated seconds.
pub struct ProgressObserver {
    pub bar: indicatif::ProgressBar,
}

impl Observe for ProgressObserver {
    fn observe_step(&mut self, rec: &StepRecord<'_>) {
        self.bar.set_position(rec.t.max(0.0) as u64);
    }
}
