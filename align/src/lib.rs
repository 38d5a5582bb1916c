//! taxel-align: topic tables (or recordings, ingested on the fly) into a dataset with one row per
//! control step, from a declarative spec: features resampled onto the output clock without
//! look-ahead unless asked, the action aligned, episodes cut at markers, gaps or files, rewards
//! from the seeds' presets, and terminal/truncation rules. Topics are read a batch at a time
//! through cursors that only move forward, so memory is bounded by the batch, not the recording.
//!
//! ```no_run
//! use std::path::{Path, PathBuf};
//! use taxel_align::spec::BuildSpec;
//! use taxel_ingest::ingest::IngestOptions;
//!
//! let spec = BuildSpec::read(Path::new("examples/retrieval_build.toml"))?;
//! let ingest = IngestOptions { topics: None, recover: false, jobs: 2, msg_path: None };
//! let inputs = [PathBuf::from("run.mcap")];
//! let built = taxel_align::build(&spec, &inputs, Path::new("out/datasets/run"), &ingest)?;
//! println!("{} episodes, {} frames", built.episodes.len(), built.written.frames);
//! # Ok::<(), taxel_align::Error>(())
//! ```

// Field paths into messages, whose errors `Error` names.
mod path;
mod error;
pub mod spec;
// Reading the inputs: forward-only cursors, resampled series.
mod source_encoder;
mod input;
mod series;
// Episodes, their done flags and rewards, and the dataset they make.
mod episodes;
mod done;
mod dataset;

pub use dataset::{build, Built, EpisodeReport};
pub use error::{Error, MarkerProblem, Staleness};
pub use path::{PathError, PathProblem, SyntaxError};
