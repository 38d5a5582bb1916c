#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error(transparent)]
    Record(#[from] taxel_sim::record::Error),
    #[error(transparent)]
    Env(#[from] taxel_env::Error),
    #[error(transparent)]
    Ingest(#[from] taxel_ingest::Error),
    #[error(transparent)]
    Build(#[from] taxel_align::Error),
    #[error("the bundled build spec: {0}")]
    Spec(#[from] toml::de::Error),
    #[error(transparent)]
    Dataset(#[from] taxel_datasets::Error),
    /// Staged outputs: the target exists, or the output cannot be written.
    #[error(transparent)]
    Storage(#[from] taxel_storage::Error),
    #[error(transparent)]
    Learner(#[from] taxel_offline_rl::Error),
    #[error(transparent)]
    Affordance(#[from] taxel_affordance::Error),
    #[error(transparent)]
    Plot(#[from] taxel_plot::Error),
}
