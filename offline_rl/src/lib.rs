//! taxel-offline-rl: learners trained from stored datasets (DQN, SAC, CQL, IQL, TD3+BC, RBF-Q,
//! BC), their evaluation without a robot (offline metrics, FQE, rollouts in any
//! `taxel_env::Env`), collection of behaviour data in an environment, online training, and
//! policy export.
//!
//! ```no_run
//! use std::path::Path;
//! use taxel_offline_rl::algorithm::Algorithm;
//! use taxel_offline_rl::config::TrainConfig;
//! use taxel_offline_rl::train::train;
//!
//! let dataset = "out/datasets/focused".into();
//! let config = TrainConfig { algorithm: Algorithm::Cql, dataset, ..TrainConfig::default() };
//! let summary = train(&config, Path::new("out/runs/cql"), false, tch::Device::Cpu, &mut ())?;
//! println!("FQE of the initial states: {:?}", summary.offline.fqe_initial_value);
//! # Ok::<(), taxel_offline_rl::Error>(())
//! ```

mod error;
// A dataset as the learners see it, and their networks.
pub mod data;
pub mod nets;
// The learners.
mod learner;
pub mod dqn;
mod sac;
mod iql;
mod td3bc;
mod rbfq;
mod bc;
pub mod algorithm;
pub mod config;
// Training, evaluation and export.
pub mod policy;
pub mod export;
pub mod eval;
pub mod train;
pub mod seeds;
// In an environment: collecting behaviour data, training online.
pub mod collect;
pub mod online;

pub use error::Error;
pub use iql::IqlConfig;
pub use learner::Learner;
pub use rbfq::{RbfConfig, Widths};
pub use sac::SacConfig;
pub use td3bc::Td3BcConfig;
