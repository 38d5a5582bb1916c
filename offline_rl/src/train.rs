//! The training loop: a run directory with its full config, metrics.csv every K steps,
//! checkpoints that `--resume` continues from exactly, a NaN/Inf guard that keeps the last good
//! checkpoint, offline evaluation on held-out episodes, the exported policy and curve plots.

use std::io::Write;
use std::path::{Path, PathBuf};

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use taxel_datasets::Dataset;
use tch::Device;

use crate::bc::Bc;
use crate::data::{ActionKind, Columns, OfflineData};
use crate::dqn::{Dqn, DqnConfig};
use crate::error::Error;
use crate::eval::{offline_metrics, OfflineMetrics};
use crate::learner::{self, Learner};
use crate::policy::{self, ObservationSpec, PolicyJson};
use crate::rbfq::{RbfConfig, RbfQ};
use crate::sac::{Sac, SacConfig};

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Algorithm {
    Dqn,
    Sac,
    /// DQN with the discrete CQL regulariser, or SAC with CQL(H), by the dataset's action type.
    Cql,
    Rbfq,
    Bc,
}

impl std::str::FromStr for Algorithm {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self, Error> {
        serde_json::from_value(serde_json::Value::String(s.to_owned())).map_err(|_| Error::Request(format!("no learner {s:?} (dqn, sac, cql, rbfq, bc)")))
    }
}

/// Everything a run needs; written to `RUN/config.toml`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TrainConfig {
    pub algorithm: Algorithm,
    pub dataset: PathBuf,
    pub observation: Vec<String>,
    pub action_column: String,
    pub steps: u64,
    pub batch_size: usize,
    pub gamma: f64,
    pub lr: f64,
    pub hidden: Vec<i64>,
    pub seed: u64,
    /// Fraction of episodes held out for the offline metrics.
    pub holdout: f64,
    pub log_every: u64,
    pub checkpoint_every: u64,
    /// Gradient steps of Fitted Q Evaluation at the end (0: skip).
    pub fqe_steps: u64,
    /// FQE's steps between target copies; each copy is one Bellman backup, so the estimate sees
    /// `fqe_steps / fqe_target_every` steps of the future (γ^that is what it leaves out).
    pub fqe_target_every: u64,
    /// `seed000-hybrid` records seed 000's action meaning in policy.json.
    pub action_semantics: Option<String>,
    /// Overrides what the dataset says of its actions.
    pub action: Option<ActionKind>,
    pub dqn: DqnConfig,
    pub sac: SacConfig,
    pub rbfq: RbfConfig,
}

impl Default for TrainConfig {
    fn default() -> Self {
        Self {
            algorithm: Algorithm::Dqn,
            dataset: PathBuf::new(),
            observation: Columns::default().observation,
            action_column: Columns::default().action,
            steps: 20_000,
            batch_size: 256,
            gamma: 0.99,
            lr: 3e-4,
            hidden: vec![256, 256],
            seed: 0,
            holdout: 0.1,
            log_every: 500,
            checkpoint_every: 5_000,
            fqe_steps: 25_000,
            fqe_target_every: 50,
            action_semantics: None,
            action: None,
            dqn: DqnConfig::default(),
            sac: SacConfig::default(),
            rbfq: RbfConfig::default(),
        }
    }
}

impl TrainConfig {
    pub fn read(path: &Path) -> Result<Self, Error> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        toml::from_str(&text).map_err(|e| Error::file(path, e.to_string()))
    }

    /// Refuses intervals and sizes of zero, which would divide by zero or sample nothing.
    pub(crate) fn check(&self) -> Result<(), Error> {
        let sizes = [("batch_size", self.batch_size as u64), ("log_every", self.log_every), ("checkpoint_every", self.checkpoint_every), ("fqe_target_every", self.fqe_target_every)];
        match sizes.iter().find(|(_, v)| *v == 0) {
            Some((name, _)) => Err(Error::Request(format!("{name} = 0 in the training config; it must be at least 1"))),
            None => Ok(()),
        }
    }
}

/// Progress of a run, for a progress bar.
pub trait Progress {
    fn step(&mut self, step: u64, total: u64, metrics: &[(&'static str, f64)]);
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
}

/// The learner `config` asks for, for the actions of `data`, initialised from `config.seed`.
pub fn build(config: &TrainConfig, data: &OfflineData, device: Device) -> Result<Box<dyn Learner>, Error> {
    let c = config;
    let _init = learner::seeded(c.seed);
    Ok(match (c.algorithm, &data.action) {
        (Algorithm::Dqn | Algorithm::Cql, ActionKind::Discrete { heads }) => {
            let mut d = c.dqn.clone();
            if c.algorithm == Algorithm::Cql && d.cql_alpha == 0.0 {
                d.cql_alpha = 1.0;
            }
            Box::new(Dqn::new(data.obs_dim, heads, &c.hidden, c.lr, c.gamma, d, device))
        }
        (Algorithm::Sac | Algorithm::Cql, ActionKind::Continuous { low, .. }) => {
            let mut s = c.sac.clone();
            if c.algorithm == Algorithm::Cql && s.cql_alpha == 0.0 {
                s.cql_alpha = 5.0;
            }
            Box::new(Sac::new(data.obs_dim, low.len(), &c.hidden, c.lr, c.gamma, s, device))
        }
        (Algorithm::Rbfq, ActionKind::Discrete { heads }) if heads.len() == 1 => Box::new(RbfQ::new(data, heads[0], c.gamma, c.rbfq.clone(), c.seed, device)),
        (Algorithm::Bc, a) => Box::new(Bc::new(data.obs_dim, a, &c.hidden, c.lr, device)),
        (alg, a) => return Err(Error::Request(format!("{alg:?} does not learn {a:?} actions (DQN and RBF-Q: discrete; SAC: continuous; CQL and BC: both; RBF-Q: one head)"))),
    })
}

/// The RNG of step `step`: every step draws from its own stream, so a resumed run replays the
/// uninterrupted one exactly.
fn step_rng(seed: u64, step: u64) -> ChaCha8Rng {
    let mut r = ChaCha8Rng::seed_from_u64(seed);
    r.set_stream(step);
    r
}

fn checkpoint_dir(run: &Path, step: u64) -> PathBuf {
    run.join("checkpoints").join(format!("step-{step:010}"))
}

/// The newest complete checkpoint (one with its `state.json`).
fn latest_checkpoint(run: &Path) -> Option<(u64, PathBuf)> {
    let dir = run.join("checkpoints");
    let mut found: Vec<(u64, PathBuf)> = std::fs::read_dir(dir)
        .ok()?
        .filter_map(|e| e.ok())
        .filter_map(|e| Some((e.file_name().to_str()?.strip_prefix("step-")?.parse().ok()?, e.path())))
        .filter(|(_, p)| p.join("state.json").is_file())
        .collect();
    found.sort();
    found.pop()
}

fn write_checkpoint(learner: &mut dyn Learner, run: &Path, step: u64) -> Result<(), Error> {
    let dir = checkpoint_dir(run, step);
    let tmp = dir.with_extension("partial");
    if tmp.exists() {
        std::fs::remove_dir_all(&tmp).map_err(|e| Error::io(&tmp, e))?;
    }
    learner::save(learner, &tmp)?;
    std::fs::write(tmp.join("state.json"), serde_json::json!({"step": step}).to_string()).map_err(|e| Error::io(&tmp, e))?;
    if dir.exists() {
        std::fs::remove_dir_all(&dir).map_err(|e| Error::io(&dir, e))?;
    }
    std::fs::rename(&tmp, &dir).map_err(|e| Error::io(&dir, e))?;
    // Keep the two newest.
    let parent = run.join("checkpoints");
    let mut all: Vec<PathBuf> = std::fs::read_dir(&parent).map_err(|e| Error::io(&parent, e))?.filter_map(|e| e.ok().map(|e| e.path())).filter(|p| p.join("state.json").is_file()).collect();
    all.sort();
    while all.len() > 2 {
        let old = all.remove(0);
        std::fs::remove_dir_all(&old).map_err(|e| Error::io(&old, e))?;
    }
    Ok(())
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

/// Makes glibc keep freed memory for reuse instead of returning it to the kernel: a training step
/// allocates and frees many 0.25–1 MB tensors, and with glibc's defaults each comes back as fresh
/// pages, so page faults cost as much as the arithmetic (Adam's update over 137 k parameters:
/// 470 µs with the defaults, 140 µs with these). Process-wide; the heap keeps its high-water mark.
pub fn keep_freed_memory() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: mallopt only changes allocator tunables; any value is valid.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, 32 << 20);
        libc::mallopt(libc::M_TRIM_THRESHOLD, 512 << 20);
    }
}

/// Trains (or with `resume`, continues) the run at `run`.
pub fn train(config: &TrainConfig, run: &Path, resume: bool, device: Device, progress: &mut dyn Progress) -> Result<RunSummary, Error> {
    keep_freed_memory();
    let config_path = run.join("config.toml");
    let mut config = config.clone();
    let mut start = 0;
    let mut resumed_from = None;
    if resume {
        let saved = TrainConfig::read(&config_path)?;
        // Only the length of the run may change on resume.
        config = TrainConfig { steps: config.steps.max(saved.steps), ..saved };
    } else if run.exists() && std::fs::read_dir(run).map_err(|e| Error::io(run, e))?.next().is_some() {
        return Err(Error::Request(format!("{} exists already; pass --resume to continue it, or choose another --out", run.display())));
    }
    config.check()?;
    semantics(&config)?;
    let ds = Dataset::open(&config.dataset)?;
    let columns = Columns { observation: config.observation.clone(), action: config.action_column.clone() };
    let data = OfflineData::load(&ds, &columns, config.action.clone(), config.holdout, config.seed)?;
    let mut learner = build(&config, &data, device)?;
    std::fs::create_dir_all(run).map_err(|e| Error::io(run, e))?;
    if resume {
        if let Some((step, dir)) = latest_checkpoint(run) {
            learner::load(learner.as_mut(), &dir)?;
            start = step;
            resumed_from = Some(step);
        }
    } else {
        let text = toml::to_string_pretty(&config).map_err(|e| Error::Request(format!("config: {e}")))?;
        std::fs::write(&config_path, text).map_err(|e| Error::io(&config_path, e))?;
    }

    let metrics_path = run.join("metrics.csv");
    let mut rows = read_metrics(&metrics_path)?;
    rows.retain(|(s, _)| *s <= start);
    let mut header: Vec<String> = Vec::new();
    let mut last = Vec::new();
    let mut good_checkpoint = latest_checkpoint(run).map(|(s, _)| format!("step {s}")).unwrap_or_else(|| "none yet".into());
    for step in start + 1..=config.steps {
        let mut rng = step_rng(config.seed, step);
        let batch = data.sample(&mut rng, config.batch_size, device);
        let m = learner.update(&batch, &mut rng, step);
        if let Some((what, value)) = m.iter().find(|(_, v)| !v.is_finite()) {
            return Err(Error::Diverged { step, what: what.to_string(), value: *value, checkpoint: good_checkpoint });
        }
        progress.step(step, config.steps, &m);
        if step % config.log_every == 0 || step == config.steps {
            rows.push((step, m.iter().map(|(n, v)| (n.to_string(), *v)).collect()));
            write_metrics(&metrics_path, &rows, &mut header)?;
        }
        if step % config.checkpoint_every == 0 || step == config.steps {
            if let Some(what) = parameters_finite(learner.as_mut()) {
                return Err(Error::Diverged { step, what, value: f64::NAN, checkpoint: good_checkpoint });
            }
            write_checkpoint(learner.as_mut(), run, step)?;
            good_checkpoint = format!("step {step}");
        }
        last = m;
    }

    let offline = offline_metrics(learner.as_ref(), &data, &config, device)?;
    std::fs::write(run.join("offline_eval.json"), serde_json::to_string_pretty(&offline).expect("serialisable")).map_err(|e| Error::io(run, e))?;
    export_policy(learner.as_ref(), &data, &config, run)?;
    crate::plot::curves(&metrics_path, &run.join("plots"))?;
    Ok(RunSummary {
        run: run.to_owned(),
        algorithm: config.algorithm,
        steps: config.steps,
        resumed_from,
        last_metrics: last.into_iter().map(|(n, v)| (n.to_owned(), v)).collect(),
        offline,
        device: format!("{device:?}"),
    })
}

/// Writes the learner's policy (policy.safetensors + policy.json) into `dir`.
pub fn export_policy(learner: &dyn Learner, data: &OfflineData, config: &TrainConfig, dir: &Path) -> Result<(), Error> {
    let (vs, trunk, output) = learner.policy();
    let weights: Vec<(String, tch::Tensor)> = vs.variables().into_iter().collect();
    let json = PolicyJson {
        format: policy::FORMAT.into(),
        algorithm: format!("{:?}", config.algorithm).to_lowercase(),
        observation: ObservationSpec { columns: config.observation.clone(), dim: data.obs_dim, normalizer: data.normalizer.clone() },
        action: data.action.clone(),
        network: crate::policy::Network { trunk, output },
        semantics: semantics(config)?,
    };
    policy::export(dir, &json, &weights)
}

fn semantics(config: &TrainConfig) -> Result<Option<serde_json::Value>, Error> {
    match config.action_semantics.as_deref() {
        None => Ok(None),
        Some("seed000-hybrid") => Ok(Some(policy::seed000_hybrid())),
        Some(other) => Err(Error::Request(format!("unknown action_semantics {other:?} (seed000-hybrid)"))),
    }
}

type MetricRow = (u64, Vec<(String, f64)>);

pub fn read_metrics(path: &Path) -> Result<Vec<MetricRow>, Error> {
    let Ok(text) = std::fs::read_to_string(path) else { return Ok(Vec::new()) };
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().map(|h| h.split(',').collect()).unwrap_or_default();
    let mut rows = Vec::new();
    for (i, line) in lines.enumerate() {
        let cells: Vec<&str> = line.split(',').collect();
        let bad = || Error::file(path, format!("line {}: {line:?} is not step,values...", i + 2));
        let step = cells.first().and_then(|c| c.parse().ok()).ok_or_else(bad)?;
        let values = header[1..].iter().zip(&cells[1..]).map(|(h, c)| Ok((h.to_string(), c.parse::<f64>().map_err(|_| bad())?))).collect::<Result<_, Error>>()?;
        rows.push((step, values));
    }
    Ok(rows)
}

fn write_metrics(path: &Path, rows: &[MetricRow], header: &mut Vec<String>) -> Result<(), Error> {
    if header.is_empty() {
        if let Some((_, first)) = rows.first() {
            *header = first.iter().map(|(n, _)| n.clone()).collect();
        }
    }
    let tmp = path.with_extension("csv.partial");
    let mut f = std::io::BufWriter::new(std::fs::File::create(&tmp).map_err(|e| Error::io(&tmp, e))?);
    let io = |e| Error::io(&tmp, e);
    writeln!(f, "step,{}", header.join(",")).map_err(io)?;
    for (step, values) in rows {
        let cells: Vec<String> = header.iter().map(|h| values.iter().find(|(n, _)| n == h).map_or(String::new(), |(_, v)| format!("{v}"))).collect();
        writeln!(f, "{step},{}", cells.join(",")).map_err(io)?;
    }
    f.flush().map_err(io)?;
    drop(f);
    std::fs::rename(&tmp, path).map_err(|e| Error::io(path, e))
}
