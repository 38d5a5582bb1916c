//! The exported policy: `policy.safetensors` (the weights, by name) and `policy.json`
//! (architecture, observation normalisation, action scaling), enough to rebuild it in PyTorch.
//! [`ExportedPolicy`] runs it from those two files alone, as the README's PyTorch snippet does,
//! and [`PolicyInEnv`] in any environment whose observation parts its columns name.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use taxel_datasets::columns::ColumnPart;
use taxel_env::{Action, ActionSpace, Env, ObservationView, PartPick};
use taxel_storage::{Existing, Staged};
use tch::{Device, Kind, Tensor};

use crate::data::{ActionKind, Normalizer};
use crate::error::Error;
use crate::nets::{Layer, Output};

pub const FORMAT: &str = "taxel-policy/1";

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PolicyJson {
    pub format: String,
    pub algorithm: String,
    pub observation: ObservationSpec,
    pub action: ActionKind,
    pub network: Network,
    /// What the actions mean on the robot (seed 000's hybrid move/primitive action).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub semantics: Option<serde_json::Value>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ObservationSpec {
    pub columns: Vec<String>,
    pub dim: usize,
    #[serde(flatten)]
    pub normalizer: Normalizer,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Network {
    pub trunk: Vec<Layer>,
    pub output: Output,
}

/// Seed 000's hybrid action a = [a_x, a_y, a_p] ∈ [-1, 1]³: a_p > 0 runs the backward-adjust
/// primitive over a_p · 30 mm, else the end effector moves by (a_x · 0.5 mm, a_y · 0.2 mm).
pub fn retrieval_hybrid() -> serde_json::Value {
    serde_json::json!({
        "name": "retrieval-hybrid",
        "components": ["a_x", "a_y", "a_p"],
        "rule": "a_p > 0: backward-adjust primitive of distance a_p * primitive_mm; else move (a_x * move_mm[0], a_y * move_mm[1])",
        "primitive_mm": 30.0,
        "move_mm": [0.5, 0.2]
    })
}

/// Writes the policy files into `dir` (each staged, then renamed).
pub fn export(dir: &Path, json: &PolicyJson, weights: &[(String, Tensor)]) -> Result<(), Error> {
    let staged = Staged::file(&dir.join("policy.safetensors"), Existing::Replace)?;
    let cpu: Vec<(String, Tensor)> =
        weights.iter().map(|(n, t)| (n.clone(), t.to_device(Device::Cpu))).collect();
    Tensor::write_safetensors(&cpu, staged.path())
        .map_err(|e| Error::torch(format!("writing {}", staged.target().display()), e))?;
    staged.commit()?;
    let text = serde_json::to_string_pretty(json).expect("serialisable");
    taxel_storage::write_file(&dir.join("policy.json"), text.as_bytes())?;
    Ok(())
}

/// A policy rebuilt from `policy.json` and `policy.safetensors`.
pub struct ExportedPolicy {
    pub json: PolicyJson,
    dir: PathBuf,
    weights: Vec<(String, Tensor)>,
}

impl ExportedPolicy {
    pub fn load(dir: &Path) -> Result<Self, Error> {
        let jp = dir.join("policy.json");
        let text = std::fs::read_to_string(&jp).map_err(|e| Error::io(&jp, e))?;
        let json: PolicyJson = serde_json::from_str(&text)
            .map_err(|source| Error::PolicyJson { path: jp.clone(), source })?;
        if json.format != FORMAT {
            return Err(Error::PolicyFormat { path: jp, format: json.format, expected: FORMAT });
        }
        let wp = dir.join("policy.safetensors");
        let weights = Tensor::read_safetensors(&wp)
            .map_err(|e| Error::torch(format!("reading {}", wp.display()), e))?;
        if matches!(
            (&json.network.output, &json.action),
            (Output::Tanh { .. }, ActionKind::Discrete { .. })
        ) {
            return Err(Error::TanhDiscrete { path: jp });
        }
        let p = Self { json, dir: dir.to_owned(), weights };
        for l in p.json.network.trunk.iter().chain(p.output_layers()) {
            p.weight(&l.weight)?;
            p.weight(&l.bias)?;
        }
        if let Output::Rbf { centres, weights, sigmas, .. } = &p.json.network.output {
            for name in [centres, weights, sigmas] {
                p.weight(name)?;
            }
        }
        Ok(p)
    }

    fn output_layers(&self) -> Vec<&Layer> {
        match &self.json.network.output {
            Output::Q { heads, value } => heads.iter().chain(value.iter()).collect(),
            Output::Tanh { mean } => vec![mean],
            Output::Rbf { .. } => vec![],
        }
    }

    fn weight(&self, name: &str) -> Result<&Tensor, Error> {
        self.weights.iter().find(|(n, _)| n == name).map(|(_, t)| t).ok_or_else(|| {
            Error::MissingTensor {
                path: self.dir.join("policy.safetensors"),
                name: name.to_owned(),
            }
        })
    }

    fn layer(&self, x: &Tensor, l: &Layer) -> Tensor {
        let y = x.matmul(&self.weight(&l.weight).expect("checked at load").tr())
            + self.weight(&l.bias).expect("checked at load");
        l.activation.apply(y)
    }

    /// Actions in dataset (environment) units for observations in dataset units, [B, dim].
    pub fn act(&self, obs: &Tensor) -> Tensor {
        tch::no_grad(|| {
            let n = &self.json.observation.normalizer;
            let mut x = (obs.to_kind(Kind::Float) - Tensor::from_slice(&n.mean))
                / Tensor::from_slice(&n.std);
            for l in &self.json.network.trunk {
                x = self.layer(&x, l);
            }
            match (&self.json.network.output, &self.json.action) {
                (Output::Q { heads, value }, _) => {
                    let v = value.as_ref().map(|v| self.layer(&x, v));
                    let greedy: Vec<Tensor> = heads
                        .iter()
                        .map(|h| {
                            let a = self.layer(&x, h);
                            let q = match &v {
                                Some(v) => v + &a - a.mean_dim(1, true, Kind::Float),
                                None => a,
                            };
                            q.argmax(1, true)
                        })
                        .collect();
                    Tensor::cat(&greedy, 1).to_kind(Kind::Float)
                }
                (Output::Tanh { mean }, ActionKind::Continuous { low, high }) => {
                    let a = self.layer(&x, mean).tanh();
                    let (lo, hi) = (Tensor::from_slice(low), Tensor::from_slice(high));
                    &lo + (a + 1.0) / 2.0 * (hi - &lo)
                }
                (Output::Rbf { centres, weights, sigmas, actions }, _) => {
                    let (c, w, sigma) = (
                        self.weight(centres).expect("checked at load"),
                        self.weight(weights).expect("checked at load"),
                        self.weight(sigmas).expect("checked at load"),
                    );
                    let b = x.size()[0];
                    let n = *actions as i64;
                    let eye = Tensor::eye(n, (Kind::Float, Device::Cpu));
                    let v = Tensor::cat(
                        &[
                            x.unsqueeze(1).expand([b, n, x.size()[1]], false),
                            eye.unsqueeze(0).expand([b, n, n], false),
                        ],
                        2,
                    );
                    let phi = ((v.unsqueeze(2) - c.unsqueeze(0).unsqueeze(0))
                        .square()
                        .sum_dim_intlist(3, false, Kind::Float)
                        / -sigma.square())
                    .exp();
                    phi.matmul(&w.unsqueeze(1)).squeeze_dim(2).argmax(1, true).to_kind(Kind::Float)
                }
                (Output::Tanh { .. }, ActionKind::Discrete { .. }) => {
                    unreachable!("refused at load")
                }
            }
        })
    }

    /// One observation → one action, in environment units.
    pub fn act_one(&self, obs: &[f32]) -> Vec<f32> {
        let a = self.act(&Tensor::from_slice(obs).view([1, obs.len() as i64]));
        Vec::<f32>::try_from(a.flatten(0, -1)).expect("a float tensor")
    }

    /// The policy acting in `env`: its observation columns (`observation.<part>`) are gathered
    /// from the environment's parts of those names.
    pub fn in_env(self, env: &dyn Env) -> Result<PolicyInEnv, Error> {
        let space = env.observation_space();
        let picks = self
            .json
            .observation
            .columns
            .iter()
            .map(|c| {
                let name = c.strip_prefix("observation.").unwrap_or(c);
                match ColumnPart::parse(name) {
                    Some(p) => PartPick {
                        part: p.column.to_owned(),
                        values: Some((p.start, p.end)),
                        reduce: None,
                    },
                    None => PartPick { part: name.to_owned(), values: None, reduce: None },
                }
            })
            .collect::<Vec<_>>();
        let view = space.view(&picks)?;
        Ok(PolicyInEnv { policy: self, view, actions: env.action_space(), observation: Vec::new() })
    }
}

/// An exported policy acting in an environment (the `taxel_env::Policy` of `eval` and `collect`).
pub struct PolicyInEnv {
    policy: ExportedPolicy,
    view: ObservationView,
    actions: ActionSpace,
    observation: Vec<f32>,
}

impl taxel_env::Policy for PolicyInEnv {
    fn describe(&self) -> String {
        format!("policy ({}) of {}", self.policy.json.algorithm, self.policy.dir.display())
    }

    fn act(&mut self, observation: &[f32]) -> Result<Action, taxel_env::Error> {
        self.observation.clear();
        self.view.apply(observation, &mut self.observation)?;
        self.actions.from_values(&self.policy.act_one(&self.observation))
    }
}
