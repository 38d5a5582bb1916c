//! Worker time per step of an ingest (expand, decode, encode), for `recording.json`'s phases.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::Instant;

/// Worker time of one step, summed over its tasks on every worker; clones count into the same
/// total (the files of a table set, an encoding running in the background).
#[derive(Clone, Default)]
pub struct WorkClock(Arc<AtomicU64>);

impl WorkClock {
    /// Runs a task, adding the time it took.
    pub fn time<T>(&self, task: impl FnOnce() -> T) -> T {
        let started = Instant::now();
        let out = task();
        self.0.fetch_add(started.elapsed().as_nanos() as u64, Ordering::Relaxed);
        out
    }

    pub fn seconds(&self) -> f64 {
        self.0.load(Ordering::Relaxed) as f64 * 1e-9
    }
}
