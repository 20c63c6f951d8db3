//! The figures by which runs are compared: one list, [`Metric`], that `runs.csv`,
//! `summary.csv`, `summary.json`, the box plots and the `compare` table all read.
//!
//! Each metric knows its name (the column of `runs.csv` and the key of the sweep's
//! `summary.json`), its value in a [`RunSummary`] (`PAPER-SCENARIO.md` §11 for the
//! integrals and marks; issue 23 for the leak-rate figures), its axis title and whether
//! it gets a box plot. The list is the enum's own (`clap::ValueEnum::value_variants`),
//! so a new metric is one arm here and the compiler finds every match on it.
use clap::ValueEnum;

use super::record::RunSummary;

/// A scalar figure of one run; lower is better except for the coverages.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, ValueEnum)]
pub enum Metric {
    /// `∫₀^T ‖θ − θ̂‖₂ dt`, (g s⁻¹)·s.
    #[value(name = "theta_error_integral")]
    ThetaErrorIntegral,
    /// `∫₀^T ‖c − ĉ‖₂ dt`, unit of `c` × s.
    #[value(name = "concentration_error_integral")]
    ConcentrationErrorIntegral,
    /// `∫₀^T ‖χ₃‖₂ dt` (27), unit of `c` × s.
    #[value(name = "chi3_error_integral")]
    Chi3ErrorIntegral,
    /// `‖θ − θ̂‖₂` at `t = 100 s`, g s⁻¹.
    #[value(name = "theta_error_t100")]
    ThetaErrorT100,
    /// `‖θ − θ̂‖₂` at `t = 300 s`, g s⁻¹.
    #[value(name = "theta_error_t300")]
    ThetaErrorT300,
    /// `‖c − ĉ‖₂` at `t = 100 s`, unit of `c`.
    #[value(name = "concentration_error_t100")]
    ConcentrationErrorT100,
    /// `‖c − ĉ‖₂` at `t = 300 s`, unit of `c`.
    #[value(name = "concentration_error_t300")]
    ConcentrationErrorT300,
    /// When every `θ̂ᵢ` is within 10 % of `θᵢ` for good, s (`None`: never).
    #[value(name = "theta_time_to_10pct_all")]
    ThetaTimeTo10pctAll,
    /// The fraction of sources with `θᵢ ∈ θ̂ᵢ ± 2σᵢ` at `t = 600 s`.
    #[value(name = "theta_coverage_t600")]
    ThetaCoverageT600,
    /// The same fraction at the end of the run.
    #[value(name = "theta_coverage_end")]
    ThetaCoverageEnd,
    /// [`Metric::ThetaCoverageT600`] with the model's own `σᵢ` (`√diag Σ_θ`, before
    /// the score check's widening, `estimation::score_check`).
    #[value(name = "theta_model_coverage_t600")]
    ThetaModelCoverageT600,
    /// [`Metric::ThetaCoverageEnd`] with the model's own `σᵢ`.
    #[value(name = "theta_model_coverage_end")]
    ThetaModelCoverageEnd,
}

impl Metric {
    /// Every metric, in the order of the enum (the column order of `runs.csv`).
    pub fn all() -> &'static [Metric] {
        Self::value_variants()
    }

    /// The name: the column of `runs.csv`, the key of `summary.json`.
    pub const fn name(self) -> &'static str {
        match self {
            Metric::ThetaErrorIntegral => "theta_error_integral",
            Metric::ConcentrationErrorIntegral => "concentration_error_integral",
            Metric::Chi3ErrorIntegral => "chi3_error_integral",
            Metric::ThetaErrorT100 => "theta_error_t100",
            Metric::ThetaErrorT300 => "theta_error_t300",
            Metric::ConcentrationErrorT100 => "concentration_error_t100",
            Metric::ConcentrationErrorT300 => "concentration_error_t300",
            Metric::ThetaTimeTo10pctAll => "theta_time_to_10pct_all",
            Metric::ThetaCoverageT600 => "theta_coverage_t600",
            Metric::ThetaCoverageEnd => "theta_coverage_end",
            Metric::ThetaModelCoverageT600 => "theta_model_coverage_t600",
            Metric::ThetaModelCoverageEnd => "theta_model_coverage_end",
        }
    }

    /// The metric named `name`, if there is one.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::all().iter().copied().find(|m| m.name() == name)
    }

    /// Its value in a run's summary (`None` where the run did not reach it).
    pub fn of(self, s: &RunSummary) -> Option<f64> {
        match self {
            Metric::ThetaErrorIntegral => Some(s.theta_error_integral),
            Metric::ConcentrationErrorIntegral => Some(s.concentration_error_integral),
            Metric::Chi3ErrorIntegral => Some(s.chi3_error_integral),
            Metric::ThetaErrorT100 => s.theta_error_t100,
            Metric::ThetaErrorT300 => s.theta_error_t300,
            Metric::ConcentrationErrorT100 => s.concentration_error_t100,
            Metric::ConcentrationErrorT300 => s.concentration_error_t300,
            Metric::ThetaTimeTo10pctAll => s.theta_time_to_10pct_all,
            Metric::ThetaCoverageT600 => s.theta_coverage_t600,
            Metric::ThetaCoverageEnd => s.theta_coverage_end,
            Metric::ThetaModelCoverageT600 => s.theta_model_coverage_t600,
            Metric::ThetaModelCoverageEnd => s.theta_model_coverage_end,
        }
    }

    /// Whether the sweep draws `box_<name>.png` for it (the three integrals).
    pub fn box_plot(self) -> bool {
        matches!(
            self,
            Metric::ThetaErrorIntegral
                | Metric::ConcentrationErrorIntegral
                | Metric::Chi3ErrorIntegral
        )
    }

    /// Its column in the table `compare` and `run` print: header and width (`None`:
    /// not in the table).
    pub fn table_column(self) -> Option<(&'static str, usize)> {
        Some(match self {
            Metric::ThetaErrorIntegral => ("∫|θ−θ̂|dt", 12),
            Metric::ConcentrationErrorIntegral => ("∫‖c−ĉ‖dt", 12),
            Metric::Chi3ErrorIntegral => ("∫‖χ₃‖dt", 12),
            Metric::ThetaErrorT100 => ("|θ−θ̂|@100", 11),
            Metric::ThetaErrorT300 => ("|θ−θ̂|@300", 11),
            Metric::ConcentrationErrorT100 => ("‖c−ĉ‖@100", 11),
            Metric::ConcentrationErrorT300 => ("‖c−ĉ‖@300", 11),
            Metric::ThetaTimeTo10pctAll => ("θ±10% s", 9),
            Metric::ThetaCoverageT600
            | Metric::ThetaModelCoverageT600
            | Metric::ThetaModelCoverageEnd => return None,
            Metric::ThetaCoverageEnd => ("2σ@end", 7),
        })
    }

    /// Its value as that table writes it: `-` where the run did not reach it, `never`
    /// for a leak rate that never held within 10 %.
    pub fn table_cell(self, v: Option<f64>) -> String {
        match (self, v) {
            (Metric::ThetaTimeTo10pctAll, None) => "never".into(),
            (_, None) => "-".into(),
            (Metric::ThetaTimeTo10pctAll, Some(v)) => format!("{v:.0}"),
            (
                Metric::ThetaCoverageT600
                | Metric::ThetaCoverageEnd
                | Metric::ThetaModelCoverageT600
                | Metric::ThetaModelCoverageEnd,
                Some(v),
            ) => format!("{v:.2}"),
            (
                Metric::ThetaErrorIntegral
                | Metric::ConcentrationErrorIntegral
                | Metric::Chi3ErrorIntegral,
                Some(v),
            ) => format!("{v:.4e}"),
            (_, Some(v)) => format!("{v:.3e}"),
        }
    }

    /// The axis title of its plots, with the unit.
    pub fn title(self) -> String {
        match self {
            Metric::ThetaErrorIntegral => "∫‖θ − estimate‖₂ dt (g)".into(),
            Metric::ConcentrationErrorIntegral => "∫‖c − ĉ‖₂ dt (unit of c × s)".into(),
            Metric::Chi3ErrorIntegral => "∫‖χ₃‖₂ dt (unit of c × s)".into(),
            Metric::ThetaErrorT100 => "‖θ − estimate‖₂ at t = 100 s (g/s)".into(),
            Metric::ThetaErrorT300 => "‖θ − estimate‖₂ at t = 300 s (g/s)".into(),
            Metric::ConcentrationErrorT100 => "‖c − ĉ‖₂ at t = 100 s (unit of c)".into(),
            Metric::ConcentrationErrorT300 => "‖c − ĉ‖₂ at t = 300 s (unit of c)".into(),
            Metric::ThetaTimeTo10pctAll => "time to every θ within 10 % (s)".into(),
            Metric::ThetaCoverageT600 => "θ in θ̂ ± 2σ at t = 600 s (fraction)".into(),
            Metric::ThetaCoverageEnd => "θ in θ̂ ± 2σ at the end (fraction)".into(),
            Metric::ThetaModelCoverageT600 => {
                "θ in θ̂ ± 2σ (model σ) at t = 600 s (fraction)".into()
            }
            Metric::ThetaModelCoverageEnd => "θ in θ̂ ± 2σ (model σ) at the end (fraction)".into(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The names are distinct, read back, and are `clap`'s names for the same variant,
    /// so `--metric NAME` and the CSV column agree.
    #[test]
    fn names_are_distinct_and_read_back() {
        let all = Metric::all();
        assert_eq!(all.len(), 12);
        for (i, m) in all.iter().enumerate() {
            assert_eq!(Metric::from_name(m.name()), Some(*m));
            let pv = m.to_possible_value().expect("every metric has a name");
            assert_eq!(pv.get_name(), m.name());
            assert!(all[..i].iter().all(|o| o.name() != m.name()));
        }
        assert_eq!(Metric::from_name("wall_seconds"), None);
    }

    /// Each metric reads its own field of the summary: every field set to a distinct
    /// value comes back through exactly one metric.
    #[test]
    fn each_metric_reads_its_own_field() {
        let s = RunSummary {
            theta_error_integral: 1.0,
            concentration_error_integral: 2.0,
            chi3_error_integral: 3.0,
            theta_error_t100: Some(4.0),
            theta_error_t300: Some(5.0),
            concentration_error_t100: Some(6.0),
            concentration_error_t300: Some(7.0),
            theta_time_to_10pct_all: Some(8.0),
            theta_coverage_t600: Some(9.0),
            theta_coverage_end: Some(10.0),
            theta_model_coverage_t600: Some(11.0),
            theta_model_coverage_end: Some(12.0),
            ..RunSummary::default()
        };
        let got: Vec<f64> = Metric::all().iter().map(|m| m.of(&s).unwrap()).collect();
        assert_eq!(got, (1..=12).map(f64::from).collect::<Vec<_>>());
        let boxed: Vec<&str> = Metric::all()
            .iter()
            .filter(|m| m.box_plot())
            .map(|m| m.name())
            .collect();
        assert_eq!(
            boxed,
            [
                "theta_error_integral",
                "concentration_error_integral",
                "chi3_error_integral"
            ]
        );
    }
}
