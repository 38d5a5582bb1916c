//! taxel-features: the tactile encodings of the seed papers, computed identically offline (over a
//! dataset) and online (frame by frame), and the shared libtorch plumbing (devices, MLPs).

pub mod error;
pub mod mlp;
pub mod torch;

pub use error::Error;
