//! The sweep's tables: `runs.csv`, `timing.csv` and `summary.csv`, written and (for
//! merging shards) read with the `csv` crate and serde.
//!
//! Numbers are written as Rust's `Display` writes them (the shortest decimal that reads
//! back to the same `f64`), so reading and writing a `runs.csv` again gives the same
//! bytes: [`super::merge_shards`] relies on that. Missing values (a metric at a time
//! past the horizon) are empty fields; `final_theta_hat` is `;`-separated.
use std::path::Path;

use serde::{Deserialize, Serialize};

use super::sweep_rows::{SweepRow, TimingRow, METRICS};
use super::sweep_stats::SweepStats;
use super::AppError;
use crate::io::csv_table::{CsvText, Shortest, Table};

const RUNS_COLS: [&str; 17] = [
    "strategy",
    "seed",
    "theta_error_integral",
    "concentration_error_integral",
    "chi3_error_integral",
    "theta_error_t100",
    "theta_error_t300",
    "concentration_error_t100",
    "concentration_error_t300",
    "theta_time_to_10pct_all",
    "theta_coverage_t600",
    "theta_coverage_end",
    "plans",
    "plans_optimal",
    "plans_failed",
    "limit_steps",
    "final_theta_hat",
];

const TIMING_COLS: [&str; 6] = [
    "strategy",
    "seed",
    "wall_seconds",
    "plan_seconds_mean",
    "plan_seconds_max",
    "copied_from_seed",
];

const SUMMARY_COLS: [&str; 10] = [
    "strategy",
    "metric",
    "n",
    "mean",
    "std",
    "t_quantile",
    "ci95_low",
    "ci95_high",
    "min",
    "max",
];

/// A `runs.csv` record as written (field order = [`RUNS_COLS`]).
#[derive(Serialize)]
struct RunsOut<'a> {
    strategy: &'a str,
    seed: u64,
    theta_error_integral: Shortest,
    concentration_error_integral: Shortest,
    chi3_error_integral: Shortest,
    theta_error_t100: Option<Shortest>,
    theta_error_t300: Option<Shortest>,
    concentration_error_t100: Option<Shortest>,
    concentration_error_t300: Option<Shortest>,
    theta_time_to_10pct_all: Option<Shortest>,
    theta_coverage_t600: Option<Shortest>,
    theta_coverage_end: Option<Shortest>,
    plans: usize,
    plans_optimal: usize,
    plans_failed: usize,
    limit_steps: usize,
    final_theta_hat: String,
}

/// A `runs.csv` record as read.
#[derive(Deserialize)]
struct RunsIn {
    strategy: String,
    seed: u64,
    theta_error_integral: f64,
    concentration_error_integral: f64,
    chi3_error_integral: f64,
    theta_error_t100: Option<f64>,
    theta_error_t300: Option<f64>,
    concentration_error_t100: Option<f64>,
    concentration_error_t300: Option<f64>,
    theta_time_to_10pct_all: Option<f64>,
    theta_coverage_t600: Option<f64>,
    theta_coverage_end: Option<f64>,
    plans: usize,
    plans_optimal: usize,
    plans_failed: usize,
    limit_steps: usize,
    final_theta_hat: String,
}

#[derive(Serialize)]
struct TimingOut<'a> {
    strategy: &'a str,
    seed: u64,
    wall_seconds: Shortest,
    plan_seconds_mean: Shortest,
    plan_seconds_max: Shortest,
    copied_from_seed: Option<u64>,
}

#[derive(Deserialize)]
struct TimingIn {
    strategy: String,
    seed: u64,
    wall_seconds: f64,
    plan_seconds_mean: f64,
    plan_seconds_max: f64,
    copied_from_seed: Option<u64>,
}

#[derive(Serialize)]
struct SummaryOut<'a> {
    strategy: &'a str,
    metric: &'a str,
    n: usize,
    mean: Shortest,
    std: Shortest,
    t_quantile: Shortest,
    ci95_low: Shortest,
    ci95_high: Shortest,
    min: Shortest,
    max: Shortest,
}

fn sh(v: Option<f64>) -> Option<Shortest> {
    v.map(Shortest)
}

fn finish(w: CsvText, errors: Result<(), String>) -> String {
    // Every field is a scalar, so serialising cannot fail; keep the first error visible.
    debug_assert!(errors.is_ok(), "{errors:?}");
    w.finish()
}

/// The text of `runs.csv`.
pub fn runs_csv(rows: &[SweepRow]) -> String {
    let mut w = CsvText::new(RUNS_COLS);
    let res = rows.iter().try_for_each(|r| {
        let th: Vec<String> = r.final_theta_hat.iter().map(f64::to_string).collect();
        w.row(&RunsOut {
            strategy: &r.strategy,
            seed: r.seed,
            theta_error_integral: Shortest(r.theta_error_integral),
            concentration_error_integral: Shortest(r.concentration_error_integral),
            chi3_error_integral: Shortest(r.chi3_error_integral),
            theta_error_t100: sh(r.theta_error_t100),
            theta_error_t300: sh(r.theta_error_t300),
            concentration_error_t100: sh(r.concentration_error_t100),
            concentration_error_t300: sh(r.concentration_error_t300),
            theta_time_to_10pct_all: sh(r.theta_time_to_10pct_all),
            theta_coverage_t600: sh(r.theta_coverage_t600),
            theta_coverage_end: sh(r.theta_coverage_end),
            plans: r.plans,
            plans_optimal: r.plans_optimal,
            plans_failed: r.plans_failed,
            limit_steps: r.limit_steps,
            final_theta_hat: th.join(";"),
        })
    });
    finish(w, res)
}

/// The text of `timing.csv`.
pub(crate) fn timing_csv(rows: &[TimingRow]) -> String {
    let mut w = CsvText::new(TIMING_COLS);
    let res = rows.iter().try_for_each(|r| {
        w.row(&TimingOut {
            strategy: &r.strategy,
            seed: r.seed,
            wall_seconds: Shortest(r.wall_seconds),
            plan_seconds_mean: Shortest(r.plan_seconds_mean),
            plan_seconds_max: Shortest(r.plan_seconds_max),
            copied_from_seed: r.copied_from_seed,
        })
    });
    finish(w, res)
}

/// The text of `summary.csv`: per strategy, the metrics in [`METRICS`] order.
pub(crate) fn summary_csv(stats: &SweepStats) -> String {
    let mut w = CsvText::new(SUMMARY_COLS);
    let res = stats.iter().try_for_each(|(k, ms)| {
        METRICS.iter().try_for_each(|m| match ms.get(*m) {
            Some(s) => w.row(&SummaryOut {
                strategy: k,
                metric: m,
                n: s.n,
                mean: Shortest(s.mean),
                std: Shortest(s.std),
                t_quantile: Shortest(s.t_quantile),
                ci95_low: Shortest(s.ci95_low),
                ci95_high: Shortest(s.ci95_high),
                min: Shortest(s.min),
                max: Shortest(s.max),
            }),
            None => Ok(()),
        })
    });
    finish(w, res)
}

/// Parse `text` as a table whose header must be exactly `cols`.
fn table(text: &str, path: &Path, cols: &[&str]) -> Result<Table, AppError> {
    let t = Table::parse(text, path, false)?;
    if !t.headers.iter().eq(cols.iter().copied()) {
        return Err(AppError::Invalid(format!(
            "{}: line 1: unexpected header (expected `{}`)",
            path.display(),
            cols.join(",")
        )));
    }
    Ok(t)
}

/// Read the text of a `runs.csv` (`path` names it in errors).
pub(crate) fn parse_runs_csv(text: &str, path: &Path) -> Result<Vec<SweepRow>, AppError> {
    let t = table(text, path, &RUNS_COLS)?;
    let theta_col = RUNS_COLS.len() - 1;
    t.deserialize::<RunsIn>()?
        .into_iter()
        .map(|(line, r)| {
            let final_theta_hat = r
                .final_theta_hat
                .split(';')
                .filter(|x| !x.is_empty())
                .map(|x| {
                    x.parse::<f64>().map_err(|_| {
                        let e = t.error(line, Some(theta_col), format!("`{x}` is not a number"));
                        AppError::Csv(e)
                    })
                })
                .collect::<Result<_, _>>()?;
            Ok(SweepRow {
                strategy: r.strategy,
                seed: r.seed,
                theta_error_integral: r.theta_error_integral,
                concentration_error_integral: r.concentration_error_integral,
                chi3_error_integral: r.chi3_error_integral,
                theta_error_t100: r.theta_error_t100,
                theta_error_t300: r.theta_error_t300,
                concentration_error_t100: r.concentration_error_t100,
                concentration_error_t300: r.concentration_error_t300,
                theta_time_to_10pct_all: r.theta_time_to_10pct_all,
                theta_coverage_t600: r.theta_coverage_t600,
                theta_coverage_end: r.theta_coverage_end,
                plans: r.plans,
                plans_optimal: r.plans_optimal,
                plans_failed: r.plans_failed,
                limit_steps: r.limit_steps,
                final_theta_hat,
            })
        })
        .collect()
}

/// Read the text of a `timing.csv` (`path` names it in errors).
pub(crate) fn parse_timing_csv(text: &str, path: &Path) -> Result<Vec<TimingRow>, AppError> {
    let t = table(text, path, &TIMING_COLS)?;
    Ok(t.deserialize::<TimingIn>()?
        .into_iter()
        .map(|(_, r)| TimingRow {
            strategy: r.strategy,
            seed: r.seed,
            wall_seconds: r.wall_seconds,
            plan_seconds_mean: r.plan_seconds_mean,
            plan_seconds_max: r.plan_seconds_max,
            copied_from_seed: r.copied_from_seed,
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The metric columns of `runs.csv` are [`METRICS`], in order, after strategy and seed.
    #[test]
    fn runs_columns_hold_the_metrics_in_order() {
        assert_eq!(RUNS_COLS[2..2 + METRICS.len()], METRICS);
    }

    fn row(strategy: &str, seed: u64) -> SweepRow {
        SweepRow {
            strategy: strategy.into(),
            seed,
            theta_error_integral: 0.1 + seed as f64,
            concentration_error_integral: 1e-7,
            chi3_error_integral: 12345.678,
            theta_error_t100: Some(1.0),
            theta_error_t300: None,
            concentration_error_t100: Some(f64::MIN_POSITIVE),
            concentration_error_t300: None,
            theta_time_to_10pct_all: Some(600.5),
            theta_coverage_t600: None,
            theta_coverage_end: Some(2.0 / 3.0),
            plans: 3,
            plans_optimal: 2,
            plans_failed: 1,
            limit_steps: 0,
            final_theta_hat: vec![0.5, -2.0, 1e300],
        }
    }

    #[test]
    fn runs_csv_round_trips_byte_for_byte() {
        let rows = vec![row("adaptive:log_det", 0), row("circular", 1)];
        let text = runs_csv(&rows);
        assert!(text.starts_with(
            "strategy,seed,theta_error_integral,concentration_error_integral,chi3_error_integral,\
             theta_error_t100,theta_error_t300,concentration_error_t100,concentration_error_t300,\
             theta_time_to_10pct_all,theta_coverage_t600,theta_coverage_end,\
             plans,plans_optimal,plans_failed,limit_steps,final_theta_hat\n"
        ));
        // The format the hand-written writer had: Display numbers, empty None.
        let line = text.lines().nth(1).unwrap();
        let expected = format!(
            "adaptive:log_det,0,0.1,0.0000001,12345.678,1,,{},,600.5,,0.6666666666666666,3,2,1,0,0.5;-2;{}",
            f64::MIN_POSITIVE,
            1e300
        );
        assert_eq!(line, expected);
        let p = Path::new("runs.csv");
        let back = parse_runs_csv(&text, p).unwrap();
        assert_eq!(back, rows);
        assert_eq!(runs_csv(&back), text);
        // CRLF line ends and trailing empty lines read the same.
        let crlf = format!("{}\r\n\r\n", text.replace('\n', "\r\n"));
        assert_eq!(parse_runs_csv(&crlf, p).unwrap(), rows);
    }

    #[test]
    fn bad_runs_csv_names_line_and_column() {
        let mut text = runs_csv(&[row("a", 0), row("b", 1)]);
        text = text.replacen(",12345.678,", ",zz,", 2);
        let e = parse_runs_csv(&text, Path::new("d/runs.csv"))
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "d/runs.csv: line 2, column `chi3_error_integral`: `zz` is not a number"
        );
        let e = parse_runs_csv("strategy,seed\n", Path::new("r.csv")).unwrap_err();
        assert!(e.to_string().contains("line 1: unexpected header"), "{e}");
        let bad_theta = runs_csv(&[row("a", 0)]).replace("0.5;-2", "0.5;x");
        let e = parse_runs_csv(&bad_theta, Path::new("r.csv")).unwrap_err();
        assert!(
            e.to_string().contains("column `final_theta_hat`: `x`"),
            "{e}"
        );
    }

    #[test]
    fn timing_csv_round_trips() {
        let rows = vec![
            TimingRow {
                strategy: "circular".into(),
                seed: 0,
                wall_seconds: 1.25,
                plan_seconds_mean: 0.0,
                plan_seconds_max: 3e-5,
                copied_from_seed: None,
            },
            TimingRow {
                strategy: "circular".into(),
                seed: 1,
                wall_seconds: 1.25,
                plan_seconds_mean: 0.0,
                plan_seconds_max: 3e-5,
                copied_from_seed: Some(0),
            },
        ];
        let text = timing_csv(&rows);
        assert_eq!(
            text,
            "strategy,seed,wall_seconds,plan_seconds_mean,plan_seconds_max,copied_from_seed\n\
             circular,0,1.25,0,0.00003,\ncircular,1,1.25,0,0.00003,0\n"
        );
        let back = parse_timing_csv(&text, Path::new("timing.csv")).unwrap();
        assert_eq!(back, rows);
    }
}
