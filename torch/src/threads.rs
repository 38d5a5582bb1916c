//! libtorch's threads: how many a run's kernels use, chosen for the cores this process may use,
//! and how OpenMP's idle threads wait.
//!
//! With every core in each kernel and OpenMP's threads spinning while they wait, two runs on one
//! machine fight for the cores and each kernel waits for a thread the other run holds (measured:
//! docs/benchmarks.md). The CLI starts libtorch's process with OpenMP's passive waiting (libgomp
//! reads `OMP_WAIT_POLICY` once, as libtorch loads), and [`Threads::choose`] never asks for more
//! threads than the process may run at once.

use serde::Serialize;

use crate::Error;

/// The cores this process may use: its CPU affinity and, on Linux, its cgroup's CPU quota (a
/// container or a cluster job's share), not the machine's count.
pub fn usable_cores() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// The threads of a run's kernels and where the number came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct Threads {
    /// The threads libtorch's kernels use.
    pub threads: usize,
    /// The cores this process may use.
    pub usable: usize,
    /// The number asked for, when it was more than the usable cores and was lowered to them.
    pub clamped_from: Option<usize>,
}

impl Threads {
    /// `requested` (`--threads`, a config's `threads`), else `OMP_NUM_THREADS` when it is set, else
    /// every usable core. Zero is refused; more than the usable cores is lowered to them
    /// (`clamped_from` says so, for the caller's warning).
    pub fn choose(requested: Option<usize>) -> Result<Self, Error> {
        let from_env = || std::env::var("OMP_NUM_THREADS").ok()?.trim().parse::<usize>().ok();
        Self::choose_among(requested.or_else(from_env), usable_cores())
    }

    fn choose_among(requested: Option<usize>, usable: usize) -> Result<Self, Error> {
        match requested {
            Some(0) => Err(Error::ZeroThreads),
            Some(n) if n > usable => Ok(Self { threads: usable, usable, clamped_from: Some(n) }),
            Some(n) => Ok(Self { threads: n, usable, clamped_from: None }),
            None => Ok(Self { threads: usable, usable, clamped_from: None }),
        }
    }

    /// Sets libtorch's intra-op threads (process-wide) to this choice.
    pub fn apply(self) -> Self {
        set_threads(self.threads);
        self
    }
}

/// OpenMP's waiting policy in this process's environment, as libtorch's OpenMP read it at start.
pub fn wait_policy() -> Option<String> {
    std::env::var("OMP_WAIT_POLICY").ok()
}

/// Sets libtorch's intra-op threads; tests and callers that run networks in parallel set one.
pub fn set_threads(n: usize) {
    tch::set_num_threads(n.max(1) as i32);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_choice_is_at_most_the_usable_cores_and_never_zero() {
        assert!(matches!(Threads::choose_among(Some(0), 4), Err(Error::ZeroThreads)));
        let t = |requested| Threads::choose_among(requested, 4).unwrap();
        assert_eq!(t(None), Threads { threads: 4, usable: 4, clamped_from: None });
        assert_eq!(t(Some(3)), Threads { threads: 3, usable: 4, clamped_from: None });
        assert_eq!(t(Some(16)), Threads { threads: 4, usable: 4, clamped_from: Some(16) });
    }

    #[test]
    fn the_choice_reaches_libtorch() {
        Threads::choose(Some(1)).unwrap().apply();
        assert_eq!(tch::get_num_threads(), 1);
        assert!(usable_cores() >= 1);
    }
}
