//! Line charts of time series (Figs 2 and 3), PNG or SVG by extension, with one or
//! more panels stacked vertically.
use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::atomic::render_atomic;

pub struct Series<'a> {
    pub label: String,
    pub points: &'a [(f64, f64)],
    pub color: RGBColor,
}

pub struct Panel<'a> {
    pub y_label: String,
    pub series: Vec<Series<'a>>,
    /// Logarithmic y axis (values ≤ 0 are dropped).
    pub log_y: bool,
}

pub struct LineChart<'a> {
    pub title: String,
    pub x_label: String,
    pub panels: Vec<Panel<'a>>,
}

pub const PALETTE: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(23, 190, 207),
];

pub fn render(chart: &LineChart<'_>, path: &Path) -> Result<(), String> {
    let svg = path.extension().and_then(|e| e.to_str()) == Some("svg");
    let h = 60 + 320 * chart.panels.len() as u32;
    render_atomic(path, |tmp| -> Result<(), String> {
        if svg {
            let root = SVGBackend::new(tmp, (900, h)).into_drawing_area();
            draw(chart, &root).map_err(|e| e.to_string())?;
            root.present().map_err(|e| e.to_string())
        } else {
            let root = BitMapBackend::new(tmp, (900, h)).into_drawing_area();
            draw(chart, &root).map_err(|e| e.to_string())?;
            root.present().map_err(|e| e.to_string())
        }
    })
}

fn draw<DB: DrawingBackend>(
    c: &LineChart<'_>,
    root: &DrawingArea<DB, Shift>,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    root.fill(&WHITE)?;
    let root = root.titled(&c.title, ("sans-serif", 22))?;
    let areas = root.split_evenly((c.panels.len().max(1), 1));
    for (panel, area) in c.panels.iter().zip(areas) {
        let pts = panel.series.iter().flat_map(|s| s.points.iter());
        let (mut x0, mut x1, mut y0, mut y1) = (
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        );
        for &(x, y) in pts {
            if !x.is_finite() || !y.is_finite() || (panel.log_y && y <= 0.0) {
                continue;
            }
            x0 = x0.min(x);
            x1 = x1.max(x);
            y0 = y0.min(y);
            y1 = y1.max(y);
        }
        if !x0.is_finite() {
            (x0, x1, y0, y1) = (0.0, 1.0, if panel.log_y { 1e-6 } else { 0.0 }, 1.0);
        }
        if x1 <= x0 {
            x1 = x0 + 1.0;
        }
        if y1 <= y0 {
            y1 = y0
                + if panel.log_y {
                    y0.abs().max(1e-12)
                } else {
                    1.0
                };
        }
        let mut b = ChartBuilder::on(&area);
        b.margin(12).x_label_area_size(40).y_label_area_size(80);
        if panel.log_y {
            let mut ch = b.build_cartesian_2d(x0..x1, (y0..y1).log_scale())?;
            ch.configure_mesh()
                .x_desc(&c.x_label)
                .y_desc(&panel.y_label)
                .y_label_formatter(&|v| super::heatmap::short_number(*v))
                .draw()?;
            for s in &panel.series {
                let color = s.color;
                ch.draw_series(LineSeries::new(
                    s.points.iter().copied().filter(|p| p.1 > 0.0),
                    color.stroke_width(2),
                ))?
                .label(s.label.clone())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                });
            }
            ch.configure_series_labels()
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .draw()?;
        } else {
            let pad = 0.05 * (y1 - y0);
            let mut ch = b.build_cartesian_2d(x0..x1, (y0 - pad)..(y1 + pad))?;
            ch.configure_mesh()
                .x_desc(&c.x_label)
                .y_desc(&panel.y_label)
                .y_label_formatter(&|v| super::heatmap::short_number(*v))
                .draw()?;
            for s in &panel.series {
                let color = s.color;
                ch.draw_series(LineSeries::new(
                    s.points.iter().copied(),
                    color.stroke_width(2),
                ))?
                .label(s.label.clone())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                });
            }
            ch.configure_series_labels()
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .draw()?;
        }
    }
    Ok(())
}
