//! XELA uSkin column features (seed 000, III-B-1 and Fig. 3): from a 4×4 patch with (x, y, z)
//! per taxel, `f_n[i]` is the largest normal force (z) along column i and `f_x[i]` the shear in x
//! along column i with the largest magnitude, sign kept.

use serde::{Deserialize, Serialize};

/// How the taxels of a patch are laid out in the stream.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct PatchLayout {
    pub rows: usize,
    pub cols: usize,
    /// Row-major (the default, taxel k = row·cols + col, as the XELA driver streams them) or
    /// column-major (k = col·rows + row).
    pub row_major: bool,
    /// Swap what counts as a column: the features then run along rows.
    pub columns_are_rows: bool,
}

impl Default for PatchLayout {
    fn default() -> Self {
        Self { rows: 4, cols: 4, row_major: true, columns_are_rows: false }
    }
}

impl PatchLayout {
    pub fn taxels(&self) -> usize {
        self.rows * self.cols
    }

    /// Values per frame: (x, y, z) per taxel.
    pub fn width(&self) -> usize {
        3 * self.taxels()
    }

    /// How many column features there are.
    pub fn columns(&self) -> usize {
        if self.columns_are_rows {
            self.rows
        } else {
            self.cols
        }
    }

    fn taxel(&self, row: usize, col: usize) -> usize {
        if self.row_major {
            row * self.cols + col
        } else {
            col * self.rows + row
        }
    }

    /// The taxel indices of feature column `i`.
    fn column(&self, i: usize) -> impl Iterator<Item = usize> + '_ {
        let n = if self.columns_are_rows { self.cols } else { self.rows };
        (0..n).map(move |j| if self.columns_are_rows { self.taxel(i, j) } else { self.taxel(j, i) })
    }
}

/// Writes `f_n` then `f_x` (each `layout.columns()` long) for one frame of `layout.width()` values.
pub fn column_features(patch: &[f32], layout: &PatchLayout, f_n: &mut [f32], f_x: &mut [f32]) {
    debug_assert_eq!(patch.len(), layout.width());
    for i in 0..layout.columns() {
        let (mut normal, mut shear) = (f32::NEG_INFINITY, 0.0f32);
        for k in layout.column(i) {
            normal = normal.max(patch[3 * k + 2]);
            let x = patch[3 * k];
            if x.abs() > shear.abs() {
                shear = x;
            }
        }
        f_n[i] = normal;
        f_x[i] = shear;
    }
}

/// The sum of shear x over every taxel: the default signal of the FFT slip feature.
pub fn total_shear_x(patch: &[f32]) -> f32 {
    patch.chunks_exact(3).map(|t| t[0]).sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A patch where taxel k = row·4 + col has x = (k − 7.5) with sign alternating by row, z = k.
    fn patch() -> Vec<f32> {
        (0..16)
            .flat_map(|k| {
                [if (k / 4) % 2 == 0 { k as f32 - 7.5 } else { 7.5 - k as f32 }, 0.1, k as f32]
            })
            .collect()
    }

    #[test]
    fn columns_take_the_largest_normal_and_the_strongest_signed_shear() {
        let (mut f_n, mut f_x) = ([0.0; 4], [0.0; 4]);
        column_features(&patch(), &PatchLayout::default(), &mut f_n, &mut f_x);
        // Column c holds taxels c, 4+c, 8+c, 12+c: the largest z is 12+c.
        assert_eq!(f_n, [12.0, 13.0, 14.0, 15.0]);
        // x of column 0: -7.5, 3.5, 0.5, -4.5 → -7.5; column 2: -5.5, 1.5, 2.5, -6.5 → -6.5.
        assert_eq!(f_x, [-7.5, -6.5, -6.5, -7.5]);
    }

    #[test]
    fn columns_can_run_along_rows() {
        let (mut f_n, mut f_x) = ([0.0; 4], [0.0; 4]);
        let layout = PatchLayout { columns_are_rows: true, ..Default::default() };
        column_features(&patch(), &layout, &mut f_n, &mut f_x);
        assert_eq!(f_n, [3.0, 7.0, 11.0, 15.0]);
        assert_eq!(f_x, [-7.5, 3.5, 3.5, -7.5]);
    }
}
