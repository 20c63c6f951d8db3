//! [`FieldError`]: one field of a settings document with a value outside its range,
//! shared by every settings type's `validate()` (planner, cost map, observer, vehicle,
//! `[geo]`, `[live]`) and by the scenario's own section checks.
//!
//! A settings type reports its key relative to its section (`time_limit_s`,
//! `mass[0]`); the scenario puts it inside the section with [`FieldError::within`]
//! (`planner.time_limit_s`, `vehicle.mass[0]`) and the loader adds the file name.
/// The error a field's value led to (a file input its reader refused), kept whole as
/// the [`std::error::Error::source`] of the error that names the field.
pub type Cause = Box<dyn std::error::Error + Send + Sync>;

/// A field and why its value is refused.
#[derive(Debug, thiserror::Error)]
#[error("`{path}`: {reason}")]
pub struct FieldError {
    /// Key path of the field, e.g. `vehicle.mass[0]` or `planner.time_limit_s`.
    pub path: String,
    /// What is wrong with the value, and the bound it breaks.
    pub reason: String,
    /// The error `reason` was made from, when there is one (a reader's).
    #[source]
    pub cause: Option<Cause>,
}

/// Equal when they name the same field for the same reason (the cause is in `reason`).
impl PartialEq for FieldError {
    fn eq(&self, other: &Self) -> bool {
        self.path == other.path && self.reason == other.reason
    }
}

impl Eq for FieldError {}

impl FieldError {
    pub fn new(path: impl Into<String>, reason: impl Into<String>) -> Self {
        Self {
            path: path.into(),
            reason: reason.into(),
            cause: None,
        }
    }

    /// The field `path` refused for `cause`: its message is the reason, and it is kept
    /// as the source.
    pub fn caused_by(
        path: impl Into<String>,
        cause: impl std::error::Error + Send + Sync + 'static,
    ) -> Self {
        Self {
            path: path.into(),
            reason: cause.to_string(),
            cause: Some(Box::new(cause)),
        }
    }

    /// The same error with its path inside `section` (`mass[0]` → `vehicle.mass[0]`).
    pub fn within(self, section: &str) -> Self {
        let path = if section.is_empty() {
            self.path
        } else if self.path.is_empty() {
            section.to_string()
        } else {
            format!("{section}.{}", self.path)
        };
        Self { path, ..self }
    }
}

/// `v` for a message: as written when moderate (`0.1`, `30`, `-1`), in exponent form
/// when huge or tiny (`1e300`, not three hundred digits).
pub(crate) fn num(v: f64) -> String {
    if v == 0.0 || !v.is_finite() || (1e-4..1e9).contains(&v.abs()) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}
