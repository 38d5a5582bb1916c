//! The learners by name (which one a run gets for its dataset's actions is
//! [`TrainConfig::learner`](crate::config::TrainConfig::learner)).

use serde::{Deserialize, Serialize};

use crate::error::Error;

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

    /// As papers write it, for titles.
    pub fn label(self) -> &'static str {
        match self {
            Self::Dqn => "DQN",
            Self::Sac => "SAC",
            Self::Cql => "CQL",
            Self::Iql => "IQL",
            Self::Td3bc => "TD3+BC",
            Self::Rbfq => "RBF-Q",
            Self::Bc => "BC",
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
