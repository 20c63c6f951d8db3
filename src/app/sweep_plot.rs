//! The sweep's box plots `box_<metric>.png`.
use std::collections::BTreeMap;
use std::path::Path;

use super::sweep_rows::SweepRow;
use crate::report::boxplot::{self, BoxPlot};

/// The quantity and unit of a metric, for the axis title (the metric's name when it
/// is not one of the summary's). The concentration's unit is the scenario's (`g` or
/// `g m⁻²`), so those metrics name it as "unit of c". The estimate is written out,
/// as in Fig. 2: plotters cannot place the combining hat of θ̂.
pub(crate) fn metric_title(metric: &str) -> String {
    match metric {
        "theta_error_integral" => "∫‖θ − estimate‖₂ dt (g)".into(),
        "concentration_error_integral" => "∫‖c − ĉ‖₂ dt (unit of c × s)".into(),
        "chi3_error_integral" => "∫‖χ₃‖₂ dt (unit of c × s)".into(),
        "theta_error_t100" | "theta_error_t300" => {
            format!(
                "‖θ − estimate‖₂ at t = {} s (g/s)",
                &metric[metric.len() - 3..]
            )
        }
        "concentration_error_t100" | "concentration_error_t300" => {
            format!(
                "‖c − ĉ‖₂ at t = {} s (unit of c)",
                &metric[metric.len() - 3..]
            )
        }
        other => other.to_string(),
    }
}

/// One horizontal box per strategy (see [`boxplot`]).
pub(crate) fn box_plot(
    scenario: &str,
    metric: &str,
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
        title: format!("{scenario}: {metric} over {} runs", rows.len()),
        x_title: metric_title(metric),
        rows: by.into_iter().map(|(k, v)| (k.to_string(), v)).collect(),
    };
    boxplot::render(&plot, path)
}
