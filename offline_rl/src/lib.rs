//! taxel-offline-rl: learners trained from stored datasets (DQN, SAC, CQL, RBF-Q, BC), their
//! evaluation without a robot, built-in environments to collect data in, and policy export.

pub mod adam;
pub mod bc;
pub mod collect;
pub mod data;
pub mod dqn;
pub mod env;
pub mod error;
pub mod eval;
pub mod learner;
pub mod nets;
pub mod plot;
pub mod policy;
pub mod rbfq;
pub mod sac;
pub mod train;

pub use error::Error;
