//! Colour scales and the colour bar beside a field plot: the bar, its ticks with the
//! labels to the right of it, and its title reading upwards right of the labels.
use plotters::coord::Shift;
use plotters::prelude::*;

use super::axis::{self, upward_title, Axis, Scale, Side, TICK, TICK_GAP};
use super::layout::{line_height, Label, Rect};
use super::ticks::{self, Ticks};

/// Colour of values that have none (non-finite, or ≤ 0 on a log scale).
pub const NO_VALUE: RGBColor = RGBColor(160, 160, 160);

/// How values become colours (viridis). On a log scale `lo` and `hi` are `log₁₀` of
/// the value range.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ColourScale {
    pub lo: f64,
    pub hi: f64,
    pub log: bool,
}

impl ColourScale {
    /// A linear scale over the finite values of `values` (`[0, 1]` if none; an empty
    /// range is widened by 1 upwards).
    pub fn linear_over(values: &[f64]) -> ColourScale {
        let (lo, hi) = finite_range(values).unwrap_or((0.0, 1.0));
        ColourScale::linear(lo, hi)
    }

    /// A linear scale over `[lo, hi]` (an empty or reversed range becomes `[lo, lo + 1]`).
    pub fn linear(lo: f64, hi: f64) -> ColourScale {
        let (lo, hi) = if lo.is_finite() && hi.is_finite() {
            (lo, if hi > lo { hi } else { lo + 1.0 })
        } else {
            (0.0, 1.0)
        };
        ColourScale { lo, hi, log: false }
    }

    /// The position `[0, 1]` of `v` along the bar, `None` where it has no colour.
    pub fn fraction(&self, v: f64) -> Option<f64> {
        let v = if self.log {
            (v > 0.0).then(|| v.log10())?
        } else {
            v
        };
        if !v.is_finite() {
            return None;
        }
        Some(if self.hi > self.lo {
            ((v - self.lo) / (self.hi - self.lo)).clamp(0.0, 1.0)
        } else {
            0.0
        })
    }

    pub fn colour(&self, v: f64) -> RGBColor {
        match self.fraction(v) {
            Some(f) => ViridisRGB::get_color(f),
            None => NO_VALUE,
        }
    }

    /// Ticks along a bar `length` px high: linear ones, or `10ⁿ` at whole exponents.
    pub fn ticks(&self, length: i32) -> Ticks {
        if self.log {
            let most = ((length / 40) as usize).max(2);
            ticks::log_exponents(self.lo, self.hi, most)
        } else {
            axis::fit_ticks(self.lo, self.hi, false, length, Side::Right, 40)
        }
    }
}

/// `(min, max)` of the finite values, if any.
pub fn finite_range(values: &[f64]) -> Option<(f64, f64)> {
    let mut it = values.iter().copied().filter(|v| v.is_finite());
    let first = it.next()?;
    Some(it.fold((first, first), |(a, b), v| (a.min(v), b.max(v))))
}

/// Bar width and the gap between the plot and the bar, px.
pub const BAR_W: i32 = 18;
pub const BAR_GAP: i32 = 18;

/// The horizontal room the bar needs right of a plot: gap, bar, tick marks, the
/// widest label, its title, for ticks `t` and title `title`.
pub fn room(t: &Ticks, title: &str) -> i32 {
    let title_h = if title.is_empty() {
        0
    } else {
        8 + line_height(axis::TITLE_SIZE)
    };
    BAR_GAP + BAR_W + TICK + TICK_GAP + axis::widest(t) + title_h
}

/// A colour bar laid out: where it is, its axis, and its labels.
#[derive(Clone, Debug, PartialEq)]
pub struct Bar {
    pub rect: Rect,
    pub axis: Axis,
    pub labels: Vec<Label>,
}

/// The bar right of `plot`, as high as it, with tick labels of axis number `axis_id`.
pub fn place(scale: &ColourScale, title: &str, plot: Rect, axis_id: usize) -> Bar {
    let x0 = plot.x1 + BAR_GAP;
    let rect = Rect::new(x0, plot.y0, x0 + BAR_W, plot.y1);
    let t = scale.ticks(rect.height());
    let s = Scale::y(scale.lo, scale.hi, false, rect);
    let mut labels = axis::tick_labels(&t, &s, Side::Right, rect.x1, axis_id);
    if !title.is_empty() {
        let right = labels.iter().map(|l| l.bbox.x1).max().unwrap_or(rect.x1);
        labels.push(upward_title(&t.title(title), right + 8, rect));
    }
    Bar {
        rect,
        axis: Axis {
            scale: s,
            ticks: t,
            side: Side::Right,
        },
        labels,
    }
}

impl Bar {
    /// The bar's colours, frame and tick marks (its labels are drawn with the rest).
    pub fn draw<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
    ) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
        let r = self.rect;
        // One band per pixel row (plotters fills `[x0, x1) × [y0, y1)`), the colour of
        // the value at that row.
        for y in r.y0..r.y1 {
            let f = (r.y1 - 1 - y) as f64 / (r.height() - 1).max(1) as f64;
            area.draw(&Rectangle::new(
                [(r.x0, y), (r.x1, y + 1)],
                ViridisRGB::get_color(f).filled(),
            ))?;
        }
        axis::draw_frame(area, r, &[&self.axis])
    }
}
