//! DQN from a stored buffer: double DQN, a target network (hard copy every C steps or Polyak),
//! Huber or MSE TD loss, dueling and factorised heads (seed 003, IV-B-2: one state value and two
//! action heads on a shared trunk, the loss summing both heads' TD errors, eq. 3–4), and the
//! discrete CQL regulariser α · E[logsumexp_a Q(s, a) − Q(s, a_data)] for purely offline data.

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
}

impl Default for DqnConfig {
    fn default() -> Self {
        Self { double: true, target_every: 1000, tau: 0.005, loss: TdLoss::Huber, dueling: false, cql_alpha: 0.0 }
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
    pub fn new(obs_dim: usize, heads: &[usize], hidden: &[i64], lr: f64, gamma: f64, config: DqnConfig, device: Device) -> Self {
        let spec = QSpec { obs_dim: obs_dim as i64, hidden: hidden.to_vec(), heads: heads.iter().map(|&n| n as i64).collect(), dueling: config.dueling || heads.len() > 1 };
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

impl Learner for Dqn {
    fn update(&mut self, b: &TensorBatch, _rng: &mut ChaCha8Rng, step: u64) -> Vec<(&'static str, f64)> {
        let q = self.online.forward(&b.obs);
        let (next_online, next_target) = tch::no_grad(|| {
            let t = self.target.forward(&b.next_obs);
            let o = if self.config.double { self.online.forward(&b.next_obs) } else { t.iter().map(|x| x.shallow_clone()).collect() };
            (o, t)
        });
        let actions = b.action.to_kind(Kind::Int64);
        let not_done = 1.0 - &b.done;
        let (mut loss, mut td, mut q_mean, mut penalty) = (Tensor::zeros([], (Kind::Float, b.obs.device())), 0.0, 0.0, 0.0);
        for h in 0..q.len() {
            let a = actions.narrow(1, h as i64, 1);
            let q_sa = q[h].gather(1, &a, false);
            let best = next_online[h].argmax(1, true);
            let y = &b.reward + self.gamma * &not_done * next_target[h].gather(1, &best, false);
            let head_loss = match self.config.loss {
                TdLoss::Huber => q_sa.huber_loss(&y, tch::Reduction::Mean, 1.0),
                TdLoss::Mse => q_sa.mse_loss(&y, tch::Reduction::Mean) * 0.5,
            };
            loss += head_loss;
            if self.config.cql_alpha > 0.0 {
                let p = (q[h].logsumexp([1], true) - &q_sa).mean(Kind::Float);
                penalty += scalar(&p);
                loss += p * self.config.cql_alpha;
            }
            td += scalar(&(&y - &q_sa).abs().mean(Kind::Float));
            q_mean += scalar(&q_sa.mean(Kind::Float));
        }
        self.opt.minimize(&loss);
        // A hard copy is a Polyak step with τ = 1 (torch's lerp lands on its end point exactly).
        if self.config.target_every == 0 {
            polyak(&self.target_flat, self.opt.parameters(), self.config.tau);
        } else if step % self.config.target_every == 0 {
            polyak(&self.target_flat, self.opt.parameters(), 1.0);
        }
        let mut m = vec![("loss", scalar(&loss)), ("td_error", td), ("mean_q", q_mean / q.len() as f64)];
        if self.config.cql_alpha > 0.0 {
            m.push(("cql_penalty", penalty));
        }
        m
    }

    fn act(&self, obs: &Tensor) -> Tensor {
        tch::no_grad(|| Tensor::cat(&self.online.forward(obs).iter().map(|q| q.argmax(1, true)).collect::<Vec<_>>(), 1).to_kind(Kind::Float))
    }

    fn q_value(&self, obs: &Tensor, action: &Tensor) -> Option<Tensor> {
        tch::no_grad(|| {
            let a = action.to_kind(Kind::Int64);
            let q = self.online.forward(obs);
            let parts: Vec<Tensor> = q.iter().enumerate().map(|(h, qh)| qh.gather(1, &a.narrow(1, h as i64, 1), false)).collect();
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
