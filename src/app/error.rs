use std::path::PathBuf;

use crate::io::ais::AisError;
use crate::io::csv_table::CsvError;
use crate::io::mission::MissionError;
use crate::scenario::ScenarioError;
use crate::simulation::{SimulationError, StrategyError};

/// Everything a command can fail with; each says what and where. A variant built from
/// another error keeps it as its [`std::error::Error::source`] (or, when it adds
/// nothing, shows it as it is), so `main` prints the chain of causes under it.
#[derive(Debug, thiserror::Error)]
pub enum AppError {
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("writing {0}")]
    Output(String),
    /// An output that could not be made or written, with the error that stopped it.
    #[error("writing {0}")]
    Write(#[source] WriteError),
    #[error(transparent)]
    CostMap(#[from] crate::costmap::CostMapError),
    /// A strategy that could not be set up.
    #[error(transparent)]
    Strategy(#[from] StrategyError),
    /// A closed-loop run that failed (its strategy, observer or dynamics).
    #[error(transparent)]
    Simulation(#[from] SimulationError),
    /// One run of a sweep failed: its variant's label and seed.
    #[error("{label} seed {seed}: {source}")]
    SweepRun {
        label: String,
        seed: u64,
        source: SimulationError,
    },
    /// A run directory's file that does not read or write.
    #[error(transparent)]
    RunDir(#[from] crate::rundir::RunDirError),
    /// A CSV input (a sweep's `runs.csv` or `timing.csv`) that does not hold
    /// what it must; names the file, line and column.
    #[error(transparent)]
    Csv(#[from] CsvError),
    /// A `[geo]` value out of range; names the key.
    #[error(transparent)]
    Geo(#[from] crate::field_error::FieldError),
    /// A JSON file that does not parse.
    #[error("{path}: {source}")]
    Json {
        path: PathBuf,
        source: serde_json::Error,
    },
    /// A mission that cannot be made for a run directory.
    #[error("{dir}: {source}")]
    Mission { dir: PathBuf, source: MissionError },
    /// The `plan` command's input or request.
    #[error(transparent)]
    Plan(#[from] crate::planning::PlanCliError),
    /// The map server did not start.
    #[cfg(feature = "serve")]
    #[error(transparent)]
    Serve(#[from] crate::serve::ServeError),
    /// A current forecast that cannot be read, with the option that named it.
    #[cfg(feature = "netcdf")]
    #[error("{option}: {source}")]
    Forcing {
        option: &'static str,
        source: crate::io::netcdf_reader::ForcingError,
    },
    /// An AIS file that cannot be read, with the option that named it.
    #[error("{option}: {source}")]
    Ais {
        option: &'static str,
        source: AisError,
    },
    /// `init` wrote a scenario that its own loader refuses.
    #[error("init made a scenario that does not load (please report it): {0}")]
    InitScenario(#[source] ScenarioError),
    #[error("{0}")]
    Invalid(String),
}

/// What stopped an output from being written ([`AppError::Write`]); each shows as the
/// error it holds.
#[derive(Debug, thiserror::Error)]
pub enum WriteError {
    #[error(transparent)]
    Io(#[from] std::io::Error),
    #[error(transparent)]
    Json(#[from] serde_json::Error),
    #[error(transparent)]
    CostMap(#[from] crate::costmap::CostMapError),
    #[error(transparent)]
    Mission(#[from] MissionError),
    #[cfg(feature = "netcdf")]
    #[error(transparent)]
    Netcdf(#[from] crate::io::cf_writer::CfWriteError),
}

impl AppError {
    /// `map_err(AppError::write)`: an output that could not be written, its error kept.
    pub(crate) fn write(e: impl Into<WriteError>) -> AppError {
        AppError::Write(e.into())
    }

    pub(crate) fn io(path: &std::path::Path) -> impl FnOnce(std::io::Error) -> AppError + '_ {
        move |source| AppError::Io {
            path: path.to_path_buf(),
            source,
        }
    }
}
