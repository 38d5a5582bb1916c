//! The encodings `taxel build` computes on every sample of a topic, at the topic's own rate, as
//! the input's batches are read (`encode` in a build spec's feature).

use taxel_features::slip::SourceSlip;

/// A build-time encoding of a topic's samples: per sample, the value and a 0/1 flag of whether it
/// is defined (a full window).
pub struct SourceEncoder {
    slip: SourceSlip,
}

impl SourceEncoder {
    /// The value and its flag.
    pub const WIDTH: usize = 2;

    pub fn new(slip: SourceSlip) -> Self {
        Self { slip }
    }

    /// The encoder's output for a batch of samples (`width` values each), in time order.
    pub fn encode(&mut self, times: &[i64], values: &[f64], width: usize) -> Vec<f64> {
        let mut out = Vec::with_capacity(times.len() * Self::WIDTH);
        for (k, &t) in times.iter().enumerate() {
            let signal = values[k * width..(k + 1) * width].iter().sum();
            let (mu, full) = self.slip.push(t, signal);
            out.extend([mu, if full { 1.0 } else { 0.0 }]);
        }
        out
    }
}
