//! Horizontal box plots, one box per category (the sweeps' `box_<metric>.png`).
//!
//! Each box spans the quartiles with a line at the median; the whiskers reach the
//! most extreme values within 1.5 IQR of the box (Tukey), and values beyond are drawn
//! as dots. Quartiles interpolate linearly between order statistics (as plotters'
//! `Quartiles`). Non-finite values are left out.
use std::path::Path;

use plotters::prelude::*;

use super::axis::{self, Axis, Scale, Side, TICK, TICK_GAP, TICK_SIZE, TITLE_SIZE};
use super::figure::{self, Canvas, Drawn, Figure};
use super::layout::{self, line_height, text_width, Align, Label, Layout, Rect, Role};

/// What to draw.
pub struct BoxPlot {
    pub title: String,
    /// The measured quantity and its unit.
    pub x_title: String,
    /// `(category, values)`, drawn top to bottom.
    pub rows: Vec<(String, Vec<f64>)>,
}

/// Write to `path` (`.png` or `.svg`), atomically.
pub fn render(plot: &BoxPlot, path: &Path) -> Result<(), String> {
    figure::render(plot, path)
}

/// The five numbers of a box, and the outliers.
#[derive(Clone, Debug, PartialEq)]
pub struct Summary {
    pub whisker_lo: f64,
    pub q1: f64,
    pub median: f64,
    pub q3: f64,
    pub whisker_hi: f64,
    pub outliers: Vec<f64>,
}

/// The box of `values` (`None` when none is finite).
pub fn summary(values: &[f64]) -> Option<Summary> {
    let mut s: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
    if s.is_empty() {
        return None;
    }
    s.sort_by(f64::total_cmp);
    let pct = |p: f64| {
        let rank = p * (s.len() - 1) as f64;
        let (i, d) = (rank.floor() as usize, rank.fract());
        let hi = s.get(i + 1).copied().unwrap_or(s[i]);
        s[i] + (hi - s[i]) * d
    };
    let (q1, median, q3) = (pct(0.25), pct(0.5), pct(0.75));
    let (f0, f1) = (q1 - 1.5 * (q3 - q1), q3 + 1.5 * (q3 - q1));
    let inside = || s.iter().copied().filter(|v| (f0..=f1).contains(v));
    Some(Summary {
        whisker_lo: inside().fold(q1, f64::min),
        q1,
        median,
        q3,
        whisker_hi: inside().fold(q3, f64::max),
        outliers: s
            .iter()
            .copied()
            .filter(|v| !(f0..=f1).contains(v))
            .collect(),
    })
}

const WIDTH: u32 = 1000;
const PAD: i32 = 12;
const TITLE_PX: f64 = 18.0;
const ROW: i32 = 40;
const BOX_FILL: RGBColor = RGBColor(174, 199, 232);
const BOX_LINE: RGBColor = RGBColor(31, 119, 180);

struct Geometry {
    layout: Layout,
    x: Axis,
    /// Vertical centre of each row.
    rows: Vec<i32>,
}

impl BoxPlot {
    fn height(&self) -> u32 {
        120 + ROW as u32 * self.rows.len().max(1) as u32
    }

    fn geometry(&self) -> Geometry {
        let (w, h) = (WIDTH as i32, self.height() as i32);
        let mut labels = Vec::new();
        let top = layout::title_row(&mut labels, &self.title, TITLE_PX, (w, PAD), PAD, 10);
        let all: Vec<f64> = self
            .rows
            .iter()
            .flat_map(|(_, v)| v.iter().copied())
            .filter(|v| v.is_finite())
            .collect();
        let (lo, hi) = super::colourbar::finite_range(&all).unwrap_or((0.0, 1.0));
        let pad = ((hi - lo) * 0.05).max(hi.abs() * 1e-3).max(1e-12);
        let (x0, x1) = (lo - pad, hi + pad);
        let names = self
            .rows
            .iter()
            .map(|(n, _)| text_width(n, TICK_SIZE))
            .max()
            .unwrap_or(0);
        let left = PAD + names + TICK + TICK_GAP;
        let bottom =
            h - PAD - line_height(TITLE_SIZE) - 6 - TICK - TICK_GAP - line_height(TICK_SIZE);
        let mut plot = Rect::new(left, top, w - PAD - 4, bottom);
        let mut xt = axis::fit_ticks(x0, x1, false, plot.width(), Side::Bottom, 100);
        // Keep the last x label inside the canvas.
        for _ in 0..3 {
            let s = Scale::x(x0, x1, false, plot);
            let over = axis::tick_labels(&xt, &s, Side::Bottom, plot.y1, 0)
                .iter()
                .map(|l| l.bbox.x1 - (w - PAD))
                .max()
                .unwrap_or(0);
            if over <= 0 {
                break;
            }
            plot.x1 -= over;
            xt = axis::fit_ticks(x0, x1, false, plot.width(), Side::Bottom, 100);
        }
        let x = Axis {
            scale: Scale::x(x0, x1, false, plot),
            ticks: xt,
            side: Side::Bottom,
        };
        let n = self.rows.len().max(1) as i32;
        let rows: Vec<i32> = (0..n)
            .map(|i| plot.y0 + (2 * i + 1) * plot.height() / (2 * n))
            .collect();
        for ((name, _), &y) in self.rows.iter().zip(&rows) {
            labels.push(Label::place(
                name,
                TICK_SIZE,
                Role::Category,
                false,
                Align::End,
                plot.x0 - TICK - TICK_GAP,
                Align::Centre,
                y,
            ));
        }
        labels.extend(axis::tick_labels(
            &x.ticks,
            &x.scale,
            Side::Bottom,
            plot.y1,
            0,
        ));
        labels.push(axis::x_title(
            &x.ticks.title(&self.x_title),
            (plot.x0 + plot.x1) / 2,
            plot.y1 + TICK + TICK_GAP + line_height(TICK_SIZE) + 6,
        ));
        let layout = Layout {
            width: WIDTH,
            height: self.height(),
            labels,
            plots: vec![plot],
            bars: Vec::new(),
            legends: Vec::new(),
        };
        Geometry { layout, x, rows }
    }
}

impl Figure for BoxPlot {
    fn layout(&self) -> Layout {
        self.geometry().layout
    }

    fn draw<DB: DrawingBackend>(&self, root: &Canvas<DB>, layout: &Layout) -> Drawn<DB> {
        let g = self.geometry();
        let plot = layout.plots.first().copied().unwrap_or_default();
        axis::draw_grid(root, plot, &[&g.x])?;
        let px = |v: f64| g.x.scale.px(v);
        for ((_, values), &y) in self.rows.iter().zip(&g.rows) {
            let Some(b) = summary(values) else { continue };
            let half = 10;
            root.draw(&PathElement::new(
                vec![(px(b.whisker_lo), y), (px(b.whisker_hi), y)],
                BOX_LINE.stroke_width(1),
            ))?;
            for v in [b.whisker_lo, b.whisker_hi] {
                root.draw(&PathElement::new(
                    vec![(px(v), y - half / 2), (px(v), y + half / 2)],
                    BOX_LINE.stroke_width(1),
                ))?;
            }
            let (a, c) = (px(b.q1), px(b.q3).max(px(b.q1) + 1));
            root.draw(&Rectangle::new(
                [(a, y - half), (c, y + half)],
                BOX_FILL.filled(),
            ))?;
            root.draw(&Rectangle::new(
                [(a, y - half), (c, y + half)],
                BOX_LINE.stroke_width(1),
            ))?;
            root.draw(&PathElement::new(
                vec![(px(b.median), y - half), (px(b.median), y + half)],
                BLACK.stroke_width(2),
            ))?;
            for &v in &b.outliers {
                root.draw(&Circle::new((px(v), y), 3, BOX_LINE.stroke_width(1)))?;
            }
        }
        axis::draw_frame(root, plot, &[&g.x])?;
        for l in &layout.labels {
            l.draw(root)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn whiskers_stop_at_the_last_value_within_the_fences() {
        // 1..=9 and 40: quartiles 3.25, 5.5, 7.75, fences −3.5 and 14.5, so 40 is an
        // outlier and the upper whisker stops at 9.
        let mut v: Vec<f64> = (1..=9).map(f64::from).collect();
        v.push(40.0);
        v.push(f64::NAN);
        let b = summary(&v).unwrap();
        assert_eq!((b.q1, b.median, b.q3), (3.25, 5.5, 7.75));
        assert_eq!((b.whisker_lo, b.whisker_hi), (1.0, 9.0));
        assert_eq!(b.outliers, [40.0]);
        assert!(summary(&[f64::NAN]).is_none());
        let one = summary(&[2.0]).unwrap();
        assert_eq!(
            (one.q1, one.median, one.q3, one.whisker_hi),
            (2.0, 2.0, 2.0, 2.0)
        );
    }
}
