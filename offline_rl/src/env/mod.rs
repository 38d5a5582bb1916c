//! Built-in environments for tests and demos, behind one small trait that later environments
//! (seed 003's affordance search, seed 000's retrieval simulator) implement too.

mod cartpole;
mod pendulum;

pub use cartpole::CartPole;
pub use pendulum::Pendulum;

use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::error::Error;

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase", tag = "kind")]
pub enum ActionSpace {
    /// One of `n` actions, passed to [`Env::step`] as its index.
    Discrete { n: usize },
    /// A vector within per-dimension bounds.
    Box { low: Vec<f32>, high: Vec<f32> },
}


#[derive(Clone, Debug, PartialEq)]
pub struct Step {
    pub observation: Vec<f32>,
    pub reward: f64,
    /// The episode reached a terminal state: no value after it.
    pub terminated: bool,
    /// The time limit cut the episode.
    pub truncated: bool,
}

pub trait Env {
    fn id(&self) -> &'static str;
    fn observation_dim(&self) -> usize;
    fn action_space(&self) -> ActionSpace;
    /// Steps after which an episode is truncated (gymnasium's TimeLimit).
    fn max_episode_steps(&self) -> usize;
    /// Starts an episode; the initial state is drawn from `rng`.
    fn reset(&mut self, rng: &mut ChaCha8Rng) -> Vec<f32>;
    /// Applies `action` (a discrete index as one value, or a vector).
    fn step(&mut self, action: &[f32]) -> Step;
    /// Control steps per second.
    fn fps(&self) -> u32;
    /// A hand-written controller for collecting demonstration data, if the environment has one.
    fn heuristic(&self, observation: &[f32]) -> Option<Vec<f32>>;
}

/// The environment called `name` (`cartpole`, `pendulum`, or the gymnasium ids).
pub fn make(name: &str) -> Result<Box<dyn Env>, Error> {
    match name.to_ascii_lowercase().as_str() {
        "cartpole" | "cartpole-v1" => Ok(Box::new(CartPole::default())),
        "pendulum" | "pendulum-v1" => Ok(Box::new(Pendulum::default())),
        other => Err(Error::Request(format!("no built-in environment {other:?} (cartpole, pendulum)"))),
    }
}

/// A uniform draw in [lo, hi), as gymnasium's `np_random.uniform`.
pub(crate) fn uniform(rng: &mut ChaCha8Rng, lo: f64, hi: f64) -> f64 {
    use rand::Rng;
    lo + (hi - lo) * rng.random::<f64>()
}
