//! The exported policy of a run: `policy.safetensors` + `policy.json`, from the learner's policy
//! network, the dataset's observation normalisation and action scaling.

use std::path::Path;

use crate::config::TrainConfig;
use crate::data::OfflineData;
use crate::error::Error;
use crate::learner::Learner;
use crate::policy::{self, ObservationSpec, PolicyJson};

/// Writes the learner's policy (policy.safetensors + policy.json) into `dir`.
pub fn export_policy(
    learner: &dyn Learner,
    data: &OfflineData,
    config: &TrainConfig,
    dir: &Path,
) -> Result<(), Error> {
    let (vs, trunk, output) = learner.policy();
    let weights: Vec<(String, tch::Tensor)> = vs.variables().into_iter().collect();
    let json = PolicyJson {
        format: policy::FORMAT.into(),
        algorithm: config.algorithm.name().to_owned(),
        observation: ObservationSpec {
            columns: config.observation.clone(),
            dim: data.obs_dim,
            normalizer: data.normalizer.clone(),
        },
        action: data.action.clone(),
        network: policy::Network { trunk, output },
        semantics: semantics(config)?,
    };
    policy::export(dir, &json, &weights)
}

/// What the actions mean on the robot, as `action_semantics` names it.
pub(crate) fn semantics(config: &TrainConfig) -> Result<Option<serde_json::Value>, Error> {
    match config.action_semantics.as_deref() {
        None => Ok(None),
        Some("retrieval-hybrid" | "seed000-hybrid") => Ok(Some(policy::retrieval_hybrid())),
        Some(other) => Err(Error::UnknownSemantics { name: other.to_owned() }),
    }
}
