//! Heat maps of a field on the grid's interior nodes, with paths drawn over them
//! (source tracks, UAV paths). PNG or SVG by the file's extension.
//!
//! Layout: the title; the legend of the paths in a row under it, outside the map (a
//! map has data everywhere, so no corner of it is free); the map at equal scale in x
//! and y with its ticks and titles; the colour bar right of it, as high as the map,
//! with its tick labels right of the bar and its title right of those.
use std::path::Path;

use plotters::prelude::*;

use super::axis::{self, Axis, Scale, Side, TICK, TICK_GAP, TICK_SIZE, TITLE_SIZE};
use super::colourbar::{self, Bar, ColourScale};
use super::figure::{self, Canvas, Drawn, Figure};
use super::layout::{self, legend_rows, line_height, Layout, Legend, Rect, Role};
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
    /// The colour bar's title: the quantity and its unit.
    pub unit: String,
    pub overlays: Vec<Overlay<'a>>,
}

/// Render to `path` (`.png` or `.svg`), atomically.
pub fn render(map: &HeatMap<'_>, path: &Path) -> Result<(), String> {
    figure::render(&map.field(), path)
}

impl<'a> HeatMap<'a> {
    /// The general field plot this map is: one cell of side `h` per interior node,
    /// over the whole domain, 760 × 640 px.
    pub fn field(&self) -> FieldPlot<'a> {
        let g = self.grid;
        let h = g.h;
        let [lx, ly] = g.extent();
        let cells = self
            .values
            .iter()
            .enumerate()
            .map(|(i, &v)| {
                let (m, n) = g.node_of(i);
                let [x, y] = g.node(m, n);
                Cell {
                    x: (x - h / 2.0, x + h / 2.0),
                    y: (y - h / 2.0, y + h / 2.0),
                    value: v,
                }
            })
            .collect();
        let scale = match self.range {
            Some((lo, hi)) => ColourScale::linear(lo, hi),
            None => ColourScale::linear_over(self.values),
        };
        FieldPlot {
            size: (760, 640),
            title: self.title.clone(),
            x_title: "east x (m)".into(),
            y_title: "north y (m)".into(),
            x_range: (0.0, lx),
            y_range: (0.0, ly),
            cells,
            scale,
            bar_title: self.unit.clone(),
            overlays: self
                .overlays
                .iter()
                .map(|o| Overlay {
                    label: o.label.clone(),
                    points: o.points,
                    color: o.color,
                    mark_end: o.mark_end,
                })
                .collect(),
        }
    }
}

/// One coloured rectangle of a field, in data units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cell {
    pub x: (f64, f64),
    pub y: (f64, f64),
    pub value: f64,
}

/// A field drawn as coloured cells, with a colour bar and paths over it.
pub struct FieldPlot<'a> {
    pub size: (u32, u32),
    pub title: String,
    pub x_title: String,
    pub y_title: String,
    pub x_range: (f64, f64),
    pub y_range: (f64, f64),
    pub cells: Vec<Cell>,
    pub scale: ColourScale,
    pub bar_title: String,
    pub overlays: Vec<Overlay<'a>>,
}

const PAD: i32 = 10;
const TITLE_PX: f64 = 18.0;
const LEGEND_PX: f64 = 14.0;
/// Backdrop of the legend strokes: mid grey, so black and white paths both show.
const SWATCH_BG: RGBColor = RGBColor(128, 128, 128);

struct Geometry {
    layout: Layout,
    x: Axis,
    y: Axis,
    bar: Bar,
    legend: Legend,
}

impl FieldPlot<'_> {
    fn geometry(&self) -> Geometry {
        let (w, h) = (self.size.0 as i32, self.size.1 as i32);
        let mut labels = Vec::new();
        let mut top = layout::title_row(&mut labels, &self.title, TITLE_PX, (w, PAD), PAD, 6);
        let entries: Vec<(String, RGBColor)> = self
            .overlays
            .iter()
            .filter(|o| !o.label.is_empty())
            .map(|o| (o.label.clone(), o.color))
            .collect();
        let legend = legend_rows(
            &entries,
            Some(SWATCH_BG),
            LEGEND_PX,
            w / 2,
            w - 2 * PAD,
            top,
        );
        if !legend.labels.is_empty() {
            top = legend.bbox.y1 + 8;
        }
        let tick_h = line_height(TICK_SIZE);
        let plot_top = top + tick_h / 2 + 2;
        let below = TICK + TICK_GAP + tick_h + 6 + line_height(TITLE_SIZE);
        let plot_bottom = h - PAD - below;
        let (x0, x1) = self.x_range;
        let (y0, y1) = self.y_range;
        // Two passes: the margins depend on the tick labels, the ticks on the size.
        let mut plot = Rect::new(PAD, plot_top, w - PAD, plot_bottom);
        for _ in 0..3 {
            let yt = axis::fit_ticks(y0, y1, false, plot.height(), Side::Left, 40);
            let bt = self.scale.ticks(plot.height());
            let left = PAD + line_height(TITLE_SIZE) + 8 + axis::widest(&yt) + TICK + TICK_GAP;
            let right = w - PAD - colourbar::room(&bt, &bt.title(&self.bar_title));
            let (aw, ah) = (
                (right - left).max(10) as f64,
                (plot_bottom - plot_top).max(10) as f64,
            );
            let (dx, dy) = ((x1 - x0).abs().max(1e-300), (y1 - y0).abs().max(1e-300));
            let k = (aw / dx).min(ah / dy);
            let next = Rect::new(
                left,
                plot_top,
                left + (dx * k) as i32,
                plot_top + (dy * k) as i32,
            );
            if next == plot {
                break;
            }
            plot = next;
        }
        let x = Axis {
            scale: Scale::x(x0, x1, false, plot),
            ticks: axis::fit_ticks(x0, x1, false, plot.width(), Side::Bottom, 80),
            side: Side::Bottom,
        };
        let y = Axis {
            scale: Scale::y(y0, y1, false, plot),
            ticks: axis::fit_ticks(y0, y1, false, plot.height(), Side::Left, 40),
            side: Side::Left,
        };
        let bar = colourbar::place(&self.scale, &self.bar_title, plot, 2);
        labels.extend(legend.labels.iter().cloned());
        labels.extend(axis::tick_labels(
            &x.ticks,
            &x.scale,
            Side::Bottom,
            plot.y1,
            0,
        ));
        labels.extend(axis::tick_labels(
            &y.ticks,
            &y.scale,
            Side::Left,
            plot.x0,
            1,
        ));
        labels.push(axis::upward_title(&y.ticks.title(&self.y_title), PAD, plot));
        labels.push(axis::x_title(
            &x.ticks.title(&self.x_title),
            (plot.x0 + plot.x1) / 2,
            plot.y1 + TICK + TICK_GAP + tick_h + 6,
        ));
        labels.extend(bar.labels.iter().cloned());
        let layout = Layout {
            width: self.size.0,
            height: self.size.1,
            labels,
            plots: vec![plot],
            bars: vec![bar.rect],
            legends: legend.boxes(),
        };
        Geometry {
            layout,
            x,
            y,
            bar,
            legend,
        }
    }
}

impl Figure for FieldPlot<'_> {
    fn layout(&self) -> Layout {
        self.geometry().layout
    }

    fn draw<DB: DrawingBackend>(&self, root: &Canvas<DB>, layout: &Layout) -> Drawn<DB> {
        let g = self.geometry();
        let plot = layout.plots.first().copied().unwrap_or(g.bar.rect);
        let clampx = |p: i32| p.clamp(plot.x0, plot.x1 - 1);
        let clampy = |p: i32| p.clamp(plot.y0, plot.y1 - 1);
        for c in &self.cells {
            let (a, b) = (clampx(g.x.scale.px(c.x.0)), clampx(g.x.scale.px(c.x.1)));
            let (d, e) = (clampy(g.y.scale.px(c.y.1)), clampy(g.y.scale.px(c.y.0)));
            root.draw(&Rectangle::new(
                [(a.min(b), d.min(e)), (a.max(b), d.max(e))],
                self.scale.colour(c.value).filled(),
            ))?;
        }
        for o in &self.overlays {
            let pts: Vec<(f64, f64)> = o
                .points
                .iter()
                .map(|p| (g.x.scale.px_f(p[0]), g.y.scale.px_f(p[1])))
                .collect();
            for run in clip_polyline(&pts, plot) {
                root.draw(&PathElement::new(run, o.color.stroke_width(2)))?;
            }
            if let Some(&(px, py)) = pts.last().filter(|_| o.mark_end) {
                let (px, py) = (px.round() as i32, py.round() as i32);
                if px >= plot.x0 && px < plot.x1 && py >= plot.y0 && py < plot.y1 {
                    root.draw(&Circle::new((px, py), 5, o.color.filled()))?;
                }
            }
        }
        axis::draw_frame(root, plot, &[&g.x, &g.y])?;
        g.bar.draw(root)?;
        g.legend.draw(root)?;
        for l in layout.labels.iter().filter(|l| l.role != Role::Legend) {
            l.draw(root)?;
        }
        Ok(())
    }
}

/// The parts of a polyline (pixel coordinates) inside `r`, as runs of whole pixels.
fn clip_polyline(pts: &[(f64, f64)], r: Rect) -> Vec<Vec<(i32, i32)>> {
    let (x0, y0, x1, y1) = (
        r.x0 as f64,
        r.y0 as f64,
        (r.x1 - 1) as f64,
        (r.y1 - 1) as f64,
    );
    let mut runs: Vec<Vec<(i32, i32)>> = Vec::new();
    let mut open = false;
    let px = |(x, y): (f64, f64)| (x.round() as i32, y.round() as i32);
    for w in pts.windows(2) {
        let ((ax, ay), (bx, by)) = (w[0], w[1]);
        if !(ax.is_finite() && ay.is_finite() && bx.is_finite() && by.is_finite()) {
            open = false;
            continue;
        }
        // Liang–Barsky: the parameter interval of the segment inside the rectangle.
        let (dx, dy) = (bx - ax, by - ay);
        let (mut t0, mut t1) = (0.0f64, 1.0f64);
        let mut inside = true;
        for (p, q) in [(-dx, ax - x0), (dx, x1 - ax), (-dy, ay - y0), (dy, y1 - ay)] {
            if p == 0.0 {
                if q < 0.0 {
                    inside = false;
                }
            } else {
                let t = q / p;
                if p < 0.0 {
                    t0 = t0.max(t);
                } else {
                    t1 = t1.min(t);
                }
            }
        }
        if !inside || t0 > t1 {
            open = false;
            continue;
        }
        let a = px((ax + t0 * dx, ay + t0 * dy));
        let b = px((ax + t1 * dx, ay + t1 * dy));
        match runs.last_mut() {
            Some(run) if open && t0 == 0.0 => run.push(b),
            _ => runs.push(vec![a, b]),
        }
        open = t1 == 1.0;
    }
    runs
}
