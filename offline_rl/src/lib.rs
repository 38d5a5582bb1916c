//! taxel-offline-rl: learners trained from stored datasets (DQN, SAC, CQL, IQL, TD3+BC, RBF-Q, BC), their
//! evaluation without a robot (offline metrics, FQE, rollouts in any `taxel_env::Env`),
//! collection of behaviour data in an environment, and policy export.

pub mod algorithm;
pub mod bc;
pub mod collect;
pub mod config;
pub mod data;
pub mod dqn;
pub mod error;
pub mod eval;
pub mod export;
pub mod iql;
pub mod learner;
pub mod nets;
pub mod online;
pub mod policy;
pub mod rbfq;
pub mod sac;
pub mod td3bc;
pub mod train;

pub use error::Error;
