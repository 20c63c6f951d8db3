//! The commands behind the binary, as library functions that return data and write
//! files; the binary only parses arguments and prints.
mod bench;
mod collect;
mod compare;
mod error;
mod estimates;
mod export;
mod geo_example;
mod simulate;
mod sweep;
mod sweep_summary;

pub use bench::{bench_compare, bench_sweep, scaled_scenario, BenchRow, Spread};
pub use collect::Collector;
pub use compare::{
    build_strategy, compare, run_one, summary_table, write_outputs, StrategyRun, SummaryDoc, FRAME,
};
pub use error::AppError;
pub use estimates::{run_geo, write_estimates, EstimateRecorder};
pub use export::{export_mission, export_run_dir, read_flown, read_plans, RunRecord};
pub use geo_example::{
    generate_geo_example, geo_example_ais, GEO_EXAMPLE_MMSI, GEO_EXAMPLE_ORIGIN, GEO_EXAMPLE_START,
    GEO_EXAMPLE_TOML,
};
pub use simulate::{simulate, SimulateReport};
pub use sweep::{
    measure_name, merge_shards, parse_shard, parse_variants, runs_csv, stat, summarise, sweep,
    t975, variant_scenario, Stat, SweepOptions, SweepReport, SweepRow, SweepStats, TimingRow,
    Variant, ALL_MEASURES, BOX_METRICS, METRICS,
};
pub use sweep_summary::{markdown_table, versus, Verdict, CONTROL};

use std::path::Path;

/// Create the output folder (and parents), with an error that names it.
pub(crate) fn ensure_dir(dir: &Path) -> Result<(), AppError> {
    std::fs::create_dir_all(dir).map_err(|source| AppError::Io {
        path: dir.to_path_buf(),
        source,
    })
}

/// A progress bar on stderr (hidden when stderr is not a terminal).
pub(crate) fn progress_bar(len: u64, what: &str) -> indicatif::ProgressBar {
    let pb = indicatif::ProgressBar::new(len);
    pb.set_style(
        indicatif::ProgressStyle::with_template(
            "{prefix:>12} [{bar:40}] {pos}/{len} {msg} ({elapsed}, eta {eta})",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
        .progress_chars("=> "),
    );
    pb.set_prefix(what.to_string());
    pb
}

/// The cost source of the adaptive strategy: the Gramian measure the scenario chooses.
pub(crate) fn gramian_cost_source(
    s: &crate::scenario::Scenario,
) -> Result<Box<dyn crate::simulation::strategies::CostSource>, AppError> {
    Ok(Box::new(crate::simulation::strategies::GramianCost {
        sensor: s.sensing.model,
        p3_initial: s.observer.p3_initial,
    }))
}
