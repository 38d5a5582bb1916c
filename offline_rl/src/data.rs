//! The learner's view of a dataset: transitions with normalised observations, actions in the
//! learner's units (indices, or [-1, 1] per dimension), a seeded split into training and held-out
//! episodes, and minibatches as tensors.

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use taxel_datasets::transitions::Transitions;
use taxel_datasets::{Dataset, Dtype};
use taxel_env::ActionSpace;
use tch::{Device, Tensor};

use crate::error::Error;

/// Observation normalisation, from the dataset's stats: (x − mean) / std.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Normalizer {
    pub mean: Vec<f32>,
    pub std: Vec<f32>,
}

impl Normalizer {
    pub fn apply(&self, x: &[f32], out: &mut [f32]) {
        for (i, (o, v)) in out.iter_mut().zip(x).enumerate() {
            *o = (v - self.mean[i]) / self.std[i];
        }
    }
}

/// What the actions are, and how the learner's units map to the dataset's.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase", tag = "kind")]
pub enum ActionKind {
    /// One index per head (seed 003: 8 directions and 5 step sizes), stored as integers.
    Discrete { heads: Vec<usize> },
    /// The learner acts in [-1, 1]; the dataset's action is low + (a + 1) / 2 · (high − low).
    Continuous { low: Vec<f32>, high: Vec<f32> },
}

impl ActionKind {
    pub fn width(&self) -> usize {
        match self {
            Self::Discrete { heads } => heads.len(),
            Self::Continuous { low, .. } => low.len(),
        }
    }

    /// Dataset units → learner units.
    pub fn to_learner(&self, a: &[f32], out: &mut [f32]) {
        match self {
            Self::Discrete { .. } => out.copy_from_slice(a),
            Self::Continuous { low, high } => {
                for i in 0..a.len() {
                    out[i] = (2.0 * (a[i] - low[i]) / (high[i] - low[i]) - 1.0).clamp(-1.0, 1.0);
                }
            }
        }
    }

    /// What the actions are, in words, for errors.
    pub fn describe(&self) -> String {
        match self {
            Self::Discrete { heads } => format!("discrete ({heads:?} choices)"),
            Self::Continuous { low, .. } => format!("continuous ({} values)", low.len()),
        }
    }

    /// The learner's view of an environment's action space.
    pub fn of_space(space: &ActionSpace) -> Self {
        match space {
            ActionSpace::Box { low, high } => {
                Self::Continuous { low: low.clone(), high: high.clone() }
            }
            discrete => Self::Discrete { heads: discrete.factors().unwrap_or_default() },
        }
    }

    /// Learner units → dataset (environment) units.
    pub fn to_env(&self, a: &[f32]) -> Vec<f32> {
        match self {
            Self::Discrete { .. } => a.to_vec(),
            Self::Continuous { low, high } => a
                .iter()
                .enumerate()
                .map(|(i, &x)| low[i] + (x.clamp(-1.0, 1.0) + 1.0) / 2.0 * (high[i] - low[i]))
                .collect(),
        }
    }
}

/// Which columns a learner reads.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Columns {
    pub observation: Vec<String>,
    pub action: String,
}

impl Default for Columns {
    fn default() -> Self {
        Self { observation: vec!["observation.state".into()], action: "action".into() }
    }
}

pub struct OfflineData {
    pub transitions: Transitions,
    pub normalizer: Normalizer,
    pub action: ActionKind,
    /// Indices into `transitions.starts`.
    pub train: Vec<u32>,
    pub holdout: Vec<u32>,
    /// First frames of the held-out episodes (initial states).
    pub holdout_initial: Vec<u32>,
    pub obs_dim: usize,
}

/// A minibatch on the training device.
pub struct TensorBatch {
    pub obs: Tensor,
    pub action: Tensor,
    pub reward: Tensor,
    pub next_obs: Tensor,
    pub done: Tensor,
}

impl OfflineData {
    /// Loads `ds`: `holdout` is the fraction of episodes kept out of training (seeded by `seed`);
    /// `action` overrides what the dataset says of its actions.
    pub fn load(
        ds: &Dataset,
        columns: &Columns,
        action: Option<ActionKind>,
        holdout: f64,
        seed: u64,
    ) -> Result<Self, Error> {
        let cols: Vec<&str> = columns.observation.iter().map(String::as_str).collect();
        let transitions = Transitions::load(ds, &cols, &columns.action)?;
        if transitions.is_empty() {
            return Err(Error::NoTransitions { dataset: ds.root.clone() });
        }
        let normalizer = normalizer(ds, &cols, transitions.obs.width)?;
        let action = match action {
            Some(a) => a,
            None => infer_action(ds, &columns.action, &transitions)?,
        };
        if action.width() != transitions.action.width {
            return Err(Error::ActionWidth {
                column: columns.action.clone(),
                width: transitions.action.width,
                settings: action.width(),
            });
        }
        // Held-out episodes, drawn without replacement.
        let n_ep = ds.episodes.len();
        let n_hold = ((n_ep as f64 * holdout).round() as usize).min(n_ep.saturating_sub(1));
        let mut order: Vec<usize> = (0..n_ep).collect();
        let mut rng = <ChaCha8Rng as rand::SeedableRng>::seed_from_u64(seed ^ 0x005E_ED0F_4E1D);
        for i in (1..n_ep).rev() {
            order.swap(i, rng.random_range(0..=i));
        }
        let mut held = vec![false; n_ep];
        order[..n_hold].iter().for_each(|&e| held[e] = true);
        let mut frame_episode = vec![0u32; transitions.obs.rows];
        for (e, ep) in ds.episodes.iter().enumerate() {
            frame_episode[ep.from as usize..ep.to as usize].iter_mut().for_each(|x| *x = e as u32);
        }
        let (mut train, mut holdout_idx) = (Vec::new(), Vec::new());
        for (k, &s) in transitions.starts.iter().enumerate() {
            if held[frame_episode[s as usize] as usize] {
                holdout_idx.push(k as u32)
            } else {
                train.push(k as u32)
            }
        }
        let holdout_initial = ds
            .episodes
            .iter()
            .enumerate()
            .filter(|(e, _)| held[*e])
            .map(|(_, ep)| ep.from as u32)
            .collect();
        let obs_dim = transitions.obs.width;
        Ok(Self {
            transitions,
            normalizer,
            action,
            train,
            holdout: holdout_idx,
            holdout_initial,
            obs_dim,
        })
    }

    /// Normalised observations of `frames`, row-major.
    pub fn observations(&self, frames: &[u32], device: Device) -> Tensor {
        let d = self.obs_dim;
        let mut buf = vec![0f32; frames.len() * d];
        for (i, &f) in frames.iter().enumerate() {
            self.normalizer
                .apply(self.transitions.obs.row(f as usize), &mut buf[i * d..(i + 1) * d]);
        }
        Tensor::from_slice(&buf).view([frames.len() as i64, d as i64]).to_device(device)
    }

    /// Transitions `picks` (indices into `starts`) as tensors.
    pub fn batch(&self, picks: &[u32], device: Device) -> TensorBatch {
        let t = &self.transitions;
        let (d, aw, b) = (self.obs_dim, t.action.width, picks.len());
        let (mut obs, mut next, mut act) =
            (vec![0f32; b * d], vec![0f32; b * d], vec![0f32; b * aw]);
        let (mut rew, mut done) = (vec![0f32; b], vec![0f32; b]);
        for (i, &k) in picks.iter().enumerate() {
            let (s, n) = (t.starts[k as usize] as usize, t.next[k as usize] as usize);
            self.normalizer.apply(t.obs.row(s), &mut obs[i * d..(i + 1) * d]);
            self.normalizer.apply(t.obs.row(n), &mut next[i * d..(i + 1) * d]);
            self.action.to_learner(t.action.row(s), &mut act[i * aw..(i + 1) * aw]);
            rew[i] = t.reward[s];
            done[i] = if t.done[s] { 1.0 } else { 0.0 };
        }
        let m = |v: &[f32], w: usize| {
            Tensor::from_slice(v).view([b as i64, w as i64]).to_device(device)
        };
        TensorBatch {
            obs: m(&obs, d),
            action: m(&act, aw),
            reward: m(&rew, 1),
            next_obs: m(&next, d),
            done: m(&done, 1),
        }
    }

    /// A uniform minibatch (with replacement) of training transitions.
    pub fn sample(&self, rng: &mut ChaCha8Rng, size: usize, device: Device) -> TensorBatch {
        let picks: Vec<u32> =
            (0..size).map(|_| self.train[rng.random_range(0..self.train.len())]).collect();
        self.batch(&picks, device)
    }
}

fn normalizer(ds: &Dataset, cols: &[&str], width: usize) -> Result<Normalizer, Error> {
    let stats = ds.stats()?;
    let (mut mean, mut std) = (Vec::with_capacity(width), Vec::with_capacity(width));
    for c in cols {
        let (column, range) = ds.column_part(c)?;
        let s = stats.iter().find(|(n, _)| n == column).map(|(_, s)| s).ok_or_else(|| {
            Error::NoStats { dataset: ds.root.clone(), column: column.to_owned() }
        })?;
        let (m, sd) = (s.mean.get(range.clone()), s.std.get(range));
        let (Some(m), Some(sd)) = (m, sd) else {
            return Err(Error::StatsWidth {
                dataset: ds.root.clone(),
                stats: s.mean.len(),
                frames: width,
            });
        };
        mean.extend(m.iter().map(|&m| m as f32));
        // A constant feature is centred, not scaled.
        std.extend(sd.iter().map(|&v| if v > 1e-8 { v as f32 } else { 1.0 }));
    }
    if mean.len() != width {
        return Err(Error::StatsWidth {
            dataset: ds.root.clone(),
            stats: mean.len(),
            frames: width,
        });
    }
    Ok(Normalizer { mean, std })
}

/// Integer actions are discrete (heads sized by the largest index, or by the `action_space` a
/// `taxel collect` dataset records); float actions are continuous within the recorded space, else
/// within the data's range.
fn infer_action(ds: &Dataset, column: &str, t: &Transitions) -> Result<ActionKind, Error> {
    let feature = ds.info.feature(column).ok_or_else(|| ds.no_such_column(column))?;
    let recorded = ds
        .provenance()
        .and_then(|p| p.get("action_space").cloned())
        .and_then(|v| serde_json::from_value::<ActionSpace>(v).ok());
    let w = t.action.width;
    match feature.dtype {
        Dtype::Int64 | Dtype::Int32 | Dtype::Bool => {
            match recorded {
                Some(ActionSpace::Discrete { n }) => {
                    return Ok(ActionKind::Discrete { heads: vec![n; w] })
                }
                Some(ActionSpace::Factorised { factors }) if factors.len() == w => {
                    return Ok(ActionKind::Discrete { heads: factors })
                }
                _ => {}
            }
            let mut heads = vec![1usize; w];
            for r in 0..t.action.rows {
                for (j, &a) in t.action.row(r).iter().enumerate() {
                    if a < 0.0 {
                        return Err(Error::NegativeAction {
                            column: column.to_owned(),
                            value: a,
                            frame: r,
                        });
                    }
                    heads[j] = heads[j].max(a as usize + 1);
                }
            }
            Ok(ActionKind::Discrete { heads })
        }
        _ => {
            if let Some(ActionSpace::Box { low, high }) = recorded {
                return Ok(ActionKind::Continuous { low, high });
            }
            let (mut low, mut high) = (vec![f32::INFINITY; w], vec![f32::NEG_INFINITY; w]);
            for r in 0..t.action.rows {
                for (j, &a) in t.action.row(r).iter().enumerate() {
                    low[j] = low[j].min(a);
                    high[j] = high[j].max(a);
                }
            }
            for j in 0..w {
                if high[j] <= low[j] {
                    high[j] = low[j] + 1.0;
                }
            }
            Ok(ActionKind::Continuous { low, high })
        }
    }
}
