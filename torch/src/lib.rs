//! taxel-torch: the libtorch plumbing every network of taxel shares: which device to run on, a
//! seeded lock on libtorch's generator, MLP and convolution blocks, an Adam whose state can be checkpointed, and
//! the run folder (config, metrics.csv, checkpoints, curve plots) that learners write.

pub mod adam;
pub mod checkpoint;
pub mod conv;
pub mod device;
pub mod mlp;
pub mod plot;
pub mod run;

use std::path::PathBuf;

pub use adam::Adam;
pub use device::DeviceChoice;

/// Seeds libtorch's generator and holds it until the guard drops, so that what is drawn inside
/// (network weights, shuffles) is the same for the same seed even when other threads of the
/// process (parallel tests) draw from libtorch too. Not reentrant: take it once per section.
pub fn seeded(seed: u64) -> std::sync::MutexGuard<'static, ()> {
    static TORCH_RNG: std::sync::Mutex<()> = std::sync::Mutex::new(());
    let guard = TORCH_RNG.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
    tch::manual_seed(seed as i64);
    guard
}

/// Makes glibc keep freed memory for reuse instead of returning it to the kernel: a training step
/// allocates and frees many 0.25–1 MB tensors, and with glibc's defaults each comes back as fresh
/// pages, so page faults cost as much as the arithmetic (Adam's update over 137 k parameters:
/// 470 µs with the defaults, 140 µs with these); an ingest's batch buffers the same (system time
/// of two ingests of the benchmark's 300 MB MCAP: 1.2 s with the defaults, 0.5 s with these). It changes
/// the whole process and the heap keeps its high-water mark, so binaries call it (the CLI, at
/// start), libraries never do.
pub fn keep_freed_memory() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: mallopt only changes allocator tunables; any value is valid.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, 32 << 20);
        libc::mallopt(libc::M_TRIM_THRESHOLD, 512 << 20);
    }
}

/// libtorch uses every core in each op by default; tests and parallel callers set this to one.
pub fn set_threads(n: usize) {
    tch::set_num_threads(n.max(1) as i32);
}

#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error("{context}")]
    Torch {
        context: String,
        #[source]
        source: tch::TchError,
    },
    /// Files of the run that could not be read or written (paths named).
    #[error(transparent)]
    Dataset(#[from] taxel_datasets::Error),
    #[error("--device cuda was asked for, but libtorch sees no CUDA device ({why})")]
    CudaUnavailable { why: &'static str },
    #[error("unknown device '{0}': expected auto, cpu or cuda")]
    UnknownDevice(String),
    #[error("{path}: not a valid run config")]
    Config {
        path: PathBuf,
        #[source]
        source: toml::de::Error,
    },
    #[error("{path} line {line}: {text:?} is not step,values...")]
    Metrics { path: PathBuf, line: usize, text: String },
    #[error("{path}: no {key} in the saved state")]
    MissingState { path: PathBuf, key: String },
    #[error("{path}")]
    Png {
        path: PathBuf,
        #[source]
        source: png::EncodingError,
    },
}

impl Error {
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Self::Dataset(taxel_datasets::Error::io(&path.into(), source))
    }

    pub fn torch(context: impl Into<String>, source: tch::TchError) -> Self {
        Self::Torch { context: context.into(), source }
    }
}
