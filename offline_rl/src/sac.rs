//! SAC trained purely from a stored buffer (seed 000, III-C: actor and twin critics 256-256 ReLU,
//! a tanh-squashed Gaussian actor, a learned entropy temperature with target −dim(A)), with the
//! CQL(H) regulariser for continuous actions as an option: α_cql · (log Σ exp Q over uniform,
//! current-policy and next-policy actions, importance-weighted − Q(s, a_data)).

use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use taxel_torch::checkpoint::Checkpoint;
use taxel_torch::Adam;
use tch::nn::VarStore;
use tch::{Device, Kind, Tensor};

use crate::data::TensorBatch;
use crate::learner::{normal, scalar, uniform, Learner};
use crate::nets::{Actor, ActorCritic, Critics, Layer, Output};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SacConfig {
    pub tau: f64,
    pub initial_alpha: f64,
    /// Learn the temperature towards the target entropy −dim(A); else keep `initial_alpha`.
    pub learn_alpha: bool,
    /// The CQL(H) weight (0: plain SAC).
    pub cql_alpha: f64,
    /// Actions per kind (uniform, current policy, next policy) in the CQL log-sum-exp.
    pub cql_samples: usize,
}

impl Default for SacConfig {
    fn default() -> Self {
        Self { tau: 0.005, initial_alpha: 1.0, learn_alpha: true, cql_alpha: 0.0, cql_samples: 10 }
    }
}

pub struct Sac {
    ac: ActorCritic,
    alpha_vs: VarStore,
    actor: Actor,
    log_alpha: Tensor,
    alpha_opt: Adam,
    act_dim: usize,
    gamma: f64,
    config: SacConfig,
}

impl Sac {
    pub fn new(
        obs_dim: usize,
        act_dim: usize,
        hidden: &[i64],
        lr: f64,
        gamma: f64,
        config: SacConfig,
        device: Device,
    ) -> Self {
        let (o, a) = (obs_dim as i64, act_dim as i64);
        let actor_vs = VarStore::new(device);
        let actor = Actor::new(&actor_vs.root(), o, hidden, a);
        let critics = Critics::new(o, a, hidden, lr, device);
        let alpha_vs = VarStore::new(device);
        let log_alpha =
            alpha_vs.root().var("log_alpha", &[1], tch::nn::Init::Const(config.initial_alpha.ln()));
        let alpha_opt = Adam::new(&alpha_vs, lr);
        Self {
            ac: ActorCritic::new(actor_vs, critics, hidden, lr),
            alpha_vs,
            actor,
            log_alpha,
            alpha_opt,
            act_dim,
            gamma,
            config,
        }
    }

    /// CQL(H)'s log-sum-exp of both critics over sampled actions, with their importance
    /// weights: [2, B, 1].
    fn cql_logsumexp(&self, obs: &Tensor, sampled: &[(Tensor, Tensor)]) -> Tensor {
        let b = obs.size()[0];
        let n = self.config.cql_samples as i64;
        let rep = obs.repeat_interleave_self_int(n, 0, None);
        let parts: Vec<Tensor> = sampled
            .iter()
            .map(|(a, logp)| {
                (self.ac.critics.online.forward(&rep, a) - logp.unsqueeze(0)).view([2, b, n])
            })
            .collect();
        Tensor::cat(&parts, 2).logsumexp([2], true)
    }
}

impl Learner for Sac {
    fn update(
        &mut self,
        b: &TensorBatch,
        rng: &mut ChaCha8Rng,
        _step: u64,
    ) -> Vec<(&'static str, f64)> {
        let dev = b.obs.device();
        let batch = b.obs.size()[0] as usize;
        let a_dim = self.act_dim;
        let alpha = self.log_alpha.exp().detach();
        let y: Tensor = tch::no_grad(|| {
            let (a2, logp2) = self.actor.sample(&b.next_obs, &normal(rng, batch, a_dim, dev));
            let q_next = self.ac.critics.target.min(&b.next_obs, &a2) - &alpha * logp2;
            &b.reward + self.gamma * (1.0 - &b.done) * q_next
        });
        let q = self.ac.critics.online.forward(&b.obs, &b.action);
        let mut critic_loss = Critics::td_loss(&q, &y);
        let mut penalty = 0.0;
        if self.config.cql_alpha > 0.0 {
            let n = self.config.cql_samples;
            let sampled = tch::no_grad(|| {
                let rep = b.obs.repeat_interleave_self_int(n as i64, 0, None);
                let rep_next = b.next_obs.repeat_interleave_self_int(n as i64, 0, None);
                let rand_a = uniform(rng, batch * n, a_dim, dev);
                // The uniform density on [-1, 1]^d.
                let rand_logp = Tensor::full(
                    [(batch * n) as i64, 1],
                    -(a_dim as f64) * 2f64.ln(),
                    (Kind::Float, dev),
                );
                let (pi_a, pi_logp) = self.actor.sample(&rep, &normal(rng, batch * n, a_dim, dev));
                let (next_a, next_logp) =
                    self.actor.sample(&rep_next, &normal(rng, batch * n, a_dim, dev));
                vec![(rand_a, rand_logp), (pi_a, pi_logp), (next_a, next_logp)]
            });
            // Per critic: E[logsumexp − Q(s, a_data)]; both summed into the loss.
            let p = (self.cql_logsumexp(&b.obs, &sampled) - &q).mean(Kind::Float) * 2.0;
            penalty = scalar(&p) / 2.0;
            critic_loss += p * self.config.cql_alpha;
        }
        self.ac.critics.opt.minimize(&critic_loss);

        let (a_pi, logp) = self.actor.sample(&b.obs, &normal(rng, batch, a_dim, dev));
        let actor_loss = self.ac.critics.frozen(|critic| {
            let loss = (&alpha * &logp - critic.min(&b.obs, &a_pi)).mean(Kind::Float);
            self.ac.actor_opt.minimize(&loss);
            loss
        });
        if self.config.learn_alpha {
            let target_entropy = -(a_dim as f64);
            let alpha_loss =
                -(&self.log_alpha * (logp.detach() + target_entropy)).mean(Kind::Float);
            self.alpha_opt.minimize(&alpha_loss);
        }
        self.ac.critics.update_target(self.config.tau);
        let mut m = vec![
            ("critic_loss", scalar(&critic_loss)),
            ("actor_loss", scalar(&actor_loss)),
            ("alpha", scalar(&alpha.squeeze())),
            ("mean_q", scalar(&q.get(0).mean(Kind::Float))),
            ("entropy", -scalar(&logp.mean(Kind::Float))),
        ];
        if self.config.cql_alpha > 0.0 {
            m.push(("cql_penalty", penalty));
        }
        m
    }

    fn act(&self, obs: &Tensor) -> Tensor {
        tch::no_grad(|| self.actor.deterministic(obs))
    }

    fn explore(&self, obs: &Tensor, rng: &mut ChaCha8Rng) -> Tensor {
        let rows = obs.size()[0] as usize;
        tch::no_grad(|| self.actor.sample(obs, &normal(rng, rows, self.act_dim, obs.device())).0)
    }

    fn q_value(&self, obs: &Tensor, action: &Tensor) -> Option<Tensor> {
        self.ac.q_value(obs, action)
    }

    fn policy(&self) -> (&VarStore, Vec<Layer>, Output) {
        self.ac.policy()
    }
}

impl Checkpoint for Sac {
    fn stores(&mut self) -> Vec<(&'static str, &mut VarStore)> {
        self.ac.stores([("alpha", &mut self.alpha_vs)])
    }

    fn optimizers(&mut self) -> Vec<(&'static str, &mut Adam)> {
        self.ac.optimizers([("alpha", &mut self.alpha_opt)])
    }
}
