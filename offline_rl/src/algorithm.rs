//! The learners by name, and which one a run gets for its dataset's actions.

use serde::{Deserialize, Serialize};
use tch::Device;

use crate::bc::Bc;
use crate::config::TrainConfig;
use crate::data::{ActionKind, OfflineData};
use crate::dqn::Dqn;
use crate::error::Error;
use crate::iql::Iql;
use crate::learner::Learner;
use crate::rbfq::RbfQ;
use crate::sac::Sac;
use crate::td3bc::Td3Bc;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Algorithm {
    Dqn,
    Sac,
    /// DQN with the discrete CQL regulariser, or SAC with CQL(H), by the dataset's action type.
    Cql,
    /// Implicit Q-Learning, continuous actions.
    Iql,
    /// TD3 with a behaviour-cloning term, continuous actions.
    Td3bc,
    Rbfq,
    Bc,
}

impl Algorithm {
    pub fn name(self) -> &'static str {
        match self {
            Self::Dqn => "dqn",
            Self::Sac => "sac",
            Self::Cql => "cql",
            Self::Iql => "iql",
            Self::Td3bc => "td3bc",
            Self::Rbfq => "rbfq",
            Self::Bc => "bc",
        }
    }
}

impl std::str::FromStr for Algorithm {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self, Error> {
        [Self::Dqn, Self::Sac, Self::Cql, Self::Iql, Self::Td3bc, Self::Rbfq, Self::Bc]
            .into_iter()
            .find(|a| a.name() == s)
            .ok_or_else(|| Error::UnknownLearner { name: s.to_owned() })
    }
}

/// The learner `config` asks for, for the actions of `data`, initialised from `config.seed`.
pub fn build(
    config: &TrainConfig,
    data: &OfflineData,
    device: Device,
) -> Result<Box<dyn Learner>, Error> {
    let c = config;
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
