//! The networks of the learners. Parameter names (`trunk.fc0.weight`, `head0.weight`, ...) are the
//! keys of the exported `policy.safetensors`, and [`Layer`] lists say how to apply them.

use serde::{Deserialize, Serialize};
use taxel_torch::adam::{flat_target, polyak};
use taxel_torch::mlp::{Activation, Mlp, MlpSpec};
use taxel_torch::Adam;
use tch::nn::{self, Module, VarStore};
use tch::{Device, Tensor};

/// One affine layer and the activation after it, as policy.json lists them.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Layer {
    pub weight: String,
    pub bias: String,
    pub activation: Activation,
}

fn layer(name: &str, activation: Activation) -> Layer {
    Layer { weight: format!("{name}.weight"), bias: format!("{name}.bias"), activation }
}

/// A ReLU MLP trunk `obs → hidden...`, its layers named `{prefix}.fc{i}`.
pub fn trunk(p: &nn::Path, input: i64, hidden: &[i64]) -> Mlp {
    let mut sizes = vec![input];
    sizes.extend_from_slice(hidden);
    Mlp::new(
        p,
        MlpSpec { sizes, hidden_activation: Activation::Relu, output_activation: Activation::Relu },
    )
}

pub fn trunk_layers(prefix: &str, hidden: &[i64]) -> Vec<Layer> {
    (0..hidden.len()).map(|i| layer(&format!("{prefix}.fc{i}"), Activation::Relu)).collect()
}

/// Q-values over discrete actions: a shared trunk, one head per action factor and, when dueling,
/// a state value V with Q_h = V + A_h − mean(A_h) (seed 003, eq. 3: V, moving direction and step
/// size heads on one feature extractor).
pub struct QNet {
    trunk: Mlp,
    value: Option<nn::Linear>,
    heads: Vec<nn::Linear>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct QSpec {
    pub obs_dim: i64,
    pub hidden: Vec<i64>,
    pub heads: Vec<i64>,
    pub dueling: bool,
}

impl QNet {
    pub fn new(p: &nn::Path, spec: &QSpec) -> Self {
        let h = *spec.hidden.last().unwrap_or(&spec.obs_dim);
        let trunk = trunk(&(p / "trunk"), spec.obs_dim, &spec.hidden);
        let value = spec.dueling.then(|| nn::linear(p / "value", h, 1, Default::default()));
        let heads = spec
            .heads
            .iter()
            .enumerate()
            .map(|(i, &n)| nn::linear(p / format!("head{i}"), h, n, Default::default()))
            .collect();
        Self { trunk, value, heads }
    }

    /// [B, n_h] per head.
    pub fn forward(&self, obs: &Tensor) -> Vec<Tensor> {
        match self.parts(obs) {
            (Some(v), adv) => adv.iter().map(|a| &v + a).collect(),
            (None, adv) => adv,
        }
    }

    /// The state value [B, 1] (when dueling) and each head's [B, n_h]: centred advantages when
    /// dueling, Q-values otherwise.
    pub fn parts(&self, obs: &Tensor) -> (Option<Tensor>, Vec<Tensor>) {
        let h = self.trunk.forward(obs);
        let adv = self.heads.iter().map(|l| l.forward(&h));
        match &self.value {
            Some(v) => {
                (Some(v.forward(&h)), adv.map(|a| &a - a.mean_dim(1, true, a.kind())).collect())
            }
            None => (None, adv.collect()),
        }
    }

    pub fn output(spec: &QSpec) -> Output {
        Output::Q {
            heads: (0..spec.heads.len())
                .map(|i| layer(&format!("head{i}"), Activation::Identity))
                .collect(),
            value: spec.dueling.then(|| layer("value", Activation::Identity)),
        }
    }
}

/// What follows the trunk in an exported policy.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase", tag = "type")]
pub enum Output {
    /// Greedy over each head's Q-values (dueling when `value` is set).
    Q { heads: Vec<Layer>, value: Option<Layer> },
    /// a = tanh(mean layer), then scaled to the action bounds.
    Tanh { mean: Layer },
    /// Seed 001's RBF network: Q(s, a) = wᵀ φ([s, onehot(a)]), φ_j = exp(−‖v − μ_j‖² / σ_j²).
    Rbf { centres: String, weights: String, sigmas: String, actions: usize },
}

/// SAC's actor: a tanh-squashed Gaussian on a ReLU trunk.
pub struct Actor {
    trunk: Mlp,
    mean: nn::Linear,
    log_std: nn::Linear,
}

impl Actor {
    pub fn new(p: &nn::Path, obs_dim: i64, hidden: &[i64], act_dim: i64) -> Self {
        let h = *hidden.last().unwrap_or(&obs_dim);
        Self {
            trunk: trunk(&(p / "trunk"), obs_dim, hidden),
            mean: nn::linear(p / "mean", h, act_dim, Default::default()),
            log_std: nn::linear(p / "log_std", h, act_dim, Default::default()),
        }
    }

    /// A reparameterised sample a = tanh(μ + σ ε) for the given noise ε, and its log-density.
    pub fn sample(&self, obs: &Tensor, noise: &Tensor) -> (Tensor, Tensor) {
        let h = self.trunk.forward(obs);
        let mu = self.mean.forward(&h);
        let log_std = self.log_std.forward(&h).clamp(-20.0, 2.0);
        let pre = &mu + log_std.exp() * noise;
        let gauss = (noise.square() * -0.5 - &log_std - 0.5 * (2.0 * std::f64::consts::PI).ln())
            .sum_dim_intlist(1, true, tch::Kind::Float);
        // log(1 − tanh(x)²) = 2 (log 2 − x − softplus(−2x)), stable for large |x|.
        let squash = ((-&pre * 2.0).softplus() + &pre - 2f64.ln()).sum_dim_intlist(
            1,
            true,
            tch::Kind::Float,
        ) * 2.0;
        (pre.tanh(), gauss + squash)
    }

    pub fn deterministic(&self, obs: &Tensor) -> Tensor {
        self.mean.forward(&self.trunk.forward(obs)).tanh()
    }

    pub fn output() -> Output {
        Output::Tanh { mean: layer("mean", Activation::Identity) }
    }
}

/// A deterministic policy a = tanh(mean(trunk(s))): behaviour cloning's and TD3+BC's actor.
pub struct TanhActor {
    trunk: Mlp,
    mean: nn::Linear,
}

impl TanhActor {
    pub fn new(p: &nn::Path, obs_dim: i64, hidden: &[i64], act_dim: i64) -> Self {
        let h = *hidden.last().unwrap_or(&obs_dim);
        Self {
            trunk: trunk(&(p / "trunk"), obs_dim, hidden),
            mean: nn::linear(p / "mean", h, act_dim, Default::default()),
        }
    }

    pub fn forward(&self, obs: &Tensor) -> Tensor {
        self.mean.forward(&self.trunk.forward(obs)).tanh()
    }
}

/// IQL's policy (Kostrikov et al. 2021, as their code and d3rlpy build it): a Gaussian whose mean
/// is tanh(μ(s)) and whose log standard deviation is one learned vector, not a function of the
/// state, clipped to [−5, 2]. Not squashed, so the data's actions (±1 included) have a finite
/// density; the greedy action is the mean, which exports as [`Output::Tanh`].
pub struct GaussianActor {
    mean: TanhActor,
    log_std: Tensor,
}

impl GaussianActor {
    pub fn new(p: &nn::Path, obs_dim: i64, hidden: &[i64], act_dim: i64) -> Self {
        Self {
            mean: TanhActor::new(p, obs_dim, hidden, act_dim),
            log_std: p.var("log_std", &[act_dim], nn::Init::Const(0.0)),
        }
    }

    fn log_std(&self) -> Tensor {
        self.log_std.clamp(-5.0, 2.0)
    }

    /// log π(a | s) of the given actions: [B, 1].
    pub fn log_prob(&self, obs: &Tensor, action: &Tensor) -> Tensor {
        let log_std = self.log_std();
        let z = (action - self.mean.forward(obs)) / log_std.exp();
        (z.square() * -0.5 - log_std - 0.5 * (2.0 * std::f64::consts::PI).ln()).sum_dim_intlist(
            1,
            true,
            tch::Kind::Float,
        )
    }

    /// A sample from the policy for the given standard normal noise, clipped to [−1, 1].
    pub fn sample(&self, obs: &Tensor, noise: &Tensor) -> Tensor {
        (self.mean.forward(obs) + self.log_std().exp() * noise).clamp(-1.0, 1.0)
    }

    pub fn deterministic(&self, obs: &Tensor) -> Tensor {
        self.mean.forward(obs)
    }
}

/// A ReLU MLP from `input` values to one (IQL's state value V(s), FQE's critic on [s, a]).
pub fn scalar_mlp(p: &nn::Path, input: i64, hidden: &[i64]) -> Mlp {
    let mut sizes = vec![input];
    sizes.extend_from_slice(hidden);
    sizes.push(1);
    Mlp::new(
        p,
        MlpSpec {
            sizes,
            hidden_activation: Activation::Relu,
            output_activation: Activation::Identity,
        },
    )
}

/// Q(s, a) for continuous actions: an MLP on the concatenation.
pub struct Critic {
    net: Mlp,
}

impl Critic {
    pub fn new(p: &nn::Path, obs_dim: i64, act_dim: i64, hidden: &[i64]) -> Self {
        Self { net: scalar_mlp(p, obs_dim + act_dim, hidden) }
    }

    pub fn forward(&self, obs: &Tensor, action: &Tensor) -> Tensor {
        self.net.forward(&Tensor::cat(&[obs, action], 1))
    }
}

/// SAC's twin critics as one network: every layer holds both critics' weights ([2, in, out]) and
/// one batched matmul runs the two, so each evaluation costs one pass, not two.
pub struct TwinCritic {
    layers: Vec<(Tensor, Tensor)>,
}

impl TwinCritic {
    pub fn new(p: &nn::Path, obs_dim: i64, act_dim: i64, hidden: &[i64]) -> Self {
        let mut sizes = vec![obs_dim + act_dim];
        sizes.extend_from_slice(hidden);
        sizes.push(1);
        let layers = sizes
            .windows(2)
            .enumerate()
            .map(|(i, w)| {
                // torch.nn.Linear's default: U(−1/√in, 1/√in) for weights and biases.
                let bound = 1.0 / (w[0] as f64).sqrt();
                let init = nn::Init::Uniform { lo: -bound, up: bound };
                let layer = p / format!("fc{i}");
                (
                    layer.var("weight", &[2, w[0], w[1]], init),
                    layer.var("bias", &[2, 1, w[1]], init),
                )
            })
            .collect();
        Self { layers }
    }

    /// Its layers' weights ([2, in, out]) and biases ([2, 1, out]).
    pub(crate) fn layers(&self) -> &[(Tensor, Tensor)] {
        &self.layers
    }

    /// Both critics' Q(s, a): [2, B, 1].
    pub fn forward(&self, obs: &Tensor, action: &Tensor) -> Tensor {
        let x = Tensor::cat(&[obs, action], 1);
        let (b, d) = (x.size()[0], x.size()[1]);
        let mut h = x.unsqueeze(0).expand([2, b, d], false);
        let last = self.layers.len() - 1;
        for (i, (w, bias)) in self.layers.iter().enumerate() {
            h = bias.expand([2, b, bias.size()[2]], false).baddbmm(&h, w, 1, 1);
            if i < last {
                h = h.relu();
            }
        }
        h
    }

    /// min(Q1, Q2): [B, 1].
    pub fn min(&self, obs: &Tensor, action: &Tensor) -> Tensor {
        self.forward(obs, action).amin([0], false)
    }
}

/// Twin critics with their Polyak-averaged target and their optimiser: what SAC, IQL and TD3+BC
/// share. Checkpoints name them `critic` and `critic_target`.
pub struct Critics {
    vs: VarStore,
    target_vs: VarStore,
    /// The target's variables, flat (for one-kernel Polyak steps).
    target_flat: Tensor,
    pub online: TwinCritic,
    pub target: TwinCritic,
    pub opt: Adam,
}

impl Critics {
    pub fn new(obs_dim: i64, act_dim: i64, hidden: &[i64], lr: f64, device: Device) -> Self {
        let vs = VarStore::new(device);
        let online = TwinCritic::new(&vs.root(), obs_dim, act_dim, hidden);
        let mut target_vs = VarStore::new(device);
        let target = TwinCritic::new(&target_vs.root(), obs_dim, act_dim, hidden);
        target_vs.copy(&vs).expect("same networks");
        target_vs.freeze();
        let opt = Adam::new(&vs, lr);
        let target_flat = flat_target(&target_vs, &opt);
        Self { vs, target_vs, target_flat, online, target, opt }
    }

    /// The sum of both critics' mean squared errors of `q` ([2, B, 1]) against `y` ([B, 1]).
    pub fn td_loss(q: &Tensor, y: &Tensor) -> Tensor {
        q.mse_loss(&y.unsqueeze(0).expand_as(q), tch::Reduction::Mean) * 2.0
    }

    /// One Polyak step of the target towards the critics.
    pub fn update_target(&self, tau: f64) {
        polyak(&self.target_flat, self.opt.parameters(), tau);
    }

    /// min(Q1, Q2) without gradients, for the offline evaluation.
    pub fn q_value(&self, obs: &Tensor, action: &Tensor) -> Tensor {
        tch::no_grad(|| self.online.min(obs, action))
    }

    /// The actor's loss reaches the critics only through the action: `f` runs with the critics'
    /// weights frozen, which spares a third of its backward pass.
    pub fn frozen<T>(&mut self, f: impl FnOnce(&TwinCritic) -> T) -> T {
        self.vs.freeze();
        let out = f(&self.online);
        self.vs.unfreeze();
        out
    }

    pub fn stores(&mut self) -> [(&'static str, &mut VarStore); 2] {
        [("critic", &mut self.vs), ("critic_target", &mut self.target_vs)]
    }
}

/// What SAC, IQL and TD3+BC share beside their actor network: the actor's variables and
/// optimiser, the twin critics and the trunk's sizes. Their offline Q-values, exported policy and
/// checkpointed parts come from here.
pub struct ActorCritic {
    pub actor_vs: VarStore,
    pub actor_opt: Adam,
    pub critics: Critics,
    hidden: Vec<i64>,
}

impl ActorCritic {
    pub fn new(actor_vs: VarStore, critics: Critics, hidden: &[i64], lr: f64) -> Self {
        let actor_opt = Adam::new(&actor_vs, lr);
        Self { actor_vs, actor_opt, critics, hidden: hidden.to_vec() }
    }

    /// min(Q1, Q2), for the offline evaluation.
    pub fn q_value(&self, obs: &Tensor, action: &Tensor) -> Option<Tensor> {
        Some(self.critics.q_value(obs, action))
    }

    /// The actor as the exported policy sees it: its store, its trunk, its tanh output.
    pub fn policy(&self) -> (&VarStore, Vec<Layer>, Output) {
        (&self.actor_vs, trunk_layers("trunk", &self.hidden), Actor::output())
    }

    /// The checkpointed stores: the actor, the critics and their target, then the learner's own.
    pub fn stores<'a>(
        &'a mut self,
        own: impl IntoIterator<Item = (&'static str, &'a mut VarStore)>,
    ) -> Vec<(&'static str, &'a mut VarStore)> {
        let [critic, target] = self.critics.stores();
        [("actor", &mut self.actor_vs), critic, target].into_iter().chain(own).collect()
    }

    /// The checkpointed optimisers: the actor's, the critics', then the learner's own.
    pub fn optimizers<'a>(
        &'a mut self,
        own: impl IntoIterator<Item = (&'static str, &'a mut Adam)>,
    ) -> Vec<(&'static str, &'a mut Adam)> {
        [("actor", &mut self.actor_opt), ("critic", &mut self.critics.opt)]
            .into_iter()
            .chain(own)
            .collect()
    }
}

/// The layers of several seeds' networks of one shape, stacked along a leading dimension
/// ([K, in, out] weights, [K, 1, out] biases), so that one batched matmul runs the layer of every
/// seed. Stacked anew from the seeds' own variables at each use: the gradients of a loss reach
/// each seed's variables, which its own optimiser steps.
pub(crate) struct Stacked(Vec<(Tensor, Tensor)>);

impl Stacked {
    /// The `nn::Linear` layers (weight [out, in], bias [out]) of each seed, in order.
    pub(crate) fn linear(seeds: &[Vec<(Tensor, Tensor)>]) -> Self {
        let layers: Vec<&[(Tensor, Tensor)]> = seeds.iter().map(Vec::as_slice).collect();
        Self::stack(&layers, |(w, b)| (w.tr(), b.unsqueeze(0)), Tensor::stack)
    }

    /// The twin critics of each seed: [2S, in, out], seed s's two critics at rows 2s and 2s + 1.
    pub(crate) fn twins(seeds: &[&TwinCritic]) -> Self {
        let layers: Vec<&[(Tensor, Tensor)]> = seeds.iter().map(|c| c.layers()).collect();
        Self::stack(&layers, |(w, b)| (w.shallow_clone(), b.shallow_clone()), Tensor::cat)
    }

    /// Layer i of every seed, shaped by `each`, joined along dimension 0 by `join` (stacked, or
    /// concatenated where each seed's layer has a leading dimension already).
    fn stack(
        seeds: &[&[(Tensor, Tensor)]],
        each: impl Fn(&(Tensor, Tensor)) -> (Tensor, Tensor),
        join: fn(&[Tensor], i64) -> Tensor,
    ) -> Self {
        let depth = seeds[0].len();
        let layers = (0..depth)
            .map(|i| {
                let (ws, bs): (Vec<Tensor>, Vec<Tensor>) =
                    seeds.iter().map(|l| each(&l[i])).unzip();
                (join(&ws, 0), join(&bs, 0))
            })
            .collect();
        Self(layers)
    }

    /// `x` ([K, B, in]) through every layer, ReLU after all but the last: [K, B, out].
    pub(crate) fn forward(&self, x: &Tensor) -> Tensor {
        let last = self.0.len() - 1;
        let mut h = x.shallow_clone();
        for (i, (w, b)) in self.0.iter().enumerate() {
            let (k, rows) = (h.size()[0], h.size()[1]);
            h = b.expand([k, rows, b.size()[2]], false).baddbmm(&h, w, 1, 1);
            if i < last {
                h = h.relu();
            }
        }
        h
    }

    /// Twin critics' Q(s, a) of S seeds from observations and actions [S, B, ·]: [S, 2, B, 1].
    pub(crate) fn twin_q(&self, obs: &Tensor, action: &Tensor) -> Tensor {
        let x = Tensor::cat(&[obs, action], 2);
        let (seeds, rows, width) = (x.size()[0], x.size()[1], x.size()[2]);
        let x =
            x.unsqueeze(1).expand([seeds, 2, rows, width], false).reshape([2 * seeds, rows, width]);
        self.forward(&x).view([seeds, 2, rows, 1])
    }
}
