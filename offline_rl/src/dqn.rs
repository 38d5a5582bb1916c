//! DQN from a stored buffer: double DQN, a target network (hard copy every C steps or Polyak),
//! Huber or MSE TD loss, dueling and factorised heads, and the discrete CQL regulariser
//! α · E[logsumexp_a Q(s, a) − Q(s, a_data)] for purely offline data.
//!
//! Factorised actions (seed 003, IV-B-2: a moving direction and a step size) share one trunk and
//! one state value V. Two ways to learn them: `branches`, each head a dueling Q of its own with
//! its own TD target (the loss summing the heads' errors); or `sum`, eq. 3's single
//! Q(s, a) = V(s) + A_md(s, a_md) + A_ms(s, a_ms) with one TD target (eq. 4). The advantages are
//! centred (mean zero over their actions), so that V is the state value; the greedy action is
//! each head's argmax either way.

use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use taxel_torch::adam::{flat_target, polyak};
use taxel_torch::checkpoint::Checkpoint;
use taxel_torch::Adam;
use tch::nn::VarStore;
use tch::{Device, Kind, Tensor};

use crate::data::TensorBatch;
use crate::learner::{scalar, Learner};
use crate::nets::{trunk_layers, Layer, Output, QNet, QSpec};

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TdLoss {
    Huber,
    Mse,
}

/// How factorised heads make a Q-value.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Heads {
    /// Every head a Q-function with its own target.
    Branches,
    /// One Q: the state value plus every head's advantage (seed 003, eq. 3).
    Sum,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DqnConfig {
    pub double: bool,
    /// Copy the online network into the target every this many steps; 0 uses Polyak averaging.
    pub target_every: u64,
    pub tau: f64,
    pub loss: TdLoss,
    /// A state value beside the advantage heads; always on with more than one head.
    pub dueling: bool,
    /// The CQL weight α (0: plain DQN).
    pub cql_alpha: f64,
    /// How several heads combine (one head: no difference).
    pub heads: Heads,
}

impl Default for DqnConfig {
    fn default() -> Self {
        Self {
            double: true,
            target_every: 1000,
            tau: 0.005,
            loss: TdLoss::Huber,
            dueling: false,
            cql_alpha: 0.0,
            heads: Heads::Branches,
        }
    }
}

pub struct Dqn {
    online_vs: VarStore,
    target_vs: VarStore,
    /// The target's variables, flat (for Polyak steps).
    target_flat: Tensor,
    online: QNet,
    target: QNet,
    opt: Adam,
    spec: QSpec,
    config: DqnConfig,
    gamma: f64,
}

impl Dqn {
    pub fn new(
        obs_dim: usize,
        heads: &[usize],
        hidden: &[i64],
        lr: f64,
        gamma: f64,
        config: DqnConfig,
        device: Device,
    ) -> Self {
        let spec = QSpec {
            obs_dim: obs_dim as i64,
            hidden: hidden.to_vec(),
            heads: heads.iter().map(|&n| n as i64).collect(),
            dueling: config.dueling || heads.len() > 1,
        };
        let online_vs = VarStore::new(device);
        let online = QNet::new(&online_vs.root(), &spec);
        let mut target_vs = VarStore::new(device);
        let target = QNet::new(&target_vs.root(), &spec);
        target_vs.copy(&online_vs).expect("same networks");
        target_vs.freeze();
        let opt = Adam::new(&online_vs, lr);
        let target_flat = flat_target(&target_vs, &opt);
        Self { online_vs, target_vs, target_flat, online, target, opt, spec, config, gamma }
    }
}

impl Dqn {
    fn td_loss(&self, q_sa: &Tensor, y: &Tensor) -> Tensor {
        match self.config.loss {
            TdLoss::Huber => q_sa.huber_loss(y, tch::Reduction::Mean, 1.0),
            TdLoss::Mse => q_sa.mse_loss(y, tch::Reduction::Mean) * 0.5,
        }
    }

    /// Eq. 3's Q(s, a) = V + Σ_h A_h(a_h) at `actions` ([B, H] integers), and per head the
    /// advantages (for the greedy action and CQL's logsumexp, which both separate by head).
    fn summed(net: &QNet, obs: &Tensor, actions: &Tensor) -> (Tensor, Tensor, Vec<Tensor>) {
        let (value, adv) = net.parts(obs);
        let value = value.expect("summed heads have a state value");
        let q = adv.iter().enumerate().fold(value.shallow_clone(), |q, (h, a)| {
            q + a.gather(1, &actions.narrow(1, h as i64, 1), false)
        });
        (q, value, adv)
    }

    /// The update of eq. 3–4: one TD target for the summed Q.
    fn update_summed(&mut self, b: &TensorBatch, actions: &Tensor) -> (Tensor, f64, f64, f64) {
        let (q_sa, value, adv) = Self::summed(&self.online, &b.obs, actions);
        let y = tch::no_grad(|| {
            // The target network runs once: its advantages pick the greedy action unless
            // double DQN lets the online network pick it.
            let (value, adv) = self.target.parts(&b.next_obs);
            let greedy = if self.config.double {
                self.online.parts(&b.next_obs).1
            } else {
                adv.iter().map(Tensor::shallow_clone).collect()
            };
            let value = value.expect("summed heads have a state value");
            let next = adv
                .iter()
                .zip(&greedy)
                .fold(value, |q, (a, g)| q + a.gather(1, &g.argmax(1, true), false));
            &b.reward + self.gamma * (1.0 - &b.done) * next
        });
        let mut loss = self.td_loss(&q_sa, &y);
        let mut penalty = 0.0;
        if self.config.cql_alpha > 0.0 {
            // logsumexp over the joint actions of V + Σ A_h is V + Σ logsumexp A_h.
            let lse = adv.iter().fold(value, |acc, a| acc + a.logsumexp([1], true));
            let p = (lse - &q_sa).mean(Kind::Float);
            penalty = scalar(&p);
            loss += p * self.config.cql_alpha;
        }
        let td = scalar(&(&y - &q_sa).abs().mean(Kind::Float));
        (loss, td, scalar(&q_sa.mean(Kind::Float)), penalty)
    }

    /// Every head its own TD target; the loss sums them.
    fn update_branches(&mut self, b: &TensorBatch, actions: &Tensor) -> (Tensor, f64, f64, f64) {
        let q = self.online.forward(&b.obs);
        let (next_online, next_target) = tch::no_grad(|| {
            let t = self.target.forward(&b.next_obs);
            let o = if self.config.double {
                self.online.forward(&b.next_obs)
            } else {
                t.iter().map(|x| x.shallow_clone()).collect()
            };
            (o, t)
        });
        let not_done = 1.0 - &b.done;
        let (mut loss, mut td, mut q_mean, mut penalty) =
            (Tensor::zeros([], (Kind::Float, b.obs.device())), 0.0, 0.0, 0.0);
        for h in 0..q.len() {
            let a = actions.narrow(1, h as i64, 1);
            let q_sa = q[h].gather(1, &a, false);
            let best = next_online[h].argmax(1, true);
            let y = &b.reward + self.gamma * &not_done * next_target[h].gather(1, &best, false);
            loss += self.td_loss(&q_sa, &y);
            if self.config.cql_alpha > 0.0 {
                let p = (q[h].logsumexp([1], true) - &q_sa).mean(Kind::Float);
                penalty += scalar(&p);
                loss += p * self.config.cql_alpha;
            }
            td += scalar(&(&y - &q_sa).abs().mean(Kind::Float));
            q_mean += scalar(&q_sa.mean(Kind::Float));
        }
        let heads = q.len() as f64;
        (loss, td, q_mean / heads, penalty)
    }

    fn sums_heads(&self) -> bool {
        self.config.heads == Heads::Sum && self.spec.heads.len() > 1
    }
}

impl Learner for Dqn {
    fn update(
        &mut self,
        b: &TensorBatch,
        _rng: &mut ChaCha8Rng,
        step: u64,
    ) -> Vec<(&'static str, f64)> {
        let actions = b.action.to_kind(Kind::Int64);
        let (loss, td, q_mean, penalty) = if self.sums_heads() {
            self.update_summed(b, &actions)
        } else {
            self.update_branches(b, &actions)
        };
        self.opt.minimize(&loss);
        // A hard copy is a Polyak step with τ = 1 (torch's lerp lands on its end point exactly).
        if self.config.target_every == 0 {
            polyak(&self.target_flat, self.opt.parameters(), self.config.tau);
        } else if step % self.config.target_every == 0 {
            polyak(&self.target_flat, self.opt.parameters(), 1.0);
        }
        let mut m = vec![("loss", scalar(&loss)), ("td_error", td), ("mean_q", q_mean)];
        if self.config.cql_alpha > 0.0 {
            m.push(("cql_penalty", penalty));
        }
        m
    }

    fn act(&self, obs: &Tensor) -> Tensor {
        tch::no_grad(|| {
            Tensor::cat(
                &self.online.forward(obs).iter().map(|q| q.argmax(1, true)).collect::<Vec<_>>(),
                1,
            )
            .to_kind(Kind::Float)
        })
    }

    fn q_value(&self, obs: &Tensor, action: &Tensor) -> Option<Tensor> {
        tch::no_grad(|| {
            let a = action.to_kind(Kind::Int64);
            if self.sums_heads() {
                return Some(Self::summed(&self.online, obs, &a).0);
            }
            let q = self.online.forward(obs);
            let parts: Vec<Tensor> = q
                .iter()
                .enumerate()
                .map(|(h, qh)| qh.gather(1, &a.narrow(1, h as i64, 1), false))
                .collect();
            Some(Tensor::cat(&parts, 1).sum_dim_intlist(1, true, Kind::Float) / parts.len() as f64)
        })
    }

    fn policy(&self) -> (&VarStore, Vec<Layer>, Output) {
        (&self.online_vs, trunk_layers("trunk", &self.spec.hidden), QNet::output(&self.spec))
    }
}

impl Checkpoint for Dqn {
    fn stores(&mut self) -> Vec<(&'static str, &mut VarStore)> {
        vec![("online", &mut self.online_vs), ("target", &mut self.target_vs)]
    }

    fn optimizers(&mut self) -> Vec<(&'static str, &mut Adam)> {
        vec![("online", &mut self.opt)]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    /// A one-step problem with two factors, reward f(a₁) + g(a₂): eq. 3's summed Q learns every
    /// joint action's value, where each branch only learns its factor's mean.
    #[test]
    fn summed_heads_learn_the_joint_value_of_an_additive_reward() {
        let (f, g) = ([0.0f32, 1.0, -0.5, 0.25], [0.5f32, -1.0, 0.0]);
        let pairs: Vec<(usize, usize)> = (0..4).flat_map(|a| (0..3).map(move |b| (a, b))).collect();
        let n = pairs.len() as i64 * 8;
        let actions: Vec<f32> = (0..n as usize)
            .flat_map(|i| [pairs[i % 12].0 as f32, pairs[i % 12].1 as f32])
            .collect();
        let rewards: Vec<f32> =
            (0..n as usize).map(|i| f[pairs[i % 12].0] + g[pairs[i % 12].1]).collect();
        let batch = TensorBatch {
            obs: Tensor::ones([n, 3], (Kind::Float, Device::Cpu)),
            action: Tensor::from_slice(&actions).view([n, 2]),
            reward: Tensor::from_slice(&rewards).view([n, 1]),
            next_obs: Tensor::ones([n, 3], (Kind::Float, Device::Cpu)),
            done: Tensor::ones([n, 1], (Kind::Float, Device::Cpu)),
        };
        let _seeded = taxel_torch::seeded(0);
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let config = DqnConfig { heads: Heads::Sum, loss: TdLoss::Mse, ..Default::default() };
        let mut dqn = Dqn::new(3, &[4, 3], &[16], 1e-2, 0.9, config, Device::Cpu);
        for step in 1..=600 {
            dqn.update(&batch, &mut rng, step);
        }
        let q: Vec<f32> = Vec::try_from(
            dqn.q_value(&batch.obs.narrow(0, 0, 12), &batch.action.narrow(0, 0, 12))
                .unwrap()
                .flatten(0, -1),
        )
        .unwrap();
        for (k, &(a, b)) in pairs.iter().enumerate() {
            assert!(
                (q[k] - (f[a] + g[b])).abs() < 0.02,
                "Q({a}, {b}) = {} for {}",
                q[k],
                f[a] + g[b]
            );
        }
        let greedy: Vec<f32> =
            Vec::try_from(dqn.act(&batch.obs.narrow(0, 0, 1)).flatten(0, -1)).unwrap();
        assert_eq!(greedy, vec![1.0, 0.0]);
    }
}
