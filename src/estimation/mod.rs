//! State and parameter estimation, Section III-B: the adaptive observer of Zhang
//! (2002) with the Riccati gain (33)–(34).
pub mod covariance;
pub mod current_gain;
mod observer;
pub mod score_check;
mod settings;
pub mod two_stage;

pub use covariance::{Covariance, CovarianceChoice};
pub use current_gain::CurrentGain;
pub use observer::{AdaptiveObserver, ObserverError};
pub use settings::{
    ErrorBars, ForecastError, ObserverSettings, ThetaUpdate, DEFAULT_LOCALIZATION_RADIUS,
    TABLE_III_R,
};
