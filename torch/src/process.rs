//! Settings of the whole process: the seeded lock on libtorch's generator and the allocator's
//! handling of freed memory (libtorch's threads: [`crate::threads`]).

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
/// pages, so page faults cost as much as the arithmetic; an ingest's batch buffers the same
/// (measured: docs/benchmarks.md). It changes the whole process and the heap keeps its high-water
/// mark, so binaries call it (the CLI, at start), libraries never do.
pub fn keep_freed_memory() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: mallopt only changes allocator tunables; any value is valid.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, 32 << 20);
        libc::mallopt(libc::M_TRIM_THRESHOLD, 512 << 20);
    }
}
