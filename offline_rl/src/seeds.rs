//! Several seeds of one config in one command, as the seed protocols ask (three or more): one run
//! folder per seed, `RUN/seed-S/`, each what `train` writes for that seed, and `RUN/seeds.json`
//! with every seed's summary and the mean ± SD over the seeds of each offline metric and last
//! training metric. TD3+BC's seeds can train together, their networks stacked along a seed
//! dimension (one batched matmul per layer for all of them: on a GPU by default). Otherwise each
//! seed's own run trains, on the CPU as many at a time as the process may use cores, in threads
//! of their own with one libtorch thread each: runs side by side with one thread each finish
//! sooner than runs in turn with every core each, or stacked (measured: docs/benchmarks.md).

use std::any::Any;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

use serde::Serialize;
use taxel_torch::run::RunDir;
use tch::Device;

use crate::algorithm::Algorithm;
use crate::config::TrainConfig;
use crate::error::Error;
use crate::td3bc::{Td3Bc, Td3BcSeeds};
use crate::train::{train, Progress, RunSummary, Training};

/// The runs of every seed and their spread.
#[derive(Debug, Serialize)]
pub struct SeedsSummary {
    pub run: PathBuf,
    pub seeds: Vec<u64>,
    pub runs: Vec<RunSummary>,
    /// Whether the seeds trained together (stacked networks) rather than as runs of their own.
    pub batched: bool,
    /// How many seeds trained at a time: all of them where batched; else their own runs, each in
    /// a thread with one libtorch thread where more than one (1: one after another).
    pub at_a_time: usize,
    /// Wall-clock seconds of all the seeds' gradient steps, and their steps per second in all.
    pub training_seconds: f64,
    pub steps_per_second: f64,
    /// Each metric's mean ± SD over the seeds, by name: the offline evaluation's (`td_error`,
    /// `initial_value`, `action_agreement`, `fqe_initial_value`) and the last training step's.
    pub spread: BTreeMap<String, Spread>,
}

/// Mean and sample standard deviation (n − 1) of one metric over the seeds; one seed has no SD.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Spread {
    pub mean: f64,
    pub sd: Option<f64>,
    pub n: usize,
}

impl Spread {
    pub fn of(values: &[f64]) -> Self {
        let n = values.len();
        let mean = values.iter().sum::<f64>() / n.max(1) as f64;
        let ss: f64 = values.iter().map(|v| (v - mean).powi(2)).sum();
        let sd = (n > 1).then(|| (ss / (n - 1) as f64).sqrt());
        Self { mean, sd, n }
    }
}

impl std::fmt::Display for Spread {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.sd {
            Some(sd) => write!(f, "{:.4} ± {sd:.4}", self.mean),
            None => write!(f, "{:.4} (one seed, no spread)", self.mean),
        }
    }
}

/// The folder of one seed's run inside `run`.
pub fn seed_run(run: &Path, seed: u64) -> PathBuf {
    run.join(format!("seed-{seed}"))
}

/// Trains `config` once per seed of `seeds` into `run/seed-S/` and writes `run/seeds.json`.
/// `progress` hears each run's steps in turn. A repeated seed, or none, is refused.
pub fn train_seeds(
    config: &TrainConfig,
    seeds: &[u64],
    run: &Path,
    device: Device,
    progress: &mut (dyn Progress + Send),
) -> Result<SeedsSummary, Error> {
    check_seeds(seeds)?;
    let dir = RunDir::new(run);
    if dir.has_files()? {
        return Err(Error::RunExists { run: run.to_owned() });
    }
    let stack = config.td3bc.stack_seeds.unwrap_or(device != Device::Cpu);
    let batched = config.algorithm == Algorithm::Td3bc && stack && seeds.len() > 1;
    let at_a_time = if batched { seeds.len() } else { side_by_side(config, seeds.len(), device) };
    let (runs, training_seconds) = if batched {
        together(config, seeds, run, device, progress)?
    } else {
        in_threads(config, seeds, run, device, at_a_time, progress)?
    };
    let summary = SeedsSummary {
        run: run.to_owned(),
        seeds: seeds.to_vec(),
        batched,
        at_a_time,
        training_seconds,
        steps_per_second: (config.steps * seeds.len() as u64) as f64
            / training_seconds.max(f64::MIN_POSITIVE),
        spread: spread(&runs),
        runs,
    };
    dir.write_json("seeds.json", &summary)?;
    Ok(summary)
}

/// The seeds' TD3+BC runs stepped together; each run's `training_seconds` is their shared time.
fn together(
    config: &TrainConfig,
    seeds: &[u64],
    run: &Path,
    device: Device,
    progress: &mut dyn Progress,
) -> Result<(Vec<RunSummary>, f64), Error> {
    let mut runs = seeds
        .iter()
        .map(|&seed| {
            let config = TrainConfig { seed, ..config.clone() };
            Training::open(&config, &seed_run(run, seed), false, device)
        })
        .collect::<Result<Vec<_>, _>>()?;
    let stepper = {
        let learners: Vec<&Td3Bc> = runs.iter_mut().map(|r| &*td3bc(r)).collect();
        Td3BcSeeds::new(&learners, &config.hidden)
    };
    let clock = Instant::now();
    for step in 1..=config.steps {
        let (batches, mut rngs): (Vec<_>, Vec<_>) = runs.iter().map(|r| r.sample(step)).unzip();
        let metrics = {
            let mut learners: Vec<&mut Td3Bc> = runs.iter_mut().map(td3bc).collect();
            stepper.update(&mut learners, &batches, &mut rngs, step)
        };
        for (r, m) in runs.iter_mut().zip(metrics) {
            r.record(step, m, progress)?;
        }
    }
    let seconds = clock.elapsed().as_secs_f64();
    let runs = runs.into_iter().map(|r| r.finish(seconds, progress)).collect::<Result<_, _>>()?;
    Ok((runs, seconds))
}

/// How many seeds' runs train at a time: on the CPU, one per usable core when nothing fixed the
/// threads (a fixed number is kept for each run, one after another); elsewhere one.
fn side_by_side(config: &TrainConfig, seeds: usize, device: Device) -> usize {
    let fixed = config.threads.is_some() || taxel_torch::threads::threads_from_env().is_some();
    if device != Device::Cpu || fixed {
        return 1;
    }
    taxel_torch::threads::usable_cores().min(seeds).max(1)
}

/// Each seed's own run, `at_a_time` at once in scoped threads with one libtorch thread each (or,
/// with one at a time, in turn on this thread with the run's own threads). The training seconds
/// are those of the gradient steps: summed over the runs of one thread, which follow each other,
/// and of the threads, which run at once, the longest.
fn in_threads(
    config: &TrainConfig,
    seeds: &[u64],
    run: &Path,
    device: Device,
    at_a_time: usize,
    progress: &mut (dyn Progress + Send),
) -> Result<(Vec<RunSummary>, f64), Error> {
    if at_a_time <= 1 {
        let mut runs = Vec::with_capacity(seeds.len());
        for &seed in seeds {
            let config = TrainConfig { seed, ..config.clone() };
            runs.push(train(&config, &seed_run(run, seed), false, device, progress)?);
        }
        let seconds = runs.iter().map(|r| r.training_seconds).sum();
        return Ok((runs, seconds));
    }
    let next = AtomicUsize::new(0);
    let shared = Mutex::new(Shared { progress, steps: vec![0; seeds.len()] });
    // Per thread, the runs it trained in turn: (the seed's place, its run).
    let threads: Vec<Vec<(usize, Result<RunSummary, Error>)>> = std::thread::scope(|scope| {
        let workers: Vec<_> = (0..at_a_time)
            .map(|_| {
                scope.spawn(|| {
                    let mut mine = Vec::new();
                    loop {
                        let i = next.fetch_add(1, Ordering::Relaxed);
                        let Some(&seed) = seeds.get(i) else { break };
                        let config = TrainConfig { seed, threads: Some(1), ..config.clone() };
                        let mut progress = SeedProgress { shared: &shared, seed: i };
                        let result =
                            train(&config, &seed_run(run, seed), false, device, &mut progress);
                        if result.is_err() {
                            // The other threads finish the seeds they hold; no new one starts.
                            next.store(seeds.len(), Ordering::Relaxed);
                        }
                        mine.push((i, result));
                    }
                    mine
                })
            })
            .collect();
        workers.into_iter().map(|w| w.join().expect("a seed's thread panicked")).collect()
    });
    let seconds = threads
        .iter()
        .map(|runs| {
            runs.iter().flat_map(|(_, r)| r.as_ref().ok()).map(|r| r.training_seconds).sum()
        })
        .fold(0.0, f64::max);
    let mut done: Vec<_> = threads.into_iter().flatten().collect();
    done.sort_by_key(|(i, _)| *i);
    let runs = done.into_iter().map(|(_, r)| r).collect::<Result<Vec<_>, _>>()?;
    Ok((runs, seconds))
}

/// The progress of seeds trained side by side: their mean step.
struct Shared<'a> {
    progress: &'a mut (dyn Progress + Send),
    steps: Vec<u64>,
}

struct SeedProgress<'a, 'b> {
    shared: &'a Mutex<Shared<'b>>,
    seed: usize,
}

impl Progress for SeedProgress<'_, '_> {
    fn step(&mut self, step: u64, total: u64, metrics: &[(&'static str, f64)]) {
        let mut shared = self.shared.lock().unwrap_or_else(|e| e.into_inner());
        shared.steps[self.seed] = step;
        let mean = shared.steps.iter().sum::<u64>() / shared.steps.len() as u64;
        shared.progress.step(mean, total, metrics);
    }
}

fn check_seeds(seeds: &[u64]) -> Result<(), Error> {
    if seeds.is_empty() {
        return Err(Error::NoSeeds);
    }
    let mut seen = std::collections::BTreeSet::new();
    match seeds.iter().find(|s| !seen.insert(**s)) {
        Some(&seed) => Err(Error::RepeatedSeed { seed }),
        None => Ok(()),
    }
}

/// Mean ± SD of every metric that each run has.
fn spread(runs: &[RunSummary]) -> BTreeMap<String, Spread> {
    let mut values: BTreeMap<String, Vec<f64>> = BTreeMap::new();
    for r in runs {
        let o = &r.offline;
        let offline = [
            ("td_error", o.td_error),
            ("initial_value", o.initial_value),
            ("action_agreement", Some(o.action_agreement)),
            ("fqe_initial_value", o.fqe_initial_value),
        ];
        let last = r.last_metrics.iter().map(|(n, v)| (n.as_str(), Some(*v)));
        for (name, value) in offline.into_iter().chain(last) {
            if let Some(v) = value {
                values.entry(name.to_owned()).or_default().push(v);
            }
        }
    }
    values
        .into_iter()
        .filter(|(_, v)| v.len() == runs.len())
        .map(|(name, v)| (name, Spread::of(&v)))
        .collect()
}

fn td3bc(r: &mut Training) -> &mut Td3Bc {
    (r.learner.as_mut() as &mut dyn Any).downcast_mut().expect("the seeds train TD3+BC")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spread_is_the_mean_and_the_sample_sd() {
        let s = Spread::of(&[1.0, 2.0, 3.0, 6.0]);
        assert_eq!(s.mean, 3.0);
        assert!((s.sd.unwrap() - (14.0f64 / 3.0).sqrt()).abs() < 1e-12);
        assert_eq!(Spread::of(&[5.0]).sd, None);
    }

    #[test]
    fn seeds_are_one_or_more_and_distinct() {
        assert!(matches!(check_seeds(&[]), Err(Error::NoSeeds)));
        assert!(matches!(check_seeds(&[0, 1, 0]), Err(Error::RepeatedSeed { seed: 0 })));
        assert!(check_seeds(&[3, 1, 2]).is_ok());
    }
}
