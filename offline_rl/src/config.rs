//! A run's settings: the ones every learner shares, and a table per learner family (`[dqn]`,
//! `[sac]`, `[iql]`, `[td3bc]`, `[rbfq]`, each defined beside its learner, as d3rlpy gives each algorithm its config).
//! Written to `RUN/config.toml`; a `--config` file may set any of them.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::algorithm::Algorithm;
use taxel_torch::Threads;
use tch::Device;

use crate::bc::Bc;
use crate::data::{ActionKind, Columns, OfflineData};
use crate::dqn::Dqn;
use crate::dqn::DqnConfig;
use crate::error::Error;
use crate::iql::Iql;
use crate::iql::IqlConfig;
use crate::learner::Learner;
use crate::rbfq::RbfConfig;
use crate::rbfq::RbfQ;
use crate::sac::Sac;
use crate::sac::SacConfig;
use crate::td3bc::Td3Bc;
use crate::td3bc::Td3BcConfig;

/// Everything a run needs; written to `RUN/config.toml`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TrainConfig {
    pub algorithm: Algorithm,
    pub dataset: PathBuf,
    pub observation: Vec<String>,
    pub action_column: String,
    pub steps: u64,
    pub batch_size: usize,
    pub gamma: f64,
    pub lr: f64,
    pub hidden: Vec<i64>,
    pub seed: u64,
    /// Fraction of episodes held out for the offline metrics.
    pub holdout: f64,
    pub log_every: u64,
    pub checkpoint_every: u64,
    /// libtorch's threads (`--threads`), fixed; without, a run follows the free cores. A run's
    /// saved config records a fixed number.
    pub threads: Option<usize>,
    /// Gradient steps of Fitted Q Evaluation at the end (0: skip).
    pub fqe_steps: u64,
    /// FQE's steps between target copies; each copy is one Bellman backup, so the estimate sees
    /// `fqe_steps / fqe_target_every` steps of the future (γ^that is what it leaves out).
    pub fqe_target_every: u64,
    /// `retrieval-hybrid` (or its first name `seed000-hybrid`) records seed 000's action meaning in policy.json.
    pub action_semantics: Option<String>,
    /// Overrides what the dataset says of its actions.
    pub action: Option<ActionKind>,
    pub dqn: DqnConfig,
    pub sac: SacConfig,
    pub iql: IqlConfig,
    pub td3bc: Td3BcConfig,
    pub rbfq: RbfConfig,
}

impl Default for TrainConfig {
    fn default() -> Self {
        Self {
            algorithm: Algorithm::Dqn,
            dataset: PathBuf::new(),
            observation: Columns::default().observation,
            action_column: Columns::default().action,
            steps: 20_000,
            batch_size: 256,
            gamma: 0.99,
            lr: 3e-4,
            hidden: vec![256, 256],
            seed: 0,
            holdout: 0.1,
            log_every: 500,
            checkpoint_every: 5_000,
            threads: None,
            fqe_steps: 25_000,
            fqe_target_every: 50,
            action_semantics: None,
            action: None,
            dqn: DqnConfig::default(),
            sac: SacConfig::default(),
            iql: IqlConfig::default(),
            td3bc: Td3BcConfig::default(),
            rbfq: RbfConfig::default(),
        }
    }
}

/// What the command line sets over a config file.
#[derive(Clone, Debug, Default)]
pub struct Overrides {
    pub dataset: Option<PathBuf>,
    pub steps: Option<u64>,
    pub seed: Option<u64>,
    pub observation: Option<Vec<String>>,
    pub action_column: Option<String>,
    /// Fitting steps of the offline evaluation (FQE); 0 leaves it out.
    pub fqe_steps: Option<u64>,
}

impl TrainConfig {
    pub fn read(path: &Path) -> Result<Self, Error> {
        Ok(taxel_torch::run::read_toml(path)?)
    }

    /// The config of `taxel train ALGORITHM [--config FILE] [overrides]`.
    pub fn for_command(
        algorithm: &str,
        file: Option<&Path>,
        overrides: Overrides,
    ) -> Result<Self, Error> {
        let mut c = match file {
            Some(p) => Self::read(p)?,
            None => Self::default(),
        };
        c.algorithm = algorithm.parse()?;
        let Overrides { dataset, steps, seed, observation, action_column, fqe_steps } = overrides;
        c.fqe_steps = fqe_steps.unwrap_or(c.fqe_steps);
        c.dataset = dataset.unwrap_or(c.dataset);
        c.steps = steps.unwrap_or(c.steps);
        c.seed = seed.unwrap_or(c.seed);
        c.observation = observation.unwrap_or(c.observation);
        c.action_column = action_column.unwrap_or(c.action_column);
        Ok(c)
    }

    /// Gives libtorch the threads this config asks for (lowered to the usable cores), or without
    /// a number, `OMP_NUM_THREADS` or the free cores followed during the run. `threads` then holds
    /// a fixed number, for the saved config, or none where the run follows the free cores.
    pub(crate) fn apply_threads(&mut self) -> Result<Threads, Error> {
        let chosen = Threads::choose(self.threads)?.apply();
        self.threads = (!chosen.follows_free_cores).then_some(chosen.threads);
        Ok(chosen)
    }

    /// Refuses settings that would divide by zero, sample nothing or build no network.
    pub(crate) fn check(&self) -> Result<(), Error> {
        let sizes = [
            ("batch_size", self.batch_size as u64),
            ("log_every", self.log_every),
            ("checkpoint_every", self.checkpoint_every),
            ("fqe_target_every", self.fqe_target_every),
            ("td3bc.policy_delay", self.td3bc.policy_delay),
        ];
        if let Some((name, _)) = sizes.iter().find(|(_, v)| *v == 0) {
            return Err(Error::ZeroSetting { name });
        }
        if self.hidden.is_empty() || self.hidden.iter().any(|&h| h < 1) {
            return Err(Error::Hidden { sizes: self.hidden.clone() });
        }
        Ok(())
    }
}

impl TrainConfig {
    /// The learner this run asks for, for the actions of `data`, initialised from `self.seed`.
    pub fn learner(&self, data: &OfflineData, device: Device) -> Result<Box<dyn Learner>, Error> {
        let c = self;
        c.check()?;
        let _init = taxel_torch::seeded(c.seed);
        Ok(match (c.algorithm, &data.action) {
            (Algorithm::Dqn | Algorithm::Cql, ActionKind::Discrete { heads }) => {
                let mut d = c.dqn.clone();
                if c.algorithm == Algorithm::Cql && d.cql_alpha == 0.0 {
                    d.cql_alpha = 1.0;
                }
                Box::new(Dqn::new(data.obs_dim, heads, &c.hidden, c.lr, c.gamma, d, device))
            }
            (Algorithm::Sac | Algorithm::Cql, ActionKind::Continuous { low, .. }) => {
                let mut s = c.sac.clone();
                if c.algorithm == Algorithm::Cql && s.cql_alpha == 0.0 {
                    s.cql_alpha = 5.0;
                }
                Box::new(Sac::new(data.obs_dim, low.len(), &c.hidden, c.lr, c.gamma, s, device))
            }
            (Algorithm::Iql, ActionKind::Continuous { low, .. }) => Box::new(Iql::new(
                data.obs_dim,
                low.len(),
                &c.hidden,
                c.lr,
                c.gamma,
                c.steps,
                c.iql.clone(),
                device,
            )),
            (Algorithm::Td3bc, ActionKind::Continuous { low, .. }) => Box::new(Td3Bc::new(
                data.obs_dim,
                low.len(),
                &c.hidden,
                c.lr,
                c.gamma,
                c.td3bc.clone(),
                device,
            )),
            (Algorithm::Rbfq, ActionKind::Discrete { heads }) if heads.len() == 1 => {
                Box::new(RbfQ::new(data, heads[0], c.gamma, c.rbfq.clone(), c.seed, device))
            }
            (Algorithm::Bc, a) => Box::new(Bc::new(data.obs_dim, a, &c.hidden, c.lr, device)),
            (alg, a) => {
                return Err(Error::Unsupported {
                    algorithm: alg.name().to_owned(),
                    actions: a.describe(),
                })
            }
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Seed 000 (III-C): SAC's actor and critics have two hidden layers of 256 ReLU units; its other
    /// settings are those of Stable-Baselines3's SAC, which the paper used as shipped (lr 3e-4,
    /// γ 0.99, batch 256, τ 0.005, a learned temperature starting at 1).
    #[test]
    fn defaults_are_the_seeds() {
        let c = TrainConfig::default();
        assert_eq!(c.hidden, vec![256, 256]);
        assert_eq!((c.lr, c.gamma, c.batch_size), (3e-4, 0.99, 256));
        assert_eq!((c.sac.tau, c.sac.initial_alpha, c.sac.learn_alpha), (0.005, 1.0, true));
    }
}
