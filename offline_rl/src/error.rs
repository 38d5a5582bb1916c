use std::path::PathBuf;

/// What went wrong training, evaluating or exporting: names the file, step or setting.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error(transparent)]
    Dataset(#[from] taxel_datasets::Error),
    /// Staged outputs: the target exists, or the output cannot be written.
    #[error(transparent)]
    Storage(#[from] taxel_storage::Error),
    #[error(transparent)]
    Env(#[from] taxel_env::Error),
    #[error(transparent)]
    Run(#[from] taxel_torch::Error),
    /// A loss or parameter became NaN or infinite; the last good checkpoint is kept.
    #[error("training diverged at step {step}: {what} is {value}; the last good checkpoint ({checkpoint}) is kept")]
    Diverged { step: u64, what: String, value: f64, checkpoint: String },
    #[error("no learner {name:?} (dqn, sac, cql, iql, td3bc, rbfq, bc)")]
    UnknownLearner { name: String },
    #[error("{name} = 0 in the training config; it must be at least 1")]
    ZeroSetting { name: &'static str },
    #[error(
        "hidden = {sizes:?} in the training config: at least one layer, each of at least one unit"
    )]
    Hidden { sizes: Vec<i64> },
    #[error("no dataset: pass --dataset D (or `dataset` in --config)")]
    NoDataset,
    #[error("{algorithm} does not learn {actions} actions (DQN and RBF-Q: discrete; SAC, IQL and TD3+BC: continuous; CQL and BC: both; RBF-Q: one head)")]
    Unsupported { algorithm: String, actions: String },
    #[error("unknown action_semantics {name:?} (retrieval-hybrid)")]
    UnknownSemantics { name: String },
    #[error("{run} exists already; pass --resume to continue it, or choose another --out")]
    RunExists { run: PathBuf },
    #[error("--seeds lists no seed")]
    NoSeeds,
    #[error("--seeds lists seed {seed} twice: each seed is one run")]
    RepeatedSeed { seed: u64 },
    #[error("{dataset}: no transitions to learn from")]
    NoTransitions { dataset: PathBuf },
    #[error("{column} has {width} values per frame, the action settings {settings}")]
    ActionWidth { column: String, width: usize, settings: usize },
    #[error("{dataset}: no statistics for {column} in meta/stats.json")]
    NoStats { dataset: PathBuf, column: String },
    #[error("{dataset}: the statistics hold {stats} observation values, the frames {frames}")]
    StatsWidth { dataset: PathBuf, stats: usize, frames: usize },
    #[error("{column}: a negative action index {value} in frame {frame}")]
    NegativeAction { column: String, value: f32, frame: usize },
    #[error("{path}: not a taxel policy")]
    PolicyJson {
        path: PathBuf,
        #[source]
        source: serde_json::Error,
    },
    #[error("{path}: not valid JSON")]
    Json {
        path: PathBuf,
        #[source]
        source: serde_json::Error,
    },
    #[error("{path}: format {format:?}, expected {expected:?}")]
    PolicyFormat { path: PathBuf, format: String, expected: &'static str },
    #[error("{path}: a tanh output needs continuous actions")]
    TanhDiscrete { path: PathBuf },
    #[error("{path}: no tensor {name}")]
    MissingTensor { path: PathBuf, name: String },
}

impl Error {
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Self::Dataset(taxel_datasets::Error::io(&path.into(), source))
    }

    pub fn torch(context: impl Into<String>, source: tch::TchError) -> Self {
        Self::Run(taxel_torch::Error::torch(context, source))
    }
}
