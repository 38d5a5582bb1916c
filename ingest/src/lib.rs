//! taxel-ingest: recordings (MCAP, ROS1 bags, rosbag2 directories) into topic tables, every
//! message decoded from the definition embedded in the file itself and written losslessly as
//! one Parquet table per topic, with the typed reader of those tables ([`tables::reader`]); and
//! simulator logs (Minari, D4RL, NumPy) straight into datasets ([`simlog`]).

pub mod container;
pub mod decode;
mod decompress;
pub mod error;
pub mod ingest;
pub mod inspect;
pub mod mcap;
pub mod msgdef;
pub mod msglib;
pub mod pipeline;
pub mod recording;
pub mod rosbag1;
pub mod rosbag2;
pub mod simlog;
pub mod tables;

pub use error::Error;

/// Keeps freed buffers of up to 32 MiB in the process's heap for the next batch, instead of
/// glibc's default of giving each large one its own mapping, whose pages are faulted and zeroed
/// anew on every batch: a fifth of an ingest's CPU time was the kernel's doing that. Process-wide,
/// so the programs that ingest (the CLI, the benchmark) call it once at start.
pub fn keep_freed_buffers() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: mallopt only sets the allocator's thresholds; glibc takes its own lock.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, 32 << 20);
        libc::mallopt(libc::M_TRIM_THRESHOLD, 128 << 20);
    }
}
