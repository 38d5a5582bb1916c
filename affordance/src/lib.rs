//! taxel-affordance: seed 003's visuo-tactile affordances. Exploration datasets and their
//! generator (a test bed of the paper's setting), the attention-guided networks tAGN, AGN and
//! DAP, AUROC as the Mann–Whitney statistic, five-fold cross-validation under the "seen" and
//! "unseen" protocols, and the DQN-guided search for a manipulation point.
//!
//! ```no_run
//! use std::path::Path;
//! use taxel_affordance::cv::{cross_validate, CvOptions, Predictor, Protocol};
//! use taxel_affordance::nets::Model;
//! use taxel_affordance::synth::{synth, SynthOptions};
//! use taxel_affordance::train::TrainOptions;
//!
//! let data = Path::new("out/affordance/explorations");
//! synth(data, &SynthOptions::default())?;
//! let ds = taxel_datasets::Dataset::open(data)?;
//! let models = vec![Predictor::Network(Model::Tagn), Predictor::Network(Model::Dap)];
//! let explorations = vec![1, 5];
//! let train = TrainOptions::default();
//! let cv = CvOptions { models, explorations, folds: 5, protocol: Protocol::Seen, seed: 0, train };
//! let run = Path::new("out/affordance/cv");
//! let report = cross_validate(&ds, &cv, run, tch::Device::Cpu, &mut |_, _, _| {})?;
//! println!("{}", report.markdown);
//! # Ok::<(), taxel_affordance::Error>(())
//! ```

mod error;
// Exploration datasets: their frames, their import from trials and their generator.
mod image;
pub mod exploration;
pub mod import;
pub mod synth;
// AUROC, over scores or a table of them.
pub mod auroc;
pub mod table;
// The networks, their training, the non-neural references and cross-validation.
pub mod nets;
pub mod train;
pub mod reference;
mod plots;
pub mod cv;
// The search for a manipulation point.
pub mod search;

pub use error::Error;
