//! State and parameter estimation, Section III-B: the adaptive observer of Zhang
//! (2002) with the Riccati gain (33)–(34).
mod settings;

pub use settings::ObserverSettings;
