//! The entries of a sweep: strategies, and the adaptive strategy with a chosen cost
//! measure (`adaptive:<measure>`).
use clap::ValueEnum;
use serde::{Deserialize, Serialize};

use super::AppError;
use crate::costmap::Measure;
use crate::scenario::StrategyKind;

/// One entry of a sweep: a strategy, and for the adaptive strategy optionally a cost
/// measure that replaces `costmap.measure` of the scenario.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Variant {
    /// Name in the outputs: the strategy name, or `adaptive:<measure>`.
    pub label: String,
    pub kind: StrategyKind,
    pub measure: Option<Measure>,
}

/// Every cost measure, in the order of the `Measure` enum (its `clap::ValueEnum`
/// variants: a new measure is in `--strategies all` without a list to update).
pub fn all_measures() -> Vec<Measure> {
    <Measure as ValueEnum>::value_variants().to_vec()
}

/// The snake-case name of a measure, as in scenario files and on the command line.
pub fn measure_name(m: Measure) -> String {
    m.to_possible_value()
        .map(|v| v.get_name().to_string())
        .unwrap_or_else(|| format!("{m:?}"))
}

impl Variant {
    pub fn strategy(kind: StrategyKind) -> Self {
        Self {
            label: kind.name().into(),
            kind,
            measure: None,
        }
    }

    pub fn adaptive_with(m: Measure) -> Self {
        Self {
            label: format!("adaptive:{}", measure_name(m)),
            kind: StrategyKind::Adaptive,
            measure: Some(m),
        }
    }

    /// `adaptive`, `static`, `circular`, `lawnmower`, `random_cost`, or
    /// `adaptive:<measure>` with a measure name of the scenario file (`log_det`, …).
    pub fn parse(text: &str) -> Result<Self, AppError> {
        let text = text.trim();
        let (kind, measure) = match text.split_once(':') {
            Some((k, m)) => (k, Some(m)),
            None => (text, None),
        };
        let kind = StrategyKind::parse(kind).ok_or_else(|| {
            AppError::Invalid(format!(
                "unknown strategy `{kind}` ({})",
                StrategyKind::names()
            ))
        })?;
        match measure {
            None => Ok(Self::strategy(kind)),
            Some(m) if kind == StrategyKind::Adaptive => {
                let m = <Measure as ValueEnum>::from_str(m, false).map_err(|_| {
                    AppError::Invalid(format!(
                        "unknown measure `{m}` ({})",
                        all_measures()
                            .into_iter()
                            .map(measure_name)
                            .collect::<Vec<_>>()
                            .join(", ")
                    ))
                })?;
                Ok(Self::adaptive_with(m))
            }
            Some(_) => Err(AppError::Invalid(format!(
                "`{text}`: only the adaptive strategy takes a measure"
            ))),
        }
    }

    /// The measure comparison of issue #9: the adaptive strategy with every measure,
    /// the random-cost control and the three baselines.
    pub fn measures_and_baselines() -> Vec<Self> {
        let mut v: Vec<Self> = all_measures()
            .into_iter()
            .map(Self::adaptive_with)
            .collect();
        for k in [
            StrategyKind::RandomCost,
            StrategyKind::Static,
            StrategyKind::Circular,
            StrategyKind::Lawnmower,
        ] {
            v.push(Self::strategy(k));
        }
        v
    }
}

/// A comma-separated list of [`Variant::parse`] names; `all` is
/// [`Variant::measures_and_baselines`].
pub fn parse_variants(list: &str) -> Result<Vec<Variant>, AppError> {
    let mut out = Vec::new();
    for item in list.split(',').filter(|t| !t.trim().is_empty()) {
        if item.trim() == "all" {
            out.extend(Variant::measures_and_baselines());
        } else {
            out.push(Variant::parse(item)?);
        }
    }
    Ok(out)
}
