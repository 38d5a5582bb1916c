//! What the demo measured: each object set's recording and dataset, the trained policies, their
//! evaluations and the ablations, gathered in the [`DemoReport`].

use std::path::PathBuf;

use serde::Serialize;

use crate::options::DemoOptions;

/// One object set's recording and dataset.
#[derive(Clone, Debug, Serialize)]
pub struct SetResult {
    pub name: String,
    pub objects: String,
    pub recording: PathBuf,
    pub episodes: usize,
    pub messages: u64,
    pub behaviour_goal_rate: f64,
    pub dataset: PathBuf,
    pub frames: u64,
}

#[derive(Clone, Debug, Serialize)]
pub struct TrainedPolicy {
    pub name: String,
    pub run: PathBuf,
    pub steps: u64,
    pub seconds: f64,
    pub fqe: Option<f64>,
    /// Its critic's value of the held-out episodes' first states, Q(s₀, π(s₀)).
    pub initial_value: Option<f64>,
    /// The data's own discounted return from those states.
    pub data_return: f64,
}

/// Successes of one policy on one object.
#[derive(Clone, Debug, Serialize)]
pub struct Trials {
    pub object: u8,
    pub successes: usize,
    pub trials: usize,
    pub mean_advance_mm: f64,
}

#[derive(Clone, Debug, Serialize)]
pub struct Evaluation {
    pub policy: String,
    pub per_object: Vec<Trials>,
    /// What it did, over every trial: decisions, the share that ran the backward adjustment,
    /// the mean a_x of the others (the heuristic advances at 0.8).
    pub decisions: usize,
    pub adjustment_share: f64,
    pub mean_a_x: f64,
}

impl Evaluation {
    /// Success rate over objects `ids`.
    pub fn rate(&self, ids: std::ops::RangeInclusive<u8>) -> f64 {
        let (s, n) = self
            .per_object
            .iter()
            .filter(|t| ids.contains(&t.object))
            .fold((0, 0), |(s, n), t| (s + t.successes, n + t.trials));
        s as f64 / n.max(1) as f64
    }
}

#[derive(Clone, Debug, Serialize)]
pub struct CurriculumAblation {
    pub goal: String,
    pub env_steps: u64,
    /// Environment steps until the first episode that reached its goal.
    pub first_goal_at: Option<u64>,
}

#[derive(Debug, Serialize)]
pub struct DemoReport {
    pub options: DemoOptions,
    pub sets: Vec<SetResult>,
    pub merged: PathBuf,
    pub policies: Vec<TrainedPolicy>,
    pub evaluations: Vec<Evaluation>,
    pub ablation_no_primitive: Option<Evaluation>,
    pub ablation_curriculum: Vec<CurriculumAblation>,
    pub affordance_markdown: Option<String>,
    pub report: PathBuf,
    pub seconds: f64,
}
