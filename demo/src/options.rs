//! How big a demo to run: the full run and the quick one for CI.

use std::path::{Path, PathBuf};

use serde::Serialize;

/// How big a demo to run.
#[derive(Clone, Debug, Serialize)]
pub struct DemoOptions {
    pub out: PathBuf,
    pub seed: u64,
    /// Recorded episodes per object set.
    pub episodes_per_set: usize,
    /// The behaviour's chance of a random decision.
    pub epsilon: f64,
    /// σ of the Gaussian noise on the behaviour's other decisions.
    pub noise: f64,
    pub sac_steps: u64,
    pub cql_steps: u64,
    pub fqe_steps: u64,
    pub hidden: Vec<i64>,
    /// Evaluation trials per object (the paper's 5).
    pub trials: usize,
    /// The ablations of IV-C and IV-D.
    pub ablations: bool,
    /// Online SAC steps of each curriculum-ablation run.
    pub online_steps: u64,
    pub affordance: bool,
    pub affordance_objects: usize,
    pub affordance_folds: usize,
    pub affordance_epochs: usize,
}

impl DemoOptions {
    /// The default run, sized for two CPU cores (measured: docs/benchmarks.md).
    pub fn full(out: &Path) -> Self {
        Self {
            out: out.to_owned(),
            seed: 0,
            episodes_per_set: 40,
            epsilon: 0.1,
            noise: 0.3,
            sac_steps: 10_000,
            cql_steps: 10_000,
            fqe_steps: 2_000,
            // The seed's networks are 256-256; at that size SAC+CQL gets too few steps in the
            // demo's budget and retrieves fewer unseen objects than 64-64 does with more steps
            // (measured: docs/benchmarks.md).
            hidden: vec![64, 64],
            trials: 5,
            ablations: false,
            online_steps: 3_000,
            affordance: true,
            affordance_objects: 10,
            affordance_folds: 5,
            affordance_epochs: 20,
        }
    }

    /// The same steps, small, for CI.
    pub fn quick(out: &Path) -> Self {
        Self {
            episodes_per_set: 6,
            sac_steps: 300,
            cql_steps: 100,
            fqe_steps: 100,
            hidden: vec![64, 64],
            trials: 1,
            online_steps: 300,
            affordance_objects: 4,
            affordance_folds: 2,
            affordance_epochs: 2,
            ..Self::full(out)
        }
    }
}
