//! How good a learned policy is without a robot: offline metrics on held-out episodes (TD error,
//! initial-state value, action agreement with the data, Fitted Q Evaluation) and returns in the
//! built-in environments.

use std::path::Path;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use taxel_env::{episode_seed, Env, Policy};
use taxel_torch::adam::{flat_target, polyak};
use taxel_torch::run::RunDir;
use taxel_torch::Adam;
use tch::nn::VarStore;
use tch::{Device, Kind, Tensor};

use crate::config::TrainConfig;
use crate::data::{ActionKind, OfflineData};
use crate::error::Error;
use crate::learner::{scalar, Learner};
use crate::nets::{Critic, QNet, QSpec};
use crate::policy::ExportedPolicy;

#[derive(Clone, Debug, Default, Serialize)]
pub struct OfflineMetrics {
    /// "holdout" episodes, or "train" when none were held out.
    pub on: String,
    pub transitions: usize,
    pub episodes: usize,
    /// Mean |r + γ(1−d) Q(s', π(s')) − Q(s, a)| (none for BC).
    pub td_error: Option<f64>,
    /// Mean Q(s₀, π(s₀)) over the episodes' first frames.
    pub initial_value: Option<f64>,
    /// Discrete: the fraction of frames where the policy picks the data's action; continuous:
    /// the mean |π(s) − a| in [-1, 1] units.
    pub action_agreement: f64,
    /// Fitted Q Evaluation of the policy: mean Q_FQE(s₀, π(s₀)) over the first frames of all
    /// episodes, the Q-function fitted for `fqe_steps` steps on all transitions.
    pub fqe_initial_value: Option<f64>,
    /// FQE's Bellman backups (target copies): rewards further ahead than this are not in the
    /// estimate, a shortfall of at most γ^backups of the value scale.
    pub fqe_backups: Option<u64>,
    /// The data's own mean discounted return from those first frames, for comparison.
    pub behaviour_discounted_return: f64,
}

const CHUNK: usize = 4096;

/// `fqe_progress` hears (step, of steps) of the FQE fit.
pub fn offline_metrics(
    learner: &dyn Learner,
    data: &OfflineData,
    config: &TrainConfig,
    device: Device,
    fqe_progress: &mut dyn FnMut(u64, u64),
) -> Result<OfflineMetrics, Error> {
    config.check()?;
    let (on, set) =
        if data.holdout.is_empty() { ("train", &data.train) } else { ("holdout", &data.holdout) };
    let initial: Vec<u32> =
        if data.holdout.is_empty() { episode_starts(data) } else { data.holdout_initial.clone() };
    let (mut td_sum, mut agree_sum, mut have_q) = (0.0, 0.0, true);
    for chunk in set.chunks(CHUNK) {
        let b = data.batch(chunk, device);
        let pi = learner.act(&b.obs);
        agree_sum += match &data.action {
            ActionKind::Discrete { .. } => scalar(
                &pi.eq_tensor(&b.action).all_dim(1, false).to_kind(Kind::Float).sum(Kind::Float),
            ),
            ActionKind::Continuous { .. } => {
                scalar(&(&pi - &b.action).abs().mean_dim(1, false, Kind::Float).sum(Kind::Float))
            }
        };
        match (
            learner.q_value(&b.obs, &b.action),
            learner.q_value(&b.next_obs, &learner.act(&b.next_obs)),
        ) {
            (Some(q), Some(qn)) => {
                let y: Tensor = &b.reward + config.gamma * (1.0 - &b.done) * qn;
                td_sum += scalar(&(y - q).abs().sum(Kind::Float));
            }
            _ => have_q = false,
        }
    }
    let n = set.len().max(1) as f64;
    let s0 = data.observations(&initial, device);
    let initial_value =
        learner.q_value(&s0, &learner.act(&s0)).map(|q| scalar(&q.mean(Kind::Float)));
    // FQE regresses on every transition: on the held-out tenth alone (~2,400 CartPole
    // transitions) its bootstrapped estimate ran away to several times the largest possible value.
    // And estimates from every episode's first frame: more draws of the start distribution
    // than the held-out episodes give.
    let fqe = (config.fqe_steps > 0 && have_q).then(|| {
        let all: Vec<u32> = data.train.iter().chain(&data.holdout).copied().collect();
        fqe(learner, data, &all, &episode_starts(data), config, device, fqe_progress)
    });
    Ok(OfflineMetrics {
        on: on.into(),
        transitions: set.len(),
        episodes: initial.len(),
        td_error: have_q.then_some(td_sum / n),
        initial_value,
        action_agreement: agree_sum / n,
        fqe_initial_value: fqe,
        fqe_backups: fqe.map(|_| config.fqe_steps / config.fqe_target_every),
        behaviour_discounted_return: discounted_returns(data, &initial, config.gamma),
    })
}

/// First frames of every episode: frames that are transition starts with no transition into them.
fn episode_starts(data: &OfflineData) -> Vec<u32> {
    let t = &data.transitions;
    let mut has_pred = vec![false; t.obs.rows];
    for (k, &s) in t.starts.iter().enumerate() {
        if t.next[k] != s {
            has_pred[t.next[k] as usize] = true;
        }
    }
    t.starts.iter().copied().filter(|&s| !has_pred[s as usize]).collect()
}

fn discounted_returns(data: &OfflineData, initial: &[u32], gamma: f64) -> f64 {
    let t = &data.transitions;
    let mut next_of = vec![u32::MAX; t.obs.rows];
    for (k, &s) in t.starts.iter().enumerate() {
        next_of[s as usize] = t.next[k];
    }
    let mut total = 0.0;
    for &s0 in initial {
        let (mut s, mut g, mut disc) = (s0 as usize, 0.0, 1.0);
        while next_of[s] != u32::MAX {
            g += disc * t.reward[s] as f64;
            disc *= gamma;
            if t.done[s] || next_of[s] as usize == s {
                break;
            }
            s = next_of[s] as usize;
        }
        total += g;
    }
    total / initial.len().max(1) as f64
}

/// Fitted Q Evaluation: a fresh Q-function regressed on r + γ(1−d) Q⁻(s', π(s')) over the set.
fn fqe(
    learner: &dyn Learner,
    data: &OfflineData,
    set: &[u32],
    initial: &[u32],
    config: &TrainConfig,
    device: Device,
    progress: &mut dyn FnMut(u64, u64),
) -> f64 {
    use rand::Rng;
    let init = taxel_torch::seeded(config.seed ^ 0xF0E);
    let mut rng = ChaCha8Rng::seed_from_u64(config.seed ^ 0xF0E);
    let (vs, target_vs) = (VarStore::new(device), VarStore::new(device));
    enum Q {
        Discrete(QNet, QNet),
        Continuous(Critic, Critic),
    }
    let q = match &data.action {
        ActionKind::Discrete { heads } => {
            let spec = QSpec {
                obs_dim: data.obs_dim as i64,
                hidden: config.hidden.clone(),
                heads: heads.iter().map(|&n| n as i64).collect(),
                dueling: false,
            };
            Q::Discrete(QNet::new(&vs.root(), &spec), QNet::new(&target_vs.root(), &spec))
        }
        ActionKind::Continuous { low, .. } => {
            let a = low.len() as i64;
            Q::Continuous(
                Critic::new(&vs.root(), data.obs_dim as i64, a, &config.hidden),
                Critic::new(&target_vs.root(), data.obs_dim as i64, a, &config.hidden),
            )
        }
    };
    drop(init);
    let mut opt = Adam::new(&vs, 1e-3);
    let target = flat_target(&target_vs, &opt);
    polyak(&target, opt.parameters(), 1.0);
    let eval = |net_is_target: bool, obs: &Tensor, a: &Tensor| -> Tensor {
        match &q {
            Q::Discrete(o, t) => {
                let qs = if net_is_target { t.forward(obs) } else { o.forward(obs) };
                let ai = a.to_kind(Kind::Int64);
                let parts: Vec<Tensor> = qs
                    .iter()
                    .enumerate()
                    .map(|(h, x)| x.gather(1, &ai.narrow(1, h as i64, 1), false))
                    .collect();
                Tensor::cat(&parts, 1).mean_dim(1, true, Kind::Float)
            }
            Q::Continuous(o, t) => {
                if net_is_target {
                    t.forward(obs, a)
                } else {
                    o.forward(obs, a)
                }
            }
        }
    };
    // The policy is fixed: its actions at every successor state, once.
    let next_actions = Tensor::cat(
        &set.chunks(CHUNK)
            .map(|chunk| learner.act(&data.batch(chunk, device).next_obs))
            .collect::<Vec<_>>(),
        0,
    );
    for step in 0..config.fqe_steps {
        let positions: Vec<i64> =
            (0..config.batch_size).map(|_| rng.random_range(0..set.len()) as i64).collect();
        let picks: Vec<u32> = positions.iter().map(|&p| set[p as usize]).collect();
        let b = data.batch(&picks, device);
        let next_a =
            next_actions.index_select(0, &Tensor::from_slice(&positions).to_device(device));
        let y: Tensor = tch::no_grad(|| {
            &b.reward + config.gamma * (1.0 - &b.done) * eval(true, &b.next_obs, &next_a)
        });
        let loss = eval(false, &b.obs, &b.action).mse_loss(&y, tch::Reduction::Mean);
        opt.minimize(&loss);
        // Hard copies: Polyak-averaged FQE diverges on these near-duplicate consecutive states,
        // as DQN does.
        if (step + 1) % config.fqe_target_every == 0 {
            polyak(&target, opt.parameters(), 1.0);
        }
        progress(step + 1, config.fqe_steps);
    }
    let s0 = data.observations(initial, device);
    tch::no_grad(|| scalar(&eval(false, &s0, &learner.act(&s0)).mean(Kind::Float)))
}

#[derive(Clone, Debug, Serialize)]
pub struct EnvReturns {
    pub env: String,
    pub episodes: usize,
    pub mean: f64,
    pub std: f64,
    pub returns: Vec<f64>,
    /// The mean discounted return from the first state: what FQE estimates offline.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub discounted: Option<Discounted>,
}

#[derive(Clone, Debug, Serialize)]
pub struct Discounted {
    pub gamma: f64,
    pub mean: f64,
}

/// Runs `policy` for `episodes` episodes of at most the environment's step limit; episode i
/// starts from the reset seed [`episode_seed`]`(seed, i)`. Returns are summed plain and, with
/// `gamma`, discounted.
pub fn evaluate(
    env: &mut dyn Env,
    policy: &mut dyn Policy,
    episodes: usize,
    seed: u64,
    gamma: f64,
) -> Result<EnvReturns, Error> {
    let (mut returns, mut discounted) =
        (Vec::with_capacity(episodes), Vec::with_capacity(episodes));
    for i in 0..episodes {
        let mut obs = env.reset(episode_seed(seed, i as u64));
        policy.reset();
        let (mut total, mut disc, mut weight) = (0.0, 0.0, 1.0);
        for _ in 0..env.max_episode_steps() {
            let s = env.step(&policy.act(&obs)?)?;
            total += s.reward;
            disc += weight * s.reward;
            weight *= gamma;
            obs = s.observation;
            if s.terminated || s.truncated {
                break;
            }
        }
        returns.push(total);
        discounted.push(disc);
    }
    let mean = discounted.iter().sum::<f64>() / episodes.max(1) as f64;
    Ok(EnvReturns { discounted: Some(Discounted { gamma, mean }), ..summarize(env.id(), returns) })
}

/// `taxel eval RUN --env E`: the run's exported policy in `env`, discounted with the run's γ.
pub fn evaluate_run(
    run: &Path,
    env: &mut dyn Env,
    episodes: usize,
    seed: u64,
) -> Result<EnvReturns, Error> {
    let config: TrainConfig = RunDir::new(run).read_config()?;
    let mut policy = ExportedPolicy::load(run)?.in_env(env)?;
    evaluate(env, &mut policy, episodes, seed, config.gamma)
}

/// `taxel eval RUN`: the offline metrics the run wrote when it finished.
pub fn offline_report(run: &Path) -> Result<serde_json::Value, Error> {
    let path = run.join("offline_eval.json");
    let text = std::fs::read_to_string(&path).map_err(|e| Error::io(&path, e))?;
    serde_json::from_str(&text).map_err(|source| Error::Json { path, source })
}

pub fn summarize(env: &str, returns: Vec<f64>) -> EnvReturns {
    let n = returns.len().max(1) as f64;
    let mean = returns.iter().sum::<f64>() / n;
    let std = (returns.iter().map(|r| (r - mean).powi(2)).sum::<f64>() / n).sqrt();
    EnvReturns { env: env.into(), episodes: returns.len(), mean, std, returns, discounted: None }
}
