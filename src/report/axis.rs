//! Axes of a plotting area: the map from data to pixels, the choice of how many ticks
//! fit, the placement of their labels (the policy of [`super::ticks`]) and the drawing
//! of the frame, tick marks and grid.
use plotters::coord::Shift;
use plotters::prelude::*;

use super::layout::{line_height, text_width, Align, Label, Rect, Role};
use super::ticks::{self, Ticks};

/// Tick mark length, px.
pub const TICK: i32 = 5;
/// Gap between a tick mark and its label, px.
pub const TICK_GAP: i32 = 3;
/// Size of tick labels, px.
pub const TICK_SIZE: f64 = 13.0;
/// Size of axis titles, px.
pub const TITLE_SIZE: f64 = 15.0;
/// Least gap between neighbouring tick labels, px.
pub const LABEL_GAP: i32 = 8;

/// A linear or logarithmic map from `[lo, hi]` to pixels `[p0, p1]` (`p1 < p0` for
/// a y axis, which grows upwards).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Scale {
    pub lo: f64,
    pub hi: f64,
    pub log: bool,
    pub p0: f64,
    pub p1: f64,
}

impl Scale {
    /// The x axis of `plot`: `lo` at its left pixel, `hi` at its right one.
    pub fn x(lo: f64, hi: f64, log: bool, plot: Rect) -> Scale {
        Scale {
            lo,
            hi,
            log,
            p0: plot.x0 as f64,
            p1: (plot.x1 - 1) as f64,
        }
    }

    /// The y axis of `plot`: `lo` at its bottom pixel, `hi` at its top one.
    pub fn y(lo: f64, hi: f64, log: bool, plot: Rect) -> Scale {
        Scale {
            lo,
            hi,
            log,
            p0: (plot.y1 - 1) as f64,
            p1: plot.y0 as f64,
        }
    }

    fn t(&self, v: f64) -> f64 {
        let (a, b, v) = if self.log {
            (self.lo.log10(), self.hi.log10(), v.log10())
        } else {
            (self.lo, self.hi, v)
        };
        if b > a {
            (v - a) / (b - a)
        } else {
            0.5
        }
    }

    /// Pixel coordinate of `v`, unrounded.
    pub fn px_f(&self, v: f64) -> f64 {
        self.p0 + self.t(v) * (self.p1 - self.p0)
    }

    /// Pixel coordinate of `v`, rounded; far-off values are clamped so that they
    /// stay representable.
    pub fn px(&self, v: f64) -> i32 {
        let p = self.px_f(v);
        if p.is_finite() {
            p.round().clamp(-1e6, 1e6) as i32
        } else {
            self.p0 as i32
        }
    }
}

/// Which side of a plotting area an axis is drawn on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Side {
    Bottom,
    Left,
    /// A colour bar's labels, right of the bar.
    Right,
}

/// The ticks of `[lo, hi]` for an axis `length` px long whose labels, laid out along
/// it, must keep [`LABEL_GAP`] apart: the most ticks (up to one per `spacing` px) that
/// fit. `log`: decades (the range is expected to be decade-aligned).
pub fn fit_ticks(lo: f64, hi: f64, log: bool, length: i32, side: Side, spacing: i32) -> Ticks {
    // A non-positive length (a figure squeezed by a huge legend) still gets 2 ticks.
    let most = ((length.max(0) / spacing.max(1)) as usize).max(2);
    let mut target = most;
    loop {
        let t = if log {
            ticks::decades(lo, hi, target + 1)
        } else {
            ticks::linear(lo, hi, target)
        };
        if target <= 2 || fits(&t, lo, hi, log, length, side) {
            return t;
        }
        target -= 1;
    }
}

/// Whether neighbouring labels of `t` keep [`LABEL_GAP`] apart on an axis `length` px.
fn fits(t: &Ticks, lo: f64, hi: f64, log: bool, length: i32, side: Side) -> bool {
    let s = Scale {
        lo,
        hi,
        log,
        p0: 0.0,
        p1: length as f64,
    };
    let extent = |l: &str| match side {
        Side::Bottom => text_width(l, TICK_SIZE),
        Side::Left | Side::Right => line_height(TICK_SIZE),
    };
    t.values.windows(2).zip(t.labels.windows(2)).all(|(v, l)| {
        let d = (s.px_f(v[1]) - s.px_f(v[0])).abs();
        d >= (extent(&l[0]) + extent(&l[1])) as f64 / 2.0 + LABEL_GAP as f64
    })
}

/// Tick labels of axis `axis` along `side` of a plotting area whose edge is at `edge`
/// (the bottom edge's y, the left edge's x, or a colour bar's right edge's x).
pub fn tick_labels(t: &Ticks, scale: &Scale, side: Side, edge: i32, axis: usize) -> Vec<Label> {
    t.values
        .iter()
        .zip(&t.labels)
        .map(|(&v, text)| {
            let p = scale.px(v);
            let off = TICK + TICK_GAP;
            let l = match side {
                Side::Bottom => Label::place(
                    text,
                    TICK_SIZE,
                    Role::Tick,
                    false,
                    Align::Centre,
                    p,
                    Align::Start,
                    edge + off,
                ),
                Side::Left => Label::place(
                    text,
                    TICK_SIZE,
                    Role::Tick,
                    false,
                    Align::End,
                    edge - off,
                    Align::Centre,
                    p,
                ),
                Side::Right => Label::place(
                    text,
                    TICK_SIZE,
                    Role::Tick,
                    false,
                    Align::Start,
                    edge + off,
                    Align::Centre,
                    p,
                ),
            };
            l.on_axis(axis)
        })
        .collect()
}

/// Widest label of `t` at the tick size.
pub fn widest(t: &Ticks) -> i32 {
    t.labels
        .iter()
        .map(|l| text_width(l, TICK_SIZE))
        .max()
        .unwrap_or(0)
}

/// An axis as drawn: its scale, ticks and side.
#[derive(Clone, Debug, PartialEq)]
pub struct Axis {
    pub scale: Scale,
    pub ticks: Ticks,
    pub side: Side,
}

const GRID: RGBColor = RGBColor(225, 225, 225);

/// Light grid lines at the ticks of `axes` across `plot`.
pub fn draw_grid<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    plot: Rect,
    axes: &[&Axis],
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    for a in axes {
        for &v in &a.ticks.values {
            let p = a.scale.px(v);
            let pts = match a.side {
                Side::Bottom => vec![(p, plot.y0), (p, plot.y1 - 1)],
                Side::Left | Side::Right => vec![(plot.x0, p), (plot.x1 - 1, p)],
            };
            area.draw(&PathElement::new(pts, GRID.stroke_width(1)))?;
        }
    }
    Ok(())
}

/// The frame of `plot` and the tick marks of `axes`, outside the frame.
pub fn draw_frame<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    plot: Rect,
    axes: &[&Axis],
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    area.draw(&Rectangle::new(
        [(plot.x0, plot.y0), (plot.x1 - 1, plot.y1 - 1)],
        BLACK.stroke_width(1),
    ))?;
    for a in axes {
        for &v in &a.ticks.values {
            let p = a.scale.px(v);
            let pts = match a.side {
                Side::Bottom => vec![(p, plot.y1 - 1), (p, plot.y1 - 1 + TICK)],
                Side::Left => vec![(plot.x0 - TICK, p), (plot.x0, p)],
                Side::Right => vec![(plot.x1 - 1, p), (plot.x1 - 1 + TICK, p)],
            };
            area.draw(&PathElement::new(pts, BLACK.stroke_width(1)))?;
        }
    }
    Ok(())
}

/// An x-axis title centred on `centre_x` with its top at `top` (below the tick labels).
pub fn x_title(text: &str, centre_x: i32, top: i32) -> Label {
    Label::place(
        text,
        TITLE_SIZE,
        Role::AxisTitle,
        false,
        Align::Centre,
        centre_x,
        Align::Start,
        top,
    )
}

/// A y-axis title reading upwards, its left at `x0`, centred on `plot`, shrunk until
/// it is no longer than the plot is high.
pub fn upward_title(text: &str, x0: i32, plot: Rect) -> Label {
    let mut s = TITLE_SIZE;
    while s > 9.0 && text_width(text, s) > plot.height() {
        s -= 1.0;
    }
    Label::place(
        text,
        s,
        Role::AxisTitle,
        true,
        Align::Start,
        x0,
        Align::Centre,
        (plot.y0 + plot.y1) / 2,
    )
}
