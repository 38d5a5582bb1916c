use std::path::PathBuf;

use arrow::datatypes::DataType;
use taxel_datasets::ImageError;

use crate::auroc::AurocError;

#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error(transparent)]
    Dataset(#[from] taxel_datasets::Error),
    /// Staged outputs: the target exists, or the output cannot be written.
    #[error(transparent)]
    Storage(#[from] taxel_storage::Error),
    #[error(transparent)]
    Network(#[from] taxel_torch::Error),
    /// A picture that could not be drawn or written.
    #[error(transparent)]
    Plot(#[from] taxel_plot::Error),
    #[error(transparent)]
    Offline(#[from] taxel_offline_rl::Error),
    #[error(transparent)]
    Auroc(#[from] AurocError),
    #[error("{dataset} is not from `taxel affordance synth` (its meta/taxel.json has no synth options): the search explores the test bed's objects")]
    NotSynthetic { dataset: PathBuf },
    #[error(
        "a search budget of {budget} leaves nothing to search after the first try (at least 2)"
    )]
    Budget { budget: usize },
    #[error(
        "{dataset}: no object where a {affordance} succeeds anywhere, in training or held out"
    )]
    NothingToSearch { dataset: PathBuf, affordance: &'static str },
    #[error("{dataset}: column {column} does not hold {expected}")]
    Column { dataset: PathBuf, column: String, expected: &'static str },
    #[error("{dataset}: {column} row {row}: {problem}")]
    Image { dataset: PathBuf, column: String, row: usize, problem: taxel_datasets::ImageError },
    #[error("{dataset}: episode {episode} frame {frame}: action_type {found:?} is not grasp, push_translate, push_cw or push_ccw")]
    ActionType { dataset: PathBuf, episode: u64, frame: usize, found: String },
    #[error("{setting} = {value}: expected {expected}")]
    Setting { setting: &'static str, value: String, expected: &'static str },
    #[error("training diverged at epoch {epoch}: the loss is {loss}")]
    Diverged { epoch: usize, loss: f64 },
    #[error("no protocol {name:?} (seen, unseen)")]
    Protocol { name: String },
    #[error("no model {name:?} (tagn, agn, dap; in cv also knn-vision, knn-touch)")]
    UnknownModel { name: String },
    #[error("trial {trial}: {field}: {problem}")]
    Trial { trial: PathBuf, field: String, problem: TrialProblem },
    #[error("{dir} holds no trial folders")]
    NoTrials { dir: PathBuf },
    #[error("{path}: {problem}")]
    Table { path: PathBuf, problem: TableProblem },
}

/// What is wrong with one field of a trial.
#[derive(Debug, thiserror::Error)]
pub enum TrialProblem {
    #[error("missing")]
    Missing,
    #[error("expected {expected}, found {found}")]
    Type { expected: &'static str, found: String },
    #[error("{found} values, expected {expected}")]
    Length { found: usize, expected: usize },
    #[error("{0:?} is not an action (grasp, push_translate, push_cw, push_ccw)")]
    Action(String),
    #[error("not JSON: {0}")]
    Json(String),
    #[error("{0}")]
    Csv(String),
    #[error(transparent)]
    Image(ImageError),
    #[error("cannot be read: {0}")]
    Io(std::io::Error),
}

/// What is wrong with a table of scores.
#[derive(Debug, thiserror::Error)]
pub enum TableProblem {
    #[error("not a table taxel reads: {0}")]
    Read(String),
    #[error("no column {column:?}; columns are {columns:?}")]
    NoColumn { column: String, columns: Vec<String> },
    #[error("column {column} is {dtype}, not numbers")]
    NotNumbers { column: String, dtype: DataType },
    #[error("column {column}: row {row} is {value}, not a label (true/false or 1/0)")]
    Label { column: String, row: usize, value: String },
    #[error("column {column} has a null in row {row}")]
    Null { column: String, row: usize },
}
