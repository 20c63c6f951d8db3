//! Cost approximator (35)–(41): the map `U_kmn`.
mod map;
pub use map::{Area, CostMap, CostMapError};
