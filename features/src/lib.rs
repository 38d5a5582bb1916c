//! taxel-features: the tactile encodings of the seed papers, computed identically offline (over a
//! dataset) and online (frame by frame), the seed-001 autoencoder, and the seeds' reward presets
//! with their curricula, applicable to any dataset.

pub mod autoencoder;
pub mod error;
pub mod latent_plot;
pub mod modality;
pub mod pipeline;
pub mod reward;
pub mod retrieval_state;
pub mod slip;
pub mod temporal;
pub mod xela;

pub use error::Error;
