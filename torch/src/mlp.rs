//! Multi-layer perceptrons: the building block of the autoencoder, the Q-networks and the actors.
//! The spec is serialisable so that exported policies say exactly how to rebuild them.

use serde::{Deserialize, Serialize};
use tch::nn::{self, Module};
use tch::Tensor;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Activation {
    Identity,
    Relu,
    Tanh,
    /// The logistic function of seed 001's autoencoder.
    Sigmoid,
}

impl Activation {
    pub fn apply(self, xs: Tensor) -> Tensor {
        match self {
            Self::Identity => xs,
            Self::Relu => xs.relu(),
            Self::Tanh => xs.tanh(),
            Self::Sigmoid => xs.sigmoid(),
        }
    }
}

/// Layer sizes from input to output, with one activation between hidden layers and one after the
/// last layer. Parameters are named `fc{i}.weight` / `fc{i}.bias` in the var store.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct MlpSpec {
    pub sizes: Vec<i64>,
    pub hidden_activation: Activation,
    pub output_activation: Activation,
}

#[derive(Debug)]
pub struct Mlp {
    layers: Vec<nn::Linear>,
    spec: MlpSpec,
}

impl Mlp {
    pub fn new(path: &nn::Path, spec: MlpSpec) -> Self {
        assert!(spec.sizes.len() >= 2, "an MLP needs an input and an output size");
        let layers = spec
            .sizes
            .windows(2)
            .enumerate()
            .map(|(i, w)| nn::linear(path / format!("fc{i}"), w[0], w[1], Default::default()))
            .collect();
        Self { layers, spec }
    }

    pub fn spec(&self) -> &MlpSpec {
        &self.spec
    }
}

impl Module for Mlp {
    fn forward(&self, xs: &Tensor) -> Tensor {
        let last = self.layers.len() - 1;
        let mut h = xs.shallow_clone();
        for (i, layer) in self.layers.iter().enumerate() {
            let act =
                if i == last { self.spec.output_activation } else { self.spec.hidden_activation };
            h = act.apply(layer.forward(&h));
        }
        h
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use tch::nn::OptimizerConfig;
    use tch::{Device, Kind};

    /// y = sin(3 x0) + x1², a smooth target an untrained net cannot fit.
    fn regression_problem(n: i64) -> (Tensor, Tensor) {
        let x = Tensor::rand([n, 2], (Kind::Float, Device::Cpu)) * 2.0 - 1.0;
        let y = (x.select(1, 0) * 3.0).sin() + x.select(1, 1).square();
        (x, y.unsqueeze(1))
    }

    fn spec() -> MlpSpec {
        MlpSpec {
            sizes: vec![2, 32, 32, 1],
            hidden_activation: Activation::Tanh,
            output_activation: Activation::Identity,
        }
    }

    #[test]
    fn trains_saves_and_reloads_identically() {
        crate::set_threads(1);
        let _seeded = crate::seeded(7);
        let (x, y) = regression_problem(512);
        let variance = y.var(false).double_value(&[]);

        let vs = nn::VarStore::new(Device::Cpu);
        let net = Mlp::new(&vs.root(), spec());
        let mut opt = nn::Adam::default().build(&vs, 1e-2).unwrap();
        let initial = net.forward(&x).mse_loss(&y, tch::Reduction::Mean).double_value(&[]);
        for _ in 0..400 {
            let loss = net.forward(&x).mse_loss(&y, tch::Reduction::Mean);
            opt.backward_step(&loss);
        }
        let trained = net.forward(&x).mse_loss(&y, tch::Reduction::Mean).double_value(&[]);
        // Predicting the mean scores the variance; a fitted net must do far better than that.
        assert!(
            trained < 0.02 * variance,
            "loss {trained} vs variance {variance} (initial {initial})"
        );

        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("mlp.safetensors");
        vs.save(&file).unwrap();
        let mut fresh_vs = nn::VarStore::new(Device::Cpu);
        let fresh = Mlp::new(&fresh_vs.root(), spec());
        fresh_vs.load(&file).unwrap();
        let a = net.forward(&x);
        let b = fresh.forward(&x);
        assert!(a.equal(&b), "reloaded net gives different outputs");
    }
}
