//! Curves as PNG: a line over a light grid, no text (the file name says what it shows).

use std::path::Path;

use taxel_storage::{Existing, Staged};

use crate::Error;

const W: usize = 640;
const H: usize = 360;
const MARGIN: usize = 24;

/// An RGB picture on white to draw points and lines into, saved as PNG.
pub struct Canvas {
    width: usize,
    height: usize,
    rgb: Vec<u8>,
}

impl Canvas {
    pub fn new(width: usize, height: usize) -> Self {
        Self { width, height, rgb: vec![255; width * height * 3] }
    }

    /// Colours pixel (x, y); outside the picture, nothing.
    pub fn put(&mut self, x: i64, y: i64, c: [u8; 3]) {
        if x >= 0 && y >= 0 && (x as usize) < self.width && (y as usize) < self.height {
            let i = (y as usize * self.width + x as usize) * 3;
            self.rgb[i..i + 3].copy_from_slice(&c);
        }
    }

    /// A line two pixels thick from `a` to `b`.
    pub fn line(&mut self, a: (f64, f64), b: (f64, f64), c: [u8; 3]) {
        let n = ((b.0 - a.0).abs().max((b.1 - a.1).abs()).ceil() as usize).max(1);
        for k in 0..=n {
            let t = k as f64 / n as f64;
            let (x, y) = (a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1));
            for (dx, dy) in [(0, 0), (1, 0), (0, 1)] {
                self.put(x as i64 + dx, y as i64 + dy, c);
            }
        }
    }

    /// Writes the picture to `path` (its folder made if missing), staged then renamed.
    pub fn save(&self, path: &Path) -> Result<(), Error> {
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
        }
        write_rgb_png(path, &self.rgb, self.width, self.height)
    }
}

/// Draws `points` (x, y) as a line into `path`.
pub fn line_png(points: &[(f64, f64)], path: &Path) -> Result<(), Error> {
    let mut c = Canvas::new(W, H);
    let grid = [225, 225, 225];
    for i in 0..=4 {
        let y = (MARGIN + i * (H - 2 * MARGIN) / 4) as f64;
        let x = (MARGIN + i * (W - 2 * MARGIN) / 4) as f64;
        c.line((MARGIN as f64, y), ((W - MARGIN) as f64, y), grid);
        c.line((x, MARGIN as f64), (x, (H - MARGIN) as f64), grid);
    }
    if points.len() >= 2 {
        let (x0, x1) = (points[0].0, points[points.len() - 1].0);
        let (mut y0, mut y1) = points
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| (a.min(p.1), b.max(p.1)));
        if y1 - y0 < 1e-12 {
            y0 -= 0.5;
            y1 += 0.5;
        }
        let map = |p: &(f64, f64)| {
            let x = MARGIN as f64 + (p.0 - x0) / (x1 - x0).max(1e-12) * (W - 2 * MARGIN) as f64;
            let y = (H - MARGIN) as f64 - (p.1 - y0) / (y1 - y0) * (H - 2 * MARGIN) as f64;
            (x, y)
        };
        for w in points.windows(2) {
            c.line(map(&w[0]), map(&w[1]), [31, 119, 180]);
        }
    }
    c.save(path)
}

/// An RGB image (rows of `width` pixels, 3 bytes each) as a PNG file, staged then renamed.
pub fn write_rgb_png(path: &Path, rgb: &[u8], width: usize, height: usize) -> Result<(), Error> {
    let staged = Staged::file(path, Existing::Replace)?;
    let file = std::fs::File::create(staged.path()).map_err(|e| Error::io(staged.path(), e))?;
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
