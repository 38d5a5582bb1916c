//! taxel-features: the tactile encodings of the seed papers, computed identically offline (over a
//! dataset) and online (frame by frame), and the shared libtorch plumbing (devices, MLPs).

pub mod autoencoder;
pub mod error;
pub mod mlp;
pub mod latent_plot;
pub mod modality;
pub mod pipeline;
pub mod seed000;
pub mod slip;
pub mod temporal;
pub mod torch;
pub mod xela;

pub use error::Error;
