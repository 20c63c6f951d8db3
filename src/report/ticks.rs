//! The one tick policy of every figure axis and colour bar.
//!
//! - Linear axes put ticks at multiples of a step `1, 2 or 5 × 10ᵏ` inside the range.
//!   All labels of an axis share one format: a fixed number of decimals set by the
//!   step (a step of 0.005 prints `0.000 0.005 0.010`, a step of 50 prints `0 50 100`,
//!   so integers never carry `.0`). When that would need more than
//!   [`MAX_DECIMALS`] decimals or the largest tick reaches [`MAX_FIXED`], one common
//!   factor `×10ⁿ` is taken out of every label and put on the axis title instead
//!   ([`Ticks::title`]), so the labels stay short and never switch between `0.010`
//!   and `5.0e-3` on one axis.
//! - Logarithmic axes put ticks at whole decades, every label `10ⁿ`.
//!
//! Negative labels use the minus sign `−` (U+2212), as typeset mathematics does; the
//! embedded font has the glyph.

/// The most decimals a fixed-format label may have before the axis switches to a
/// common `×10ⁿ` factor (`0.005` is fine, `0.0005` becomes `5` with `×10⁻⁴`).
pub const MAX_DECIMALS: usize = 3;

/// Ticks of this magnitude or more switch the axis to a common factor (`100000`
/// becomes `1` with `×10⁵`): longer labels crowd an axis.
pub const MAX_FIXED: f64 = 1e5;

/// The ticks of one axis: where they are and what they say.
#[derive(Clone, Debug, PartialEq)]
pub struct Ticks {
    /// Tick positions in data units (for a log axis, the values, not their logs).
    pub values: Vec<f64>,
    /// One label per value, all in the same format.
    pub labels: Vec<String>,
    /// The common factor `10^exponent` taken out of the labels; `0` for none.
    pub exponent: i32,
}

impl Ticks {
    /// The axis title with the common factor, if any, written into its unit:
    /// `θ₁ error (g/s)` with `10⁻³` becomes `θ₁ error (×10⁻³ g/s)`; a title without a
    /// parenthesised unit gets ` (×10⁻³)` appended.
    pub fn title(&self, title: &str) -> String {
        if self.exponent == 0 {
            return title.to_string();
        }
        let factor = format!("×10{}", superscript(self.exponent));
        match (title.rfind('('), title.ends_with(')')) {
            (Some(i), true) => format!("{}({factor} {}", &title[..i], &title[i + 1..]),
            _ if title.is_empty() => factor,
            _ => format!("{title} ({factor})"),
        }
    }
}

/// The smallest step `1, 2 or 5 × 10ᵏ` that divides `span` into at most `target`
/// intervals (`target ≥ 1`). A non-positive or non-finite span gives `1`.
pub fn nice_step(span: f64, target: usize) -> f64 {
    if !(span.is_finite() && span > 0.0) {
        return 1.0;
    }
    let raw = span / target.max(1) as f64;
    let k = raw.log10().floor();
    let base = 10f64.powf(k);
    for m in [1.0, 2.0, 5.0, 10.0] {
        // A relative slack of 1e-9 so that a span of exactly 5 steps gives 5 steps.
        if m * base >= raw * (1.0 - 1e-9) {
            return m * base;
        }
    }
    10.0 * base
}

/// Ticks of a linear axis over `[lo, hi]`: the multiples of [`nice_step`] that lie in
/// the range (ends included), with at most about `target + 1` ticks. A degenerate or
/// non-finite range is widened to something drawable rather than rejected.
pub fn linear(lo: f64, hi: f64, target: usize) -> Ticks {
    let (lo, hi) = sane_range(lo, hi);
    let mut target = target.max(1);
    loop {
        let ticks = with_step(lo, hi, nice_step(hi - lo, target));
        // A range narrower than its step around a multiple can hold one tick only; a
        // finer step always gives two (target 5 already guarantees it).
        if ticks.values.len() >= 2 || target >= 5 {
            return ticks;
        }
        target += 1;
    }
}

/// Most ticks [`with_step`] makes; a step finer than that (or a range too wide for
/// `f64`, such as `[−1e308, 1e308]`) gets its two ends only.
pub const MAX_TICKS: f64 = 1000.0;

/// Ticks at the multiples of `step` inside `[lo, hi]`, formatted by [`format`].
pub fn with_step(lo: f64, hi: f64, step: f64) -> Ticks {
    let count = hi / step - lo / step;
    if !(step > 0.0 && count.is_finite() && count <= MAX_TICKS) {
        let values = vec![lo, hi];
        let spread = if (hi - lo).is_finite() {
            hi - lo
        } else {
            hi.abs().max(lo.abs())
        };
        let (labels, exponent) = format(&values, spread);
        return Ticks {
            values,
            labels,
            exponent,
        };
    }
    // Slack of 1e-6 steps, so that range ends which are multiples up to round-off
    // (0.30000000000000004) still get their tick.
    let k0 = (lo / step - 1e-6).ceil() as i64;
    let k1 = (hi / step + 1e-6).floor() as i64;
    let values: Vec<f64> = (k0..=k1.max(k0)).map(|k| k as f64 * step).collect();
    let (labels, exponent) = format(&values, step);
    Ticks {
        values,
        labels,
        exponent,
    }
}

/// Labels for `values`, multiples of `step`, in one format, and the common exponent
/// taken out of them (see the module docs). The decimals are the fewest that write
/// `step` exactly (`0.25` needs two), so every label differs from its neighbours.
pub fn format(values: &[f64], step: f64) -> (Vec<String>, i32) {
    let step = if step.is_finite() && step != 0.0 {
        step.abs()
    } else {
        1.0
    };
    let biggest = values.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    // The step's last significant digit: 10^step_exp (0.25 → −2, 50 → 1).
    let step_exp = last_digit_exponent(step);
    let decimals = (-step_exp).max(0) as usize;
    let (exponent, decimals) = if decimals <= MAX_DECIMALS && biggest < MAX_FIXED {
        (0, decimals)
    } else {
        // Scale so the largest tick is in [1, 10); the step then needs
        // `exponent − step_exp` decimals.
        let e = if biggest > 0.0 {
            biggest.log10().floor() as i32
        } else {
            step_exp
        };
        (e, (e - step_exp).max(0) as usize)
    };
    let scale = 10f64.powi(exponent);
    let labels = values.iter().map(|v| fixed(v / scale, decimals)).collect();
    (labels, exponent)
}

/// Ticks of a logarithmic axis over `[lo, hi]` (both > 0): the decades `10ⁿ` inside
/// the range, every other (or every k-th) one when there are more than `max_ticks`.
/// Call [`decade_range`] first to make sure the range holds at least one decade.
pub fn decades(lo: f64, hi: f64, max_ticks: usize) -> Ticks {
    let (a, b) = (log_floor(lo), log_ceil(hi));
    decades_between(a, b, lo, hi, max_ticks)
}

/// The range `[10^⌊log₁₀ lo⌋, 10^⌈log₁₀ hi⌉]`, so a log axis starts and ends on a
/// decade and always has two ticks. Non-positive or non-finite input gives `[1, 10]`.
pub fn decade_range(lo: f64, hi: f64) -> (f64, f64) {
    if !(lo.is_finite() && hi.is_finite() && lo > 0.0 && hi > 0.0) {
        return (1.0, 10.0);
    }
    let (a, mut b) = (log_floor(lo.min(hi)), log_ceil(hi.max(lo)));
    if b <= a {
        b = a + 1;
    }
    (10f64.powi(a), 10f64.powi(b))
}

/// Ticks of a colour bar on a `log₁₀` scale: the bar runs over the exponents
/// `[lo, hi]` (already logarithms), the ticks sit at the whole exponents inside and are
/// labelled `10ⁿ`; [`Ticks::values`] are the exponents.
pub fn log_exponents(lo: f64, hi: f64, max_ticks: usize) -> Ticks {
    let (lo, hi) = sane_range(lo, hi);
    let (a, b) = ((lo - 1e-9).ceil() as i32, (hi + 1e-9).floor() as i32);
    if b < a {
        // Less than a decade: fall back to linear ticks of the exponent itself.
        return linear(lo, hi, max_ticks);
    }
    let every = thin(a, b, max_ticks);
    let exps: Vec<i32> = (a..=b).filter(|e| (e - a) % every == 0).collect();
    Ticks {
        values: exps.iter().map(|&e| e as f64).collect(),
        labels: exps.iter().map(|&e| power_of_ten(e)).collect(),
        exponent: 0,
    }
}

fn decades_between(a: i32, b: i32, lo: f64, hi: f64, max_ticks: usize) -> Ticks {
    let every = thin(a, b, max_ticks);
    let exps: Vec<i32> = (a..=b)
        .filter(|e| (e - a) % every == 0)
        .filter(|&e| {
            let v = 10f64.powi(e);
            v >= lo * (1.0 - 1e-9) && v <= hi * (1.0 + 1e-9)
        })
        .collect();
    Ticks {
        values: exps.iter().map(|&e| 10f64.powi(e)).collect(),
        labels: exps.iter().map(|&e| power_of_ten(e)).collect(),
        exponent: 0,
    }
}

/// Every how many decades a tick goes so that `a..=b` has at most `max_ticks`.
fn thin(a: i32, b: i32, max_ticks: usize) -> i32 {
    let n = (b - a + 1).max(1) as usize;
    n.div_ceil(max_ticks.max(1)) as i32
}

/// The exponent of the last significant digit of `v > 0`: `0.25` → −2, `0.005` → −3,
/// `50` → 1, `2` → 0 (at most 15 significant digits are looked at).
fn last_digit_exponent(v: f64) -> i32 {
    let top = v.log10().floor() as i32;
    for e in (top - 15..=top).rev() {
        let m = v / 10f64.powi(e);
        // 1e-6 relative: round-off in `v` (0.1 + 0.2) must not add digits.
        if (m - m.round()).abs() <= 1e-6 * m {
            return e;
        }
    }
    top - 15
}

fn log_floor(v: f64) -> i32 {
    // 1e-9 relative slack: 1e-3 stored as 0.00099999… is still the decade −3.
    (v.log10() + 1e-9).floor() as i32
}

fn log_ceil(v: f64) -> i32 {
    (v.log10() - 1e-9).ceil() as i32
}

/// `v` with `decimals` decimals, the minus sign `−`, and no negative zero.
fn fixed(v: f64, decimals: usize) -> String {
    let s = format!("{v:.decimals$}");
    if s.starts_with('-') {
        if s[1..].chars().all(|c| c == '0' || c == '.') {
            s[1..].to_string()
        } else {
            format!("−{}", &s[1..])
        }
    } else {
        s
    }
}

/// A finite range with `hi > lo`: NaN or infinite ends become `[0, 1]`, an empty one
/// is widened by half its magnitude (or by 0.5 at zero) on each side.
fn sane_range(lo: f64, hi: f64) -> (f64, f64) {
    if !(lo.is_finite() && hi.is_finite()) {
        return (0.0, 1.0);
    }
    let (lo, hi) = (lo.min(hi), lo.max(hi));
    if hi > lo {
        return (lo, hi);
    }
    let d = if lo == 0.0 { 0.5 } else { 0.5 * lo.abs() };
    (lo - d, hi + d)
}

/// `10ⁿ` with a superscript exponent: `10⁻³`, `10⁰`, `10²`.
pub fn power_of_ten(e: i32) -> String {
    format!("10{}", superscript(e))
}

/// An integer in superscript digits: `−12` → `⁻¹²`.
pub fn superscript(e: i32) -> String {
    const DIGITS: [char; 10] = ['⁰', '¹', '²', '³', '⁴', '⁵', '⁶', '⁷', '⁸', '⁹'];
    let mut s = String::new();
    if e < 0 {
        s.push('⁻');
    }
    for c in e.unsigned_abs().to_string().chars() {
        s.push(DIGITS[c.to_digit(10).unwrap_or(0) as usize]);
    }
    s
}

#[cfg(test)]
mod tests;
