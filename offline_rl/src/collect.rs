//! `taxel collect`: runs a behaviour policy in a built-in environment and writes what it did as a
//! dataset (N+1 observations per episode: the final one as a `final_observation` frame), so the
//! whole collect → train → eval loop runs without hardware.

use std::path::Path;
use std::sync::Arc;

use arrow::array::{ArrayRef, BooleanArray, Float32Array, Int64Array, RecordBatch};
use arrow::datatypes::{Field, Schema};
use indexmap::IndexMap;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use taxel_datasets::columns::wrap_rows;
use taxel_datasets::meta::FINAL_OBSERVATION;
use taxel_datasets::{DatasetSpec, DatasetWriter, Dtype, Feature, FrameTasks, Written};

use crate::env::{ActionSpace, Env};
use crate::error::Error;
use crate::eval::{summarize, EnvReturns};
use crate::learner::normal_pair;
use crate::policy::Policy;

pub enum Behaviour {
    Random,
    Heuristic,
    Policy(Box<Policy>),
}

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

fn random_action(space: &ActionSpace, rng: &mut ChaCha8Rng) -> Vec<f32> {
    match space {
        ActionSpace::Discrete { n } => vec![rng.random_range(0..*n) as f32],
        ActionSpace::Box { low, high } => low.iter().zip(high).map(|(l, h)| l + (h - l) * rng.random::<f32>()).collect(),
    }
}

pub fn collect(env: &mut dyn Env, behaviour: &Behaviour, opts: &CollectOptions, out: &Path) -> Result<Collected, Error> {
    let space = env.action_space();
    let d = env.observation_dim();
    let (action_dtype, aw) = match &space {
        ActionSpace::Discrete { .. } => (Dtype::Int64, 1),
        ActionSpace::Box { low, .. } => (Dtype::Float32, low.len()),
    };
    if matches!(behaviour, Behaviour::Heuristic) && env.heuristic(&vec![0.0; d]).is_none() {
        return Err(Error::Request(format!("{} has no heuristic controller", env.id())));
    }
    let mut features = IndexMap::new();
    features.insert("observation.state".to_owned(), Feature::new(Dtype::Float32, vec![d]));
    features.insert("action".to_owned(), Feature::new(action_dtype, vec![aw]));
    features.insert("next.reward".to_owned(), Feature::new(Dtype::Float32, vec![1]));
    for f in ["next.done", "next.truncated", FINAL_OBSERVATION] {
        features.insert(f.to_owned(), Feature::new(Dtype::Bool, vec![1]));
    }
    let mut writer = DatasetWriter::create(out, DatasetSpec { fps: env.fps(), robot_type: None, features: features.clone(), record_sources: false })?;
    let mut rng = ChaCha8Rng::seed_from_u64(opts.seed);
    let (mut done_steps, mut returns) = (0, Vec::new());
    while done_steps < opts.steps {
        let mut obs = env.reset(&mut rng);
        let (mut states, mut actions, mut rewards, mut dones, mut truncs) = (obs.clone(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
        let mut total = 0.0;
        loop {
            let mut a = if rng.random::<f64>() < opts.epsilon {
                random_action(&space, &mut rng)
            } else {
                match behaviour {
                    Behaviour::Random => random_action(&space, &mut rng),
                    Behaviour::Heuristic => env.heuristic(&obs).expect("checked above"),
                    Behaviour::Policy(p) => p.act_one(&obs),
                }
            };
            if let ActionSpace::Box { low, high } = &space {
                for (i, x) in a.iter_mut().enumerate() {
                    *x = (*x + opts.noise as f32 * normal_pair(&mut rng).0 as f32).clamp(low[i], high[i]);
                }
            }
            let s = env.step(&a);
            done_steps += 1;
            total += s.reward;
            let limit = actions.len() + 1 >= env.max_episode_steps() || done_steps >= opts.steps;
            actions.extend(a);
            rewards.push(s.reward as f32);
            dones.push(s.terminated);
            truncs.push(!s.terminated && (s.truncated || limit));
            states.extend_from_slice(&s.observation);
            obs = s.observation;
            if s.terminated || s.truncated || limit {
                break;
            }
        }
        returns.push(total);
        let n = rewards.len();
        let pad = |mut v: Vec<f32>, w: usize| {
            v.extend(std::iter::repeat_n(0.0, w));
            v
        };
        let action_col: ArrayRef = match action_dtype {
            Dtype::Int64 => Arc::new(Int64Array::from_iter_values(pad(actions, aw).iter().map(|&a| a as i64))),
            _ => Arc::new(Float32Array::from(pad(actions, aw))),
        };
        let flag = |v: Vec<bool>| -> ArrayRef { Arc::new(v.into_iter().chain([false]).map(Some).collect::<BooleanArray>()) };
        let cols: Vec<(&str, ArrayRef)> = vec![
            ("observation.state", Arc::new(Float32Array::from(states))),
            ("action", action_col),
            ("next.reward", Arc::new(Float32Array::from(pad(rewards, 1)))),
            ("next.done", flag(dones)),
            ("next.truncated", flag(truncs)),
            (FINAL_OBSERVATION, Arc::new((0..=n).map(|t| Some(t == n)).collect::<BooleanArray>())),
        ];
        let mut fields = Vec::new();
        let mut arrays = Vec::new();
        for (name, flat) in cols {
            let a = wrap_rows(&features[name], flat).map_err(Error::Request)?;
            fields.push(Field::new(name, a.data_type().clone(), false));
            arrays.push(a);
        }
        let batch = RecordBatch::try_new(Arc::new(Schema::new(fields)), arrays).map_err(|e| Error::Request(e.to_string()))?;
        writer.write_episode(&batch, FrameTasks::Same(env.id()), None)?;
    }
    let returns = summarize(env.id(), returns);
    let behaviour_name = match behaviour {
        Behaviour::Random => "random".to_owned(),
        Behaviour::Heuristic => "heuristic".to_owned(),
        Behaviour::Policy(p) => format!("policy ({})", p.json.algorithm),
    };
    writer.set_provenance("action_space", serde_json::to_value(&space).expect("serialisable"));
    writer.set_provenance(
        "collect",
        serde_json::json!({"env": env.id(), "behaviour": behaviour_name, "options": opts, "episodes": returns.episodes, "mean_return": returns.mean, "std_return": returns.std}),
    );
    Ok(Collected { written: writer.finish()?, returns })
}
