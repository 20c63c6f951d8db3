//! Output writers: atomic files, CSV tables and figures.
mod atomic;
pub mod heatmap;
pub mod lines;

pub use atomic::{render_atomic, temp_path, write_atomic};
