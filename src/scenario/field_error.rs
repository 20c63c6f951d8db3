//! The scenario's use of [`crate::field_error`]: its section checks (`validate/`)
//! return a [`FieldError`] with the full key path (`vehicle.mass[0]`, `uavs[1].q0`,
//! `planner.separation`); the loader turns it into [`super::ScenarioError::Invalid`]
//! with the file name.
pub(crate) use crate::field_error::num;
pub use crate::field_error::{Cause, FieldError};
