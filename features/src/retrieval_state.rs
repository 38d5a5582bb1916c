//! The seed-000 observation s = [f_n (4), f_x (4), μ_FFT] ∈ R⁹ from a XELA 4×4 patch stream.

use crate::slip::{FftSlip, SlipParams};
use crate::xela::{column_features, total_shear_x, PatchLayout};

/// Online encoder; `push` one frame of 48 tactile values, read nine values back.
pub struct RetrievalObservation {
    layout: PatchLayout,
    slip: FftSlip,
}

impl RetrievalObservation {
    pub const WIDTH: usize = 9;

    pub fn new(layout: PatchLayout, slip: SlipParams) -> Self {
        Self { layout, slip: FftSlip::new(slip) }
    }

    pub fn reset(&mut self) {
        self.slip.reset();
    }

    /// Writes s into `out` (9 values); returns whether μ_FFT had a full window.
    pub fn push(&mut self, patch: &[f32], out: &mut [f32]) -> bool {
        let c = self.layout.columns();
        let (f_n, rest) = out.split_at_mut(c);
        let (f_x, mu) = rest.split_at_mut(c);
        column_features(patch, &self.layout, f_n, f_x);
        let (value, full) = self.slip.push(total_shear_x(patch) as f64);
        mu[0] = value as f32;
        full
    }
}
