use std::path::PathBuf;

/// Everything a command can fail with; each says what and where.
#[derive(Debug, thiserror::Error)]
pub enum AppError {
    #[error(transparent)]
    Scenario(#[from] crate::scenario::ScenarioError),
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("writing {0}")]
    Output(String),
    #[error(transparent)]
    CostMap(#[from] crate::costmap::CostMapError),
    #[error("{0}")]
    Invalid(String),
}

impl From<crate::rundir::RunDirError> for AppError {
    fn from(e: crate::rundir::RunDirError) -> Self {
        match e {
            crate::rundir::RunDirError::Invalid(m) => AppError::Invalid(m),
            crate::rundir::RunDirError::Output(m) => AppError::Output(m),
        }
    }
}

impl AppError {
    pub(crate) fn io(path: &std::path::Path) -> impl FnOnce(std::io::Error) -> AppError + '_ {
        move |source| AppError::Io {
            path: path.to_path_buf(),
            source,
        }
    }
}
