//! `taxel collect`: runs a behaviour policy in an environment and writes what it did as a dataset
//! (N+1 observations per episode: the final one as a `final_observation` frame), one column per
//! observation part (`observation.<part>`), so the collect → train → eval loop runs without
//! hardware.

use std::path::Path;
use std::sync::Arc;

use arrow::array::{ArrayRef, BooleanArray, Float32Array, Int64Array, RecordBatch};
use indexmap::IndexMap;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use taxel_datasets::columns::frames;
use taxel_datasets::meta::FINAL_OBSERVATION;
use taxel_datasets::{DatasetSpec, DatasetWriter, Dtype, Feature, FrameTasks, Written};
use taxel_env::{episode_seed, Action, ActionSpace, Env, Policy};

use crate::error::Error;
use crate::eval::{summarize, EnvReturns};
use crate::learner::normal_pair;

#[derive(Clone, Debug, Serialize)]
pub struct CollectOptions {
    /// Probability of a uniformly random action instead of the behaviour's.
    pub epsilon: f64,
    /// σ of Gaussian noise added to continuous actions (then clipped to the bounds).
    pub noise: f64,
    /// Environment steps in all; the last episode is cut (truncated) there.
    pub steps: usize,
    pub seed: u64,
}

#[derive(Debug, Serialize)]
pub struct Collected {
    pub written: Written,
    pub returns: EnvReturns,
}

/// One episode's record, row-major per column: N + 1 observations, N steps.
#[derive(Default)]
pub struct EpisodeRecord {
    pub observations: Vec<f32>,
    pub actions: Vec<f32>,
    pub rewards: Vec<f32>,
    pub terminated: Vec<bool>,
    pub truncated: Vec<bool>,
}

/// A dataset of an environment's episodes, as `collect` and online training write them.
pub struct EpisodeWriter {
    writer: DatasetWriter,
    features: IndexMap<String, Feature>,
    observation_space: taxel_env::ObservationSpace,
    action_space: ActionSpace,
    action_dtype: Dtype,
    task: String,
}

impl EpisodeWriter {
    pub fn create(env: &dyn Env, out: &Path) -> Result<Self, Error> {
        let action_space = env.action_space();
        let observation_space = env.observation_space();
        let (action_dtype, aw) = match &action_space {
            ActionSpace::Box { low, .. } => (Dtype::Float32, low.len()),
            discrete => (Dtype::Int64, discrete.width()),
        };
        let mut features = IndexMap::new();
        for part in observation_space.parts() {
            features.insert(
                format!("observation.{}", part.name),
                Feature::new(Dtype::Float32, vec![part.width]),
            );
        }
        features.insert("action".to_owned(), Feature::new(action_dtype, vec![aw]));
        features.insert("next.reward".to_owned(), Feature::new(Dtype::Float32, vec![1]));
        for f in ["next.done", "next.truncated", FINAL_OBSERVATION] {
            features.insert(f.to_owned(), Feature::new(Dtype::Bool, vec![1]));
        }
        let writer = DatasetWriter::create(
            out,
            DatasetSpec {
                fps: env.fps(),
                robot_type: None,
                features: features.clone(),
                record_sources: false,
            },
        )?;
        Ok(Self {
            writer,
            features,
            observation_space,
            action_space,
            action_dtype,
            task: env.id().to_owned(),
        })
    }

    pub fn write(&mut self, episode: EpisodeRecord) -> Result<(), Error> {
        let batch = episode_batch(
            episode,
            &self.features,
            &self.observation_space,
            self.action_dtype,
            self.action_space.width(),
        )?;
        self.writer.write_episode(&batch, FrameTasks::Same(&self.task), None)?;
        Ok(())
    }

    /// Records the spaces and `how` (the behaviour, options, returns) in the provenance.
    pub fn finish(mut self, key: &str, how: serde_json::Value) -> Result<Written, Error> {
        self.writer.set_provenance(
            "action_space",
            serde_json::to_value(&self.action_space).expect("serialisable"),
        );
        self.writer.set_provenance(
            "observation_space",
            serde_json::to_value(&self.observation_space).expect("serialisable"),
        );
        self.writer.set_provenance(key, how);
        Ok(self.writer.finish()?)
    }
}

pub fn collect(
    env: &mut dyn Env,
    behaviour: &mut dyn Policy,
    opts: &CollectOptions,
    out: &Path,
) -> Result<Collected, Error> {
    let space = env.action_space();
    let mut writer = EpisodeWriter::create(env, out)?;
    let mut rng = ChaCha8Rng::seed_from_u64(opts.seed);
    let (mut done_steps, mut returns) = (0, Vec::new());
    while done_steps < opts.steps {
        let mut obs = env.reset(episode_seed(opts.seed, returns.len() as u64));
        behaviour.reset();
        let mut ep = EpisodeRecord {
            observations: obs.clone(),
            actions: Vec::new(),
            rewards: Vec::new(),
            terminated: Vec::new(),
            truncated: Vec::new(),
        };
        let mut total = 0.0;
        loop {
            let mut a = if rng.random::<f64>() < opts.epsilon {
                space.sample(&mut rng)
            } else {
                behaviour.act(&obs)?
            };
            if let (ActionSpace::Box { low, high }, Action::Continuous(v)) = (&space, &mut a) {
                for (i, x) in v.iter_mut().enumerate() {
                    *x = (*x + opts.noise as f32 * normal_pair(&mut rng).0 as f32)
                        .clamp(low[i], high[i]);
                }
            }
            let s = env.step(&a)?;
            done_steps += 1;
            total += s.reward;
            let limit = ep.rewards.len() + 1 >= env.max_episode_steps() || done_steps >= opts.steps;
            ep.actions.extend(ActionSpace::to_values(&a));
            ep.rewards.push(s.reward as f32);
            ep.terminated.push(s.terminated);
            ep.truncated.push(!s.terminated && (s.truncated || limit));
            ep.observations.extend_from_slice(&s.observation);
            obs = s.observation;
            if s.terminated || s.truncated || limit {
                break;
            }
        }
        returns.push(total);
        writer.write(ep)?;
    }
    let returns = summarize(env.id(), returns);
    let how = serde_json::json!({"env": env.id(), "behaviour": behaviour.describe(), "options": opts, "episodes": returns.episodes, "mean_return": returns.mean, "std_return": returns.std});
    Ok(Collected { written: writer.finish("collect", how)?, returns })
}

/// The frames of one episode: its N+1 observations split into their parts, the N steps padded
/// with a zero action and reward on the final observation's frame.
fn episode_batch(
    ep: EpisodeRecord,
    features: &IndexMap<String, Feature>,
    space: &taxel_env::ObservationSpace,
    action_dtype: Dtype,
    aw: usize,
) -> Result<RecordBatch, Error> {
    let n = ep.rewards.len();
    let pad = |mut v: Vec<f32>, w: usize| {
        v.extend(std::iter::repeat_n(0.0, w));
        v
    };
    let width = space.width();
    let mut cols: Vec<(String, ArrayRef)> = Vec::new();
    for part in space.parts() {
        let range = space.range(&part.name)?;
        let values: Vec<f32> = ep
            .observations
            .chunks(width)
            .flat_map(|row| row[range.clone()].iter().copied())
            .collect();
        cols.push((format!("observation.{}", part.name), Arc::new(Float32Array::from(values))));
    }
    let actions = pad(ep.actions, aw);
    let action_col: ArrayRef = match action_dtype {
        Dtype::Int64 => Arc::new(Int64Array::from_iter_values(actions.iter().map(|&a| a as i64))),
        _ => Arc::new(Float32Array::from(actions)),
    };
    let flag = |v: Vec<bool>| -> ArrayRef {
        Arc::new(v.into_iter().chain([false]).map(Some).collect::<BooleanArray>())
    };
    cols.push(("action".into(), action_col));
    cols.push(("next.reward".into(), Arc::new(Float32Array::from(pad(ep.rewards, 1)))));
    cols.push(("next.done".into(), flag(ep.terminated)));
    cols.push(("next.truncated".into(), flag(ep.truncated)));
    cols.push((
        FINAL_OBSERVATION.into(),
        Arc::new((0..=n).map(|t| Some(t == n)).collect::<BooleanArray>()),
    ));
    Ok(frames(features, cols)?)
}
