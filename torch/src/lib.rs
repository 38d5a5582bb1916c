//! taxel-torch: the libtorch plumbing every network of taxel shares: which device to run on, how
//! many threads, a seeded lock on libtorch's generator, MLP and convolution blocks, an Adam whose state can be
//! checkpointed, and the run folder (config, metrics.csv, checkpoints, curve plots) that learners
//! write.
//!
//! ```no_run
//! use taxel_torch::mlp::{Activation, Mlp, MlpSpec};
//! use taxel_torch::{Adam, DeviceChoice};
//! use tch::nn::{Module, VarStore};
//! use tch::{Kind, Reduction, Tensor};
//!
//! let device = "auto".parse::<DeviceChoice>()?.resolve()?;
//! let _seeded = taxel_torch::seeded(0);
//! let vs = VarStore::new(device);
//! let spec = MlpSpec {
//!     sizes: vec![4, 64, 1],
//!     hidden_activation: Activation::Relu,
//!     output_activation: Activation::Identity,
//! };
//! let net = Mlp::new(&vs.root(), spec);
//! let mut adam = Adam::new(&vs, 1e-3);
//! let x = Tensor::randn([32, 4], (Kind::Float, device));
//! let y = Tensor::zeros([32, 1], (Kind::Float, device));
//! adam.minimize(&net.forward(&x).mse_loss(&y, Reduction::Mean));
//! # Ok::<(), taxel_torch::Error>(())
//! ```

mod error;
mod process;
pub mod device;
pub mod threads;
// Networks and their training.
pub mod mlp;
pub mod conv;
pub mod adam;
pub mod checkpoint;
// The run folder.
pub mod curves;
pub mod run;

pub use adam::Adam;
pub use device::DeviceChoice;
pub use error::Error;
pub use process::{keep_freed_memory, seeded};
pub use threads::{follow_free_cores, set_threads, ThreadUse, Threads};
