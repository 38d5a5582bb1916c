//! libtorch's threads: how many a run's kernels use, chosen for the cores this process may use
//! and for what other processes leave free of them, and how OpenMP's idle threads wait.
//!
//! With every core in each kernel and OpenMP's threads spinning while they wait, two runs on one
//! machine fight for the cores and each kernel waits for a thread the other run holds (measured:
//! docs/benchmarks.md). Sleeping idle threads (OpenMP's passive waiting) end the fight but make a
//! run alone about twice as slow, as every kernel then waits for its threads to wake. So by
//! default a run follows the free cores ([`follow_free_cores`], called at every training step):
//! it uses every usable core while it has the machine, one thread while other processes hold the
//! cores, where no OpenMP thread waits at all, and the libgomp default of spinning briefly.
//! A thread count the user fixes is kept as it is; above one, the CLI then starts libtorch's
//! process with passive waiting (libgomp reads `OMP_WAIT_POLICY` once, as libtorch loads).

use std::sync::Mutex;
use std::time::{Duration, Instant};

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
    /// The threads libtorch's kernels use (at the start, when they follow the free cores).
    pub threads: usize,
    /// The cores this process may use.
    pub usable: usize,
    /// The number asked for, when it was more than the usable cores and was lowered to them.
    pub clamped_from: Option<usize>,
    /// Nothing fixed the number: it follows the cores that other processes leave free, between
    /// one and `usable`.
    pub follows_free_cores: bool,
}

impl Threads {
    /// `requested` (`--threads`, a config's `threads`), else `OMP_NUM_THREADS` when it is set, else
    /// the usable cores that other processes leave free, followed during the run. Zero is refused;
    /// more than the usable cores is lowered to them (`clamped_from` says so, for the caller's
    /// warning).
    pub fn choose(requested: Option<usize>) -> Result<Self, Error> {
        let usable = usable_cores();
        match requested.or_else(threads_from_env) {
            Some(n) => Self::fixed(n, usable),
            None => {
                let load = CoreLoad::now();
                Ok(Self {
                    threads: load.map_or(usable, |l| l.free_now(usable)),
                    usable,
                    clamped_from: None,
                    follows_free_cores: load.is_some(),
                })
            }
        }
    }

    fn fixed(n: usize, usable: usize) -> Result<Self, Error> {
        match n {
            0 => Err(Error::ZeroThreads),
            n if n > usable => Ok(Self {
                threads: usable,
                usable,
                clamped_from: Some(n),
                follows_free_cores: false,
            }),
            n => Ok(Self { threads: n, usable, clamped_from: None, follows_free_cores: false }),
        }
    }

    /// Sets libtorch's intra-op threads to this choice and, when it follows the free cores,
    /// starts following them. A follower already there passes on the threads used so far, so
    /// that a [`ThreadUse`] read before still measures from its moment (several runs of one
    /// process, as stacked seeds, each apply their choice).
    pub fn apply(self) -> Self {
        set_threads(self.threads);
        let load = if self.follows_free_cores { CoreLoad::now() } else { None };
        Follower::replace(&mut FOLLOWER.lock().unwrap_or_else(|e| e.into_inner()), &self, load);
        self
    }
}

/// `OMP_NUM_THREADS` as a thread count, when it is one.
pub fn threads_from_env() -> Option<usize> {
    std::env::var("OMP_NUM_THREADS").ok()?.trim().parse::<usize>().ok()
}

/// OpenMP's waiting policy in this process's environment, as libtorch's OpenMP read it at start.
pub fn wait_policy() -> Option<String> {
    std::env::var("OMP_WAIT_POLICY").ok()
}

/// Sets libtorch's intra-op threads; tests and callers that run networks in parallel set one.
pub fn set_threads(n: usize) {
    tch::set_num_threads(n.max(1) as i32);
}

/// How often a run that follows the free cores looks at them again.
const LOOK_EVERY: Duration = Duration::from_millis(500);

/// When the run follows the free cores and the last look is older than [`LOOK_EVERY`]: measures
/// the CPU time other processes took on this process's CPUs since then and sets libtorch's
/// threads to the cores they left free (at least one). Call it from the thread that runs the
/// kernels (OpenMP's thread count belongs to the calling thread), at every training step: Adam's
/// step calls it, and a loop with another optimiser calls it itself. It costs a clock read between
/// looks.
pub fn follow_free_cores() {
    let mut follower = FOLLOWER.lock().unwrap_or_else(|e| e.into_inner());
    if let Some(f) = follower.as_mut() {
        f.look();
    }
}

/// Whether this process's threads follow the free cores.
pub fn following() -> bool {
    FOLLOWER.lock().unwrap_or_else(|e| e.into_inner()).is_some()
}

/// The threads a run used, as [`ThreadUse::since`] tells from two readings.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ThreadUse {
    seconds: f64,
    thread_seconds: f64,
}

impl ThreadUse {
    /// The process's threads so far (nothing when they follow no free cores).
    pub fn now() -> Self {
        let mut follower = FOLLOWER.lock().unwrap_or_else(|e| e.into_inner());
        follower.as_mut().map_or_else(Self::default, |f| {
            f.account();
            f.used
        })
    }

    /// The mean threads between `earlier` and this reading, when the threads followed the free
    /// cores in between.
    pub fn since(&self, earlier: &Self) -> Option<f64> {
        let seconds = self.seconds - earlier.seconds;
        (seconds > 0.0).then(|| (self.thread_seconds - earlier.thread_seconds) / seconds)
    }
}

static FOLLOWER: Mutex<Option<Follower>> = Mutex::new(None);

struct Follower {
    threads: usize,
    usable: usize,
    last: CoreLoad,
    since: Instant,
    used: ThreadUse,
}

impl Follower {
    fn new(threads: usize, usable: usize, last: CoreLoad) -> Self {
        Self { threads, usable, last, since: Instant::now(), used: ThreadUse::default() }
    }

    /// The follower of `choice` (none without `load`, a reading of the cores) in `slot`, with the
    /// threads used so far by the one it replaces.
    fn replace(slot: &mut Option<Follower>, choice: &Threads, load: Option<CoreLoad>) {
        let used = slot.as_mut().map_or_else(ThreadUse::default, |f| {
            f.account();
            f.used
        });
        *slot = load
            .map(|load| Follower { used, ..Follower::new(choice.threads, choice.usable, load) });
    }

    /// Adds the time since the last accounting at the current thread count.
    fn account(&mut self) {
        let seconds = self.since.elapsed().as_secs_f64();
        self.since = Instant::now();
        self.used.seconds += seconds;
        self.used.thread_seconds += seconds * self.threads as f64;
    }

    fn look(&mut self) {
        if self.last.at.elapsed() < LOOK_EVERY {
            return;
        }
        let Some(now) = CoreLoad::now() else { return };
        let threads = threads_for(self.usable, now.cpus, now.others_since(&self.last));
        self.last = now;
        if threads != self.threads {
            self.account();
            self.threads = threads;
            set_threads(threads);
        }
    }
}

/// The threads to run when other processes kept `others` cores busy on average out of the
/// `cpus` this process may run on: the free ones, rounded, between one and `usable`.
fn threads_for(usable: usize, cpus: usize, others: f64) -> usize {
    let free = (cpus as f64 - others).round().max(0.0) as usize;
    free.clamp(1, usable)
}

/// One reading of the CPU time spent on this process's CPUs (its affinity), by everything and by
/// this process, in the kernel's clock ticks (Linux's `/proc`; elsewhere there is none).
#[derive(Clone, Copy, Debug)]
struct CoreLoad {
    at: Instant,
    cpus: usize,
    /// Ticks of every state (idle included) and of the busy states, summed over the CPUs.
    total: u64,
    busy: u64,
    /// This process's user and system ticks.
    own: u64,
    /// Runnable threads on the machine at the reading, this process's running one included.
    running: u64,
}

impl CoreLoad {
    fn now() -> Option<Self> {
        let allowed = std::fs::read_to_string("/proc/self/status").ok()?;
        let cpus = cpus_allowed(&allowed)?;
        let stat = std::fs::read_to_string("/proc/stat").ok()?;
        let own = own_ticks(&std::fs::read_to_string("/proc/self/stat").ok()?)?;
        let (total, busy, running) = cpu_ticks(&stat, &cpus)?;
        Some(Self { at: Instant::now(), cpus: cpus.len(), total, busy, own, running })
    }

    /// The cores other processes kept busy on average since `earlier`.
    fn others_since(&self, earlier: &Self) -> f64 {
        let total = self.total.saturating_sub(earlier.total) as f64;
        if total == 0.0 {
            return 0.0;
        }
        let busy = self.busy.saturating_sub(earlier.busy);
        let others = busy.saturating_sub(self.own.saturating_sub(earlier.own)) as f64;
        others / (total / self.cpus as f64)
    }

    /// The threads free at this moment, from the runnable threads of other processes: the first
    /// choice, before there is a time to measure over.
    fn free_now(&self, usable: usize) -> usize {
        threads_for(usable, self.cpus, self.running.saturating_sub(1) as f64)
    }
}

/// The CPUs of `Cpus_allowed_list` in `/proc/self/status` ("0-3,8,10-11").
fn cpus_allowed(status: &str) -> Option<Vec<usize>> {
    let list = status.lines().find_map(|l| l.strip_prefix("Cpus_allowed_list:"))?.trim();
    let mut cpus = Vec::new();
    for part in list.split(',') {
        let (first, last) = part.split_once('-').unwrap_or((part, part));
        let (first, last): (usize, usize) = (first.parse().ok()?, last.parse().ok()?);
        cpus.extend(first..=last);
    }
    (!cpus.is_empty()).then_some(cpus)
}

/// Over the `cpus` lines of `/proc/stat`: the ticks of every state and of the busy ones (user,
/// nice, system, irq, softirq, steal), and `procs_running`.
fn cpu_ticks(stat: &str, cpus: &[usize]) -> Option<(u64, u64, u64)> {
    let (mut total, mut busy, mut running, mut seen) = (0, 0, 0, 0);
    for line in stat.lines() {
        if let Some(n) = line.strip_prefix("procs_running ") {
            running = n.trim().parse().ok()?;
            continue;
        }
        let Some(rest) = line.strip_prefix("cpu") else { continue };
        let mut fields = rest.split_ascii_whitespace();
        let Some(Ok(cpu)) = fields.next().map(str::parse::<usize>) else { continue };
        if !cpus.contains(&cpu) {
            continue;
        }
        let ticks: Vec<u64> = fields.take(8).map(|f| f.parse().unwrap_or(0)).collect();
        if ticks.len() < 8 {
            return None;
        }
        // user nice system idle iowait irq softirq steal
        total += ticks.iter().sum::<u64>();
        busy += ticks[0] + ticks[1] + ticks[2] + ticks[5] + ticks[6] + ticks[7];
        seen += 1;
    }
    (seen > 0).then_some((total, busy, running))
}

/// utime + stime of `/proc/self/stat` (fields 14 and 15, counted after the command's name,
/// which may hold spaces and parentheses).
fn own_ticks(stat: &str) -> Option<u64> {
    let after_name = &stat[stat.rfind(')')? + 1..];
    let mut fields = after_name.split_ascii_whitespace().skip(11);
    Some(fields.next()?.parse::<u64>().ok()? + fields.next()?.parse::<u64>().ok()?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_fixed_choice_is_at_most_the_usable_cores_and_never_zero() {
        assert!(matches!(Threads::fixed(0, 4), Err(Error::ZeroThreads)));
        let t = |n| Threads::fixed(n, 4).unwrap();
        let fixed = |threads, clamped_from| Threads {
            threads,
            usable: 4,
            clamped_from,
            follows_free_cores: false,
        };
        assert_eq!(t(3), fixed(3, None));
        assert_eq!(t(16), fixed(4, Some(16)));
    }

    /// Held by the tests that set the process's follower, which every Adam step reads.
    static PROCESS_FOLLOWER: Mutex<()> = Mutex::new(());

    #[test]
    fn the_choice_reaches_libtorch() {
        let _follower = PROCESS_FOLLOWER.lock().unwrap_or_else(|e| e.into_inner());
        Threads::choose(Some(1)).unwrap().apply();
        assert_eq!(tch::get_num_threads(), 1);
        assert!(usable_cores() >= 1);
    }

    #[test]
    fn the_threads_are_the_cores_others_leave_free() {
        assert_eq!(threads_for(2, 2, 0.0), 2);
        assert_eq!(threads_for(2, 2, 0.4), 2);
        assert_eq!(threads_for(2, 2, 0.9), 1);
        assert_eq!(threads_for(2, 2, 2.0), 1, "never fewer than one");
        assert_eq!(threads_for(2, 2, 5.0), 1);
        // A quota of 2 cores on a 64-CPU machine: other tenants' load leaves plenty free.
        assert_eq!(threads_for(2, 64, 30.0), 2);
        assert_eq!(threads_for(8, 8, 3.2), 5);
    }

    #[test]
    fn proc_files_are_read() {
        assert_eq!(
            cpus_allowed("Name:\tx\nCpus_allowed_list:\t0-2,5,7-8\n"),
            Some(vec![0, 1, 2, 5, 7, 8])
        );
        assert_eq!(cpus_allowed("Cpus_allowed_list:\t\n"), None);
        let stat = "cpu  10 0 10 100 0 0 0 0 0 0\ncpu0 4 1 2 50 3 1 1 0 0 0\n\
                    cpu1 6 0 8 50 0 0 0 2 0 0\nintr 5\nprocs_running 3\n";
        assert_eq!(cpu_ticks(stat, &[0, 1]), Some((128, 25, 3)));
        assert_eq!(cpu_ticks(stat, &[1]), Some((66, 16, 3)));
        assert_eq!(cpu_ticks(stat, &[4]), None);
        let own = "1234 (taxel lab) (x) R 1 1 1 0 -1 4194560 100 0 0 0 250 31 0 0 20 0 3";
        assert_eq!(own_ticks(own), Some(281));
    }

    #[test]
    fn a_new_choice_keeps_the_threads_used_so_far() {
        let Some(load) = CoreLoad::now() else { return };
        let choice =
            |threads| Threads { threads, usable: 2, clamped_from: None, follows_free_cores: true };
        let mut slot = None;
        Follower::replace(&mut slot, &choice(2), Some(load));
        std::thread::sleep(Duration::from_millis(20));
        let read = |slot: &mut Option<Follower>| {
            let f = slot.as_mut().unwrap();
            f.account();
            f.used
        };
        let before = read(&mut slot);
        // A second run of the process chooses again, with one thread.
        Follower::replace(&mut slot, &choice(1), Some(load));
        std::thread::sleep(Duration::from_millis(40));
        let mean = read(&mut slot).since(&before).expect("the time goes on from the reading");
        assert!((mean - 1.0).abs() < 0.2, "{mean} threads on average since the reading");
    }

    /// Every training step follows the free cores because Adam's step looks at them: a follower
    /// whose last look is older than [`LOOK_EVERY`] has looked again after one step.
    #[test]
    fn adams_step_looks_at_the_free_cores() {
        use tch::nn::{self, Module};
        let Some(mut stale) = CoreLoad::now() else { return };
        let _follower = PROCESS_FOLLOWER.lock().unwrap_or_else(|e| e.into_inner());
        stale.at = Instant::now().checked_sub(2 * LOOK_EVERY).expect("a clock past its start");
        let threads = tch::get_num_threads().max(1) as usize;
        *FOLLOWER.lock().unwrap() = Some(Follower::new(threads, threads, stale));
        let vs = nn::VarStore::new(tch::Device::Cpu);
        let layer = nn::linear(vs.root() / "l", 3, 1, Default::default());
        let mut adam = crate::Adam::new(&vs, 1e-3);
        let x = tch::Tensor::ones([4, 3], (tch::Kind::Float, tch::Device::Cpu));
        adam.minimize(&layer.forward(&x).sum(tch::Kind::Float));
        let looked = FOLLOWER.lock().unwrap().take().expect("the follower").last.at;
        set_threads(threads);
        assert!(looked.elapsed() < LOOK_EVERY, "the step looked at the cores again");
    }

    #[test]
    fn other_processes_on_every_core_leave_one_thread() {
        let Some(first) = CoreLoad::now() else { return };
        // Children, not threads: a thread's time would be this process's own. `timeout` ends
        // them even if this test dies before it stops them.
        let spinners: Vec<_> = (0..first.cpus)
            .map(|_| {
                std::process::Command::new("timeout")
                    .args(["10", "sh", "-c", "while :; do :; done"])
                    .stdout(std::process::Stdio::null())
                    .stderr(std::process::Stdio::null())
                    .spawn()
                    .expect("timeout and sh run")
            })
            .collect();
        std::thread::sleep(Duration::from_millis(1500));
        let later = CoreLoad::now();
        // A follower that started on every core looks, and drops to one thread.
        let mut follower = Follower::new(first.cpus, first.cpus, first);
        follower.look();
        for mut s in spinners {
            // SIGTERM, which timeout passes on to its command (SIGKILL would orphan it).
            unsafe { libc::kill(s.id() as libc::pid_t, libc::SIGTERM) };
            let _ = s.wait();
        }
        let later = later.unwrap();
        let others = later.others_since(&first);
        assert!(others > first.cpus as f64 * 0.6, "{others} of {} cores busy", first.cpus);
        assert_eq!(threads_for(first.cpus, first.cpus, others), 1);
        assert_eq!(follower.threads, 1, "the follower's threads after its look");
    }
}
