//! The sweep's tables: `runs.csv`, `timing.csv` and `summary.csv`, written and (for
//! merging shards) read with the `csv` crate and serde.
//!
//! Numbers are written as Rust's `Display` writes them (the shortest decimal that reads
//! back to the same `f64`), so reading and writing a `runs.csv` again gives the same
//! bytes: [`super::merge_shards`] relies on that. Missing values (a metric at a time
//! past the horizon) are empty fields; `final_theta_hat`, `final_theta_std` and
//! `final_theta_model_std` are `;`-separated, and so is `final_current_gain` (`k_r;k_i`,
//! empty where the gain is not estimated).
use std::path::Path;

use serde::{Deserialize, Serialize};

use super::sweep_rows::{SweepRow, TimingRow};
use super::sweep_stats::SweepStats;
use super::AppError;
use crate::io::csv_table::{CsvText, Shortest, Table};
use crate::simulation::Metric;

/// The columns of `runs.csv` before and after the metrics ([`Metric::all`], in order).
const RUNS_HEAD: [&str; 2] = ["strategy", "seed"];
const RUNS_TAIL: [&str; 8] = [
    "plans",
    "plans_optimal",
    "plans_failed",
    "limit_steps",
    "final_theta_hat",
    "final_theta_std",
    "final_theta_model_std",
    "final_current_gain",
];

/// Every column of `runs.csv`.
fn runs_cols() -> Vec<&'static str> {
    let metrics = Metric::all().iter().map(|m| m.name());
    RUNS_HEAD
        .into_iter()
        .chain(metrics)
        .chain(RUNS_TAIL)
        .collect()
}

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

fn finish(w: CsvText, errors: Result<(), String>) -> String {
    // Every field is a scalar, so serialising cannot fail; keep the first error visible.
    debug_assert!(errors.is_ok(), "{errors:?}");
    w.finish()
}

/// The text of `runs.csv`.
pub fn runs_csv(rows: &[SweepRow]) -> String {
    let mut w = CsvText::new(runs_cols());
    for r in rows {
        let mut f = vec![r.strategy.clone(), r.seed.to_string()];
        f.extend(
            r.metrics
                .iter()
                .map(|v| v.map_or_else(String::new, |v| v.to_string())),
        );
        f.extend([r.plans, r.plans_optimal, r.plans_failed, r.limit_steps].map(|n| n.to_string()));
        for v in [
            &r.final_theta_hat,
            &r.final_theta_std,
            &r.final_theta_model_std,
            &r.final_current_gain,
        ] {
            let th: Vec<String> = v.iter().map(f64::to_string).collect();
            f.push(th.join(";"));
        }
        w.record(&f);
    }
    w.finish()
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

/// The text of `summary.csv`: per strategy, the metrics in [`Metric::all`] order.
pub(crate) fn summary_csv(stats: &SweepStats) -> String {
    let mut w = CsvText::new(SUMMARY_COLS);
    let res = stats.iter().try_for_each(|(k, ms)| {
        Metric::all()
            .iter()
            .try_for_each(|m| match ms.get(m.name()) {
                Some(s) => w.row(&SummaryOut {
                    strategy: k,
                    metric: m.name(),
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
    let cols = runs_cols();
    let t = table(text, path, &cols)?;
    let n_metrics = Metric::all().len();
    t.rows
        .iter()
        .map(|(line, rec)| {
            let field = |c: usize| rec.get(c).unwrap_or("");
            let bad = |c: usize, why: &str| {
                AppError::Csv(t.error(*line, Some(c), format!("`{}` {why}", field(c))))
            };
            let real = |c: usize| {
                field(c)
                    .parse::<f64>()
                    .map_err(|_| bad(c, "is not a number"))
            };
            let whole = |c: usize| {
                field(c)
                    .parse::<u64>()
                    .map_err(|_| bad(c, "is not a whole number (or out of range)"))
            };
            let metrics = (2..2 + n_metrics)
                .map(|c| (!field(c).is_empty()).then(|| real(c)).transpose())
                .collect::<Result<_, _>>()?;
            let k = 2 + n_metrics;
            let count = |c: usize| whole(c).map(|n| n as usize);
            let list = |c: usize| -> Result<Vec<f64>, AppError> {
                field(c)
                    .split(';')
                    .filter(|x| !x.is_empty())
                    .map(|x| {
                        x.parse::<f64>().map_err(|_| {
                            let e = t.error(*line, Some(c), format!("`{x}` is not a number"));
                            AppError::Csv(e)
                        })
                    })
                    .collect()
            };
            Ok(SweepRow {
                strategy: field(0).to_string(),
                seed: whole(1)?,
                metrics,
                plans: count(k)?,
                plans_optimal: count(k + 1)?,
                plans_failed: count(k + 2)?,
                limit_steps: count(k + 3)?,
                final_theta_hat: list(k + 4)?,
                final_theta_std: list(k + 5)?,
                final_theta_model_std: list(k + 6)?,
                final_current_gain: list(k + 7)?,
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

    /// The metric columns of `runs.csv` are [`Metric::all`], in order, after strategy
    /// and seed.
    #[test]
    fn runs_columns_hold_the_metrics_in_order() {
        let names: Vec<&str> = Metric::all().iter().map(|m| m.name()).collect();
        assert_eq!(runs_cols()[2..2 + names.len()], names[..]);
    }

    fn row(strategy: &str, seed: u64) -> SweepRow {
        SweepRow {
            strategy: strategy.into(),
            seed,
            metrics: vec![
                Some(0.1 + seed as f64),
                Some(1e-7),
                Some(12345.678),
                Some(1.0),
                None,
                Some(f64::MIN_POSITIVE),
                None,
                Some(600.5),
                None,
                Some(2.0 / 3.0),
                Some(0.25),
                None,
            ],
            plans: 3,
            plans_optimal: 2,
            plans_failed: 1,
            limit_steps: 0,
            final_theta_hat: vec![0.5, -2.0, 1e300],
            final_theta_std: vec![0.25, f64::MIN_POSITIVE, 3.0],
            final_theta_model_std: vec![0.125, 1e-300, 3.0],
            final_current_gain: if seed == 0 {
                vec![1.25, -0.5]
            } else {
                Vec::new()
            },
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
             theta_model_coverage_t600,theta_model_coverage_end,\
             plans,plans_optimal,plans_failed,limit_steps,final_theta_hat,\
             final_theta_std,final_theta_model_std,final_current_gain\n"
        ));
        // The format the hand-written writer had: Display numbers, empty None.
        let line = text.lines().nth(1).unwrap();
        let expected = format!(
            "adaptive:log_det,0,0.1,0.0000001,12345.678,1,,{},,600.5,,0.6666666666666666,0.25,,3,2,1,0,0.5;-2;{},0.25;{};3,0.125;{};3,1.25;-0.5",
            f64::MIN_POSITIVE,
            1e300,
            f64::MIN_POSITIVE,
            1e-300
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
