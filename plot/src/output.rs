//! A figure drawn to a PNG file (staged, then renamed into place) or to SVG text.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;
use taxel_storage::{Existing, Staged};

use crate::Error;

/// A picture that draws itself on any backend of the drawing library, so that the PNG and the
/// SVG of a figure are the same drawing.
pub trait Figure {
    /// Width and height in pixels.
    fn size(&self) -> (u32, u32);
    /// What the figure shows, for errors.
    fn title(&self) -> &str;
    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
    ) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>>;
}

fn drawn<E: std::error::Error + Send + Sync>(
    figure: &impl Figure,
) -> impl FnOnce(DrawingAreaErrorKind<E>) -> Error + '_ {
    move |e| Error::Draw { what: figure.title().to_owned(), message: e.to_string() }
}

/// The figure as a PNG at `path` (its folder made if missing), complete or absent.
pub fn png(figure: &impl Figure, path: &Path) -> Result<(), Error> {
    let (width, height) = figure.size();
    let mut rgb = vec![255u8; width as usize * height as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (width, height)).into_drawing_area();
        root.fill(&WHITE).map_err(drawn(figure))?;
        figure.draw(&root).map_err(drawn(figure))?;
        root.present().map_err(drawn(figure))?;
    }
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|source| Error::Io { path: dir.into(), source })?;
    }
    write_rgb_png(path, &rgb, width as usize, height as usize)
}

/// The figure as SVG text (its words as `<text>` elements).
pub fn svg(figure: &impl Figure) -> Result<String, Error> {
    let mut text = String::new();
    {
        let root = SVGBackend::with_string(&mut text, figure.size()).into_drawing_area();
        root.fill(&WHITE).map_err(drawn(figure))?;
        figure.draw(&root).map_err(drawn(figure))?;
        root.present().map_err(drawn(figure))?;
    }
    Ok(text)
}

/// The words of an SVG figure, one per `<text>` element, as a reader sees them (entities
/// resolved): what tests of a picture's labels compare.
pub fn svg_words(svg: &str) -> Vec<String> {
    svg.split("<text")
        .skip(1)
        .filter_map(|t| {
            let body = &t[t.find('>')? + 1..];
            Some(body[..body.find("</text>")?].trim().to_owned())
        })
        .map(|w| {
            w.replace("&lt;", "<")
                .replace("&gt;", ">")
                .replace("&quot;", "\"")
                .replace("&apos;", "'")
                .replace("&amp;", "&")
        })
        .collect()
}

/// Which of `expected` the figure does not show: each must be the text of one element, or, with
/// a space in it, run across consecutive ones (a title broken into lines).
pub fn missing_words(figure: &impl Figure, expected: &[&str]) -> Result<Vec<String>, Error> {
    let words = svg_words(&svg(figure)?);
    let joined = words.join(" ");
    Ok(expected
        .iter()
        .filter(|e| {
            let shown = words.iter().any(|w| w == *e) || (e.contains(' ') && joined.contains(*e));
            !shown
        })
        .map(|e| e.to_string())
        .collect())
}

/// An RGB image (rows of `width` pixels, 3 bytes each) as a PNG file, staged then renamed.
pub fn write_rgb_png(path: &Path, rgb: &[u8], width: usize, height: usize) -> Result<(), Error> {
    let staged = Staged::file(path, Existing::Replace)?;
    let io = |source| Error::Io { path: staged.path().to_owned(), source };
    let file = std::fs::File::create(staged.path()).map_err(io)?;
    let mut enc = png::Encoder::new(std::io::BufWriter::new(file), width as u32, height as u32);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    let png_err = |source| Error::Png { path: path.to_owned(), source };
    let mut w = enc.write_header().map_err(png_err)?;
    w.write_image_data(rgb).map_err(png_err)?;
    w.finish().map_err(png_err)?;
    staged.commit()?;
    Ok(())
}
