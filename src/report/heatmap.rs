//! Heat maps of a field on the grid's interior nodes, with paths drawn over them
//! (source tracks, UAV paths). PNG or SVG by the file's extension.
use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::atomic::render_atomic;
use crate::grid::Grid;

/// A path drawn over the map, in metres.
pub struct Overlay<'a> {
    pub label: String,
    pub points: &'a [[f64; 2]],
    pub color: RGBColor,
    /// Mark the last point (the current position).
    pub mark_end: bool,
}

/// What to draw.
pub struct HeatMap<'a> {
    pub title: String,
    pub grid: Grid,
    /// One value per interior node, natural ordering.
    pub values: &'a [f64],
    /// Colour range; `None`: the values' own range.
    pub range: Option<(f64, f64)>,
    pub unit: String,
    pub overlays: Vec<Overlay<'a>>,
}

/// Render to `path` (`.png` or `.svg`), atomically.
pub fn render(map: &HeatMap<'_>, path: &Path) -> Result<(), String> {
    let svg = path.extension().and_then(|e| e.to_str()) == Some("svg");
    render_atomic(path, |tmp| -> Result<(), String> {
        if svg {
            let root = SVGBackend::new(tmp, (760, 640)).into_drawing_area();
            draw(map, &root).map_err(|e| e.to_string())?;
            root.present().map_err(|e| e.to_string())
        } else {
            let root = BitMapBackend::new(tmp, (760, 640)).into_drawing_area();
            draw(map, &root).map_err(|e| e.to_string())?;
            root.present().map_err(|e| e.to_string())
        }
    })
}

fn color_of(v: f64, lo: f64, hi: f64) -> RGBColor {
    let f = if hi > lo {
        ((v - lo) / (hi - lo)).clamp(0.0, 1.0)
    } else {
        0.0
    };
    ViridisRGB::get_color(f)
}

fn draw<DB: DrawingBackend>(
    map: &HeatMap<'_>,
    root: &DrawingArea<DB, Shift>,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    root.fill(&WHITE)?;
    let (main, bar) = root.split_horizontally(630);
    let [lx, ly] = map.grid.extent();
    let (lo, hi) = map.range.unwrap_or_else(|| {
        let lo = map
            .values
            .iter()
            .copied()
            .filter(|v| v.is_finite())
            .fold(f64::INFINITY, f64::min);
        let hi = map
            .values
            .iter()
            .copied()
            .filter(|v| v.is_finite())
            .fold(f64::NEG_INFINITY, f64::max);
        if lo.is_finite() {
            (lo, hi)
        } else {
            (0.0, 1.0)
        }
    });
    let mut chart = ChartBuilder::on(&main)
        .caption(&map.title, ("sans-serif", 20))
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(50)
        .build_cartesian_2d(0.0..lx, 0.0..ly)?;
    chart
        .configure_mesh()
        .x_desc("east x (m)")
        .y_desc("north y (m)")
        .disable_mesh()
        .draw()?;
    let h = map.grid.h;
    chart.draw_series(map.values.iter().enumerate().map(|(i, &v)| {
        let (m, n) = map.grid.node_of(i);
        let [x, y] = map.grid.node(m, n);
        Rectangle::new(
            [(x - h / 2.0, y - h / 2.0), (x + h / 2.0, y + h / 2.0)],
            color_of(v, lo, hi).filled(),
        )
    }))?;
    for o in &map.overlays {
        let pts: Vec<(f64, f64)> = o.points.iter().map(|p| (p[0], p[1])).collect();
        let color = o.color;
        chart
            .draw_series(LineSeries::new(pts.iter().copied(), color.stroke_width(2)))?
            .label(o.label.clone())
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
            });
        if o.mark_end {
            if let Some(&last) = pts.last() {
                chart.draw_series(std::iter::once(Circle::new(last, 5, color.filled())))?;
            }
        }
    }
    if !map.overlays.is_empty() {
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()?;
    }
    // Colour bar.
    let mut cb = ChartBuilder::on(&bar)
        .margin_top(40)
        .margin_bottom(50)
        .margin_right(35)
        .y_label_area_size(70)
        .caption(&map.unit, ("sans-serif", 14))
        .build_cartesian_2d(0.0..1.0, lo..(if hi > lo { hi } else { lo + 1.0 }))?;
    cb.configure_mesh()
        .disable_x_axis()
        .disable_mesh()
        .y_labels(6)
        .y_label_style(("sans-serif", 13))
        .y_label_formatter(&|v| short_number(*v))
        .draw()?;
    let steps = 100;
    let span = if hi > lo { hi - lo } else { 1.0 };
    cb.draw_series((0..steps).map(|k| {
        let a = lo + span * k as f64 / steps as f64;
        let b = lo + span * (k + 1) as f64 / steps as f64;
        Rectangle::new(
            [(0.0, a), (1.0, b)],
            color_of(0.5 * (a + b), lo, lo + span).filled(),
        )
    }))?;
    Ok(())
}

/// A number short enough for an axis label.
pub fn short_number(v: f64) -> String {
    if v == 0.0 {
        "0".into()
    } else if v.abs() < 1e-2 || v.abs() >= 1e4 {
        format!("{v:.1e}")
    } else {
        format!("{v:.3}")
    }
}
