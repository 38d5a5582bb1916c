#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error(transparent)]
    Dataset(#[from] taxel_datasets::Error),
    #[error(transparent)]
    Network(#[from] taxel_torch::Error),
}
