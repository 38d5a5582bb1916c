//! Convolutional blocks: an encoder that halves the resolution at every stage, and the
//! up-sampling stages that double it again (a transposed convolution keeping the channels, then
//! a 3 × 3 convolution changing them), as seed 003's affordance networks use them. Every
//! convolution is followed by batch normalisation and ReLU: without it, these stacks trained from
//! scratch sit at the base rate for tens of steps before they start to learn.

use tch::nn::{self, ConvConfig, Module, ModuleT};
use tch::Tensor;

/// A convolution (or transposed convolution) with its batch normalisation.
#[derive(Debug)]
struct Normalised<C> {
    conv: C,
    norm: nn::BatchNorm,
}

impl<C: Module> Normalised<C> {
    fn forward_t(&self, xs: &Tensor, train: bool) -> Tensor {
        self.norm.forward_t(&self.conv.forward(xs), train).relu()
    }
}

/// 3 × 3 convolutions of stride 2: `channels[0]` in, each further entry a stage's output (a side
/// of 88 becomes 11 after three).
#[derive(Debug)]
pub struct Encoder {
    stages: Vec<Normalised<nn::Conv2D>>,
}

impl Encoder {
    pub fn new(p: &nn::Path, channels: &[i64]) -> Self {
        let cfg = ConvConfig { stride: 2, padding: 1, ..Default::default() };
        let stages = channels
            .windows(2)
            .enumerate()
            .map(|(i, w)| Normalised {
                conv: nn::conv2d(p / format!("conv{i}"), w[0], w[1], 3, cfg),
                norm: nn::batch_norm2d(p / format!("norm{i}"), w[1], Default::default()),
            })
            .collect();
        Self { stages }
    }
}

impl ModuleT for Encoder {
    fn forward_t(&self, xs: &Tensor, train: bool) -> Tensor {
        self.stages.iter().fold(xs.shallow_clone(), |h, c| c.forward_t(&h, train))
    }
}

/// Stages that double the side: a 2 × 2 transposed convolution of stride 2 (same channels) and a
/// 3 × 3 convolution to the stage's channels.
#[derive(Debug)]
pub struct Upsampler {
    stages: Vec<(Normalised<nn::ConvTranspose2D>, Normalised<nn::Conv2D>)>,
}

impl Upsampler {
    /// `channels[0]` in, each further entry a stage's output.
    pub fn new(p: &nn::Path, channels: &[i64]) -> Self {
        let up = nn::ConvTransposeConfig { stride: 2, ..Default::default() };
        let same = ConvConfig { padding: 1, ..Default::default() };
        let norm = |name: String, c| nn::batch_norm2d(p / name, c, Default::default());
        let stages = channels
            .windows(2)
            .enumerate()
            .map(|(i, w)| {
                (
                    Normalised {
                        conv: nn::conv_transpose2d(p / format!("up{i}"), w[0], w[0], 2, up),
                        norm: norm(format!("up_norm{i}"), w[0]),
                    },
                    Normalised {
                        conv: nn::conv2d(p / format!("conv{i}"), w[0], w[1], 3, same),
                        norm: norm(format!("norm{i}"), w[1]),
                    },
                )
            })
            .collect();
        Self { stages }
    }
}

impl ModuleT for Upsampler {
    fn forward_t(&self, xs: &Tensor, train: bool) -> Tensor {
        self.stages.iter().fold(xs.shallow_clone(), |h, (up, conv)| {
            conv.forward_t(&up.forward_t(&h, train), train)
        })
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
        let h = enc.forward_t(&x, true);
        assert_eq!(h.size(), vec![2, 32, 11, 11]);
        assert_eq!(up.forward_t(&h, false).size(), vec![2, 4, 88, 88]);
    }
}
