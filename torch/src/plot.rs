//! Curves as PNG: a line over a light grid, no text (the file name says what it shows).

use std::path::Path;

use taxel_datasets::output::{Existing, Staged};

use crate::Error;

const W: usize = 640;
const H: usize = 360;
const MARGIN: usize = 24;

/// Draws `points` (x, y) as a line into `path`.
pub fn line_png(points: &[(f64, f64)], path: &Path) -> Result<(), Error> {
    let mut px = vec![255u8; W * H * 3];
    let mut put = |x: usize, y: usize, c: [u8; 3]| {
        if x < W && y < H {
            px[(y * W + x) * 3..(y * W + x) * 3 + 3].copy_from_slice(&c);
        }
    };
    for i in 0..=4 {
        let y = MARGIN + i * (H - 2 * MARGIN) / 4;
        let x = MARGIN + i * (W - 2 * MARGIN) / 4;
        (MARGIN..W - MARGIN).for_each(|xx| put(xx, y, [225, 225, 225]));
        (MARGIN..H - MARGIN).for_each(|yy| put(x, yy, [225, 225, 225]));
    }
    if points.len() >= 2 {
        let (x0, x1) = (points[0].0, points[points.len() - 1].0);
        let (mut y0, mut y1) = points.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| (a.min(p.1), b.max(p.1)));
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
            let (a, b) = (map(&w[0]), map(&w[1]));
            let n = ((b.0 - a.0).abs().max((b.1 - a.1).abs()).ceil() as usize).max(1);
            for k in 0..=n {
                let t = k as f64 / n as f64;
                let (x, y) = (a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1));
                for (dx, dy) in [(0, 0), (1, 0), (0, 1)] {
                    put(x as usize + dx, y as usize + dy, [31, 119, 180]);
                }
            }
        }
    }
    write_rgb_png(path, &px, W, H)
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
