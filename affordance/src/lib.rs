//! taxel-affordance: seed 003's visuo-tactile affordances. Exploration datasets and their
//! generator (a test bed of the paper's setting), the attention-guided networks tAGN, AGN and
//! DAP, AUROC as the Mann–Whitney statistic, five-fold cross-validation under the "seen" and
//! "unseen" protocols, and the DQN-guided search for a manipulation point.

pub mod auroc;
pub mod cv;
pub mod exploration;
mod image;
pub mod import;
pub mod nets;
mod plots;
pub mod search;
pub mod synth;
pub mod table;
pub mod train;

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error(transparent)]
    Dataset(#[from] taxel_datasets::Error),
    #[error(transparent)]
    Network(#[from] taxel_torch::Error),
    #[error(transparent)]
    Offline(#[from] taxel_offline_rl::error::Error),
    #[error(transparent)]
    Auroc(#[from] auroc::AurocError),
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
    #[error("training diverged at epoch {epoch}: the loss is {loss}")]
    Diverged { epoch: usize, loss: f64 },
    #[error("no protocol {name:?} (seen, unseen)")]
    Protocol { name: String },
    #[error("no model {name:?} (tagn, agn, dap)")]
    UnknownModel { name: String },
    #[error("trial {trial}: {field}: {problem}")]
    Trial { trial: PathBuf, field: String, problem: import::TrialProblem },
    #[error("{dir} holds no trial folders")]
    NoTrials { dir: PathBuf },
    #[error("{path}: {problem}")]
    Table { path: PathBuf, problem: table::TableProblem },
}
