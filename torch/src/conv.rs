//! Convolutional blocks: an encoder that halves the resolution at every stage, and the
//! up-sampling stages that double it again (a transposed convolution keeping the channels, then
//! a 3 × 3 convolution changing them), as seed 003's affordance networks use them.

use tch::nn::{self, ConvConfig, Module};
use tch::Tensor;

/// 3 × 3 convolutions of stride 2, each followed by ReLU: `channels[0]` in, each further entry a
/// stage's output (a side of 88 becomes 11 after three).
#[derive(Debug)]
pub struct Encoder {
    stages: Vec<nn::Conv2D>,
}

impl Encoder {
    pub fn new(p: &nn::Path, channels: &[i64]) -> Self {
        let cfg = ConvConfig { stride: 2, padding: 1, ..Default::default() };
        let stages = channels.windows(2).enumerate().map(|(i, w)| nn::conv2d(p / format!("conv{i}"), w[0], w[1], 3, cfg)).collect();
        Self { stages }
    }
}

impl Module for Encoder {
    fn forward(&self, xs: &Tensor) -> Tensor {
        self.stages.iter().fold(xs.shallow_clone(), |h, c| c.forward(&h).relu())
    }
}

/// Stages that double the side: a 2 × 2 transposed convolution of stride 2 (same channels) and a
/// 3 × 3 convolution to the stage's channels, both followed by ReLU.
#[derive(Debug)]
pub struct Upsampler {
    stages: Vec<(nn::ConvTranspose2D, nn::Conv2D)>,
}

impl Upsampler {
    /// `channels[0]` in, each further entry a stage's output.
    pub fn new(p: &nn::Path, channels: &[i64]) -> Self {
        let up = nn::ConvTransposeConfig { stride: 2, ..Default::default() };
        let same = ConvConfig { padding: 1, ..Default::default() };
        let stages = channels
            .windows(2)
            .enumerate()
            .map(|(i, w)| (nn::conv_transpose2d(p / format!("up{i}"), w[0], w[0], 2, up), nn::conv2d(p / format!("conv{i}"), w[0], w[1], 3, same)))
            .collect();
        Self { stages }
    }
}

impl Module for Upsampler {
    fn forward(&self, xs: &Tensor) -> Tensor {
        self.stages.iter().fold(xs.shallow_clone(), |h, (up, conv)| conv.forward(&up.forward(&h).relu()).relu())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use tch::{Device, Kind};

    #[test]
    fn three_stages_take_88_to_11_and_back() {
        let _seeded = crate::seeded(0);
        let vs = nn::VarStore::new(Device::Cpu);
        let enc = Encoder::new(&(vs.root() / "enc"), &[3, 8, 16, 32]);
        let up = Upsampler::new(&(vs.root() / "up"), &[32, 16, 8, 4]);
        let x = Tensor::rand([2, 3, 88, 88], (Kind::Float, Device::Cpu));
        let h = enc.forward(&x);
        assert_eq!(h.size(), vec![2, 32, 11, 11]);
        assert_eq!(up.forward(&h).size(), vec![2, 4, 88, 88]);
    }
}
