//! Scenario files: every parameter of `PAPER-SCENARIO.md` in one typed TOML document.
//!
//! Loading is two steps: deserialisation (`deny_unknown_fields` everywhere, so an
//! unknown or misspelt key is an error, and `serde_path_to_error` gives the key path of
//! a wrong type) and [`Scenario::validate`], which checks values and their relations
//! (spacing positive, grid large enough, sources inside the domain, times ordered,
//! vehicle parameters that keep the controller and its step stable, UAV starts inside
//! the domain, observer and noise magnitudes that keep `P₃` representable, a planner
//! backend this build has, …) against bounds that state their reason.
//! Every error names the file, the key path and the reason; nothing panics on input,
//! and a scenario that loads runs with finite outputs (`tests/mutation.rs`).
mod field_error;
mod gridded_csv;
pub mod live_spec;
mod resolve;
mod spec;
mod validate;

use std::path::{Path, PathBuf};

pub use field_error::{Cause, FieldError};
pub use spec::*;
pub use validate::bounds;

#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    #[error("cannot read scenario {path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{file}: {message}")]
    Syntax { file: String, message: String },
    #[error("{file}: `{key}`: {reason}")]
    Invalid {
        file: String,
        key: String,
        reason: String,
        /// The error `reason` was made from (a file input's reader), when there is one.
        #[source]
        cause: Option<Cause>,
    },
}

impl Scenario {
    /// Read, parse and validate a scenario file. Relative file references inside it
    /// (forcing data, tracks) are resolved against the file's folder.
    pub fn load(path: &Path) -> Result<Scenario, ScenarioError> {
        let text = std::fs::read_to_string(path).map_err(|source| ScenarioError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let file = path.display().to_string();
        let mut s = Self::parse(&text, &file)?;
        s.base_dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        s.validate_and_load(&file)?;
        Ok(s)
    }

    /// Parse a scenario from TOML text (`file` names it in errors) and validate it.
    /// Relative file references are resolved against the working directory.
    pub fn from_toml_str(text: &str, file: &str) -> Result<Scenario, ScenarioError> {
        let mut s = Self::parse(text, file)?;
        s.validate_and_load(file)?;
        Ok(s)
    }

    /// Deserialise without validating.
    fn parse(text: &str, file: &str) -> Result<Scenario, ScenarioError> {
        let de = toml::Deserializer::parse(text).map_err(|e| ScenarioError::Syntax {
            file: file.into(),
            message: e.to_string(),
        })?;
        let s: Scenario = serde_path_to_error::deserialize(de).map_err(|e| {
            let key = e.path().to_string();
            let inner = e.into_inner();
            let msg = inner.message().to_string();
            let at = inner
                .span()
                .map(|sp| {
                    format!(
                        " (line {})",
                        text[..sp.start.min(text.len())].lines().count().max(1)
                    )
                })
                .unwrap_or_default();
            ScenarioError::Invalid {
                file: file.into(),
                key: if key == "." {
                    "(top level)".into()
                } else {
                    key
                },
                reason: format!("{msg}{at}"),
                cause: None,
            }
        })?;
        Ok(s)
    }

    /// The scenario as TOML (every default filled in, file references made absolute):
    /// what a run embeds in its outputs, loadable from any folder.
    pub fn to_toml(&self) -> String {
        toml::to_string_pretty(&self.with_absolute_paths())
            .unwrap_or_else(|e| format!("# scenario could not be serialised: {e}\n"))
    }

    /// The shipped paper scenario, `scenarios/paper.toml`, compiled in.
    pub fn paper() -> Scenario {
        Self::from_toml_str(
            include_str!("../../scenarios/paper.toml"),
            "scenarios/paper.toml",
        )
        .expect("the shipped paper scenario is valid")
    }
}
