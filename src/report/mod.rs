//! Output writers: atomic files, CSV tables and figures.
//!
//! Every figure ([`lines`], [`heatmap`], [`boxplot`]) is a [`figure::Figure`]: it
//! computes a [`layout::Layout`] (label boxes measured with the embedded font, plotting
//! areas, colour bars, legends) and draws exactly that, with the one tick policy of
//! [`ticks`].
mod atomic;
pub mod axis;
pub mod boxplot;
pub mod colourbar;
pub mod figure;
pub mod fonts;
pub mod heatmap;
pub mod layout;
pub mod lines;
pub mod ticks;

pub use atomic::{render_atomic, temp_path, write_atomic};
pub use fonts::register_fonts;
