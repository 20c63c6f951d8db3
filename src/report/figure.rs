//! A figure: something with a size that lays itself out and draws on any plotters
//! backend. [`render`] writes it as PNG or SVG by the file's extension, atomically.
//!
//! [`keep_copies`] lets a test see every figure the commands write: from then on each
//! render also keeps the figure's [`Layout`] and its drawing as SVG text (the same
//! drawing calls as the PNG's, so the test can measure every text with the font).
//! It is off unless a test turns it on, at the cost of one atomic load per figure.
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Mutex;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::atomic::render_atomic;
use super::layout::Layout;

/// A figure of this crate.
pub trait Figure {
    /// Where everything goes (no drawing); its `width` × `height` is the canvas, px.
    fn layout(&self) -> Layout;

    /// Draw on `root` (the whole canvas, already white) what [`Figure::layout`] says.
    fn draw<DB: DrawingBackend>(&self, root: &Canvas<DB>, layout: &Layout) -> Drawn<DB>;
}

/// The whole canvas a [`Figure`] draws on.
pub type Canvas<DB> = DrawingArea<DB, Shift>;

/// What drawing on a [`Canvas`] returns.
pub type Drawn<DB> = Result<(), DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

/// The canvas size of `layout`, px.
fn size(layout: &Layout) -> (u32, u32) {
    (layout.width, layout.height)
}

/// A figure's copy kept by [`keep_copies`].
#[derive(Clone, Debug)]
pub struct KeptFigure {
    pub path: PathBuf,
    pub layout: Layout,
    pub svg: String,
}

static KEEP: AtomicBool = AtomicBool::new(false);
static KEPT: Mutex<Vec<KeptFigure>> = Mutex::new(Vec::new());

/// From now on keep a [`KeptFigure`] of every figure rendered (for tests).
pub fn keep_copies() {
    KEEP.store(true, Ordering::SeqCst);
}

/// Take the copies kept so far of the figures written under `dir`.
pub fn take_copies(dir: &Path) -> Vec<KeptFigure> {
    let mut kept = KEPT.lock().unwrap_or_else(|e| e.into_inner());
    let (mine, rest): (Vec<KeptFigure>, Vec<KeptFigure>) =
        kept.drain(..).partition(|c| c.path.starts_with(dir));
    *kept = rest;
    mine
}

fn paint<DB: DrawingBackend>(
    fig: &impl Figure,
    layout: &Layout,
    root: DrawingArea<DB, Shift>,
) -> Result<(), String> {
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    fig.draw(&root, layout).map_err(|e| e.to_string())?;
    root.present().map_err(|e| e.to_string())
}

/// The figure drawn as SVG text.
pub fn to_svg(fig: &impl Figure) -> Result<String, String> {
    super::register_fonts();
    let layout = fig.layout();
    let mut text = String::new();
    paint(
        fig,
        &layout,
        SVGBackend::with_string(&mut text, size(&layout)).into_drawing_area(),
    )?;
    Ok(text)
}

/// The figure encoded as PNG, in memory (the map's `/api/snapshot.png`).
pub fn to_png(fig: &impl Figure) -> Result<Vec<u8>, String> {
    use image::ImageEncoder;
    super::register_fonts();
    let layout = fig.layout();
    let (w, h) = size(&layout);
    let mut rgb = vec![0u8; 3 * w as usize * h as usize];
    paint(
        fig,
        &layout,
        BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area(),
    )?;
    let mut png = Vec::new();
    image::codecs::png::PngEncoder::new(&mut png)
        .write_image(&rgb, w, h, image::ColorType::Rgb8)
        .map_err(|e| format!("PNG encoding: {e}"))?;
    Ok(png)
}

/// Write `fig` to `path` (`.svg`: SVG, else PNG), atomically.
pub fn render(fig: &impl Figure, path: &Path) -> Result<(), String> {
    let svg = path.extension().and_then(|e| e.to_str()) == Some("svg");
    let layout = fig.layout();
    let size = size(&layout);
    render_atomic(path, |tmp| -> Result<(), String> {
        if svg {
            paint(fig, &layout, SVGBackend::new(tmp, size).into_drawing_area())
        } else {
            paint(
                fig,
                &layout,
                BitMapBackend::new(tmp, size).into_drawing_area(),
            )
        }
    })?;
    if KEEP.load(Ordering::Relaxed) {
        let copy = KeptFigure {
            path: path.to_path_buf(),
            layout,
            svg: to_svg(fig)?,
        };
        KEPT.lock().unwrap_or_else(|e| e.into_inner()).push(copy);
    }
    Ok(())
}
