//! The sweep's verdict against the control: does a strategy's mean integrated error
//! differ from `random_cost`'s by more than the two 95 % intervals (issue #9)?
//!
//! With intervals `[a₋, a₊]` for the strategy and `[r₋, r₊]` for the control,
//! [`versus`] says `Better` when `a₊ < r₋`, `Worse` when `a₋ > r₊` and `Overlap`
//! otherwise. Lower errors are better. A seed-independent strategy (every seed gives
//! the same run) has `n` equal samples and the zero-width interval `[x̄, x̄]`, which is
//! exact for it; one sample (`n = 1`) has no interval and gives `NoInterval`.
use std::fmt;

use super::sweep_stats::Stat;
use super::sweep_stats::SweepStats;
use crate::simulation::Metric;

/// The control strategy every row is compared with.
pub const CONTROL: &str = "random_cost";

/// How one strategy's mean compares with the control's, for one metric.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Verdict {
    /// Its whole interval lies below the control's.
    Better,
    /// The intervals overlap: no difference shown.
    Overlap,
    /// Its whole interval lies above the control's.
    Worse,
    /// One side has a single sample, so no interval.
    NoInterval,
}

impl fmt::Display for Verdict {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Verdict::Better => "better",
            Verdict::Overlap => "overlap",
            Verdict::Worse => "worse",
            Verdict::NoInterval => "–",
        })
    }
}

/// The interval of the mean, or `None` without one (`n < 2` or non-finite bounds).
fn interval(s: &Stat) -> Option<(f64, f64)> {
    (s.n >= 2 && s.ci95_low.is_finite() && s.ci95_high.is_finite())
        .then_some((s.ci95_low, s.ci95_high))
}

/// `x` against the `control` (lower is better).
pub fn versus(x: &Stat, control: &Stat) -> Verdict {
    match (interval(x), interval(control)) {
        (Some((_, hi)), Some((lo_c, _))) if hi < lo_c => Verdict::Better,
        (Some((lo, _)), Some((_, hi_c))) if lo > hi_c => Verdict::Worse,
        (Some(_), Some(_)) => Verdict::Overlap,
        _ => Verdict::NoInterval,
    }
}

/// The per-strategy mean and 95 % interval of the two headline integrals as a Markdown
/// table (RESULTS.md, `summary.md`), with the verdict against [`CONTROL`] when the
/// sweep ran it.
pub fn markdown_table(stats: &SweepStats) -> String {
    const METRICS: [&str; 2] = [
        Metric::ThetaErrorIntegral.name(),
        Metric::ConcentrationErrorIntegral.name(),
    ];
    let control = stats.get(CONTROL);
    let mut t =
        String::from("| strategy | n | ∫‖θ−θ̂‖dt mean | 95 % CI | ∫‖c−ĉ‖dt mean | 95 % CI |");
    if control.is_some() {
        t.push_str(&format!(" θ vs {CONTROL} | c vs {CONTROL} |"));
    }
    t.push_str("\n|---|---:|---:|---:|---:|---:|");
    if control.is_some() {
        t.push_str("---|---|");
    }
    t.push('\n');
    let ci = |s: &Stat| match interval(s) {
        Some((lo, hi)) if lo == hi => "(zero width)".to_string(),
        Some((lo, hi)) => format!("[{lo:.4}, {hi:.4}]"),
        None => "–".into(),
    };
    for (k, ms) in stats {
        let (Some(a), Some(b)) = (ms.get(METRICS[0]), ms.get(METRICS[1])) else {
            continue;
        };
        t.push_str(&format!(
            "| {k} | {} | {:.4} | {} | {:.4} | {} |",
            a.n,
            a.mean,
            ci(a),
            b.mean,
            ci(b)
        ));
        if let Some(c) = control {
            for (m, x) in METRICS.iter().zip([a, b]) {
                let v = match c.get(*m) {
                    _ if k == CONTROL => "control".to_string(),
                    Some(cs) => versus(x, cs).to_string(),
                    None => "–".into(),
                };
                t.push_str(&format!(" {v} |"));
            }
        }
        t.push('\n');
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    fn stat(n: usize, lo: f64, hi: f64) -> Stat {
        Stat {
            n,
            mean: 0.5 * (lo + hi),
            std: 0.0,
            t_quantile: 2.0,
            ci95_low: lo,
            ci95_high: hi,
            min: lo,
            max: hi,
        }
    }

    #[test]
    fn verdicts_follow_the_intervals() {
        let control = stat(20, 2.0, 3.0);
        assert_eq!(versus(&stat(20, 1.0, 1.9), &control), Verdict::Better);
        assert_eq!(versus(&stat(20, 1.0, 2.1), &control), Verdict::Overlap);
        assert_eq!(versus(&stat(20, 3.1, 4.0), &control), Verdict::Worse);
        // Zero-width (seed-independent) rows are decided by their mean.
        assert_eq!(versus(&stat(20, 1.5, 1.5), &control), Verdict::Better);
        assert_eq!(versus(&stat(20, 2.5, 2.5), &control), Verdict::Overlap);
        // One sample has no interval: no verdict either way.
        let one = Stat {
            ci95_low: f64::NAN,
            ci95_high: f64::NAN,
            ..stat(1, 1.0, 1.0)
        };
        assert_eq!(versus(&one, &control), Verdict::NoInterval);
        assert_eq!(versus(&control, &one), Verdict::NoInterval);
    }

    #[test]
    fn table_marks_the_control_and_the_verdicts() {
        let mut stats = SweepStats::new();
        let put = |stats: &mut SweepStats, k: &str, th: Stat, c: Stat| {
            let mut m = std::collections::BTreeMap::new();
            m.insert("theta_error_integral".to_string(), th);
            m.insert("concentration_error_integral".to_string(), c);
            stats.insert(k.to_string(), m);
        };
        put(
            &mut stats,
            "adaptive",
            stat(20, 1.5, 1.5),
            stat(20, 300.0, 300.0),
        );
        put(
            &mut stats,
            CONTROL,
            stat(20, 2.0, 3.0),
            stat(20, 200.0, 250.0),
        );
        let t = markdown_table(&stats);
        let line = |k: &str| {
            t.lines()
                .find(|l| l.starts_with(&format!("| {k} |")))
                .unwrap()
        };
        assert!(line("adaptive").ends_with(" better | worse |"), "{t}");
        assert!(line(CONTROL).ends_with(" control | control |"), "{t}");
        // Without the control there are no verdict columns.
        stats.remove(CONTROL);
        assert!(!markdown_table(&stats).contains("vs"));
    }
}
