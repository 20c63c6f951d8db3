//! The font every figure draws its text with, embedded in the binary.
//!
//! plotters' `ab_glyph` text backend has no system font lookup: each family name a
//! chart asks for must be registered first. [`register_fonts`] registers DejaVu Sans
//! (`assets/fonts/DejaVuSans.ttf`, Bitstream Vera licence beside it) under every
//! generic family name, so no figure depends on fontconfig, freetype or the fonts
//! installed on the machine. DejaVu Sans covers the labels' Greek letters (θ χ σ),
//! sub- and superscripts (₂ ₃ ᵢ ᵀ), ‖, − and ∫.
use plotters::style::{register_font, FontStyle};
use std::sync::Once;

/// DejaVu Sans 2.37 (Debian's fonts-dejavu-core), bytes as shipped.
pub static DEJAVU_SANS: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

/// The family names registered: plotters' generic ones (`FontFamily::SansSerif`,
/// `Serif`, `Monospace`, the default text style's family) and the font's own name.
pub const FAMILIES: [&str; 4] = ["sans-serif", "serif", "monospace", "DejaVu Sans"];

static REGISTER: Once = Once::new();

/// Register the embedded font under [`FAMILIES`] (every style falls back to the
/// regular face). Idempotent and cheap after the first call; every figure writer of
/// this crate calls it before drawing, and the binary at start-up.
pub fn register_fonts() {
    REGISTER.call_once(|| {
        for family in FAMILIES {
            if register_font(family, FontStyle::Normal, DEJAVU_SANS).is_err() {
                // The bytes are compiled in; a parse failure is a packaging error.
                panic!("the embedded font assets/fonts/DejaVuSans.ttf does not parse");
            }
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;
    use plotters::style::{FontDesc, FontFamily};

    #[test]
    fn every_family_resolves_and_lays_out_the_label_glyphs() {
        register_fonts();
        for family in FAMILIES.iter().map(|f| FontFamily::Name(f)).chain([
            FontFamily::SansSerif,
            FontFamily::Serif,
            FontFamily::Monospace,
        ]) {
            let font = FontDesc::new(family, 20.0, FontStyle::Normal);
            let (w, _) = font.box_size("‖θ − θ̂‖ χ₃ σᵢ").expect("font resolves");
            assert!(w > 60, "{} lays out {w} px wide", family.as_str());
        }
    }

    #[test]
    fn the_font_has_a_glyph_for_every_label_character() {
        use ab_glyph::{Font, FontRef};
        let font = FontRef::try_from_slice(DEJAVU_SANS).unwrap();
        for c in "θ̂χσµ×ĉ–‖₂₃ᵢᵀ−∫≈²".chars() {
            assert_ne!(
                font.glyph_id(c).0,
                0,
                "no glyph for {c:?} (U+{:04X})",
                c as u32
            );
        }
    }
}
