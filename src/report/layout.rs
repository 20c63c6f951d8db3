//! Figure geometry: pixel rectangles, text labels placed with the embedded font's
//! metrics, and the [`Layout`] of a whole figure.
//!
//! Every figure first computes its layout (where each label, plotting area, colour bar
//! and legend goes) and then draws exactly that, so the boxes a layout reports are the
//! ones on the image. A label's box is its *line box*: the advance width of its text
//! by the font's ascent plus descent, which holds every glyph of DejaVu Sans.
//!
//! plotters' `ab_glyph` text backend draws a label whose anchor is vertically centred
//! with its baseline at `pos.y − ⌊⌊size/1.24⌋/2⌋ + size/2`, and scales the font so that
//! ascent − descent = `size` pixels. [`Label`] inverts that to put the line box where
//! the layout wants it. The anchor's vertical position is always the centre, which the
//! SVG backend renders within about 0.15 `size` of the PNG.
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters::style::{FontDesc, FontFamily, FontStyle, FontTransform};

/// The font family every label is drawn in (registered as DejaVu Sans).
pub const FAMILY: &str = "sans-serif";

/// DejaVu Sans's ascender as a fraction of the font size: `hhea` ascender 1901 over
/// ascender − descender = 1901 + 483 font units (ab_glyph's pixel scale).
pub const ASCENT: f64 = 1901.0 / 2384.0;

/// A pixel rectangle `[x0, x1) × [y0, y1)`, y down.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct Rect {
    pub x0: i32,
    pub y0: i32,
    pub x1: i32,
    pub y1: i32,
}

impl Rect {
    pub fn new(x0: i32, y0: i32, x1: i32, y1: i32) -> Rect {
        Rect { x0, y0, x1, y1 }
    }

    pub fn width(&self) -> i32 {
        self.x1 - self.x0
    }

    pub fn height(&self) -> i32 {
        self.y1 - self.y0
    }

    /// Whether the two share a pixel.
    pub fn intersects(&self, o: &Rect) -> bool {
        self.x0 < o.x1 && o.x0 < self.x1 && self.y0 < o.y1 && o.y0 < self.y1
    }

    /// Whether `o` lies wholly inside.
    pub fn contains(&self, o: &Rect) -> bool {
        o.x0 >= self.x0 && o.x1 <= self.x1 && o.y0 >= self.y0 && o.y1 <= self.y1
    }

    /// The smallest rectangle holding both.
    pub fn union(&self, o: &Rect) -> Rect {
        Rect::new(
            self.x0.min(o.x0),
            self.y0.min(o.y0),
            self.x1.max(o.x1),
            self.y1.max(o.y1),
        )
    }
}

/// Where a label's box sits relative to the point it is placed at.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Align {
    /// The box starts at the point (left, or top).
    Start,
    Centre,
    /// The box ends at the point (right, or bottom).
    End,
}

/// What a label is, for the checks of a layout.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Role {
    Title,
    /// The quantity and unit of an axis or a colour bar.
    AxisTitle,
    /// A tick label of axis `Label::axis`.
    Tick,
    /// A category name of a box plot.
    Category,
    Legend,
}

/// One text on the figure.
#[derive(Clone, Debug, PartialEq)]
pub struct Label {
    pub text: String,
    /// Font size in pixels (ascent + descent).
    pub size: f64,
    pub role: Role,
    /// For a tick label: the index of its axis in the figure (one format per axis).
    pub axis: Option<usize>,
    /// Turned 90° counter-clockwise, reading upwards (a y-axis title).
    pub upward: bool,
    /// How the text is aligned in its box (left, centred, right), so that a column
    /// of labels is anchored at one x.
    pub align: Align,
    /// The line box the text occupies.
    pub bbox: Rect,
}

impl Label {
    /// A label whose box has its horizontal `h` side at `x` and vertical `v` side at
    /// `y` (after turning, for an upward label).
    #[allow(clippy::too_many_arguments)]
    pub fn place(
        text: &str,
        size: f64,
        role: Role,
        upward: bool,
        h: Align,
        x: i32,
        v: Align,
        y: i32,
    ) -> Label {
        let (along, across) = (text_width(text, size), line_height(size));
        let (w, hgt) = if upward {
            (across, along)
        } else {
            (along, across)
        };
        let x0 = match h {
            Align::Start => x,
            Align::Centre => x - w / 2,
            Align::End => x - w,
        };
        let y0 = match v {
            Align::Start => y,
            Align::Centre => y - hgt / 2,
            Align::End => y - hgt,
        };
        Label {
            text: text.to_string(),
            size,
            role,
            axis: None,
            upward,
            align: if upward { Align::Centre } else { h },
            bbox: Rect::new(x0, y0, x0 + w, y0 + hgt),
        }
    }

    /// The same label as a tick of axis `axis`.
    pub fn on_axis(mut self, axis: usize) -> Label {
        self.axis = Some(axis);
        self
    }

    /// Moved by `(dx, dy)` pixels.
    pub fn shifted(mut self, dx: i32, dy: i32) -> Label {
        self.bbox = Rect::new(
            self.bbox.x0 + dx,
            self.bbox.y0 + dy,
            self.bbox.x1 + dx,
            self.bbox.y1 + dy,
        );
        self
    }

    /// The anchor plotters is given, its horizontal position and the rotation, so
    /// that the text fills [`Label::bbox`] (see the module docs).
    pub fn anchor(&self) -> ((i32, i32), HPos, FontTransform) {
        let s = self.size;
        let half_box = ((s / 1.24) as i32 / 2) as f64;
        // Offset from the top of the line box to plotters' centred anchor.
        let to_anchor = (ASCENT * s - s / 2.0 + half_box).round() as i32;
        let b = self.bbox;
        if self.upward {
            // Rotate270 maps the text's (x, y) to (y, −x): its top faces left.
            let along = b.height();
            (
                (b.x0 + to_anchor, b.y0 + along - along / 2),
                HPos::Center,
                FontTransform::Rotate270,
            )
        } else {
            // The box is one pixel wider than plotters' advance width (`text_width`).
            let (x, h) = match self.align {
                Align::Start => (b.x0, HPos::Left),
                Align::Centre => (b.x0 + b.width() / 2, HPos::Center),
                Align::End => (b.x1 - 1, HPos::Right),
            };
            ((x, b.y0 + to_anchor), h, FontTransform::None)
        }
    }

    /// Draw on `area` (whose origin is the canvas's).
    pub fn draw<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
    ) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
        let (pos, h, transform) = self.anchor();
        let style = font(self.size)
            .transform(transform)
            .color(&BLACK)
            .pos(Pos::new(h, VPos::Center));
        area.draw(&Text::new(self.text.clone(), pos, style))
    }
}

/// The font of every label, at `size` pixels.
pub fn font(size: f64) -> FontDesc<'static> {
    FontDesc::new(FontFamily::Name(FAMILY), size, FontStyle::Normal)
}

/// Advance width of `text` at `size` (what plotters lays the glyphs out along),
/// plus one pixel for the last glyph's rounding.
pub fn text_width(text: &str, size: f64) -> i32 {
    crate::report::register_fonts();
    match font(size).box_size(text) {
        Ok((w, _)) => w as i32 + 1,
        // The font is compiled in; fall back to an over-estimate if it ever fails.
        Err(_) => (text.chars().count() as f64 * size * 0.7).ceil() as i32,
    }
}

/// Height of a line box at `size`: ascent + descent, rounded up, plus one pixel for
/// the glyphs' rounding to whole pixels.
pub fn line_height(size: f64) -> i32 {
    size.ceil() as i32 + 1
}

/// A legend entry: a short stroke of the series' colour (on `background`, so that
/// white and black paths both show), then the text.
#[derive(Clone, Debug, PartialEq)]
pub struct Swatch {
    pub rect: Rect,
    pub color: RGBColor,
    pub background: Option<RGBColor>,
}

/// The legend: entries in rows, centred, outside every plotting area.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Legend {
    pub labels: Vec<Label>,
    pub swatches: Vec<Swatch>,
    /// The box around all entries (empty when there are none).
    pub bbox: Rect,
}

impl Legend {
    /// The legend's box for [`Layout::legends`]: none when it has no entries.
    pub fn boxes(&self) -> Vec<Rect> {
        if self.labels.is_empty() {
            Vec::new()
        } else {
            vec![self.bbox]
        }
    }
}

/// Lay out legend entries `(text, colour)` in rows no wider than `width`, centred on
/// `centre_x`, the first row's top at `top`.
pub fn legend_rows(
    entries: &[(String, RGBColor)],
    background: Option<RGBColor>,
    size: f64,
    centre_x: i32,
    width: i32,
    top: i32,
) -> Legend {
    const STROKE: i32 = 26;
    const GAP: i32 = 6;
    const SPACE: i32 = 20;
    let row_h = line_height(size);
    let widths: Vec<i32> = entries
        .iter()
        .map(|(t, _)| STROKE + GAP + text_width(t, size))
        .collect();
    // Greedy rows: an entry goes on the current row while it fits.
    let mut rows: Vec<Vec<usize>> = Vec::new();
    let mut used = 0;
    for (i, w) in widths.iter().enumerate() {
        match rows.last_mut() {
            Some(row) if used + SPACE + w <= width => {
                row.push(i);
                used += SPACE + w;
            }
            _ => {
                rows.push(vec![i]);
                used = *w;
            }
        }
    }
    let mut legend = Legend::default();
    for (r, row) in rows.iter().enumerate() {
        let total: i32 =
            row.iter().map(|&i| widths[i]).sum::<i32>() + SPACE * (row.len() as i32 - 1);
        let mut x = centre_x - total / 2;
        let y = top + r as i32 * (row_h + 4);
        for &i in row {
            let (text, color) = &entries[i];
            let sw = Rect::new(x, y + row_h / 2 - 6, x + STROKE, y + row_h / 2 + 6);
            let label = Label::place(
                text,
                size,
                Role::Legend,
                false,
                Align::Start,
                x + STROKE + GAP,
                Align::Start,
                y,
            );
            legend.bbox = if legend.labels.is_empty() {
                sw.union(&label.bbox)
            } else {
                legend.bbox.union(&sw).union(&label.bbox)
            };
            legend.swatches.push(Swatch {
                rect: sw,
                color: *color,
                background,
            });
            legend.labels.push(label);
            x += widths[i] + SPACE;
        }
    }
    legend
}

impl Legend {
    /// Draw the swatches and the texts.
    pub fn draw<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
    ) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
        for s in &self.swatches {
            let r = s.rect;
            if let Some(bg) = s.background {
                area.draw(&Rectangle::new([(r.x0, r.y0), (r.x1, r.y1)], bg.filled()))?;
            }
            let y = (r.y0 + r.y1) / 2;
            area.draw(&PathElement::new(
                vec![(r.x0 + 3, y), (r.x1 - 3, y)],
                s.color.stroke_width(3),
            ))?;
        }
        for l in &self.labels {
            l.draw(area)?;
        }
        Ok(())
    }
}

/// The layout of one figure: what a test checks (see `tests/figures_layout.rs`).
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Layout {
    pub width: u32,
    pub height: u32,
    pub labels: Vec<Label>,
    /// Plotting areas (data are drawn inside, nothing else).
    pub plots: Vec<Rect>,
    /// Colour bars.
    pub bars: Vec<Rect>,
    /// Legend boxes.
    pub legends: Vec<Rect>,
}

impl Layout {
    /// The whole canvas.
    pub fn canvas(&self) -> Rect {
        Rect::new(0, 0, self.width as i32, self.height as i32)
    }
}

/// A title centred on `centre_x` with its top at `top`, shrunk (down to 10 px) until
/// it fits in `width`.
pub fn title(text: &str, size: f64, centre_x: i32, width: i32, top: i32) -> Label {
    let mut s = size;
    while s > 10.0 && text_width(text, s) > width {
        s -= 1.0;
    }
    Label::place(
        text,
        s,
        Role::Title,
        false,
        Align::Centre,
        centre_x,
        Align::Start,
        top,
    )
}

/// A figure's title row: `text` ([`title`], at `size`) centred on a canvas `width` px
/// wide within margins of `pad`, its top at `top`, pushed onto `labels`. Returns where
/// what comes below starts: `gap` px under the title, or `top` without one.
pub fn title_row(
    labels: &mut Vec<Label>,
    text: &str,
    size: f64,
    (width, pad): (i32, i32),
    top: i32,
    gap: i32,
) -> i32 {
    if text.is_empty() {
        return top;
    }
    let t = title(text, size, width / 2, width - 2 * pad, top);
    let below = t.bbox.y1 + gap;
    labels.push(t);
    below
}
