//! Output writers: atomic files, CSV tables and figures.
mod atomic;
pub mod fonts;
pub mod heatmap;
pub mod lines;
pub mod ticks;

pub use atomic::{render_atomic, temp_path, write_atomic};
pub use fonts::register_fonts;
