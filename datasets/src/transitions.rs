//! The learner's view of a dataset: transitions (frame t, frame t+1 of the same episode) in
//! contiguous buffers, and seeded uniform minibatches that copy only the sampled rows.

use rand::Rng;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::error::Error;
use crate::meta::{DONE, FINAL_OBSERVATION, REWARD};
use crate::reader::{Dataset, Matrix};

/// Observations, actions, rewards and terminal flags of every frame, and which frames start a
/// transition. A frame is a transition when its successor is in the same episode, or when
/// `next.done` marks it terminal (its successor, the frame itself when the episode ends there, is
/// then never bootstrapped from). A truncated episode's last frame has no successor and is no
/// transition, nor is a `final_observation` frame (it holds only the state after the last step).
#[derive(Debug)]
pub struct Transitions {
    pub obs: Matrix,
    pub action: Matrix,
    pub reward: Vec<f32>,
    pub done: Vec<bool>,
    /// Frames that start a transition.
    pub starts: Vec<u32>,
    /// Per start: the frame of the next observation (the frame itself for terminals).
    pub next: Vec<u32>,
}

impl Transitions {
    /// Loads `obs_columns` side by side as the observation and `action_column` as the action.
    pub fn load(ds: &Dataset, obs_columns: &[&str], action_column: &str) -> Result<Self, Error> {
        if ds.info.total_frames > u32::MAX as u64 {
            return Err(Error::TooManyFrames {
                dataset: ds.root.clone(),
                frames: ds.info.total_frames,
            });
        }
        let obs = ds.load_f32(obs_columns)?;
        let action = ds.load_f32(&[action_column])?;
        let reward = match ds.info.feature(REWARD) {
            Some(_) => ds.load_f32(&[REWARD])?.data,
            None => return Err(ds.no_such_column(REWARD)),
        };
        let flags = |name: &str| -> Result<Vec<bool>, Error> {
            Ok(match ds.info.feature(name) {
                Some(_) => ds.load_f32(&[name])?.data.iter().map(|&d| d > 0.5).collect(),
                None => vec![false; obs.rows],
            })
        };
        let done = flags(DONE)?;
        let final_observation = flags(FINAL_OBSERVATION)?;
        let (mut starts, mut next) = (Vec::with_capacity(obs.rows), Vec::with_capacity(obs.rows));
        for ep in &ds.episodes {
            for t in ep.from..ep.to {
                if final_observation[t as usize] {
                    continue;
                }
                if done[t as usize] {
                    starts.push(t as u32);
                    next.push(if t + 1 < ep.to { t as u32 + 1 } else { t as u32 });
                } else if t + 1 < ep.to {
                    starts.push(t as u32);
                    next.push(t as u32 + 1);
                }
            }
        }
        Ok(Self { obs, action, reward, done, starts, next })
    }

    pub fn len(&self) -> usize {
        self.starts.len()
    }

    pub fn is_empty(&self) -> bool {
        self.starts.is_empty()
    }
}

/// A minibatch in row-major buffers, reused from one draw to the next.
#[derive(Debug, Default)]
pub struct Batch {
    pub size: usize,
    pub obs: Vec<f32>,
    pub action: Vec<f32>,
    pub reward: Vec<f32>,
    pub next_obs: Vec<f32>,
    /// 1.0 for terminal transitions (no bootstrap), else 0.0.
    pub done: Vec<f32>,
}

impl Batch {
    pub fn new(size: usize, obs_width: usize, action_width: usize) -> Self {
        Self {
            size,
            obs: vec![0.0; size * obs_width],
            action: vec![0.0; size * action_width],
            reward: vec![0.0; size],
            next_obs: vec![0.0; size * obs_width],
            done: vec![0.0; size],
        }
    }
}

/// Uniform sampling with replacement, seeded.
pub struct Sampler {
    rng: ChaCha8Rng,
}

impl Sampler {
    pub fn new(seed: u64) -> Self {
        Self { rng: ChaCha8Rng::seed_from_u64(seed) }
    }

    /// Fills `batch` (allocated by [`Batch::new`]) with `batch.size` transitions; a dataset
    /// without any (single-frame episodes only) is an error.
    pub fn sample(&mut self, t: &Transitions, batch: &mut Batch) -> Result<(), Error> {
        if t.is_empty() {
            return Err(Error::NoTransitions);
        }
        let (ow, aw) = (t.obs.width, t.action.width);
        for i in 0..batch.size {
            let k = self.rng.random_range(0..t.starts.len());
            let (s, n) = (t.starts[k] as usize, t.next[k] as usize);
            batch.obs[i * ow..(i + 1) * ow].copy_from_slice(t.obs.row(s));
            batch.next_obs[i * ow..(i + 1) * ow].copy_from_slice(t.obs.row(n));
            batch.action[i * aw..(i + 1) * aw].copy_from_slice(t.action.row(s));
            batch.reward[i] = t.reward[s];
            batch.done[i] = if t.done[s] { 1.0 } else { 0.0 };
        }
        Ok(())
    }
}
