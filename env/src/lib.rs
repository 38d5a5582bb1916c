//! taxel-env: the contract between environments, the policies that act in them and the tools
//! that run both (collection, evaluation, online training), without libtorch, so that simulators
//! implement it without linking a network library. CartPole-v1 and Pendulum-v1 are built in.
//!
//! ```
//! use taxel_env::{Env, EnvOptions, Policy, Registry};
//!
//! let registry = Registry::builtin();
//! let mut env = registry.make("cartpole", &EnvOptions::default())?;
//! let mut policy = registry.controller("cartpole", "heuristic", &EnvOptions::default())?;
//! let observation = env.reset(0);
//! let step = env.step(&policy.act(&observation)?)?;
//! assert_eq!(step.observation.len(), 4);
//! # Ok::<(), taxel_env::Error>(())
//! ```

pub mod space;
mod contract;
pub mod registry;
mod cartpole;
mod pendulum;
mod builtin;
mod error;

pub use cartpole::{CartPole, PoleAnglePd};
pub(crate) use contract::uniform;
pub use contract::{episode_seed, Env, Info, Policy, RandomPolicy, Step};
pub use error::Error;
pub use pendulum::{EnergySwingUp, Pendulum};
pub use registry::{EnvOptions, Registry};
pub use space::{
    Action, ActionSpace, ObservationPart, ObservationSpace, ObservationView, PartPick, Reduction,
};
