//! spillsense: adaptive sampling of an oil spill with a UAV sensor network, after
//! Grøtli, Haugen, Johansen and Imsland, "Adaptive sampling for UAV sensor network in
//! oil spill management". The pipeline of the paper's Fig. 1:
//!
//! - [`process`]: `ċ = A(t) c + B(t) θ` (5), driven by a current and moving sources;
//! - [`sensing`]: `y = C(q) c` (7)–(9);
//! - [`costmap`]: the cost `U_kmn` (35)–(41);
//! - [`planning`]: the receding-horizon planner of (42): the exact fleet planner, the MILP, the joint DP;
//! - [`estimation`]: the adaptive observer (18)–(24) with the Riccati gain (33)–(34);
//! - [`vehicle`]: UAV dynamics (11)–(12) and the tracking controller (15);
//! - [`simulation`]: the closed loop of Section IV and its strategies.
//!
//! Around it: [`scenario`] (TOML files, validated), [`report`] (atomic files, figures),
//! [`geo`] and [`io`] (geodesic frame, CF-NetCDF, AIS, missions) and [`app`] (the
//! commands of the `spillsense` binary as library functions), and `serve` (feature
//! `serve`: a run directory on a map in the browser).
//!
//! ```
//! use spillsense::app::run_one;
//! use spillsense::planning::Backend;
//! use spillsense::scenario::{Scenario, StrategyKind};
//!
//! let mut s = Scenario::paper();
//! s.process.t_end = 5.0; // a short run
//! s.planner.backend = Backend::Exact;
//! let run = run_one(&s, StrategyKind::Adaptive, &Default::default(), None).unwrap();
//! assert!(run.summary.theta_error_integral > 0.0);
//! ```
pub mod app;
pub mod costmap;
pub mod estimation;
pub mod field_error;
pub mod geo;
pub mod grid;
pub mod io;
pub mod live;
pub mod planning;
pub mod process;
pub mod report;
pub mod rundir;
pub mod scenario;
pub mod sensing;
#[cfg(feature = "serve")]
pub mod serve;
pub mod simulation;
pub mod sparse;
pub mod vehicle;
