//! A 2-D picture of a latent space (seed 001, Fig. 9): codes projected on their first two
//! principal components, one colour per label, drawn as a PNG scatter (no text: the legend is
//! returned for the caller to print).

use std::path::Path;

use tch::{Kind, Tensor};

use crate::Error;

/// Colours of the first labels (a qualitative palette), then grey.
const PALETTE: [[u8; 3]; 8] = [
    [31, 119, 180],
    [255, 127, 14],
    [44, 160, 44],
    [214, 39, 40],
    [148, 103, 189],
    [140, 86, 75],
    [227, 119, 194],
    [23, 190, 207],
];

/// The first two principal components of `codes` (rows × width), centred.
pub fn pca_2d(codes: &[f32], width: usize) -> Result<Vec<[f32; 2]>, Error> {
    let x = Tensor::from_slice(codes).view([-1, width as i64]);
    let centred = &x - x.mean_dim(0, true, Kind::Float);
    let (_, _, v) =
        centred.f_svd(true, true).map_err(|e| Error::torch("PCA of the latent codes", e))?;
    let k = (width as i64).min(2);
    let proj = centred.matmul(&v.narrow(1, 0, k));
    let v: Vec<f32> = Vec::try_from(proj.flatten(0, -1))
        .map_err(|e| Error::torch("PCA of the latent codes", e))?;
    Ok(v.chunks(k as usize).map(|c| [c[0], c.get(1).copied().unwrap_or(0.0)]).collect())
}

/// Draws the points into a `size`×`size` PNG; returns the legend (label, RGB) in colour order.
pub fn scatter_png(
    points: &[[f32; 2]],
    labels: &[String],
    path: &Path,
    size: usize,
) -> Result<Vec<(String, [u8; 3])>, Error> {
    let mut legend: Vec<String> = Vec::new();
    for l in labels {
        if !legend.contains(l) {
            legend.push(l.clone());
        }
    }
    let (mut lo, mut hi) = ([f32::INFINITY; 2], [f32::NEG_INFINITY; 2]);
    for p in points {
        for d in 0..2 {
            lo[d] = lo[d].min(p[d]);
            hi[d] = hi[d].max(p[d]);
        }
    }
    let mut img = vec![255u8; size * size * 3];
    let margin = size as f32 * 0.05;
    let span = |d: usize| (hi[d] - lo[d]).max(1e-12);
    for (p, l) in points.iter().zip(labels) {
        let colour = PALETTE
            .get(legend.iter().position(|x| x == l).unwrap_or(0))
            .copied()
            .unwrap_or([128, 128, 128]);
        let cx = margin + (p[0] - lo[0]) / span(0) * (size as f32 - 2.0 * margin);
        let cy = size as f32 - margin - (p[1] - lo[1]) / span(1) * (size as f32 - 2.0 * margin);
        for dy in -2i32..=2 {
            for dx in -2i32..=2 {
                let (x, y) = (cx as i32 + dx, cy as i32 + dy);
                if dx * dx + dy * dy <= 5
                    && x >= 0
                    && y >= 0
                    && (x as usize) < size
                    && (y as usize) < size
                {
                    let at = (y as usize * size + x as usize) * 3;
                    img[at..at + 3].copy_from_slice(&colour);
                }
            }
        }
    }
    taxel_torch::plot::write_rgb_png(path, &img, size, size)?;
    Ok(legend
        .into_iter()
        .enumerate()
        .map(|(i, l)| (l, PALETTE.get(i).copied().unwrap_or([128, 128, 128])))
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pca_finds_the_direction_of_largest_spread() {
        // Points along (1, 1, 0) with a little spread along (0, 0, 1).
        let codes: Vec<f32> = (0..50)
            .flat_map(|i| {
                let t = i as f32 - 25.0;
                [t, t, 0.01 * (i % 3) as f32]
            })
            .collect();
        let p = pca_2d(&codes, 3).unwrap();
        let first: Vec<f32> = p.iter().map(|q| q[0].abs()).collect();
        // The first point sits at t = -25, 24.5 below the mean of t: |projection| = 24.5·√2.
        assert!((first[0] - 24.5 * 2f32.sqrt()).abs() < 1e-3, "{}", first[0]);
        assert!(p.iter().all(|q| q[1].abs() < 0.05));
    }
}
