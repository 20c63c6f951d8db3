//! The sweep's box plots `box_<metric>.png`.
use std::collections::BTreeMap;
use std::path::Path;

use plotters::prelude::*;

use super::sweep_rows::SweepRow;
use crate::report::render_atomic;

/// One horizontal box per strategy: quartiles, whiskers at the 1.5 IQR fences
/// (plotters' `Quartiles`).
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
    let labels: Vec<String> = by.keys().map(|k| k.to_string()).collect();
    let quart: Vec<Quartiles> = by.values().map(|xs| Quartiles::new(xs)).collect();
    let (lo, hi) = by
        .values()
        .flatten()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        });
    let (lo, hi) = if lo.is_finite() { (lo, hi) } else { (0.0, 1.0) };
    let pad = ((hi - lo) * 0.05).max(hi.abs() * 1e-3).max(1e-12);
    let (x0, x1) = ((lo - pad) as f32, (hi + pad) as f32);
    let height = 120 + 40 * labels.len().max(1) as u32;
    render_atomic(path, |tmp| -> Result<(), String> {
        let root = BitMapBackend::new(tmp, (1000, height)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let mut chart = ChartBuilder::on(&root)
            .caption(
                format!("{scenario}: {metric} over {} runs", rows.len()),
                ("sans-serif", 20),
            )
            .margin(15)
            .x_label_area_size(40)
            .y_label_area_size(260)
            .build_cartesian_2d(x0..x1, labels[..].into_segmented())
            .map_err(|e| e.to_string())?;
        chart
            .configure_mesh()
            .x_desc(metric)
            .y_labels(labels.len().max(1))
            .y_label_formatter(&|v| match v {
                SegmentValue::CenterOf(l) | SegmentValue::Exact(l) => l.to_string(),
                SegmentValue::Last => String::new(),
            })
            .light_line_style(WHITE)
            .draw()
            .map_err(|e| e.to_string())?;
        chart
            .draw_series(labels.iter().zip(&quart).map(|(l, q)| {
                Boxplot::new_horizontal(SegmentValue::CenterOf(l), q)
                    .width(20)
                    .style(RGBColor(31, 119, 180))
            }))
            .map_err(|e| e.to_string())?;
        root.present().map_err(|e| e.to_string())
    })
}
