//! What every learner offers the training loop, the evaluation and the export.

use rand_chacha::ChaCha8Rng;
use taxel_torch::checkpoint::Checkpoint;
use tch::nn::VarStore;
use tch::Tensor;

use crate::data::TensorBatch;
use crate::nets::{Layer, Output};

/// A learner; its networks and optimisers ([`Checkpoint`]) go into checkpoints by name.
/// `Any`, so that a caller holding several seeds' learners of one algorithm can step them
/// together ([`crate::seeds`]).
pub trait Learner: Checkpoint + std::any::Any {
    /// Gradient step number `step` (from 1) on `batch`; returns its metrics (losses, mean Q). All
    /// randomness (policy noise, sampled actions) comes from `rng`.
    fn update(
        &mut self,
        batch: &TensorBatch,
        rng: &mut ChaCha8Rng,
        step: u64,
    ) -> Vec<(&'static str, f64)>;
    /// Greedy actions in learner units (indices, or [-1, 1]) for normalised observations: [B, w].
    fn act(&self, obs: &Tensor) -> Tensor;
    /// The actions to take while gathering experience online: a stochastic policy samples
    /// itself (its noise from `rng`); others act greedily (the online loop adds ε-greedy).
    fn explore(&self, obs: &Tensor, _rng: &mut ChaCha8Rng) -> Tensor {
        self.act(obs)
    }
    /// Q(s, a) in learner units: [B, 1] (summed over heads for factorised Q); none for BC.
    fn q_value(&self, obs: &Tensor, action: &Tensor) -> Option<Tensor>;
    /// The network the exported policy runs: its store, trunk layers and output.
    fn policy(&self) -> (&VarStore, Vec<Layer>, Output);
}

/// Standard normal noise of `shape` from `rng` (Box–Muller), so that runs replay exactly.
pub fn normal(rng: &mut ChaCha8Rng, rows: usize, cols: usize, device: tch::Device) -> Tensor {
    let n = rows * cols;
    let mut v = Vec::with_capacity(n + 1);
    while v.len() < n {
        let (a, b) = normal_pair(rng);
        v.push(a as f32);
        v.push(b as f32);
    }
    v.truncate(n);
    Tensor::from_slice(&v).view([rows as i64, cols as i64]).to_device(device)
}

/// Two independent standard normal draws from two uniforms of `rng` (Box–Muller).
pub fn normal_pair(rng: &mut ChaCha8Rng) -> (f64, f64) {
    use rand::Rng;
    let (u1, u2): (f64, f64) = (rng.random::<f64>().max(1e-300), rng.random());
    let r = (-2.0 * u1.ln()).sqrt();
    let t = 2.0 * std::f64::consts::PI * u2;
    (r * t.cos(), r * t.sin())
}

/// Uniform noise in [-1, 1) of `shape` from `rng`.
pub fn uniform(rng: &mut ChaCha8Rng, rows: usize, cols: usize, device: tch::Device) -> Tensor {
    use rand::Rng;
    let v: Vec<f32> = (0..rows * cols).map(|_| rng.random::<f32>() * 2.0 - 1.0).collect();
    Tensor::from_slice(&v).view([rows as i64, cols as i64]).to_device(device)
}

pub fn scalar(t: &Tensor) -> f64 {
    t.double_value(&[])
}
