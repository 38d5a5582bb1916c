//! TD3+BC (Fujimoto & Gu 2021): TD3 from a stored buffer with a behaviour-cloning term in the
//! actor's loss, −λ Q₁(s, π(s)) + (π(s) − a)², λ = α / mean|Q₁(s, π(s))| (α = 2.5), on
//! normalised observations (the dataset's statistics, as for every learner here). TD3's parts as
//! the paper keeps them: twin critics, target policy smoothing (noise 0.2 clipped at 0.5), the
//! actor and the targets updated every second step, Polyak τ = 0.005.

use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use taxel_torch::adam::{flat_target, polyak};
use taxel_torch::checkpoint::Checkpoint;
use taxel_torch::Adam;
use tch::nn::VarStore;
use tch::{Device, Kind, Tensor};

use crate::data::TensorBatch;
use crate::learner::{normal, scalar, Learner};
use crate::nets::{ActorCritic, Critics, Layer, Output, Stacked, TanhActor, TwinCritic};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Td3BcConfig {
    /// α: how much the critic counts against cloning the data's actions.
    pub alpha: f64,
    /// The standard deviation of the target policy's smoothing noise, in action units ([-1, 1]).
    pub policy_noise: f64,
    pub noise_clip: f64,
    /// The actor and the targets move every this many critic steps.
    pub policy_delay: u64,
    pub tau: f64,
    /// `--seeds`: stack the seeds' networks and step them together (true), or train each seed's
    /// own run (false). Unset: stacked on a GPU, where one small network's kernels leave the
    /// device idle; own runs side by side on the CPU, where stacking saves no arithmetic and
    /// measured slower (docs/benchmarks.md).
    pub stack_seeds: Option<bool>,
}

impl Default for Td3BcConfig {
    fn default() -> Self {
        Self {
            alpha: 2.5,
            policy_noise: 0.2,
            noise_clip: 0.5,
            policy_delay: 2,
            tau: 0.005,
            stack_seeds: None,
        }
    }
}

pub struct Td3Bc {
    ac: ActorCritic,
    actor_target_vs: VarStore,
    actor_target_flat: Tensor,
    actor: TanhActor,
    actor_target: TanhActor,
    act_dim: usize,
    gamma: f64,
    config: Td3BcConfig,
    /// The actor's loss at its last update, reported on the steps between (not checkpointed: a
    /// resumed run reports 0 until its first actor step).
    last_actor_loss: f64,
}

impl Td3Bc {
    pub fn new(
        obs_dim: usize,
        act_dim: usize,
        hidden: &[i64],
        lr: f64,
        gamma: f64,
        config: Td3BcConfig,
        device: Device,
    ) -> Self {
        let (o, a) = (obs_dim as i64, act_dim as i64);
        let actor_vs = VarStore::new(device);
        let actor = TanhActor::new(&actor_vs.root(), o, hidden, a);
        let mut actor_target_vs = VarStore::new(device);
        let actor_target = TanhActor::new(&actor_target_vs.root(), o, hidden, a);
        actor_target_vs.copy(&actor_vs).expect("same networks");
        actor_target_vs.freeze();
        let ac = ActorCritic::new(actor_vs, Critics::new(o, a, hidden, lr, device), hidden, lr);
        let actor_target_flat = flat_target(&actor_target_vs, &ac.actor_opt);
        Self {
            ac,
            actor_target_vs,
            actor_target_flat,
            actor,
            actor_target,
            act_dim,
            gamma,
            config,
            last_actor_loss: 0.0,
        }
    }
}

impl Learner for Td3Bc {
    fn update(
        &mut self,
        b: &TensorBatch,
        rng: &mut ChaCha8Rng,
        step: u64,
    ) -> Vec<(&'static str, f64)> {
        let batch = b.obs.size()[0] as usize;
        let c = &self.config;
        let y: Tensor = tch::no_grad(|| {
            let noise = (normal(rng, batch, self.act_dim, b.obs.device()) * c.policy_noise)
                .clamp(-c.noise_clip, c.noise_clip);
            let next = (self.actor_target.forward(&b.next_obs) + noise).clamp(-1.0, 1.0);
            &b.reward
                + self.gamma * (1.0 - &b.done) * self.ac.critics.target.min(&b.next_obs, &next)
        });
        let q = self.ac.critics.online.forward(&b.obs, &b.action);
        let critic_loss = Critics::td_loss(&q, &y);
        self.ac.critics.opt.minimize(&critic_loss);

        if step % c.policy_delay == 0 {
            let pi = self.actor.forward(&b.obs);
            let actor_loss = self.ac.critics.frozen(|critic| {
                let q_pi = critic.forward(&b.obs, &pi).get(0);
                let lambda = c.alpha / scalar(&q_pi.abs().mean(Kind::Float)).max(1e-6);
                let loss =
                    -q_pi.mean(Kind::Float) * lambda + pi.mse_loss(&b.action, tch::Reduction::Mean);
                self.ac.actor_opt.minimize(&loss);
                loss
            });
            self.last_actor_loss = scalar(&actor_loss);
            self.ac.critics.update_target(c.tau);
            polyak(&self.actor_target_flat, self.ac.actor_opt.parameters(), c.tau);
        }
        vec![
            ("critic_loss", scalar(&critic_loss)),
            ("actor_loss", self.last_actor_loss),
            ("mean_q", scalar(&q.get(0).mean(Kind::Float))),
        ]
    }

    fn act(&self, obs: &Tensor) -> Tensor {
        tch::no_grad(|| self.actor.forward(obs))
    }

    /// TD3's exploration: Gaussian noise of σ = 0.1 on the greedy action.
    fn explore(&self, obs: &Tensor, rng: &mut ChaCha8Rng) -> Tensor {
        let rows = obs.size()[0] as usize;
        tch::no_grad(|| {
            (self.actor.forward(obs) + normal(rng, rows, self.act_dim, obs.device()) * 0.1)
                .clamp(-1.0, 1.0)
        })
    }

    fn q_value(&self, obs: &Tensor, action: &Tensor) -> Option<Tensor> {
        self.ac.q_value(obs, action)
    }

    fn policy(&self) -> (&VarStore, Vec<Layer>, Output) {
        self.ac.policy()
    }
}

impl Checkpoint for Td3Bc {
    fn stores(&mut self) -> Vec<(&'static str, &mut VarStore)> {
        self.ac.stores([("actor_target", &mut self.actor_target_vs)])
    }

    fn optimizers(&mut self) -> Vec<(&'static str, &mut Adam)> {
        self.ac.optimizers([])
    }
}

/// Several seeds' TD3+BC learners stepped together (`taxel train td3bc --seeds`): each layer of
/// the seeds' networks is stacked along a leading seed dimension and runs as one batched matmul.
/// Each seed keeps its own weights, Adam, targets, minibatch and noise (from its own RNG), and the
/// loss is the sum of the seeds' own losses, whose gradient with respect to one seed's weights is
/// that seed's gradient: each run is the run it would be alone, up to the rounding of batched
/// kernels.
pub(crate) struct Td3BcSeeds {
    actor: Vec<Vec<(Tensor, Tensor)>>,
    actor_target: Vec<Vec<(Tensor, Tensor)>>,
}

/// The actor's `nn::Linear` layers in order (the trunk's, then the mean's), as handles on the
/// store's variables.
fn actor_layers(vs: &VarStore, depth: usize) -> Vec<(Tensor, Tensor)> {
    let vars = vs.variables();
    let get = |name: &str| vars[name].shallow_clone();
    (0..depth)
        .map(|i| format!("trunk.fc{i}"))
        .chain(["mean".to_owned()])
        .map(|l| (get(&format!("{l}.weight")), get(&format!("{l}.bias"))))
        .collect()
}

impl Td3BcSeeds {
    pub(crate) fn new(learners: &[&Td3Bc], hidden: &[i64]) -> Self {
        Self {
            actor: learners.iter().map(|l| actor_layers(&l.ac.actor_vs, hidden.len())).collect(),
            actor_target: learners
                .iter()
                .map(|l| actor_layers(&l.actor_target_vs, hidden.len()))
                .collect(),
        }
    }

    /// Gradient step `step` of every seed: `batches[s]` and `rngs[s]` are seed s's, as
    /// [`Learner::update`] takes them; returns each seed's metrics.
    pub(crate) fn update(
        &self,
        learners: &mut [&mut Td3Bc],
        batches: &[TensorBatch],
        rngs: &mut [ChaCha8Rng],
        step: u64,
    ) -> Vec<Vec<(&'static str, f64)>> {
        let stack = |f: fn(&TensorBatch) -> &Tensor| {
            Tensor::stack(&batches.iter().map(f).collect::<Vec<_>>(), 0)
        };
        let (obs, action, reward, next_obs, done) = (
            stack(|b| &b.obs),
            stack(|b| &b.action),
            stack(|b| &b.reward),
            stack(|b| &b.next_obs),
            stack(|b| &b.done),
        );
        let (l0, device) = (&learners[0], obs.device());
        let (c, gamma, act_dim) = (l0.config.clone(), l0.gamma, l0.act_dim);
        let rows = obs.size()[1] as usize;
        let critics = |learners: &[&mut Td3Bc], target: bool| {
            let nets: Vec<&TwinCritic> = learners
                .iter()
                .map(|l| if target { &l.ac.critics.target } else { &l.ac.critics.online })
                .collect();
            Stacked::twins(&nets)
        };

        let y: Tensor = tch::no_grad(|| {
            let noise: Vec<Tensor> = rngs
                .iter_mut()
                .map(|rng| {
                    (normal(rng, rows, act_dim, device) * c.policy_noise)
                        .clamp(-c.noise_clip, c.noise_clip)
                })
                .collect();
            let next = (Stacked::linear(&self.actor_target).forward(&next_obs).tanh()
                + Tensor::stack(&noise, 0))
            .clamp(-1.0, 1.0);
            let next_q = critics(learners, true).twin_q(&next_obs, &next).amin([1], false);
            &reward + gamma * (1.0 - &done) * next_q
        });
        let q = critics(learners, false).twin_q(&obs, &action);
        // Each seed's Critics::td_loss: both critics' mean squared errors, summed.
        let critic_loss =
            (&q - y.unsqueeze(1)).square().mean_dim([1i64, 2, 3].as_slice(), false, Kind::Float)
                * 2.0;
        learners.iter_mut().for_each(|l| l.ac.critics.opt.zero_grad());
        critic_loss.sum(Kind::Float).backward();
        learners.iter_mut().for_each(|l| l.ac.critics.opt.apply_gradients());

        if step % c.policy_delay == 0 {
            let pi = Stacked::linear(&self.actor).forward(&obs).tanh();
            // The critics as constants: the actor's loss reaches them only through the action.
            let frozen = tch::no_grad(|| critics(learners, false));
            let q_pi = frozen.twin_q(&obs, &pi).select(1, 0);
            let lambda = tch::no_grad(|| {
                q_pi.abs()
                    .mean_dim([1i64, 2].as_slice(), false, Kind::Float)
                    .clamp_min(1e-6)
                    .reciprocal()
                    * c.alpha
            });
            let actor_loss = -q_pi.mean_dim([1i64, 2].as_slice(), false, Kind::Float) * lambda
                + (&pi - &action).square().mean_dim([1i64, 2].as_slice(), false, Kind::Float);
            learners.iter_mut().for_each(|l| l.ac.actor_opt.zero_grad());
            actor_loss.sum(Kind::Float).backward();
            let losses = Vec::<f64>::try_from(&actor_loss.to_kind(Kind::Double)).expect("losses");
            for (l, loss) in learners.iter_mut().zip(losses) {
                l.ac.actor_opt.apply_gradients();
                l.last_actor_loss = loss;
                l.ac.critics.update_target(c.tau);
                polyak(&l.actor_target_flat, l.ac.actor_opt.parameters(), c.tau);
            }
        }
        let mean_q = q.select(1, 0).mean_dim([1i64, 2].as_slice(), false, Kind::Float);
        let per_seed =
            |t: &Tensor| Vec::<f64>::try_from(&t.to_kind(Kind::Double)).expect("metrics");
        let (critic_loss, mean_q) = (per_seed(&critic_loss), per_seed(&mean_q));
        learners
            .iter()
            .enumerate()
            .map(|(s, l)| {
                vec![
                    ("critic_loss", critic_loss[s]),
                    ("actor_loss", l.last_actor_loss),
                    ("mean_q", mean_q[s]),
                ]
            })
            .collect()
    }
}
