//! `taxel train`, `taxel eval` and `taxel collect`: offline learners, their evaluation and the
//! built-in environments.

use anyhow::{Context, Result};
use indicatif::ProgressBar;
use taxel_env::{EnvOptions, RandomPolicy};
use taxel_offline_rl::collect::{collect, CollectOptions};
use taxel_offline_rl::config::{Overrides, TrainConfig};
use taxel_offline_rl::eval::{evaluate_run, offline_report};
use taxel_offline_rl::online::{train_online, OnlineOptions};
use taxel_offline_rl::policy::ExportedPolicy;
use taxel_offline_rl::seeds::train_seeds;
use taxel_offline_rl::train::{train, Progress};
use taxel_torch::DeviceChoice;

use taxel::lab_args::{BehaviourArgs, CollectArgs, EvalArgs, TrainArgs};
use taxel::output::Printer;
use taxel::progress;

struct Bar(ProgressBar);

impl Progress for Bar {
    fn step(&mut self, step: u64, _total: u64, metrics: &[(&'static str, f64)]) {
        self.0.set_position(step);
        if step % 50 == 0 {
            let m: Vec<String> = metrics.iter().map(|(n, v)| format!("{n} {v:.4}")).collect();
            self.0.set_message(m.join("  "));
        }
    }

    fn fqe(&mut self, step: u64, total: u64) {
        if step == 1 {
            self.0.set_length(total);
            self.0.set_message(
                "offline evaluation: fitting FQE (--fqe-steps sets its length, 0 leaves it out)",
            );
        }
        self.0.set_position(step);
    }
}

pub fn train_cmd(a: TrainArgs, out: &Printer) -> Result<()> {
    let overrides = Overrides {
        dataset: a.dataset,
        steps: a.steps,
        seed: a.seed,
        observation: a.observation,
        action_column: a.action,
        fqe_steps: a.fqe_steps,
    };
    let mut config = TrainConfig::for_command(&a.algorithm, a.config.as_deref(), overrides)?;
    config.threads = a.threads.threads.or(config.threads);
    // Refuses zero and warns of more than the usable cores now; the run applies its choice.
    crate::threads(config.threads)?;
    let device = a.device.parse::<DeviceChoice>()?.resolve()?;
    if let Some(name) = &a.env {
        let mut env = crate::environments().make(name, &EnvOptions::parse(&a.env_options)?)?;
        let mut bar =
            Bar(progress::bar(config.steps, "training online (environment steps)", false));
        let options = OnlineOptions { warmup: a.warmup, epsilon: a.epsilon };
        let s = train_online(&config, &options, env.as_mut(), &a.out, device, &mut bar)
            .with_context(|| format!("training {} online in {name}", a.out.display()))?;
        bar.0.finish_and_clear();
        return out.print(&s, |s| {
            let last: Vec<f64> = s.episodes.iter().rev().take(10).map(|e| e.return_).collect();
            let mean = last.iter().sum::<f64>() / last.len().max(1) as f64;
            format!(
                "trained {} online in {} for {} environment steps ({} gradient steps, {} episodes) -> {}\n  return of the last {} episodes {mean:.2}; replay buffer {}",
                s.algorithm.name(),
                s.env,
                s.env_steps,
                s.gradient_steps,
                s.episodes.len(),
                s.run.display(),
                last.len(),
                s.replay
            )
        });
    }
    if let Some(seeds) = &a.seeds {
        let mut bar = Bar(progress::bar(config.steps, "training the seeds", false));
        let s = train_seeds(&config, seeds, &a.out, device, &mut bar)
            .with_context(|| format!("training {}", a.out.display()))?;
        bar.0.finish_and_clear();
        return out.print(&s, |s| {
            let mut t = format!(
                "trained {} for {} steps with seeds {:?} -> {}/seed-S, {}/seeds.json\n",
                config.algorithm.name(),
                config.steps,
                s.seeds,
                s.run.display(),
                s.run.display()
            );
            let how = match s.at_a_time {
                _ if s.batched => "together (stacked networks)".to_owned(),
                1 => "one after another".to_owned(),
                n => format!("{n} at a time, one thread each"),
            };
            t += &format!(
                "  {how} in {:.1} s of training, {:.0} steps/s in all\n",
                s.training_seconds, s.steps_per_second
            );
            t += "  mean ± SD over the seeds:";
            for (name, spread) in &s.spread {
                t += &format!("\n    {name:<20} {spread}");
            }
            t
        });
    }
    let mut bar = Bar(progress::bar(config.steps, "training", false));
    let summary = train(&config, &a.out, a.resume, device, &mut bar)
        .with_context(|| format!("training {}", a.out.display()))?;
    bar.0.finish_and_clear();
    out.print(&summary, |s| {
        let mut t = format!(
            "trained {} for {} steps on {} ({}) -> {}\n",
            s.algorithm.name(),
            s.steps,
            s.device,
            if s.follows_free_cores {
                format!("{:.1} threads on average, following the free cores", s.mean_threads)
            } else {
                format!("{} threads", s.threads)
            },
            s.run.display()
        );
        if let Some(r) = s.resumed_from {
            t += &format!("  resumed from the checkpoint at step {r}\n");
        }
        let m: Vec<String> = s.last_metrics.iter().map(|(n, v)| format!("{n} {v:.4}")).collect();
        t += &format!("  last step: {}\n", m.join(", "));
        let o = &s.offline;
        t += &format!(
            "  offline ({} {} transitions, {} episodes): action agreement {:.3}",
            o.on, o.transitions, o.episodes, o.action_agreement
        );
        if let (Some(td), Some(v)) = (o.td_error, o.initial_value) {
            t += &format!(", TD error {td:.4}, initial value {v:.3}");
        }
        if let Some(f) = o.fqe_initial_value {
            t += &format!(", FQE {f:.3}");
        }
        t += &format!(" (data's discounted return {:.3})", o.behaviour_discounted_return);
        let total = s.training_seconds + s.evaluation_seconds;
        t += &format!(
            "\n  time: training {:.1} s, offline evaluation {:.1} s ({:.0} % of the run{})",
            s.training_seconds,
            s.evaluation_seconds,
            100.0 * s.evaluation_seconds / total.max(f64::MIN_POSITIVE),
            o.fqe_backups.map_or(String::new(), |_| "; --fqe-steps 0 leaves FQE out".into())
        );
        t
    })
}

pub fn eval_cmd(a: EvalArgs, out: &Printer) -> Result<()> {
    let Some(name) = &a.env else {
        let report = offline_report(&a.run)?;
        return out.print(&report, |v| serde_json::to_string_pretty(v).expect("json"));
    };
    let mut env = crate::environments().make(name, &EnvOptions::parse(&a.env_options)?)?;
    let r = evaluate_run(&a.run, env.as_mut(), a.episodes, a.seed)
        .with_context(|| format!("evaluating {} in {name}", a.run.display()))?;
    // The offline estimate of the same discounted return, when the run fitted FQE.
    let fqe = offline_report(&a.run).ok().and_then(|o| o["fqe_initial_value"].as_f64());
    out.print(&r, |r| {
        let mut t = format!(
            "{}: {} episodes, return {:.2} ± {:.2} (mean ± std)",
            r.env, r.episodes, r.mean, r.std
        );
        if let Some(d) = &r.discounted {
            t += &format!("; discounted (γ = {}) {:.2}", d.gamma, d.mean);
            if let Some(f) = fqe {
                t += &format!(" (the run's FQE estimated {f:.2})");
            }
        }
        t
    })
}

pub fn collect_cmd(a: CollectArgs, out: &Printer) -> Result<()> {
    let registry = crate::environments();
    let b = &a.behaviour;
    let options = EnvOptions::parse(&b.env_options)?;
    let mut env = registry.make(&a.env, &options)?;
    let mut behaviour = behaviour(&registry, b, &a.env, env.as_ref(), &options, a.seed)?;
    let opts = CollectOptions { epsilon: b.epsilon, noise: b.noise, steps: a.steps, seed: a.seed };
    let c = collect(env.as_mut(), behaviour.as_mut(), &opts, &a.out)
        .with_context(|| format!("collecting into {}", a.out.display()))?;
    out.print(&c, |c| {
        format!(
            "wrote {} ({} steps) of {}; return {:.2} ± {:.2}",
            c.written, a.steps, c.returns.env, c.returns.mean, c.returns.std
        )
    })
}

/// The behaviour `--policy` names: `random`, a run directory with an exported policy, or a
/// controller of environment `env_name`.
pub fn behaviour(
    registry: &taxel_env::Registry,
    args: &BehaviourArgs,
    env_name: &str,
    env: &dyn taxel_env::Env,
    options: &EnvOptions,
    seed: u64,
) -> Result<Box<dyn taxel_env::Policy>> {
    let run = std::path::Path::new(&args.policy);
    Ok(match args.policy.as_str() {
        "random" => Box::new(RandomPolicy::new(env.action_space(), seed)),
        _ if run.join("policy.json").is_file() => Box::new(ExportedPolicy::load(run)?.in_env(env)?),
        controller => registry.controller(env_name, controller, options)?,
    })
}
