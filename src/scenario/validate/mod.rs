//! Value checks of a parsed scenario, and the construction of the process model from it.
//!
//! Every key that a run reads is checked here, against bounds that each state their
//! reason (a physical range, or what keeps the numbers representable), before anything
//! runs: a scenario that loads runs to its end with finite outputs
//! (`tests/mutation.rs` mutates every numeric key to show it). One module per section:
//!
//! - `process.rs`: `grid`, `process`, `sources`, and the step bounds of the schemes;
//! - `vehicle.rs`: `vehicle`, `uavs` (parameters, stability of the controller and of
//!   its RK4 step, starts and speeds);
//! - `planning.rs`: `planner` and `costmap`;
//! - `observer.rs`: `observer` and `sensing`;
//! - `strategies.rs`: `strategies` and `mission`;
//! - `geographic.rs`: latitude/longitude positions turned into local metres;
//! - `inputs.rs`: file inputs (a gridded current from CSV or CF-NetCDF, AIS tracks),
//!   read once while validating and kept in [`LoadedInputs`] with the settings they
//!   were read for.
//!
//! A section check returns a [`FieldError`] with the full key path; the loader adds
//! the file name ([`ScenarioError::Invalid`]).
mod geographic;
mod inputs;
mod observer;
mod planning;
mod process;
mod strategies;
mod vehicle;

pub(crate) use inputs::LoadedInputs;

/// The bounds the checks hold values to, each with its reason in its docs.
pub mod bounds {
    pub use super::observer::{MAX_P3_TAU_OVER_R, MIN_R};
    pub use super::planning::MAX_QUADRATURE_NODES;
    pub use super::process::{MAX_CURRENT, MAX_DIFFUSION, MAX_DOMAIN_M, MAX_LEAK_RATE, MAX_RUN_S};
    pub use super::strategies::MAX_LAWNMOWER_SEGMENTS;
    pub use super::vehicle::MIN_START_DISTANCE_M;
    pub use super::{MAX_MAGNITUDE, MAX_STEPS};
    pub use crate::planning::MAX_TIME_LIMIT_S;
    pub use crate::vehicle::{MAX_MASS, MAX_SPEED};
}

use super::field_error::num;
use super::{FieldError, Scenario, ScenarioError};
use crate::grid::Grid;

/// Most time steps a run may take (process steps before `t = 0`, observer steps
/// after it). The paper's run is 3 300 steps; 10⁸ dense observer steps would take
/// weeks, so a larger count comes from a unit mistake or a step of almost zero (which
/// would otherwise loop for ever).
pub const MAX_STEPS: f64 = 1e8;

/// Largest magnitude of a quantity that the estimator squares or multiplies with
/// others of its kind (concentrations, noise, covariance scales): norms such as
/// `‖c − ĉ‖₂` and products such as `P₃CᵀR₃⁻¹CP₃` (34) take up to three such factors,
/// and `(10¹⁰⁰)³ = 10³⁰⁰` is still below `f64::MAX ≈ 1.8·10³⁰⁸`.
pub const MAX_MAGNITUDE: f64 = 1e100;

type Checked = Result<(), FieldError>;

fn finite(key: &str, v: f64) -> Checked {
    if v.is_finite() {
        Ok(())
    } else {
        Err(FieldError::new(
            key,
            format!("must be a finite number, got {}", num(v)),
        ))
    }
}

fn positive(key: &str, v: f64) -> Checked {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(FieldError::new(
            key,
            format!("must be positive and finite, got {}", num(v)),
        ))
    }
}

fn non_negative(key: &str, v: f64) -> Checked {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(FieldError::new(
            key,
            format!("must be non-negative and finite, got {}", num(v)),
        ))
    }
}

/// `|v| ≤ max`, else an error that gives the bound and `why` it is there.
fn magnitude_at_most(key: &str, v: f64, max: f64, why: &str) -> Checked {
    if v.abs() <= max {
        Ok(())
    } else {
        Err(FieldError::new(
            key,
            format!("|{}| is above {}: {why}", num(v), num(max)),
        ))
    }
}

/// `position` lies in the closed domain `[0, (N_x+1)h] × [0, (N_y+1)h]`.
fn inside_domain(key: &str, grid: &Grid, position: [f64; 2], what: &str) -> Checked {
    if position.iter().all(|v| v.is_finite()) && grid.contains(position) {
        return Ok(());
    }
    let [lx, ly] = grid.extent();
    Err(FieldError::new(
        key,
        format!(
            "{what} ({}, {}) m is outside the domain [0, {lx}] × [0, {ly}] m",
            num(position[0]),
            num(position[1])
        ),
    ))
}

/// Turns the first failed check into an `Invalid` error of one file (for the checks
/// that need the file's name themselves, `geographic.rs`).
struct Check<'a> {
    file: &'a str,
}

impl Check<'_> {
    fn fail(&self, key: impl Into<String>, reason: impl Into<String>) -> ScenarioError {
        ScenarioError::Invalid {
            file: self.file.into(),
            key: key.into(),
            reason: reason.into(),
            cause: None,
        }
    }
}

impl Scenario {
    pub fn grid(&self) -> Grid {
        Grid::new(self.grid.nx, self.grid.ny, self.grid.h)
    }

    /// Validate values and relations (called by the loaders).
    pub fn validate(&self) -> Result<(), ScenarioError> {
        self.validate_named("scenario")
    }

    pub(crate) fn validate_named(&self, file: &str) -> Result<(), ScenarioError> {
        self.validate_inner(file, &mut LoadedInputs::default())
    }

    /// Validate, and keep the file inputs read on the way (the loaders call this).
    pub(crate) fn validate_and_load(&mut self, file: &str) -> Result<(), ScenarioError> {
        self.resolve_geographic(file)?;
        let mut fresh = LoadedInputs::default();
        self.validate_inner(file, &mut fresh)?;
        if fresh.flow.is_some() {
            self.inputs.flow = fresh.flow;
        }
        self.inputs.tracks.resize(self.sources.len(), None);
        for (i, t) in fresh.tracks.into_iter().enumerate() {
            if t.is_some() && i < self.inputs.tracks.len() {
                self.inputs.tracks[i] = t;
            }
        }
        Ok(())
    }

    fn validate_inner(&self, file: &str, fresh: &mut LoadedInputs) -> Result<(), ScenarioError> {
        self.check_sections(fresh)
            .map_err(|e| ScenarioError::Invalid {
                file: file.to_string(),
                key: e.path,
                reason: e.reason,
                cause: e.cause,
            })
    }

    /// Every section, in the order in which their relations need them: the grid and
    /// the time axis first, then what runs on them.
    fn check_sections(&self, fresh: &mut LoadedInputs) -> Checked {
        self.check_grid()?;
        self.check_process(fresh)?;
        self.check_sources(fresh)?;
        if let Some(g) = &self.geo {
            g.validate().map_err(|e| e.within("geo"))?;
        }
        // Before `[live]`: what live reads follows from the sensor.
        self.check_sensing()?;
        if let Some(l) = &self.live {
            let fp = crate::scenario::live_spec::live_footprint(self.sensing.footprint());
            l.validate(self.uavs.len(), fp)
                .map_err(|e| e.within("live"))?;
            let [lx, ly] = self.grid().extent();
            if l.fence && 2.0 * l.fence_margin_m >= lx.min(ly) {
                return Err(FieldError::new(
                    "live.fence_margin_m",
                    format!(
                        "{} m on each side leaves no fence inside the {lx} × {ly} m domain",
                        l.fence_margin_m
                    ),
                ));
            }
            let start = self.geo.as_ref().and_then(|g| g.start_time.as_ref());
            if l.clock == crate::scenario::live_spec::ClockSource::SystemTime && start.is_none() {
                return Err(FieldError::new(
                    "live.clock",
                    "`system_time` maps each vehicle's clock to UTC, and mission t = 0 is \
                     [geo].start_time, which this scenario does not give",
                ));
            }
        }
        self.check_mission()?;
        self.check_observer()?;
        self.check_vehicles()?;
        self.check_costmap()?;
        self.check_planner()?;
        self.check_strategies()?;
        self.check_cfl(fresh)?;
        self.check_central_step(fresh)
    }
}
