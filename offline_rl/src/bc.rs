//! Behaviour cloning, the sanity baseline every offline-RL paper reports: cross-entropy on each
//! discrete head, or the squared error of tanh(μ(s)) against the data's action in [-1, 1].

use rand_chacha::ChaCha8Rng;
use taxel_torch::checkpoint::Checkpoint;
use taxel_torch::Adam;
use tch::nn::VarStore;
use tch::{Device, Kind, Tensor};

use crate::data::{ActionKind, TensorBatch};
use crate::learner::{scalar, Learner};
use crate::nets::{trunk_layers, Layer, Output, QNet, QSpec, TanhActor};

pub struct Bc {
    vs: VarStore,
    discrete: Option<QNet>,
    spec: Option<QSpec>,
    continuous: Option<TanhActor>,
    hidden: Vec<i64>,
    opt: Adam,
}

impl Bc {
    pub fn new(
        obs_dim: usize,
        action: &ActionKind,
        hidden: &[i64],
        lr: f64,
        device: Device,
    ) -> Self {
        let vs = VarStore::new(device);
        let (mut discrete, mut spec, mut continuous) = (None, None, None);
        match action {
            ActionKind::Discrete { heads } => {
                let s = QSpec {
                    obs_dim: obs_dim as i64,
                    hidden: hidden.to_vec(),
                    heads: heads.iter().map(|&n| n as i64).collect(),
                    dueling: false,
                };
                discrete = Some(QNet::new(&vs.root(), &s));
                spec = Some(s);
            }
            ActionKind::Continuous { low, .. } => {
                continuous =
                    Some(TanhActor::new(&vs.root(), obs_dim as i64, hidden, low.len() as i64));
            }
        }
        let opt = Adam::new(&vs, lr);
        Self { vs, discrete, spec, continuous, hidden: hidden.to_vec(), opt }
    }
}

impl Learner for Bc {
    fn update(
        &mut self,
        b: &TensorBatch,
        _rng: &mut ChaCha8Rng,
        _step: u64,
    ) -> Vec<(&'static str, f64)> {
        let (loss, agreement) = match (&self.discrete, &self.continuous) {
            (Some(q), _) => {
                let a = b.action.to_kind(Kind::Int64);
                let logits = q.forward(&b.obs);
                let mut loss = Tensor::zeros([], (Kind::Float, b.obs.device()));
                let mut agree = 0.0;
                for (h, l) in logits.iter().enumerate() {
                    let target = a.narrow(1, h as i64, 1).squeeze_dim(1);
                    loss += l.cross_entropy_for_logits(&target);
                    agree += scalar(
                        &l.argmax(1, false)
                            .eq_tensor(&target)
                            .to_kind(Kind::Float)
                            .mean(Kind::Float),
                    );
                }
                (loss, agree / logits.len() as f64)
            }
            (None, Some(actor)) => {
                let pred = actor.forward(&b.obs);
                let loss = pred.mse_loss(&b.action, tch::Reduction::Mean);
                let agree = scalar(&(&pred - &b.action).abs().mean(Kind::Float));
                (loss, agree)
            }
            _ => unreachable!("one of the two heads exists"),
        };
        self.opt.minimize(&loss);
        let name = if self.discrete.is_some() { "action_agreement" } else { "action_abs_error" };
        vec![("loss", scalar(&loss)), (name, agreement)]
    }

    fn act(&self, obs: &Tensor) -> Tensor {
        tch::no_grad(|| match (&self.discrete, &self.continuous) {
            (Some(q), _) => Tensor::cat(
                &q.forward(obs).iter().map(|l| l.argmax(1, true)).collect::<Vec<_>>(),
                1,
            )
            .to_kind(Kind::Float),
            (None, Some(actor)) => actor.forward(obs),
            _ => unreachable!("one of the two heads exists"),
        })
    }

    fn q_value(&self, _obs: &Tensor, _action: &Tensor) -> Option<Tensor> {
        None
    }

    fn policy(&self) -> (&VarStore, Vec<Layer>, Output) {
        let output = match &self.spec {
            Some(s) => QNet::output(s),
            None => crate::nets::Actor::output(),
        };
        (&self.vs, trunk_layers("trunk", &self.hidden), output)
    }
}

impl Checkpoint for Bc {
    fn stores(&mut self) -> Vec<(&'static str, &mut VarStore)> {
        vec![("policy", &mut self.vs)]
    }

    fn optimizers(&mut self) -> Vec<(&'static str, &mut Adam)> {
        vec![("policy", &mut self.opt)]
    }
}
