//! Cost approximator (35)–(41): the map `U_kmn`.
mod map;
mod settings;

pub use map::{Area, CostMap, CostMapError};
pub use settings::{CostMapSettings, GramianReference, Measure};
