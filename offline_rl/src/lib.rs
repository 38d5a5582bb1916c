//! taxel-offline-rl: learners trained from stored datasets (DQN, SAC, CQL, RBF-Q, BC), their
//! evaluation without a robot, and policy export.

pub mod error;

pub use error::Error;
