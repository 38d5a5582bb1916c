//! Online training: a learner acting in an environment and learning from everything it has
//! gathered, as seed 000 trains SAC on the robot before merging the replay buffers offline. The
//! replay buffer is kept as a taxel dataset in the run (`RUN/replay/`), so that it can be merged
//! and trained on offline like any recording.
//!
//! The loop: `warmup` steps of uniformly random actions (which also fix the observation
//! normalisation, recorded in the exported policy), then per environment step one action from
//! the learner (SAC samples its policy; DQN is ε-greedy) and one gradient step on a uniform
//! minibatch of all transitions so far.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use taxel_datasets::transitions::Transitions;
use taxel_datasets::{Matrix, Written};
use taxel_env::{episode_seed, Action, ActionSpace, Env};
use taxel_torch::curves::{name_of, CurveLabels};
use taxel_torch::run::RunDir;
use tch::{Device, Tensor};

use crate::algorithm::Algorithm;
use crate::collect::{EpisodeRecord, EpisodeWriter};
use crate::config::TrainConfig;
use crate::data::{ActionKind, Normalizer, OfflineData};
use crate::error::Error;
use crate::export::{export_policy, semantics};
use crate::learner::Learner;
use crate::train::Progress;

#[derive(Clone, Debug, Serialize)]
pub struct OnlineOptions {
    /// Steps of uniformly random actions before the learner acts and learns.
    pub warmup: u64,
    /// ε-greedy exploration of discrete learners.
    pub epsilon: f64,
}

impl Default for OnlineOptions {
    fn default() -> Self {
        Self { warmup: 1_000, epsilon: 0.1 }
    }
}

/// One finished episode of the run.
#[derive(Clone, Debug, Serialize)]
pub struct EpisodeResult {
    /// Environment steps done when it ended.
    pub env_step: u64,
    pub steps: usize,
    pub return_: f64,
    /// The environment's `info` at its last step (success, the object's advance, ...).
    pub info: Vec<(String, f64)>,
}

#[derive(Debug, Serialize)]
pub struct OnlineSummary {
    pub run: PathBuf,
    pub algorithm: Algorithm,
    pub env: String,
    pub env_steps: u64,
    pub gradient_steps: u64,
    pub episodes: Vec<EpisodeResult>,
    pub replay: Written,
}

/// Everything gathered so far, as the learner samples it.
struct Replay {
    data: OfflineData,
    /// The frame the next step starts from.
    current: u32,
}

impl Replay {
    fn new(obs_dim: usize, action: ActionKind) -> Self {
        let aw = action.width();
        let transitions = Transitions {
            obs: Matrix { data: Vec::new(), rows: 0, width: obs_dim },
            action: Matrix { data: Vec::new(), rows: 0, width: aw },
            reward: Vec::new(),
            done: Vec::new(),
            starts: Vec::new(),
            next: Vec::new(),
        };
        let normalizer = Normalizer { mean: vec![0.0; obs_dim], std: vec![1.0; obs_dim] };
        Self {
            data: OfflineData {
                transitions,
                normalizer,
                action,
                train: Vec::new(),
                holdout: Vec::new(),
                holdout_initial: Vec::new(),
                obs_dim,
            },
            current: 0,
        }
    }

    fn push_frame(&mut self, observation: &[f32]) {
        let t = &mut self.data.transitions;
        t.obs.data.extend_from_slice(observation);
        t.obs.rows += 1;
        t.action.data.extend(std::iter::repeat_n(0.0, t.action.width));
        t.action.rows += 1;
        t.reward.push(0.0);
        t.done.push(false);
        self.current = t.obs.rows as u32 - 1;
    }

    /// The step from the current frame: its action (dataset units), reward and outcome, then
    /// the observation it led to.
    fn step(&mut self, action: &[f32], reward: f64, terminated: bool, next: &[f32]) {
        let s = self.current as usize;
        {
            let t = &mut self.data.transitions;
            let aw = t.action.width;
            t.action.data[s * aw..(s + 1) * aw].copy_from_slice(action);
            t.reward[s] = reward as f32;
            t.done[s] = terminated;
        }
        self.push_frame(next);
        let t = &mut self.data.transitions;
        t.starts.push(s as u32);
        t.next.push(self.current);
        self.data.train.push(t.starts.len() as u32 - 1);
    }

    /// Mean and standard deviation of every observation so far (a constant one is centred only).
    fn fix_normalizer(&mut self) {
        let m = &self.data.transitions.obs;
        let n = m.rows.max(1) as f64;
        let mut mean = vec![0.0f64; m.width];
        let mut sq = vec![0.0f64; m.width];
        for r in 0..m.rows {
            for (j, &v) in m.row(r).iter().enumerate() {
                mean[j] += v as f64 / n;
                sq[j] += (v as f64).powi(2) / n;
            }
        }
        let std = mean
            .iter()
            .zip(&sq)
            .map(|(m, s)| (s - m * m).max(0.0).sqrt())
            .map(|s| if s > 1e-8 { s as f32 } else { 1.0 })
            .collect();
        self.data.normalizer = Normalizer { mean: mean.iter().map(|&v| v as f32).collect(), std };
    }
}

/// The learner's action for `observation`, exploring, in the environment's units.
fn explore(
    learner: &dyn Learner,
    data: &OfflineData,
    space: &ActionSpace,
    observation: &[f32],
    epsilon: f64,
    rng: &mut ChaCha8Rng,
    device: Device,
) -> Result<Action, Error> {
    if let ActionKind::Discrete { .. } = data.action {
        if rng.random::<f64>() < epsilon {
            return Ok(space.sample(rng));
        }
    }
    let mut normalised = vec![0f32; data.obs_dim];
    data.normalizer.apply(observation, &mut normalised);
    let obs = Tensor::from_slice(&normalised).view([1, data.obs_dim as i64]).to_device(device);
    let out =
        learner.explore(&obs, rng).to_device(Device::Cpu).to_kind(tch::Kind::Float).view([-1]);
    let values: Vec<f32> = Vec::<f32>::try_from(&out)
        .map_err(|e| Error::Run(taxel_torch::Error::torch("reading the learner's action", e)))?;
    Ok(space.from_values(&data.action.to_env(&values))?)
}

/// Trains `config.algorithm` online in `env` for `config.steps` environment steps into `run`.
pub fn train_online(
    config: &TrainConfig,
    options: &OnlineOptions,
    env: &mut dyn Env,
    run: &Path,
    device: Device,
    progress: &mut dyn Progress,
) -> Result<OnlineSummary, Error> {
    let dir = RunDir::new(run);
    if dir.has_files()? {
        return Err(Error::RunExists { run: run.to_owned() });
    }
    let mut config = config.clone();
    config.check()?;
    config.apply_threads()?;
    semantics(&config)?;
    let observation_space = env.observation_space();
    config.observation =
        observation_space.parts().iter().map(|p| format!("observation.{}", p.name)).collect();
    config.dataset = run.join("replay");
    let space = env.action_space();
    let mut replay = Replay::new(observation_space.width(), ActionKind::of_space(&space));
    dir.create()?;
    dir.write_config(&config)?;
    let mut writer = EpisodeWriter::create(env, &run.join("replay"))?;
    let mut metrics = dir.metrics(0)?;
    let checkpoints = dir.checkpoints();

    let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
    let mut learner: Option<Box<dyn Learner>> = None;
    let (mut episodes, mut gradient_steps, mut env_step) = (Vec::new(), 0u64, 0u64);
    let mut last_metrics = Vec::new();
    while env_step < config.steps {
        let mut observation = env.reset(episode_seed(config.seed, episodes.len() as u64));
        replay.push_frame(&observation);
        let mut record = EpisodeRecord { observations: observation.clone(), ..Default::default() };
        let mut total = 0.0;
        loop {
            if learner.is_none() && env_step >= options.warmup {
                replay.fix_normalizer();
                learner = Some(config.learner(&replay.data, device)?);
            }
            let action = match &learner {
                Some(l) => explore(
                    l.as_ref(),
                    &replay.data,
                    &space,
                    &observation,
                    options.epsilon,
                    &mut rng,
                    device,
                )?,
                None => space.sample(&mut rng),
            };
            let step = env.step(&action)?;
            env_step += 1;
            total += step.reward;
            let values = ActionSpace::to_values(&action);
            replay.step(&values, step.reward, step.terminated, &step.observation);
            let limit =
                record.rewards.len() + 1 >= env.max_episode_steps() || env_step >= config.steps;
            record.actions.extend_from_slice(&values);
            record.rewards.push(step.reward as f32);
            record.terminated.push(step.terminated);
            record.truncated.push(!step.terminated && (step.truncated || limit));
            record.observations.extend_from_slice(&step.observation);
            observation = step.observation;
            if let Some(l) = learner.as_mut() {
                gradient_steps += 1;
                let mut step_rng = ChaCha8Rng::seed_from_u64(config.seed);
                step_rng.set_stream(gradient_steps);
                let batch = replay.data.sample(&mut step_rng, config.batch_size, device);
                let m = l.update(&batch, &mut step_rng, gradient_steps);
                if let Some((what, value)) = m.iter().find(|(_, v)| !v.is_finite()) {
                    return Err(Error::Diverged {
                        step: gradient_steps,
                        what: what.to_string(),
                        value: *value,
                        checkpoint: "none (online runs keep no history)".into(),
                    });
                }
                progress.step(env_step, config.steps, &m);
                if gradient_steps % config.log_every == 0 {
                    let recent: Vec<f64> =
                        episodes.iter().rev().take(10).map(|e: &EpisodeResult| e.return_).collect();
                    let mut row = m.clone();
                    row.push(("env_step", env_step as f64));
                    row.push((
                        "return_last10",
                        if recent.is_empty() {
                            f64::NAN
                        } else {
                            recent.iter().sum::<f64>() / recent.len() as f64
                        },
                    ));
                    metrics.push(gradient_steps, &row)?;
                }
                if gradient_steps % config.checkpoint_every == 0 {
                    checkpoints.write(l.as_mut(), gradient_steps)?;
                }
                last_metrics = m;
            } else {
                progress.step(env_step, config.steps, &[]);
            }
            if step.terminated || step.truncated || limit {
                episodes.push(EpisodeResult {
                    env_step,
                    steps: record.rewards.len(),
                    return_: total,
                    info: step.info.into_iter().collect(),
                });
                break;
            }
        }
        writer.write(record)?;
    }
    let Some(mut learner) = learner else {
        return Err(Error::ZeroSetting { name: "steps after warmup" });
    };
    checkpoints.write(learner.as_mut(), gradient_steps)?;
    export_policy(learner.as_ref(), &replay.data, &config, run)?;
    let mut csv = String::from("episode,env_step,steps,return");
    let keys: Vec<String> = episodes
        .first()
        .map(|e| e.info.iter().map(|(k, _)| k.clone()).collect())
        .unwrap_or_default();
    for k in &keys {
        let _ = write!(csv, ",{k}");
    }
    csv.push('\n');
    for (i, e) in episodes.iter().enumerate() {
        let _ = write!(csv, "{i},{},{},{}", e.env_step, e.steps, e.return_);
        for k in &keys {
            let _ = write!(
                csv,
                ",{}",
                e.info.iter().find(|(n, _)| n == k).map_or(f64::NAN, |(_, v)| *v)
            );
        }
        csv.push('\n');
    }
    taxel_storage::write_file(&run.join("episodes.csv"), csv.as_bytes())?;
    let how = serde_json::json!({"online": config.algorithm.name(), "options": options, "episodes": episodes.len(), "last_metrics": last_metrics});
    let replay_written = writer.finish("online", how)?;
    let subject =
        format!("online {} in {} (run {})", config.algorithm.label(), env.id(), name_of(run));
    dir.plot_curves(&CurveLabels { subject: &subject, step: "gradient step" })?;
    Ok(OnlineSummary {
        run: run.to_owned(),
        algorithm: config.algorithm,
        env: env.id().to_owned(),
        env_steps: env_step,
        gradient_steps,
        episodes,
        replay: replay_written,
    })
}
