//! The main job step by step: record, ingest, build, merge, train offline, evaluate, the
//! ablations and the affordance cross-validation, then the report.

use std::path::Path;
use std::time::Instant;

use taxel_align::spec::BuildSpec;
use taxel_datasets::merge::{merge, MergeOptions, Source};
use taxel_env::{episode_seed, Env, Policy};
use taxel_ingest::pipeline::IngestOptions;
use taxel_offline_rl::algorithm::Algorithm;
use taxel_offline_rl::config::TrainConfig;
use taxel_offline_rl::data::ActionKind;
use taxel_offline_rl::online::{train_online, OnlineOptions};
use taxel_offline_rl::policy::ExportedPolicy;
use taxel_sim::heuristic::Heuristic;
use taxel_sim::objects::CATALOGUE;
use taxel_sim::record::{record, RecordOptions};
use taxel_sim::retrieval::{info, Goal, Options as SimOptions, Retrieval, SUCCESS_MM};

use crate::error::Error;
use crate::options::DemoOptions;
use crate::report;
use crate::results::{
    CurriculumAblation, DemoReport, Evaluation, SetResult, TrainedPolicy, Trials,
};

/// The bundled build spec of the simulator's recordings.
pub const BUILD_SPEC: &str = include_str!("../../examples/retrieval_build.toml");

/// Runs the demo into `options.out`; `log` hears each step as it starts.
pub fn run(options: &DemoOptions, log: &mut dyn FnMut(&str)) -> Result<DemoReport, Error> {
    let started = Instant::now();
    let out = &options.out;
    std::fs::create_dir_all(out).map_err(|e| taxel_datasets::Error::io(out, e))?;
    let spec: BuildSpec = toml::from_str(BUILD_SPEC)?;

    let mut sets = Vec::new();
    for (name, objects) in [("cuboids", "1-4"), ("cylinders", "5-8")] {
        log(&format!("recording {} episodes of the heuristic planner (ε = {}, noise σ = {}) on the {name} (Obj-{objects}) as MCAP", options.episodes_per_set, options.epsilon, options.noise));
        sets.push(record_and_build(options, name, objects, true, &spec)?);
    }

    log("merging the two buffers (focused training)");
    let merged = out.join("datasets/focused");
    let sources: Vec<Source> =
        sets.iter().map(|s| Source { tag: s.name.clone(), path: s.dataset.clone() }).collect();
    clear(&merged)?;
    merge(&sources, &merged, &MergeOptions::default(), &mut |_, _| {})?;

    let mut policies = Vec::new();
    for (name, algorithm, steps) in [
        ("BC", Algorithm::Bc, options.sac_steps),
        ("SAC", Algorithm::Sac, options.sac_steps),
        ("SAC+CQL", Algorithm::Cql, options.cql_steps),
    ] {
        log(&format!("training {name} offline on the merged buffer for {steps} steps"));
        policies.push(train_offline(
            options,
            name,
            algorithm,
            steps,
            &merged,
            &out.join(format!("runs/{}", name.to_lowercase().replace('+', "-"))),
            log,
        )?);
    }

    log(&format!(
        "evaluating on Obj-1..20, {} trial(s) each, against the heuristic planner",
        options.trials
    ));
    let mut evaluations = vec![evaluate_all(options, "Heuristic", &mut Heuristic, true)?];
    for p in &policies {
        log(&format!("  evaluating {}", p.name));
        let mut policy = loaded(&p.run)?;
        evaluations.push(evaluate_all(options, &p.name, policy.as_mut(), true)?);
    }

    let (mut ablation_no_primitive, mut ablation_curriculum) = (None, Vec::new());
    if options.ablations {
        log("ablation IV-C: cylinders recorded and SAC trained and evaluated without the backward adjustment");
        let set = record_and_build(options, "cylinders-no-primitive", "5-8", false, &spec)?;
        let merged = out.join("datasets/focused-no-primitive");
        clear(&merged)?;
        let sources = [
            Source { tag: "cuboids".into(), path: sets[0].dataset.clone() },
            Source { tag: "cylinders".into(), path: set.dataset.clone() },
        ];
        merge(&sources, &merged, &MergeOptions::default(), &mut |_, _| {})?;
        let p = train_offline(
            options,
            "SAC (no primitive)",
            Algorithm::Sac,
            options.sac_steps,
            &merged,
            &out.join("runs/sac-no-primitive"),
            log,
        )?;
        let mut policy = loaded(&p.run)?;
        ablation_no_primitive = Some(evaluate_all(options, &p.name, policy.as_mut(), false)?);
        policies.push(p);
        for (goal, label) in
            [(Goal::default(), "curriculum 20 → 50 mm"), (Goal::Fixed { mm: 50.0 }, "fixed 50 mm")]
        {
            log(&format!(
                "ablation IV-D: online SAC on the cylinders, goal {label}, {} steps",
                options.online_steps
            ));
            ablation_curriculum.push(curriculum_run(options, goal, label)?);
        }
    }

    let affordance_markdown = if options.affordance {
        log("seed 003: synthesising explorations and cross-validating tAGN and DAP");
        Some(affordance(options)?)
    } else {
        None
    };

    let mut report = DemoReport {
        options: options.clone(),
        sets,
        merged,
        policies,
        evaluations,
        ablation_no_primitive,
        ablation_curriculum,
        affordance_markdown,
        report: out.join("REPORT.md"),
        seconds: 0.0,
    };
    report.seconds = started.elapsed().as_secs_f64();
    report::write(&report)?;
    Ok(report)
}

/// Clears the way for an output of this run: what an earlier run left at `path` (a folder or a
/// file) goes, its parent folder is made.
fn clear(path: &Path) -> Result<(), Error> {
    let removed = if path.is_dir() {
        std::fs::remove_dir_all(path)
    } else if path.exists() {
        std::fs::remove_file(path)
    } else {
        Ok(())
    };
    removed.map_err(|e| taxel_datasets::Error::io(path, e))?;
    if let Some(parent) = path.parent() {
        std::fs::create_dir_all(parent).map_err(|e| taxel_datasets::Error::io(parent, e))?;
    }
    Ok(())
}

fn record_and_build(
    options: &DemoOptions,
    name: &str,
    objects: &str,
    primitive: bool,
    spec: &BuildSpec,
) -> Result<SetResult, Error> {
    let out = &options.out;
    let ids = taxel_sim::objects::parse_ids(objects).expect("the demo's object sets exist");
    let mut env = Retrieval::new(SimOptions { objects: ids, primitive, ..SimOptions::default() })?;
    let recording = out.join(format!("recordings/{name}.mcap"));
    clear(&recording)?;
    let seed = options.seed + if name.starts_with("cuboids") { 0 } else { 1 };
    let recorded = record(
        &mut env,
        &mut Heuristic,
        &RecordOptions {
            episodes: options.episodes_per_set,
            seed,
            epsilon: options.epsilon,
            noise: options.noise,
        },
        &recording,
        |_| {},
    )?;
    let topics = out.join(format!("topics/{name}"));
    clear(&topics)?;
    taxel_ingest::ingest::ingest(
        std::slice::from_ref(&recording),
        &topics,
        &ingest_options(),
        &mut |_, _| {},
    )?;
    let dataset = out.join(format!("datasets/{name}"));
    clear(&dataset)?;
    let built =
        taxel_align::build(spec, std::slice::from_ref(&topics), &dataset, &ingest_options())?;
    let goals = recorded.episodes.iter().filter(|e| e.goal_reached).count();
    Ok(SetResult {
        name: name.to_owned(),
        objects: objects.to_owned(),
        recording,
        episodes: recorded.episodes.len(),
        messages: recorded.messages,
        behaviour_goal_rate: goals as f64 / recorded.episodes.len().max(1) as f64,
        dataset,
        frames: built.written.frames,
    })
}

fn ingest_options() -> IngestOptions {
    IngestOptions { topics: None, recover: false, jobs: 1, msg_path: None }
}

/// Tells `log` of every tenth of a training run.
struct Tenths<'a> {
    name: &'a str,
    log: &'a mut dyn FnMut(&str),
}

impl taxel_offline_rl::train::Progress for Tenths<'_> {
    fn step(&mut self, step: u64, total: u64, _: &[(&'static str, f64)]) {
        if total >= 10 && step.is_multiple_of(total / 10) && step < total {
            (self.log)(&format!("  {}: step {step} of {total}", self.name));
        }
    }
}

fn train_offline(
    options: &DemoOptions,
    name: &str,
    algorithm: Algorithm,
    steps: u64,
    dataset: &Path,
    run: &Path,
    log: &mut dyn FnMut(&str),
) -> Result<TrainedPolicy, Error> {
    let config = TrainConfig {
        algorithm,
        dataset: dataset.to_owned(),
        steps,
        hidden: options.hidden.clone(),
        seed: options.seed,
        fqe_steps: options.fqe_steps,
        log_every: (steps / 20).max(1),
        checkpoint_every: steps.max(1),
        action: Some(ActionKind::Continuous { low: vec![-1.0; 3], high: vec![1.0; 3] }),
        action_semantics: Some("retrieval-hybrid".into()),
        ..TrainConfig::default()
    };
    clear(run)?;
    let t = Instant::now();
    let summary = taxel_offline_rl::train::train(
        &config,
        run,
        false,
        tch::Device::Cpu,
        &mut Tenths { name, log },
    )?;
    Ok(TrainedPolicy {
        name: name.to_owned(),
        run: run.to_owned(),
        steps,
        seconds: t.elapsed().as_secs_f64(),
        fqe: summary.offline.fqe_initial_value,
        initial_value: summary.offline.initial_value,
        data_return: summary.offline.behaviour_discounted_return,
    })
}

fn loaded(run: &Path) -> Result<Box<dyn Policy>, Error> {
    let env = Retrieval::new(SimOptions::default())?;
    Ok(Box::new(ExportedPolicy::load(run)?.in_env(&env)?))
}

/// `policy` on every object, `options.trials` trials each, the paper's criterion (100 mm within
/// 60 s); trial k of every object and policy starts from the same reset seed.
fn evaluate_all(
    options: &DemoOptions,
    name: &str,
    policy: &mut dyn Policy,
    primitive: bool,
) -> Result<Evaluation, Error> {
    let mut per_object = Vec::new();
    let (mut decisions, mut adjustments, mut a_x_sum) = (0usize, 0usize, 0.0);
    for object in CATALOGUE {
        let mut env = Retrieval::new(SimOptions {
            objects: vec![object.id],
            goal: Goal::Fixed { mm: SUCCESS_MM },
            primitive,
            ..SimOptions::default()
        })?;
        let (mut successes, mut advance) = (0, 0.0);
        for trial in 0..options.trials {
            let mut observation = env.reset(episode_seed(options.seed + 1000, trial as u64));
            policy.reset();
            loop {
                let action = policy.act(&observation)?;
                if let taxel_env::Action::Continuous(a) = &action {
                    decisions += 1;
                    if primitive && a[2] > 0.0 {
                        adjustments += 1;
                    } else {
                        a_x_sum += a[0] as f64;
                    }
                }
                let step = env.step(&action)?;
                observation = step.observation;
                if step.terminated || step.truncated {
                    successes += usize::from(step.info[info::SUCCESS] == 1.0);
                    advance += step.info[info::ADVANCE_MM];
                    break;
                }
            }
        }
        per_object.push(Trials {
            object: object.id,
            successes,
            trials: options.trials,
            mean_advance_mm: advance / options.trials.max(1) as f64,
        });
    }
    let moves = (decisions - adjustments).max(1);
    Ok(Evaluation {
        policy: name.to_owned(),
        per_object,
        decisions,
        adjustment_share: adjustments as f64 / decisions.max(1) as f64,
        mean_a_x: a_x_sum / moves as f64,
    })
}

fn curriculum_run(
    options: &DemoOptions,
    goal: Goal,
    label: &str,
) -> Result<CurriculumAblation, Error> {
    let mut env =
        Retrieval::new(SimOptions { objects: vec![5, 6, 7, 8], goal, ..SimOptions::default() })?;
    let slug = if matches!(goal, Goal::Curriculum { .. }) { "curriculum" } else { "fixed-50" };
    let run = options.out.join(format!("runs/online-{slug}"));
    clear(&run)?;
    let config = TrainConfig {
        algorithm: Algorithm::Sac,
        steps: options.online_steps,
        hidden: options.hidden.clone(),
        seed: options.seed,
        log_every: (options.online_steps / 20).max(1),
        checkpoint_every: options.online_steps.max(1),
        ..TrainConfig::default()
    };
    let summary = train_online(
        &config,
        &OnlineOptions { warmup: (options.online_steps / 10).max(1), epsilon: 0.0 },
        &mut env,
        &run,
        tch::Device::Cpu,
        &mut (),
    )?;
    let reached = |e: &&taxel_offline_rl::online::EpisodeResult| {
        let get = |k: &str| e.info.iter().find(|(n, _)| n == k).map(|(_, v)| *v);
        matches!((get(info::ADVANCE_MM), get(info::GOAL_MM)), (Some(a), Some(g)) if a >= g)
    };
    Ok(CurriculumAblation {
        goal: label.to_owned(),
        env_steps: summary.env_steps,
        first_goal_at: summary.episodes.iter().find(reached).map(|e| e.env_step),
    })
}

fn affordance(options: &DemoOptions) -> Result<String, Error> {
    use taxel_affordance::cv::{cross_validate, CvOptions, Predictor, Protocol};
    use taxel_affordance::nets::Model;
    use taxel_affordance::reference::Reference;
    use taxel_affordance::synth::{synth, SynthOptions};
    use taxel_affordance::train::TrainOptions;
    let data = options.out.join("affordance/explorations");
    clear(&data)?;
    synth(
        &data,
        &SynthOptions {
            objects: options.affordance_objects,
            seed: options.seed,
            ..SynthOptions::default()
        },
    )?;
    let ds = taxel_datasets::Dataset::open(&data)?;
    let run = options.out.join("affordance/cv");
    clear(&run)?;
    let cv = CvOptions {
        // The references beside the networks: what the picture explains, what touch adds.
        models: vec![
            Predictor::Network(Model::Tagn),
            Predictor::Network(Model::Dap),
            Predictor::Reference(Reference::KnnVision),
            Predictor::Reference(Reference::KnnTouch),
        ],
        explorations: vec![1, 5],
        folds: options.affordance_folds,
        protocol: Protocol::Seen,
        seed: options.seed,
        train: TrainOptions { epochs: options.affordance_epochs, ..TrainOptions::default() },
    };
    Ok(cross_validate(&ds, &cv, &run, tch::Device::Cpu, &mut |_, _, _| {})?.markdown)
}
