//! taxel-encoders: learned tactile encodings, the networks that the hand-made encodings of
//! `taxel-features` leave out so that those build without libtorch. Today that is seed 001's MLP
//! autoencoder (k → l → p → l → k, logistic), its goodness-of-fit report (eq. 14) and the picture
//! of its latent space (Fig. 9).
//!
//! ```no_run
//! use std::path::Path;
//! use taxel_encoders::{train_on_dataset, encode_dataset, AeConfig};
//!
//! let ds = taxel_datasets::Dataset::open(Path::new("xela"))?;
//! let ae = train_on_dataset(&ds, "observation.tactile", AeConfig::default(),
//!                           tch::Device::Cpu, Path::new("runs/ae"))?;
//! encode_dataset(&ae, &ds, Path::new("xela_latent"))?; // adds observation.latent
//! # Ok::<(), taxel_encoders::Error>(())
//! ```

mod autoencoder;
mod error;
mod latent_plot;

pub use autoencoder::{
    encode_dataset, report, train_on_dataset, AeConfig, AeMeta, AeReport, Autoencoder,
    TrainingRecord,
};
pub use error::Error;
