//! Cost approximator (35)–(41): the map `U_kmn`.
//!
//! - [`extended`](extended_a): the extended system `c̃ = (c, θ)`, `Ã = [[A, B], [0, 0]]`,
//!   `C̃ = [C, 0]` (35)–(38), and its transition matrix `Φ̃ = [[Φ, Γ], [0, I]]` (41);
//! - [`extended_gramians`]: `W̃ᵏ_mn`, past measurements plus a static sensor at the
//!   area centre `Q_mn` (39), (41);
//! - [`Measure`]: `W̃ ↦ U_kmn`, (40) and well-posed alternatives;
//! - [`filter`](CostEngine::Filter): the same measures without an `(n + N_θ)²` matrix, a
//!   predictive filter per area on the observer's `P₃` and `Ψ`, for real-size grids;
//! - [`cost_map`]: the entry point the simulator calls;
//! - [`write_cost_map_pngs`]: one heat map per future step.
mod approximator;
mod extended;
mod filter;
mod gramian;
mod map;
mod measure;
mod plot;
mod settings;

pub use approximator::{
    cost_map, cost_map_with, CostMapDiagnostics, CostMapInput, CostMapOutput, CostMapStatus,
    SpectrumRange,
};
pub use extended::{extended_a, propagate, Transition, MAX_RK4_STEP};
pub use gramian::{extended_gramians, Gramians};
pub use map::{Area, CostMap, CostMapError};
pub use measure::{
    About, CostMeasure, Evaluation, FilterForm, Gramian, MeasureWorkspace, Spectrum,
};
pub use plot::write_cost_map_pngs;
pub use settings::{
    CostEngine, CostMapSettings, GramianReference, Measure, AUTO_GRAMIAN_MAX_STATES,
};
