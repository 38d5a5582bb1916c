//! The training loop: a run folder with its full config, metrics.csv every K steps, checkpoints
//! that `--resume` continues from exactly, a NaN/Inf guard that keeps the last good checkpoint,
//! offline evaluation on held-out episodes, the exported policy and curve plots.

use std::path::{Path, PathBuf};
use std::time::Instant;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use taxel_datasets::Dataset;
use taxel_torch::checkpoint::Checkpoints;
use taxel_torch::curves::{name_of, CurveLabels};
use taxel_torch::run::{MetricsLog, RunDir};
use taxel_torch::{ThreadUse, Threads};
use tch::Device;

use crate::algorithm::Algorithm;
use crate::config::TrainConfig;
use crate::data::{Columns, OfflineData, TensorBatch};
use crate::error::Error;
use crate::eval::{offline_metrics, OfflineMetrics};
use crate::export::{export_policy, semantics};
use crate::learner::Learner;

/// Progress of a run, for a progress bar.
pub trait Progress {
    fn step(&mut self, step: u64, total: u64, metrics: &[(&'static str, f64)]);
    /// A step of the offline evaluation's FQE fit, after training.
    fn fqe(&mut self, _step: u64, _total: u64) {}
}

impl Progress for () {
    fn step(&mut self, _: u64, _: u64, _: &[(&'static str, f64)]) {}
}

#[derive(Debug, Serialize)]
pub struct RunSummary {
    pub run: PathBuf,
    pub algorithm: Algorithm,
    pub steps: u64,
    pub resumed_from: Option<u64>,
    pub last_metrics: Vec<(String, f64)>,
    pub offline: OfflineMetrics,
    pub device: String,
    /// libtorch's threads during the run: the fixed number, or the most it may use where it
    /// follows the free cores (`follows_free_cores`), and their mean over the gradient steps.
    pub threads: usize,
    pub follows_free_cores: bool,
    pub mean_threads: f64,
    /// Wall-clock seconds of the gradient steps (this session's, on resume) and of the offline
    /// evaluation after them (FQE's fit most of it).
    pub training_seconds: f64,
    pub evaluation_seconds: f64,
}

/// The RNG of step `step`: every step draws from its own stream, so a resumed run replays the
/// uninterrupted one exactly.
fn step_rng(seed: u64, step: u64) -> ChaCha8Rng {
    let mut r = ChaCha8Rng::seed_from_u64(seed);
    r.set_stream(step);
    r
}

/// Every parameter finite?
fn parameters_finite(learner: &mut dyn Learner) -> Option<String> {
    for (store, vs) in learner.stores() {
        for (name, t) in vs.variables() {
            if !bool::try_from(t.isfinite().all()).unwrap_or(false) {
                return Some(format!("a parameter of {store}/{name}"));
            }
        }
    }
    None
}

/// Trains (or with `resume`, continues) the run at `run`.
pub fn train(
    config: &TrainConfig,
    run: &Path,
    resume: bool,
    device: Device,
    progress: &mut dyn Progress,
) -> Result<RunSummary, Error> {
    let mut r = Training::open(config, run, resume, device)?;
    let clock = Instant::now();
    for step in r.start + 1..=r.config.steps {
        let (batch, mut rng) = r.sample(step);
        let m = r.learner.update(&batch, &mut rng, step);
        r.record(step, m, progress)?;
    }
    r.finish(clock.elapsed().as_secs_f64(), progress)
}

/// A run between its start and its end: its folder, config, data, learner and logs. `train`
/// steps one; [`crate::seeds`] steps several at once.
pub(crate) struct Training {
    run: PathBuf,
    dir: RunDir,
    pub(crate) config: TrainConfig,
    threads: Threads,
    /// The threads used so far when the steps began, for their mean over the steps.
    threads_used: ThreadUse,
    device: Device,
    data: OfflineData,
    pub(crate) learner: Box<dyn Learner>,
    checkpoints: Checkpoints,
    metrics: MetricsLog,
    /// The last step done before this session (0, or the checkpoint resumed from).
    pub(crate) start: u64,
    resumed_from: Option<u64>,
    good_checkpoint: String,
    last: Vec<(&'static str, f64)>,
}

impl Training {
    /// Everything before the first step: the config (the saved one on resume), the data, the
    /// learner (from its checkpoint on resume) and the run folder.
    pub(crate) fn open(
        config: &TrainConfig,
        run: &Path,
        resume: bool,
        device: Device,
    ) -> Result<Self, Error> {
        let dir = RunDir::new(run);
        let mut config = config.clone();
        let mut start = 0;
        let mut resumed_from = None;
        if resume {
            let saved: TrainConfig = dir.read_config()?;
            // Only the length of the run may change on resume, and the threads it runs on.
            config = TrainConfig {
                steps: config.steps.max(saved.steps),
                threads: config.threads,
                ..saved
            };
        } else if dir.has_files()? {
            return Err(Error::RunExists { run: run.to_owned() });
        }
        config.check()?;
        let threads = config.apply_threads()?;
        if config.dataset.as_os_str().is_empty() {
            return Err(Error::NoDataset);
        }
        semantics(&config)?;
        let ds = Dataset::open(&config.dataset)?;
        let columns = Columns {
            observation: config.observation.clone(),
            action: config.action_column.clone(),
        };
        let data =
            OfflineData::load(&ds, &columns, config.action.clone(), config.holdout, config.seed)?;
        let mut learner = config.learner(&data, device)?;
        dir.create()?;
        let checkpoints = dir.checkpoints();
        if resume {
            if let Some((step, path)) = checkpoints.latest() {
                taxel_torch::checkpoint::load(learner.as_mut(), &path)?;
                start = step;
                resumed_from = Some(step);
            }
        } else {
            dir.write_config(&config)?;
        }
        let metrics = dir.metrics(start)?;
        let good_checkpoint = checkpoints
            .latest()
            .map(|(s, _)| format!("step {s}"))
            .unwrap_or_else(|| "none yet".into());
        Ok(Self {
            run: run.to_owned(),
            dir,
            config,
            threads,
            threads_used: ThreadUse::now(),
            device,
            data,
            learner,
            checkpoints,
            metrics,
            start,
            resumed_from,
            good_checkpoint,
            last: Vec::new(),
        })
    }

    /// Step `step`'s minibatch, and the RNG the step's other draws (noise) continue from.
    pub(crate) fn sample(&self, step: u64) -> (TensorBatch, ChaCha8Rng) {
        let mut rng = step_rng(self.config.seed, step);
        let batch = self.data.sample(&mut rng, self.config.batch_size, self.device);
        (batch, rng)
    }

    /// After step `step` with metrics `m`: the NaN/Inf guard, the progress, metrics.csv and the
    /// checkpoint when they are due.
    pub(crate) fn record(
        &mut self,
        step: u64,
        m: Vec<(&'static str, f64)>,
        progress: &mut dyn Progress,
    ) -> Result<(), Error> {
        let c = &self.config;
        if let Some((what, value)) = m.iter().find(|(_, v)| !v.is_finite()) {
            return Err(Error::Diverged {
                step,
                what: what.to_string(),
                value: *value,
                checkpoint: self.good_checkpoint.clone(),
            });
        }
        progress.step(step, c.steps, &m);
        if step % c.log_every == 0 || step == c.steps {
            self.metrics.push(step, &m)?;
        }
        if step % c.checkpoint_every == 0 || step == c.steps {
            if let Some(what) = parameters_finite(self.learner.as_mut()) {
                return Err(Error::Diverged {
                    step,
                    what,
                    value: f64::NAN,
                    checkpoint: self.good_checkpoint.clone(),
                });
            }
            self.checkpoints.write(self.learner.as_mut(), step)?;
            self.good_checkpoint = format!("step {step}");
        }
        self.last = m;
        Ok(())
    }

    /// Everything after the last step: the offline evaluation, the exported policy, the plots
    /// and summary.json.
    pub(crate) fn finish(
        self,
        training_seconds: f64,
        progress: &mut dyn Progress,
    ) -> Result<RunSummary, Error> {
        let Self {
            run,
            dir,
            config,
            threads,
            threads_used,
            device,
            data,
            learner,
            last,
            resumed_from,
            ..
        } = self;
        let mean_threads = ThreadUse::now().since(&threads_used).unwrap_or(threads.threads as f64);
        let evaluating = Instant::now();
        let offline =
            offline_metrics(learner.as_ref(), &data, &config, device, &mut |s, total| {
                progress.fqe(s, total)
            })?;
        let evaluation_seconds = evaluating.elapsed().as_secs_f64();
        dir.write_json("offline_eval.json", &offline)?;
        export_policy(learner.as_ref(), &data, &config, &run)?;
        let subject = format!(
            "{} on {} (run {})",
            config.algorithm.label(),
            name_of(&config.dataset),
            name_of(&run)
        );
        dir.plot_curves(&CurveLabels { subject: &subject, step: "gradient step" })?;
        let summary = RunSummary {
            run,
            algorithm: config.algorithm,
            steps: config.steps,
            resumed_from,
            last_metrics: last.into_iter().map(|(n, v)| (n.to_owned(), v)).collect(),
            offline,
            device: format!("{device:?}"),
            threads: if threads.follows_free_cores { threads.usable } else { threads.threads },
            follows_free_cores: threads.follows_free_cores,
            mean_threads,
            training_seconds,
            evaluation_seconds,
        };
        dir.write_json("summary.json", &summary)?;
        Ok(summary)
    }
}
