use std::path::PathBuf;

use crate::io::ais::AisError;
use crate::io::csv_table::CsvError;
use crate::io::mission::MissionError;
use crate::scenario::ScenarioError;
use crate::simulation::{SimulationError, StrategyError};

/// Everything a command can fail with; each says what and where. A variant built from
/// another error keeps it as its [`std::error::Error::source`] (or, when it adds
/// nothing, shows it as it is), so `main` prints the chain of causes under it
/// ([`report_lines`]).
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

/// The lines `main` prints for `e`: `error: {e}`, then `  caused by: {s}` for each
/// [`std::error::Error::source`] `s` down the chain, leaving out a cause whose text its
/// parent's message already shows.
///
/// Many wrappers here put their source in their own message (`"{path}: {source}"`), so
/// that a single line names the whole cause; printing that source again under it would
/// show the same text two or three times. A cause the parent does not quote is printed,
/// and the walk goes on below a left-out cause, so no text of the chain is lost.
pub fn report_lines(e: &(dyn std::error::Error + 'static)) -> Vec<String> {
    let mut lines = vec![format!("error: {e}")];
    let mut parent = e.to_string();
    let mut src = e.source();
    while let Some(s) = src {
        let text = s.to_string();
        if !parent.contains(&text) {
            lines.push(format!("  caused by: {text}"));
        }
        parent = text;
        src = s.source();
    }
    lines
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A wrapper that quotes its source (`"{label}: {source}"`) or does not.
    #[derive(Debug, thiserror::Error)]
    enum Layer {
        #[error("{label}: {source}")]
        Quoting {
            label: &'static str,
            source: Box<dyn std::error::Error + 'static>,
        },
        #[error("{label}")]
        Silent {
            label: &'static str,
            source: Box<dyn std::error::Error + 'static>,
        },
    }

    fn io() -> Box<dyn std::error::Error + 'static> {
        Box::new(std::io::Error::new(
            std::io::ErrorKind::NotFound,
            "no such file",
        ))
    }

    #[test]
    fn a_chain_that_quotes_each_cause_prints_it_once() {
        // Three layers, each quoting the one below (a sweep run's seed, the strategy,
        // the I/O error): one line holds all, and nothing is repeated under it.
        let e = Layer::Quoting {
            label: "adaptive seed 3",
            source: Box::new(Layer::Quoting {
                label: "adaptive",
                source: io(),
            }),
        };
        let lines = report_lines(&e);
        assert_eq!(lines, ["error: adaptive seed 3: adaptive: no such file"]);
    }

    #[test]
    fn a_cause_the_parent_does_not_quote_is_printed() {
        // The middle layer keeps its source silent: its cause gets a line, and a
        // quoting layer above the silent one adds none for it.
        let e = Layer::Quoting {
            label: "sweep",
            source: Box::new(Layer::Silent {
                label: "writing runs.csv",
                source: io(),
            }),
        };
        let lines = report_lines(&e);
        assert_eq!(
            lines,
            [
                "error: sweep: writing runs.csv",
                "  caused by: no such file"
            ]
        );
        let silent_top = Layer::Silent {
            label: "writing runs.csv",
            source: io(),
        };
        assert_eq!(
            report_lines(&silent_top),
            ["error: writing runs.csv", "  caused by: no such file"]
        );
    }
}
