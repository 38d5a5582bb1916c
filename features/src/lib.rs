//! taxel-features: the hand-made tactile encodings of the seed papers, computed identically
//! offline (over a dataset) and online (frame by frame), and the seeds' reward presets with their
//! curricula, applicable to any dataset. No libtorch: the learned encodings (seed 001's
//! autoencoder) are taxel-encoders'.
//!
//! ```no_run
//! use std::path::Path;
//! use taxel_datasets::Dataset;
//! use taxel_features::pipeline::{apply, PipelineSpec};
//!
//! let path = Path::new("pipeline.toml");
//! let text = std::fs::read_to_string(path).map_err(|e| taxel_features::Error::io(path, e))?;
//! let ds = Dataset::open(Path::new("out/datasets/focused"))?;
//! let (written, _fitted) = apply(PipelineSpec::from_toml(&text, path)?, &ds, Path::new("out/z"))?;
//! println!("{} frames with the pipeline's columns", written.frames);
//! # Ok::<(), taxel_features::Error>(())
//! ```

mod error;
// The encodings, each online and offline.
pub mod xela;
pub mod slip;
pub mod temporal;
pub mod modality;
pub mod retrieval_state;
// Encodings over a dataset, and rewards.
pub mod pipeline;
pub mod reward;

pub use error::Error;
