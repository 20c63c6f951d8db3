//! The checks of a figure's layout, from its SVG drawing.
//!
//! Every figure is drawn by one generic function for both backends, so its SVG holds
//! the very text calls its PNG gets: text, size, anchor point, anchor kind, rotation.
//! For each text this module computes the pixels plotters' bitmap backend paints
//! (plotters 0.3.7's `ab_glyph` text path, redone here with `ab_glyph` and the embedded
//! DejaVu Sans), and reports
//! - text cut by the canvas edge,
//! - two texts that share a pixel,
//! - text on or touching a coloured area (map cells, colour bar, swatches, boxes) or
//!   a line (axes, ticks, frames, curves): a text needs one blank pixel around it, or
//!   it reads as one glyph with what it touches (`0.030(` of issue 26),
//! - data lines (2 px or wider) hidden by an area drawn after them (a legend box),
//! - one axis whose numeric labels mix formats, or print integers with decimals.
//!
//! Pixels count as painted when their glyph coverage exceeds 0.02 (5/255: fainter
//! anti-aliasing is not visible on white).
#![allow(dead_code)]

use ab_glyph::{Font, FontRef, ScaleFont};

/// Coverage above which a glyph pixel is visible (see the module docs).
const VISIBLE: f32 = 0.02;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Rect {
    pub x0: i32,
    pub y0: i32,
    pub x1: i32,
    pub y1: i32,
}

impl Rect {
    pub fn intersects(&self, o: &Rect) -> bool {
        self.x0 < o.x1 && o.x0 < self.x1 && self.y0 < o.y1 && o.y0 < self.y1
    }
    pub fn contains_point(&self, (x, y): (i32, i32)) -> bool {
        x >= self.x0 && x < self.x1 && y >= self.y0 && y < self.y1
    }
    pub fn inside(&self, o: &Rect) -> bool {
        self.x0 >= o.x0 && self.x1 <= o.x1 && self.y0 >= o.y0 && self.y1 <= o.y1
    }
}

impl std::fmt::Display for Rect {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "[{}, {})×[{}, {})", self.x0, self.x1, self.y0, self.y1)
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum H {
    Left,
    Center,
    Right,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum V {
    Top,
    Center,
    Bottom,
}

/// One text call.
#[derive(Clone, Debug, PartialEq)]
pub struct Text {
    pub order: usize,
    pub text: String,
    pub size: f64,
    pub pos: (i32, i32),
    pub h: H,
    pub v: V,
    /// Clockwise degrees: 0, 90, 180 or 270.
    pub rotate: i32,
}

/// A filled rectangle.
#[derive(Clone, Debug, PartialEq)]
pub struct Fill {
    pub order: usize,
    pub rect: Rect,
    pub rgb: (u8, u8, u8),
    pub opacity: f64,
}

/// A polyline.
#[derive(Clone, Debug, PartialEq)]
pub struct Line {
    pub order: usize,
    pub points: Vec<(i32, i32)>,
    pub width: f64,
}

/// What an SVG drawing holds.
#[derive(Clone, Debug, Default)]
pub struct Drawing {
    pub width: i32,
    pub height: i32,
    pub texts: Vec<Text>,
    pub fills: Vec<Fill>,
    pub lines: Vec<Line>,
}

fn attr<'a>(tag: &'a str, name: &str) -> Option<&'a str> {
    let key = format!(" {name}=\"");
    let i = tag.find(&key)? + key.len();
    let j = tag[i..].find('"')?;
    Some(&tag[i..i + j])
}

fn num(tag: &str, name: &str) -> f64 {
    attr(tag, name)
        .and_then(|v| v.parse().ok())
        .unwrap_or(f64::NAN)
}

fn unescape(s: &str) -> String {
    s.replace("&lt;", "<")
        .replace("&gt;", ">")
        .replace("&quot;", "\"")
        .replace("&apos;", "'")
        .replace("&amp;", "&")
}

fn rgb(hex: &str) -> Option<(u8, u8, u8)> {
    let h = hex.strip_prefix('#')?;
    let p = |i: usize| u8::from_str_radix(h.get(i..i + 2)?, 16).ok();
    Some((p(0)?, p(2)?, p(4)?))
}

/// Parse plotters' SVG output (one element per line, as `plotters-svg` writes it).
pub fn parse(svg: &str) -> Drawing {
    let mut d = Drawing::default();
    let mut lines = svg.lines().peekable();
    let mut order = 0;
    while let Some(line) = lines.next() {
        let l = line.trim_start();
        order += 1;
        if l.starts_with("<svg ") {
            d.width = num(l, "width") as i32;
            d.height = num(l, "height") as i32;
        } else if l.starts_with("<text ") {
            let content = lines.next().unwrap_or("").to_string();
            let size = (num(l, "font-size") * 1.24 * 1e3).round() / 1e3;
            let h = match attr(l, "text-anchor") {
                Some("end") => H::Right,
                Some("middle") => H::Center,
                _ => H::Left,
            };
            let v = match attr(l, "dy") {
                Some("0.76em") => V::Top,
                Some("-0.5ex") => V::Bottom,
                _ => V::Center,
            };
            let rotate = attr(l, "transform")
                .and_then(|t| t.strip_prefix("rotate("))
                .and_then(|t| t.split(',').next())
                .and_then(|a| a.trim().parse().ok())
                .unwrap_or(0);
            d.texts.push(Text {
                order,
                text: unescape(&content),
                size,
                pos: (num(l, "x") as i32, num(l, "y") as i32),
                h,
                v,
                rotate,
            });
        } else if l.starts_with("<line ") {
            let p = |a: &str, b: &str| (num(l, a) as i32, num(l, b) as i32);
            d.lines.push(Line {
                order,
                points: vec![p("x1", "y1"), p("x2", "y2")],
                width: num(l, "stroke-width"),
            });
        } else if l.starts_with("<rect ") {
            let fill = attr(l, "fill").unwrap_or("none");
            if fill == "none" && attr(l, "stroke").is_some_and(|c| rgb(c).is_some()) {
                // An outline: its four sides are lines.
                let (x, y) = (num(l, "x") as i32, num(l, "y") as i32);
                let (w, h) = (num(l, "width") as i32, num(l, "height") as i32);
                d.lines.push(Line {
                    order,
                    points: vec![(x, y), (x + w, y), (x + w, y + h), (x, y + h), (x, y)],
                    width: 1.0,
                });
            }
            if let Some(c) = rgb(fill) {
                let (x, y) = (num(l, "x") as i32, num(l, "y") as i32);
                let (w, h) = (num(l, "width") as i32, num(l, "height") as i32);
                // Both backends fill `[x, x + w) × [y, y + h)`.
                d.fills.push(Fill {
                    order,
                    rect: Rect {
                        x0: x,
                        y0: y,
                        x1: x + w,
                        y1: y + h,
                    },
                    rgb: c,
                    opacity: num(l, "opacity"),
                });
            }
        } else if l.starts_with("<polyline ") {
            let points = attr(l, "points")
                .unwrap_or("")
                .split_whitespace()
                .filter_map(|p| {
                    let (x, y) = p.split_once(',')?;
                    Some((x.parse().ok()?, y.parse().ok()?))
                })
                .collect();
            d.lines.push(Line {
                order,
                points,
                width: num(l, "stroke-width"),
            });
        }
    }
    d
}

/// The embedded font.
pub fn font() -> FontRef<'static> {
    FontRef::try_from_slice(spillsense::report::fonts::DEJAVU_SANS).expect("font parses")
}

/// The pixels plotters' bitmap backend paints for `t`, as a bounding box (`None` for
/// a text without visible glyphs). Follows plotters 0.3.7: the layout box is the
/// advance width (kerned, truncated) by `size/1.24`; the anchor shifts by it; each
/// glyph is drawn at the pen position, `size/2 + its top` below the anchor's line.
pub fn ink(font: &FontRef<'_>, t: &Text) -> Option<Rect> {
    let f = font.as_scaled(t.size as f32);
    let mut adv = 0f32;
    let mut prev = None;
    for c in t.text.chars() {
        let g = f.glyph_id(c);
        adv += f.h_advance(g);
        if let Some(p) = prev {
            adv += f.kern(p, g);
        }
        prev = Some(g);
    }
    let (w, h) = (adv as i32, (t.size / 1.24) as i32);
    let dx = match t.h {
        H::Left => 0,
        H::Right => -w,
        H::Center => -w / 2,
    };
    let dy = match t.v {
        V::Top => 0,
        V::Center => -h / 2,
        V::Bottom => -h,
    };
    let (mut x0, mut y0, mut x1, mut y1) = (i32::MAX, i32::MAX, i32::MIN, i32::MIN);
    let mut pen = 0f32;
    let mut prev: Option<char> = None;
    for c in t.text.chars() {
        if let Some(p) = prev {
            pen += f.kern(f.glyph_id(p), f.glyph_id(c));
        }
        prev = Some(c);
        if let Some(q) = f.outline_glyph(f.scaled_glyph(c)) {
            let r = q.px_bounds();
            let ys = (t.size as f32 / 2.0 + r.min.y) as i32;
            let xs = pen as i32;
            q.draw(|gx, gy, cov| {
                if cov <= VISIBLE {
                    return;
                }
                let (lx, ly) = (gx as i32 + xs + dx, gy as i32 + ys + dy);
                let (tx, ty) = match t.rotate {
                    90 => (-ly, lx),
                    180 => (-lx, -ly),
                    270 => (ly, -lx),
                    _ => (lx, ly),
                };
                let (px, py) = (t.pos.0 + tx, t.pos.1 + ty);
                x0 = x0.min(px);
                y0 = y0.min(py);
                x1 = x1.max(px + 1);
                y1 = y1.max(py + 1);
            });
        }
        pen += f.h_advance(f.glyph_id(c));
    }
    (x0 < x1).then_some(Rect { x0, y0, x1, y1 })
}

/// The format of a numeric tick label: `(decimals, power of ten, scientific)`, or
/// `None` if the text is not a number.
pub fn number_format(label: &str) -> Option<(usize, bool, bool)> {
    const SUP: &str = "⁻⁰¹²³⁴⁵⁶⁷⁸⁹";
    if let Some(rest) = label.strip_prefix("10") {
        if !rest.is_empty() && rest.chars().all(|c| SUP.contains(c)) {
            return Some((0, true, false));
        }
    }
    let plain = label.replace('−', "-");
    plain.parse::<f64>().ok()?;
    let mantissa = plain.split(['e', 'E']).next().unwrap_or("");
    let decimals = mantissa.split_once('.').map_or(0, |(_, d)| d.len());
    Some((decimals, false, plain.contains(['e', 'E'])))
}

fn value_of(label: &str) -> Option<f64> {
    label.replace('−', "-").parse().ok()
}

/// Numeric labels that form one axis: the same anchor kind and x (a column of
/// right- or left-aligned labels) or the same y (a row of centred ones), two or more.
pub fn axis_groups(d: &Drawing) -> Vec<Vec<&Text>> {
    let mut groups: Vec<((H, i32), Vec<&Text>)> = Vec::new();
    for t in d.texts.iter().filter(|t| t.rotate == 0) {
        if number_format(&t.text).is_none() {
            continue;
        }
        let key = match t.h {
            H::Center => (H::Center, t.pos.1),
            other => (other, t.pos.0),
        };
        match groups.iter_mut().find(|(k, _)| *k == key) {
            Some((_, g)) => g.push(t),
            None => groups.push((key, vec![t])),
        }
    }
    // A column or row may hold several axes (stacked panels): split it where the
    // labels stop being evenly spaced (2 px: tick positions are rounded to pixels).
    let mut out = Vec::new();
    for (key, mut g) in groups {
        let at = |t: &Text| if key.0 == H::Center { t.pos.0 } else { t.pos.1 };
        g.sort_by_key(|t| at(t));
        let mut run: Vec<&Text> = Vec::new();
        for t in g {
            if run.len() >= 2 {
                let step = at(run[1]) - at(run[0]);
                let gap = at(t) - at(run[run.len() - 1]);
                if (gap - step).abs() > 2 {
                    out.push(std::mem::take(&mut run));
                }
            }
            run.push(t);
        }
        out.push(run);
    }
    out.into_iter().filter(|g| g.len() >= 2).collect()
}

/// Problems of one axis's labels: mixed formats, or integers with decimals.
pub fn format_problems(labels: &[&str]) -> Vec<String> {
    let mut out = Vec::new();
    let formats: Vec<_> = labels.iter().filter_map(|l| number_format(l)).collect();
    if formats.windows(2).any(|w| w[0] != w[1]) {
        out.push(format!("one axis mixes formats: {labels:?}"));
    }
    let decimals = formats.iter().any(|f| f.0 > 0 && !f.2);
    let integers = labels
        .iter()
        .filter_map(|l| value_of(l))
        .all(|v| v.fract() == 0.0);
    if decimals && integers && formats.iter().all(|f| !f.2) {
        out.push(format!("integer ticks printed with decimals: {labels:?}"));
    }
    out
}

/// Does a data line pass through `r`? Its segments are walked pixel by pixel.
fn line_hits(line: &Line, r: &Rect) -> usize {
    let mut hits = 0;
    for w in line.points.windows(2) {
        let ((ax, ay), (bx, by)) = (w[0], w[1]);
        let n = (bx - ax).abs().max((by - ay).abs()).max(1);
        for i in 0..=n {
            let p = (ax + (bx - ax) * i / n, ay + (by - ay) * i / n);
            if r.contains_point(p) {
                hits += 1;
            }
        }
    }
    hits
}

/// Every problem of the drawing `d` (see the module docs); empty when it reads well.
pub fn problems(d: &Drawing) -> Vec<String> {
    let font = font();
    let canvas = Rect {
        x0: 0,
        y0: 0,
        x1: d.width,
        y1: d.height,
    };
    let inks: Vec<(&Text, Rect)> = d
        .texts
        .iter()
        .filter_map(|t| ink(&font, t).map(|r| (t, r)))
        .collect();
    let mut out = Vec::new();
    for (t, r) in &inks {
        if !r.inside(&canvas) {
            out.push(format!(
                "{:?} is cut by the canvas edge: ink {r} on {}×{}",
                t.text, d.width, d.height
            ));
        }
    }
    for (i, (a, ra)) in inks.iter().enumerate() {
        for (b, rb) in &inks[i + 1..] {
            if ra.intersects(rb) {
                out.push(format!(
                    "{:?} (ink {ra}) overlaps {:?} (ink {rb})",
                    a.text, b.text
                ));
            }
        }
    }
    let coloured: Vec<&Fill> = d
        .fills
        .iter()
        .filter(|f| f.opacity > 0.0 && f.rgb.0.min(f.rgb.1).min(f.rgb.2) < 240)
        .collect();
    for (t, r) in &inks {
        // The ink and its one-pixel margin.
        let m = Rect {
            x0: r.x0 - 1,
            y0: r.y0 - 1,
            x1: r.x1 + 1,
            y1: r.y1 + 1,
        };
        if let Some(f) = coloured.iter().find(|f| f.rect.intersects(&m)) {
            out.push(format!(
                "{:?} (ink {r}) lies on or touches a coloured area {} of #{:02X}{:02X}{:02X}",
                t.text, f.rect, f.rgb.0, f.rgb.1, f.rgb.2
            ));
        }
        if let Some(l) = d.lines.iter().find(|l| line_hits(l, &m) > 0) {
            out.push(format!(
                "{:?} (ink {r}) lies on or touches a {} px line through {:?}",
                t.text,
                l.width,
                &l.points[..l.points.len().min(2)]
            ));
        }
    }
    let data: Vec<&Line> = d.lines.iter().filter(|l| l.width >= 2.0).collect();
    for l in &data {
        for f in d
            .fills
            .iter()
            .filter(|f| f.order > l.order && f.opacity > 0.0)
        {
            let n = line_hits(l, &f.rect);
            if n > 0 {
                out.push(format!(
                    "an area {} drawn later hides {n} px of a data line",
                    f.rect
                ));
            }
        }
    }
    for g in axis_groups(d) {
        let labels: Vec<&str> = g.iter().map(|t| t.text.as_str()).collect();
        out.extend(format_problems(&labels));
    }
    out.sort();
    out.dedup();
    out
}
