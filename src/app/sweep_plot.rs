//! The sweep's box plots `box_<metric>.png`.
use std::collections::BTreeMap;
use std::path::Path;

use super::sweep_rows::SweepRow;
use crate::report::boxplot::{self, BoxPlot};
use crate::simulation::Metric;

/// One horizontal box per strategy (see [`boxplot`]).
pub(crate) fn box_plot(
    scenario: &str,
    metric: Metric,
    rows: &[SweepRow],
    path: &Path,
) -> Result<(), String> {
    let mut by: BTreeMap<&str, Vec<f64>> = BTreeMap::new();
    for r in rows {
        if let Some(x) = r.metric(metric) {
            by.entry(&r.strategy).or_default().push(x);
        }
    }
    let plot = BoxPlot {
        title: format!("{scenario}: {} over {} runs", metric.name(), rows.len()),
        x_title: metric.title(),
        rows: by.into_iter().map(|(k, v)| (k.to_string(), v)).collect(),
    };
    boxplot::render(&plot, path)
}
