//! Line charts of time series (Figs 2 and 3), PNG or SVG by extension, with one or
//! more panels stacked vertically.
//!
//! Layout, top to bottom: the title, one legend for all panels (outside every
//! plotting area, so it never hides a curve), the panels, each with its y ticks and
//! y title on the left and its x ticks below, and the common x title at the bottom.
//! Ticks follow [`super::ticks`]; the right margin grows until the last x label fits.
use std::path::Path;

use plotters::prelude::*;

use super::axis::{self, Axis, Scale, Side, TICK, TICK_GAP, TICK_SIZE, TITLE_SIZE};
use super::figure::{self, Canvas, Drawn, Figure};
use super::layout::{self, legend_rows, line_height, Layout, Legend, Rect, Role};
use super::ticks;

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

const WIDTH: u32 = 900;
const PAD: i32 = 10;
const TITLE_PX: f64 = 20.0;
const LEGEND_PX: f64 = 14.0;

/// Write the chart to `path` (`.png` or `.svg`), atomically.
pub fn render(chart: &LineChart<'_>, path: &Path) -> Result<(), String> {
    figure::render(chart, path)
}

/// Where one panel's data go.
struct PanelGeom {
    plot: Rect,
    x: Axis,
    y: Axis,
}

/// The layout and what drawing needs beyond it.
struct Geometry {
    layout: Layout,
    panels: Vec<PanelGeom>,
    legend: Legend,
}

/// `(x0, x1, y0, y1)` of a panel's drawable points, widened to a drawable range: a
/// linear y range gets 5 % padding, a log one whole decades.
fn ranges(panel: &Panel<'_>) -> (f64, f64, f64, f64) {
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for &(x, y) in panel.series.iter().flat_map(|s| s.points.iter()) {
        if drawable(panel.log_y, x, y) {
            x0 = x0.min(x);
            x1 = x1.max(x);
            y0 = y0.min(y);
            y1 = y1.max(y);
        }
    }
    if !x0.is_finite() {
        (x0, x1, y0, y1) = (0.0, 1.0, if panel.log_y { 0.1 } else { 0.0 }, 1.0);
    }
    if x1 <= x0 {
        x1 = x0 + 1.0;
    }
    if panel.log_y {
        let (a, b) = ticks::decade_range(y0, y1);
        return (x0, x1, a, b);
    }
    if y1 <= y0 {
        let d = if y0 == 0.0 { 1.0 } else { 0.5 * y0.abs() };
        (y0, y1) = (y0 - d, y1 + d);
    }
    let pad = 0.05 * (y1 - y0);
    (x0, x1, y0 - pad, y1 + pad)
}

fn drawable(log_y: bool, x: f64, y: f64) -> bool {
    x.is_finite() && y.is_finite() && (!log_y || y > 0.0)
}

impl LineChart<'_> {
    fn height(&self) -> u32 {
        60 + 320 * self.panels.len().max(1) as u32
    }

    /// Legend entries: each distinct series label once, in first-seen order.
    fn entries(&self) -> Vec<(String, RGBColor)> {
        let mut out: Vec<(String, RGBColor)> = Vec::new();
        for s in self.panels.iter().flat_map(|p| p.series.iter()) {
            if !s.label.is_empty() && !out.iter().any(|(l, _)| *l == s.label) {
                out.push((s.label.clone(), s.color));
            }
        }
        out
    }

    fn geometry(&self) -> Geometry {
        let (w, h) = (WIDTH as i32, self.height() as i32);
        let mut labels = Vec::new();
        let mut top = layout::title_row(&mut labels, &self.title, TITLE_PX, (w, PAD), PAD, 6);
        let legend = legend_rows(&self.entries(), None, LEGEND_PX, w / 2, w - 2 * PAD, top);
        if !legend.labels.is_empty() {
            top = legend.bbox.y1 + 8;
            labels.extend(legend.labels.iter().cloned());
        }
        let x_title_top = h - PAD - line_height(TITLE_SIZE);
        let n = self.panels.len().max(1) as i32;
        let band = (x_title_top - 4 - top) / n;
        let tick_h = line_height(TICK_SIZE);
        // Vertical extent of each plot, then its y ticks (they set the left margin).
        let bands: Vec<(i32, i32)> = (0..n)
            .map(|i| {
                let b0 = top + i * band;
                (
                    b0 + tick_h / 2 + 2,
                    b0 + band - (TICK + TICK_GAP + tick_h + 6),
                )
            })
            .collect();
        let data: Vec<_> = self.panels.iter().map(ranges).collect();
        let y_ticks: Vec<ticks::Ticks> = self
            .panels
            .iter()
            .zip(&data)
            .zip(&bands)
            .map(|((p, r), (y0, y1))| axis::fit_ticks(r.2, r.3, p.log_y, y1 - y0, Side::Left, 40))
            .collect();
        let widest = y_ticks.iter().map(axis::widest).max().unwrap_or(0);
        let left = PAD + line_height(TITLE_SIZE) + 8 + widest + TICK + TICK_GAP;
        let mut right = w - PAD - 4;
        let mut panels = Vec::new();
        // The right margin grows until the last x label of every panel fits.
        for _ in 0..4 {
            panels.clear();
            let mut overflow = 0;
            for (i, ((p, r), (y0, y1))) in self.panels.iter().zip(&data).zip(&bands).enumerate() {
                let plot = Rect::new(left, *y0, right, *y1);
                let xt = axis::fit_ticks(r.0, r.1, false, plot.width(), Side::Bottom, 90);
                let x = Axis {
                    scale: Scale::x(r.0, r.1, false, plot),
                    ticks: xt,
                    side: Side::Bottom,
                };
                let y = Axis {
                    scale: Scale::y(r.2, r.3, p.log_y, plot),
                    ticks: y_ticks[i].clone(),
                    side: Side::Left,
                };
                for l in axis::tick_labels(&x.ticks, &x.scale, Side::Bottom, plot.y1, 0) {
                    overflow = overflow.max(l.bbox.x1 - (w - PAD));
                }
                panels.push(PanelGeom { plot, x, y });
            }
            if overflow <= 0 {
                break;
            }
            right -= overflow;
        }
        for (i, (g, p)) in panels.iter().zip(&self.panels).enumerate() {
            labels.extend(axis::tick_labels(
                &g.y.ticks,
                &g.y.scale,
                Side::Left,
                g.plot.x0,
                2 * i,
            ));
            labels.extend(axis::tick_labels(
                &g.x.ticks,
                &g.x.scale,
                Side::Bottom,
                g.plot.y1,
                2 * i + 1,
            ));
            labels.push(axis::upward_title(
                &g.y.ticks.title(&p.y_label),
                PAD,
                g.plot,
            ));
        }
        if let Some(last) = panels.last() {
            let x_title = panels[0].x.ticks.title(&self.x_label);
            let centre = (last.plot.x0 + last.plot.x1) / 2;
            labels.push(axis::x_title(&x_title, centre, x_title_top));
        }
        let layout = Layout {
            width: WIDTH,
            height: self.height(),
            labels,
            plots: panels.iter().map(|p| p.plot).collect(),
            bars: Vec::new(),
            legends: legend.boxes(),
        };
        Geometry {
            layout,
            panels,
            legend,
        }
    }
}

impl Figure for LineChart<'_> {
    fn layout(&self) -> Layout {
        self.geometry().layout
    }

    fn draw<DB: DrawingBackend>(&self, root: &Canvas<DB>, layout: &Layout) -> Drawn<DB> {
        let g = self.geometry();
        for (pg, panel) in g.panels.iter().zip(&self.panels) {
            axis::draw_grid(root, pg.plot, &[&pg.x, &pg.y])?;
            for s in &panel.series {
                for run in runs(s.points, panel.log_y) {
                    let pts: Vec<(i32, i32)> = run
                        .iter()
                        .map(|&(x, y)| (pg.x.scale.px(x), pg.y.scale.px(y)))
                        .collect();
                    root.draw(&PathElement::new(pts, s.color.stroke_width(2)))?;
                }
            }
            axis::draw_frame(root, pg.plot, &[&pg.x, &pg.y])?;
        }
        g.legend.draw(root)?;
        for l in layout.labels.iter().filter(|l| l.role != Role::Legend) {
            l.draw(root)?;
        }
        Ok(())
    }
}

/// The stretches of drawable points (a non-finite or, on a log axis, non-positive
/// value breaks the line).
fn runs(points: &[(f64, f64)], log_y: bool) -> Vec<Vec<(f64, f64)>> {
    let mut out = vec![Vec::new()];
    for &(x, y) in points {
        if drawable(log_y, x, y) {
            if let Some(run) = out.last_mut() {
                run.push((x, y));
            }
        } else if out.last().is_some_and(|r| !r.is_empty()) {
            out.push(Vec::new());
        }
    }
    out.retain(|r| !r.is_empty());
    out
}
