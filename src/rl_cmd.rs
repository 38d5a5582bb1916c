//! `taxel train`, `taxel eval` and `taxel collect`: offline learners, their evaluation and the
//! built-in environments.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;
use indicatif::ProgressBar;
use taxel_features::torch::DeviceChoice;
use taxel_offline_rl::collect::{collect, Behaviour, CollectOptions};
use taxel_offline_rl::env;
use taxel_offline_rl::eval::evaluate;
use taxel_offline_rl::policy::Policy;
use taxel_offline_rl::train::{train, Algorithm, Progress, TrainConfig};

use crate::output::Printer;
use crate::progress;

#[derive(Args)]
pub struct TrainArgs {
    /// dqn, sac, cql (DQN+CQL for discrete actions, SAC+CQL(H) for continuous), rbfq or bc.
    pub algorithm: String,
    #[arg(long)]
    pub dataset: Option<PathBuf>,
    /// The run directory: config.toml, metrics.csv, checkpoints/, policy.*, plots/.
    #[arg(long)]
    pub out: PathBuf,
    /// A TOML file of training settings (every key optional; see the README).
    #[arg(long)]
    pub config: Option<PathBuf>,
    #[arg(long)]
    pub steps: Option<u64>,
    #[arg(long)]
    pub seed: Option<u64>,
    /// Observation columns, side by side (default observation.state).
    #[arg(long, value_delimiter = ',')]
    pub observation: Option<Vec<String>>,
    #[arg(long)]
    pub action: Option<String>,
    #[arg(long, default_value = "cpu")]
    pub device: String,
    /// Continue the run in --out from its newest checkpoint (with its saved config; --steps may extend it).
    #[arg(long)]
    pub resume: bool,
}

struct Bar(ProgressBar);

impl Progress for Bar {
    fn step(&mut self, step: u64, _total: u64, metrics: &[(&'static str, f64)]) {
        self.0.set_position(step);
        if step % 50 == 0 {
            let m: Vec<String> = metrics.iter().map(|(n, v)| format!("{n} {v:.4}")).collect();
            self.0.set_message(m.join("  "));
        }
    }
}

pub fn train_cmd(a: TrainArgs, out: &Printer) -> Result<()> {
    let mut config = match &a.config {
        Some(p) => TrainConfig::read(p)?,
        None => TrainConfig::default(),
    };
    config.algorithm = a.algorithm.parse::<Algorithm>()?;
    if let Some(d) = a.dataset {
        config.dataset = d;
    }
    if let Some(s) = a.steps {
        config.steps = s;
    }
    if let Some(s) = a.seed {
        config.seed = s;
    }
    if let Some(o) = a.observation {
        config.observation = o;
    }
    if let Some(c) = a.action {
        config.action_column = c;
    }
    if config.dataset.as_os_str().is_empty() && !a.resume {
        anyhow::bail!("no dataset: pass --dataset D (or `dataset` in --config)");
    }
    let device = a.device.parse::<DeviceChoice>()?.resolve()?;
    let bar = progress::bar(config.steps, "training", false);
    let mut p = Bar(bar);
    let summary = train(&config, &a.out, a.resume, device, &mut p).with_context(|| format!("training {}", a.out.display()))?;
    p.0.finish_and_clear();
    out.print(&summary, |s| {
        let mut t = format!("trained {:?} for {} steps on {} -> {}\n", s.algorithm, s.steps, s.device, s.run.display());
        if let Some(r) = s.resumed_from {
            t += &format!("  resumed from the checkpoint at step {r}\n");
        }
        let m: Vec<String> = s.last_metrics.iter().map(|(n, v)| format!("{n} {v:.4}")).collect();
        t += &format!("  last step: {}\n", m.join(", "));
        let o = &s.offline;
        t += &format!("  offline ({} {} transitions, {} episodes): action agreement {:.3}", o.on, o.transitions, o.episodes, o.action_agreement);
        if let (Some(td), Some(v)) = (o.td_error, o.initial_value) {
            t += &format!(", TD error {td:.4}, initial value {v:.3}");
        }
        if let Some(f) = o.fqe_initial_value {
            t += &format!(", FQE {f:.3}");
        }
        t += &format!(" (data's discounted return {:.3})", o.behaviour_discounted_return);
        t
    })
}

#[derive(Args)]
pub struct EvalArgs {
    /// A run directory written by `taxel train`.
    pub run: PathBuf,
    /// Run the policy in a built-in environment (cartpole, pendulum); without it, print the
    /// offline metrics of the run.
    #[arg(long)]
    pub env: Option<String>,
    #[arg(long, default_value_t = 20)]
    pub episodes: usize,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
}

pub fn eval_cmd(a: EvalArgs, out: &Printer) -> Result<()> {
    match &a.env {
        Some(name) => {
            let mut e = env::make(name)?;
            let policy = Policy::load(&a.run)?;
            let config_path = a.run.join("config.toml");
            let gamma = TrainConfig::read(&config_path).with_context(|| format!("reading the run's discount from {}", config_path.display()))?.gamma;
            let r = evaluate(e.as_mut(), &policy, a.episodes, a.seed, gamma);
            out.print(&r, |r| {
                let mut t = format!("{}: {} episodes, return {:.2} ± {:.2} (mean ± std)", r.env, r.episodes, r.mean, r.std);
                if let Some(d) = &r.discounted {
                    t += &format!("; discounted (γ = {}) {:.2}, what the run's FQE estimates", d.gamma, d.mean);
                }
                t
            })
        }
        None => {
            let p = a.run.join("offline_eval.json");
            let text = std::fs::read_to_string(&p).with_context(|| format!("reading {}", p.display()))?;
            let v: serde_json::Value = serde_json::from_str(&text).with_context(|| format!("parsing {}", p.display()))?;
            out.print(&v, |v| serde_json::to_string_pretty(v).expect("json"))
        }
    }
}

#[derive(Args)]
pub struct CollectArgs {
    /// cartpole or pendulum.
    #[arg(long)]
    pub env: String,
    /// random, heuristic (CartPole: PD on the pole angle; Pendulum: energy swing-up) or a run directory.
    #[arg(long, default_value = "heuristic")]
    pub policy: String,
    /// Probability of a uniformly random action at each step.
    #[arg(long, default_value_t = 0.0)]
    pub epsilon: f64,
    /// σ of Gaussian noise on continuous actions.
    #[arg(long, default_value_t = 0.0)]
    pub noise: f64,
    #[arg(long, default_value_t = 10_000)]
    pub steps: usize,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    #[arg(long)]
    pub out: PathBuf,
}

pub fn collect_cmd(a: CollectArgs, out: &Printer) -> Result<()> {
    let mut e = env::make(&a.env)?;
    let behaviour = match a.policy.as_str() {
        "random" => Behaviour::Random,
        "heuristic" => Behaviour::Heuristic,
        run => Behaviour::Policy(Box::new(Policy::load(std::path::Path::new(run)).with_context(|| format!("loading the policy of {run}"))?)),
    };
    let opts = CollectOptions { epsilon: a.epsilon, noise: a.noise, steps: a.steps, seed: a.seed };
    let c = collect(e.as_mut(), &behaviour, &opts, &a.out).with_context(|| format!("collecting into {}", a.out.display()))?;
    out.print(&c, |c| {
        format!(
            "wrote {}: {} episodes, {} frames ({} steps) of {}; return {:.2} ± {:.2}",
            c.written.path.display(),
            c.written.episodes,
            c.written.frames,
            a.steps,
            c.returns.env,
            c.returns.mean,
            c.returns.std
        )
    })
}
