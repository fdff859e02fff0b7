//! Picture files: the format from the extension (SVG or PNG), the font the
//! pictures' text is drawn in, and PNG encoding.
//!
//! Owns:
//! - [`ImageFormat::from_path`]: `.svg` or `.png` (case-insensitive), else
//!   `InvalidInput` naming the option; the plots (`trimer plot`, `bench
//!   --plot`) and the renders (`solve --render`) both use it.
//! - The font: Go Regular (Bigelow & Holmes, BSD-3-clause licence in
//!   `assets/fonts/LICENSE`, 140 kB), embedded with `include_bytes!` and
//!   registered with plotters as `sans-serif` ([`register_font`]) before
//!   anything is drawn. plotters measures text with it for both backends
//!   (its `ab_glyph` feature); the bitmap backend also draws the glyphs with
//!   it. So a PNG needs nothing outside the binary at run time, and an SVG
//!   still names `sans-serif` for the viewer's own font.
//! - [`draw_png`]: a plotters bitmap drawing area of a given size, drawn on
//!   by a closure, then encoded as an 8-bit RGB PNG with the `png` crate.
//!
//! Why this route: plotters already makes the SVG plots, and its bitmap
//! backend draws the same chart calls into a pixel buffer; the extra crates
//! (plotters-bitmap, ab_glyph, ttf-parser, png) cost about a minute of CPU
//! in a cold build, alongside faer's several minutes. Rasterising our own
//! SVG (resvg) would pull in a text shaper and a font database as well.

use std::path::Path;
use std::sync::Once;

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::error::{Result, TrimerError};

/// The embedded font (see the module doc).
static GO_REGULAR: &[u8] = include_bytes!("../assets/fonts/Go-Regular.ttf");

/// A picture file's format.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ImageFormat {
    Svg,
    Png,
}

impl ImageFormat {
    /// The format of `path` by its extension; `field` names the option in
    /// the error (`out`, `plot`, `render`).
    pub fn from_path(field: &str, path: &Path) -> Result<ImageFormat> {
        match path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase).as_deref() {
            Some("svg") => Ok(ImageFormat::Svg),
            Some("png") => Ok(ImageFormat::Png),
            _ => Err(TrimerError::invalid(field, path.display(), "a file name ending in .svg or .png")),
        }
    }
}

/// Registers the embedded font as plotters' `sans-serif` (once per process).
pub fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The font is ours and valid; a failure here is a broken build.
        if plotters::style::register_font("sans-serif", FontStyle::Normal, GO_REGULAR).is_err() {
            panic!("the embedded font assets/fonts/Go-Regular.ttf does not parse");
        }
    });
}

/// A `width` x `height` PNG of what `draw` puts on a white bitmap.
pub fn draw_png<F>(width: u32, height: u32, draw: F) -> Result<Vec<u8>>
where
    F: FnOnce(&DrawingArea<BitMapBackend<'_>, Shift>) -> std::result::Result<(), String>,
{
    if !(16..=16384).contains(&width) || !(16..=16384).contains(&height) {
        return Err(TrimerError::invalid("picture size", format!("{width}x{height}"), "16 to 16384 pixels each way"));
    }
    register_font();
    let mut rgb = vec![255u8; width as usize * height as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (width, height)).into_drawing_area();
        draw(&root).map_err(|e| TrimerError::io("png", std::io::Error::other(e)))?;
        root.present().map_err(|e| TrimerError::io("png", std::io::Error::other(e.to_string())))?;
    }
    encode_png(&rgb, width, height)
}

/// An 8-bit RGB PNG of `rgb` (row by row, 3 bytes a pixel).
pub fn encode_png(rgb: &[u8], width: u32, height: u32) -> Result<Vec<u8>> {
    let mut out = Vec::new();
    let err = |e: png::EncodingError| TrimerError::io("png", std::io::Error::other(e));
    let mut enc = png::Encoder::new(&mut out, width, height);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    let mut w = enc.write_header().map_err(err)?;
    w.write_image_data(rgb).map_err(err)?;
    w.finish().map_err(err)?;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn formats_by_extension() {
        assert_eq!(ImageFormat::from_path("out", Path::new("a/b.SVG")).unwrap(), ImageFormat::Svg);
        assert_eq!(ImageFormat::from_path("out", Path::new("b.png")).unwrap(), ImageFormat::Png);
        assert!(ImageFormat::from_path("out", Path::new("b.pdf")).is_err());
        assert!(ImageFormat::from_path("out", Path::new("b")).is_err());
    }

    #[test]
    fn a_png_with_text_decodes_to_its_size_with_dark_text_pixels() {
        let bytes = draw_png(120, 40, |root| {
            root.draw(&Text::new("F12 [gamma R]", (4, 12), ("sans-serif", 16).into_font())).map_err(|e| e.to_string())
        })
        .unwrap();
        let mut r = png::Decoder::new(std::io::Cursor::new(bytes)).read_info().unwrap();
        let mut buf = vec![0; r.output_buffer_size().unwrap()];
        let info = r.next_frame(&mut buf).unwrap();
        assert_eq!((info.width, info.height), (120, 40));
        let dark = buf.chunks(3).filter(|p| p.iter().all(|&c| c < 128)).count();
        assert!(dark > 30, "the text drew {dark} dark pixels");
        assert!(draw_png(8, 40, |_| Ok(())).is_err());
    }
}
