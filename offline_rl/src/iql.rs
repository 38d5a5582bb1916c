//! Implicit Q-Learning (Kostrikov, Nair & Levine 2021) from a stored buffer. It never evaluates Q
//! at actions outside the data, which makes it fast and the usual first choice on continuous
//! offline data:
//! - V(s) by expectile regression on the target critics: L₂^τ(min Q̂(s, a) − V(s)), τ = 0.7;
//! - twin Q(s, a) by TD against V: r + γ (1 − d) V(s');
//! - the policy by advantage-weighted regression: −exp(β (min Q̂(s, a) − V(s))) log π(a | s),
//!   the weights clipped at 100, β = 3 (the paper's MuJoCo settings, d3rlpy's defaults).
//!
//! The actor's learning rate decays along a cosine to 0 at the run's last step, as in the paper's
//! code: advantage weights up to 100 make the policy's steps large, and without the decay the
//! last policy is wherever the oscillation left it (on Pendulum, from −175 to −360 between seeds).
//! Left out: the paper's reward rescaling by the dataset's return range.

use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use taxel_torch::checkpoint::Checkpoint;
use taxel_torch::mlp::Mlp;
use taxel_torch::Adam;
use tch::nn::{Module, VarStore};
use tch::{Device, Kind, Tensor};

use crate::data::TensorBatch;
use crate::learner::{normal, scalar, Learner};
use crate::nets::{scalar_mlp, ActorCritic, Critics, GaussianActor, Layer, Output};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct IqlConfig {
    /// The expectile τ of V's regression (0.5: the mean; towards 1: the best action in the data).
    pub expectile: f64,
    /// The inverse temperature β of the policy's advantage weights.
    pub beta: f64,
    /// The largest advantage weight.
    pub max_weight: f64,
    /// Polyak rate of the target critics.
    pub tau: f64,
    /// Decay the actor's learning rate along a cosine to 0 at the last step.
    pub cosine_actor_lr: bool,
    /// The steps the cosine spans; by default the run's length (so extending a run on resume
    /// stretches what is left of the decay).
    pub cosine_steps: Option<u64>,
}

impl Default for IqlConfig {
    fn default() -> Self {
        Self {
            expectile: 0.7,
            beta: 3.0,
            max_weight: 100.0,
            tau: 0.005,
            cosine_actor_lr: true,
            cosine_steps: None,
        }
    }
}

pub struct Iql {
    ac: ActorCritic,
    value_vs: VarStore,
    actor: GaussianActor,
    value: Mlp,
    value_opt: Adam,
    act_dim: usize,
    gamma: f64,
    lr: f64,
    /// The steps the actor's learning rate decays over.
    decay_steps: u64,
    config: IqlConfig,
}

impl Iql {
    pub fn new(
        obs_dim: usize,
        act_dim: usize,
        hidden: &[i64],
        lr: f64,
        gamma: f64,
        steps: u64,
        config: IqlConfig,
        device: Device,
    ) -> Self {
        let (o, a) = (obs_dim as i64, act_dim as i64);
        let actor_vs = VarStore::new(device);
        let actor = GaussianActor::new(&actor_vs.root(), o, hidden, a);
        let critics = Critics::new(o, a, hidden, lr, device);
        let value_vs = VarStore::new(device);
        let value = scalar_mlp(&(value_vs.root() / "value"), o, hidden);
        let value_opt = Adam::new(&value_vs, lr);
        Self {
            ac: ActorCritic::new(actor_vs, critics, hidden, lr),
            value_vs,
            actor,
            value,
            value_opt,
            act_dim,
            gamma,
            lr,
            decay_steps: config.cosine_steps.unwrap_or(steps),
            config,
        }
    }
}

/// The asymmetric squared loss L₂^τ(u) = |τ − 1(u < 0)| u², averaged.
pub fn expectile_loss(diff: &Tensor, expectile: f64) -> Tensor {
    let weight = (diff.lt(0.0).to_kind(Kind::Float) - expectile).abs();
    (weight * diff.square()).mean(Kind::Float)
}

impl Learner for Iql {
    fn update(
        &mut self,
        b: &TensorBatch,
        _rng: &mut ChaCha8Rng,
        step: u64,
    ) -> Vec<(&'static str, f64)> {
        let q_target = tch::no_grad(|| self.ac.critics.target.min(&b.obs, &b.action));

        let v = self.value.forward(&b.obs);
        let value_loss = expectile_loss(&(&q_target - &v), self.config.expectile);
        self.value_opt.minimize(&value_loss);

        let (y, advantage) = tch::no_grad(|| {
            let y: Tensor =
                &b.reward + self.gamma * (1.0 - &b.done) * self.value.forward(&b.next_obs);
            (y, &q_target - self.value.forward(&b.obs))
        });
        let q = self.ac.critics.online.forward(&b.obs, &b.action);
        let critic_loss = Critics::td_loss(&q, &y);
        self.ac.critics.opt.minimize(&critic_loss);

        if self.config.cosine_actor_lr {
            let progress = (step as f64 / self.decay_steps.max(1) as f64).min(1.0);
            self.ac.actor_opt.lr = self.lr * 0.5 * (1.0 + (std::f64::consts::PI * progress).cos());
        }
        let weight = (advantage * self.config.beta).exp().clamp_max(self.config.max_weight);
        let actor_loss = -(&weight * self.actor.log_prob(&b.obs, &b.action)).mean(Kind::Float);
        self.ac.actor_opt.minimize(&actor_loss);

        self.ac.critics.update_target(self.config.tau);
        vec![
            ("critic_loss", scalar(&critic_loss)),
            ("value_loss", scalar(&value_loss)),
            ("actor_loss", scalar(&actor_loss)),
            ("mean_q", scalar(&q.get(0).mean(Kind::Float))),
            ("mean_v", scalar(&v.mean(Kind::Float))),
            ("mean_weight", scalar(&weight.mean(Kind::Float))),
        ]
    }

    fn act(&self, obs: &Tensor) -> Tensor {
        tch::no_grad(|| self.actor.deterministic(obs))
    }

    fn explore(&self, obs: &Tensor, rng: &mut ChaCha8Rng) -> Tensor {
        let rows = obs.size()[0] as usize;
        tch::no_grad(|| self.actor.sample(obs, &normal(rng, rows, self.act_dim, obs.device())))
    }

    fn q_value(&self, obs: &Tensor, action: &Tensor) -> Option<Tensor> {
        self.ac.q_value(obs, action)
    }

    fn policy(&self) -> (&VarStore, Vec<Layer>, Output) {
        self.ac.policy()
    }
}

impl Checkpoint for Iql {
    fn stores(&mut self) -> Vec<(&'static str, &mut VarStore)> {
        self.ac.stores([("value", &mut self.value_vs)])
    }

    fn optimizers(&mut self) -> Vec<(&'static str, &mut Adam)> {
        self.ac.optimizers([("value", &mut self.value_opt)])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The minimiser of L₂^τ over a constant is the τ-expectile: for the samples {0, 1} it is τ
    /// (τ (1 − m) = (1 − τ) m), so at 0.5 the mean and at 0.9, 0.9.
    #[test]
    fn the_expectile_loss_is_minimised_at_the_expectile() {
        let samples = Tensor::from_slice(&[0.0f32, 1.0]);
        for tau in [0.5, 0.7, 0.9] {
            let best = (0..=1000).map(|i| i as f64 / 1000.0).min_by(|&a, &b| {
                let loss = |m: f64| scalar(&expectile_loss(&(&samples - m), tau));
                loss(a).total_cmp(&loss(b))
            });
            assert!((best.unwrap() - tau).abs() < 1.5e-3, "τ = {tau}: minimum at {best:?}");
        }
    }
}
