//! spillsense: adaptive sampling of an oil spill with a UAV sensor network, after
//! Grøtli, Haugen, Johansen and Imsland, "Adaptive sampling for UAV sensor network in
//! oil spill management". The pipeline of the paper's Fig. 1:
//!
//! - [`process`]: `ċ = A(t) c + B(t) θ` (5), driven by a current and moving sources;
//! - [`sensing`]: `y = C(q) c` (7)–(9);
//! - [`costmap`]: the cost `U_kmn` (35)–(41);
//! - [`planning`]: the receding-horizon MILP (42);
//! - [`vehicle`]: UAV dynamics (11)–(12) and the tracking controller (15).
pub mod app;
pub mod costmap;
pub mod estimation;
pub mod geo;
pub mod grid;
pub mod io;
pub mod planning;
pub mod process;
pub mod report;
pub mod scenario;
pub mod sensing;
pub mod simulation;
pub mod sparse;
pub mod vehicle;
