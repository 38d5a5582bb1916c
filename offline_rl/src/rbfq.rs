//! Seed 001's RBF-network Q-learning (III-B-2, eq. 8–13): Gaussian features
//! φ_j(v) = exp(−‖v − μ_j‖² / σ_j²) of the state–action vector v = [s, onehot(a)], Q = wᵀφ, the
//! update w ← w + λ (y − Q) φ of eq. 12 with y = r + γ max_a' Q(s', a'; w⁻) (eq. 13) and the
//! target weights w⁻ copied every C steps. Offline, each C steps of minibatch updates against a
//! fixed w⁻ are one iteration of fitted Q iteration over the buffer.

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use taxel_torch::checkpoint::Checkpoint;
use taxel_torch::Adam;
use tch::nn::VarStore;
use tch::{Device, Kind, Tensor};

use crate::data::{OfflineData, TensorBatch};
use crate::learner::{scalar, Learner};
use crate::nets::{Layer, Output};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RbfConfig {
    /// Number of Gaussian units m; centres are state–action pairs drawn from the buffer.
    pub centres: usize,
    /// How each unit's σ_j of eq. 9 is set.
    pub widths: Widths,
    /// σ of every unit with `widths = "shared"`, in normalised observation units.
    pub sigma: f64,
    /// λ of eq. 12.
    pub learning_rate: f64,
    /// C: steps between target copies.
    pub target_every: u64,
}

impl Default for RbfConfig {
    fn default() -> Self {
        Self {
            centres: 256,
            widths: Widths::Nearest,
            sigma: 1.5,
            learning_rate: 0.05,
            target_every: 500,
        }
    }
}

/// Eq. 9 gives every unit its own σ_j but the paper does not say how they were chosen.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Widths {
    /// σ_j = the RMS distance from μ_j to its `NEIGHBOURS` nearest other centres (Moody and
    /// Darken's rule): wide units where the data are sparse, narrow where dense. The default,
    /// being eq. 9's per-unit form with a rule that needs no tuning.
    Nearest,
    /// One σ for every unit (`sigma`).
    Shared,
}

/// The neighbours of a centre that set its width.
const NEIGHBOURS: i64 = 3;

/// σ_j for each row of `centres` [m, d]: the RMS of its nearest distinct neighbours' distances,
/// or `fallback` where a centre has none (every other centre the same point).
fn nearest_widths(centres: &Tensor, fallback: f64) -> Tensor {
    let m = centres.size()[0];
    let d2 = (centres.unsqueeze(1) - centres.unsqueeze(0)).square().sum_dim_intlist(
        2,
        false,
        Kind::Float,
    );
    // Coincident centres (drawn twice from the buffer) are not neighbours.
    let d2 = d2.where_self(
        &d2.gt(1e-12),
        &Tensor::full([], f64::INFINITY, (Kind::Float, centres.device())),
    );
    let k = NEIGHBOURS.min(m - 1).max(1);
    let (near, _) = d2.topk(k, 1, false, true);
    let finite = near.isfinite();
    let count = finite.sum_dim_intlist(1, false, Kind::Float);
    let rms = (near.where_self(&finite, &near.zeros_like()).sum_dim_intlist(1, false, Kind::Float)
        / count.clamp_min(1.0))
    .sqrt();
    rms.where_self(&count.gt(0.0), &rms.full_like(fallback))
}

pub struct RbfQ {
    vs: VarStore,
    target_vs: VarStore,
    centres: Tensor,
    /// σ_j per unit.
    sigmas: Tensor,
    weights: Tensor,
    target_weights: Tensor,
    actions: usize,
    gamma: f64,
    config: RbfConfig,
}

impl RbfQ {
    pub fn new(
        data: &OfflineData,
        actions: usize,
        gamma: f64,
        config: RbfConfig,
        seed: u64,
        device: Device,
    ) -> Self {
        let mut rng = <ChaCha8Rng as rand::SeedableRng>::seed_from_u64(seed ^ 0xCE47);
        let picks: Vec<u32> = (0..config.centres)
            .map(|_| data.train[rng.random_range(0..data.train.len())])
            .collect();
        let b = data.batch(&picks, Device::Cpu);
        let onehot = b
            .action
            .to_kind(Kind::Int64)
            .squeeze_dim(1)
            .one_hot(actions as i64)
            .to_kind(Kind::Float);
        let init = Tensor::cat(&[b.obs, onehot], 1).to_device(device);
        let vs = VarStore::new(device);
        let widths = match config.widths {
            Widths::Nearest => nearest_widths(&init, config.sigma),
            Widths::Shared => {
                Tensor::full([config.centres as i64], config.sigma, (Kind::Float, device))
            }
        };
        let centres = vs.root().var_copy("centres", &init.set_requires_grad(false));
        let sigmas = vs.root().var_copy("sigmas", &widths);
        let weights = vs.root().zeros("weights", &[config.centres as i64]);
        let mut target_vs = VarStore::new(device);
        let _ = target_vs.root().var_copy("centres", &init);
        let _ = target_vs.root().var_copy("sigmas", &widths);
        let target_weights = target_vs.root().zeros("weights", &[config.centres as i64]);
        target_vs.freeze();
        Self { vs, target_vs, centres, sigmas, weights, target_weights, actions, gamma, config }
    }

    /// φ for every action: [B, n, m].
    fn features(&self, obs: &Tensor) -> Tensor {
        let b = obs.size()[0];
        let n = self.actions as i64;
        let eye = Tensor::eye(n, (Kind::Float, obs.device()));
        let v = Tensor::cat(
            &[
                obs.unsqueeze(1).expand([b, n, obs.size()[1]], false),
                eye.unsqueeze(0).expand([b, n, n], false),
            ],
            2,
        );
        let d2 = (v.unsqueeze(2) - self.centres.detach().unsqueeze(0).unsqueeze(0))
            .square()
            .sum_dim_intlist(3, false, Kind::Float);
        (d2 / -self.sigmas.detach().square()).exp()
    }

    fn all_q(&self, obs: &Tensor, w: &Tensor) -> Tensor {
        self.features(obs).matmul(&w.detach().unsqueeze(1)).squeeze_dim(2)
    }
}

impl Learner for RbfQ {
    fn update(
        &mut self,
        b: &TensorBatch,
        _rng: &mut ChaCha8Rng,
        step: u64,
    ) -> Vec<(&'static str, f64)> {
        tch::no_grad(|| {
            let y = &b.reward
                + self.gamma
                    * (1.0 - &b.done)
                    * self.all_q(&b.next_obs, &self.target_weights).amax([1], true);
            let a = b.action.to_kind(Kind::Int64);
            let phi_all = self.features(&b.obs);
            let m = phi_all.size()[2];
            let phi =
                phi_all.gather(1, &a.unsqueeze(2).expand([-1, 1, m], false), false).squeeze_dim(1);
            let q = phi.matmul(&self.weights.unsqueeze(1));
            let err = &y - &q;
            // Eq. 12, averaged over the minibatch.
            let delta = (&err * &phi).mean_dim(0, false, Kind::Float) * self.config.learning_rate;
            let _ = self.weights.g_add_(&delta);
            if step % self.config.target_every == 0 {
                self.target_weights.copy_(&self.weights);
            }
            vec![
                ("loss", 0.5 * scalar(&err.square().mean(Kind::Float))),
                ("td_error", scalar(&err.abs().mean(Kind::Float))),
                ("mean_q", scalar(&q.mean(Kind::Float))),
                ("weight_norm", scalar(&self.weights.norm())),
            ]
        })
    }

    fn act(&self, obs: &Tensor) -> Tensor {
        tch::no_grad(|| self.all_q(obs, &self.weights).argmax(1, true).to_kind(Kind::Float))
    }

    fn q_value(&self, obs: &Tensor, action: &Tensor) -> Option<Tensor> {
        Some(tch::no_grad(|| {
            self.all_q(obs, &self.weights).gather(1, &action.to_kind(Kind::Int64), false)
        }))
    }

    fn policy(&self) -> (&VarStore, Vec<Layer>, Output) {
        (
            &self.vs,
            Vec::new(),
            Output::Rbf {
                centres: "centres".into(),
                weights: "weights".into(),
                sigmas: "sigmas".into(),
                actions: self.actions,
            },
        )
    }
}

impl Checkpoint for RbfQ {
    fn stores(&mut self) -> Vec<(&'static str, &mut VarStore)> {
        vec![("rbf", &mut self.vs), ("rbf_target", &mut self.target_vs)]
    }

    /// Eq. 12 is applied directly: no optimiser state.
    fn optimizers(&mut self) -> Vec<(&'static str, &mut Adam)> {
        Vec::new()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Eq. 12 on one terminal transition from w = 0: Q = 0 and y = r, so w ← λ · r · φ(v) with
    /// v = [s, onehot(a)] and φ_j = exp(−‖v − μ_j‖² / σ_j²), computed here by hand.
    #[test]
    fn an_update_is_eq_12() {
        let (vs, target_vs) = (VarStore::new(Device::Cpu), VarStore::new(Device::Cpu));
        let init = Tensor::from_slice(&[0.0f32, 1.0, 0.0, 1.0, 0.0, 1.0]).view([2, 3]);
        let widths = Tensor::from_slice(&[1.0f32, 2.0]);
        let centres = vs.root().var_copy("centres", &init);
        let sigmas = vs.root().var_copy("sigmas", &widths);
        let weights = vs.root().zeros("weights", &[2]);
        let _ = target_vs.root().var_copy("centres", &init);
        let _ = target_vs.root().var_copy("sigmas", &widths);
        let target_weights = target_vs.root().zeros("weights", &[2]);
        let config = RbfConfig {
            centres: 2,
            widths: Widths::Shared,
            sigma: 1.0,
            learning_rate: 0.5,
            target_every: 1000,
        };
        let mut q = RbfQ {
            vs,
            target_vs,
            centres,
            sigmas,
            weights,
            target_weights,
            actions: 2,
            gamma: 0.9,
            config,
        };
        let column = |v: f32| Tensor::from_slice(&[v]).view([1, 1]);
        let b = TensorBatch {
            obs: column(0.5),
            action: column(0.0),
            reward: column(2.0),
            next_obs: column(0.0),
            done: column(1.0),
        };
        q.update(&b, &mut <ChaCha8Rng as rand::SeedableRng>::seed_from_u64(0), 1);
        // v = [0.5, 1, 0]: ‖v − μ_1‖² = 0.25 with σ_1 = 1; ‖v − μ_2‖² = 0.25 + 1 + 1 with σ_2 = 2.
        let phi = [(-0.25f64).exp(), (-2.25f64 / 4.0).exp()];
        let got = Vec::<f32>::try_from(&q.weights).unwrap();
        for (g, p) in got.iter().zip(phi) {
            assert!((*g as f64 - 0.5 * 2.0 * p).abs() < 1e-6, "{got:?} vs λ r φ with φ = {phi:?}");
        }
    }

    /// Centres on a line at 0, 1, 3 and 7 (and 7 again): each σ_j is the RMS distance to its
    /// three nearest distinct others — for 0: √((1 + 9 + 49) / 3) — and the duplicate is no
    /// neighbour of its twin.
    #[test]
    fn each_unit_is_as_wide_as_its_neighbourhood() {
        let c = Tensor::from_slice(&[0.0f32, 1.0, 3.0, 7.0, 7.0]).view([5, 1]);
        let got = Vec::<f32>::try_from(nearest_widths(&c, 1.5)).unwrap();
        let rms = |d: &[f64]| (d.iter().map(|x| x * x).sum::<f64>() / d.len() as f64).sqrt() as f32;
        let want = [
            rms(&[1.0, 3.0, 7.0]),
            rms(&[1.0, 2.0, 6.0]),
            rms(&[2.0, 3.0, 4.0]),
            rms(&[4.0, 6.0, 7.0]),
            rms(&[4.0, 6.0, 7.0]),
        ];
        for (g, w) in got.iter().zip(want) {
            assert!((g - w).abs() < 1e-5, "{got:?} vs {want:?}");
        }
        let same = Tensor::from_slice(&[2.0f32, 2.0]).view([2, 1]);
        assert_eq!(
            Vec::<f32>::try_from(nearest_widths(&same, 1.5)).unwrap(),
            vec![1.5, 1.5],
            "no distinct neighbour: the shared σ"
        );
    }
}
