//! Every learner trains from a dataset file written by `collect`, exports a policy that the
//! rebuild from policy.json + policy.safetensors alone (the README's PyTorch recipe, here in tch)
//! reproduces, resumes exactly, and stops on NaN keeping its last good checkpoint.

use std::path::Path;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use taxel_datasets::Dataset;
use taxel_env::{Action, Env, EnvOptions, RandomPolicy, Registry};
use taxel_offline_rl::algorithm::Algorithm;
use taxel_offline_rl::collect::{collect, CollectOptions};
use taxel_offline_rl::config::TrainConfig;
use taxel_offline_rl::data::{Columns, OfflineData};
use taxel_offline_rl::export::export_policy;
use taxel_offline_rl::nets::{Layer, Output};
use taxel_offline_rl::policy::{ExportedPolicy, PolicyJson};
use taxel_offline_rl::train::train;
use taxel_offline_rl::Error;
use taxel_torch::run::read_metrics;
use tch::{Device, Kind, Tensor};

fn dataset(dir: &Path, env_name: &str, steps: usize) -> std::path::PathBuf {
    let out = dir.join(format!("{env_name}-data"));
    let (registry, none) = (Registry::builtin(), EnvOptions::default());
    let mut e = registry.make(env_name, &none).unwrap();
    let mut heuristic = registry.controller(env_name, "heuristic", &none).unwrap();
    let opts = CollectOptions { epsilon: 0.3, noise: 0.3, steps, seed: 5 };
    collect(e.as_mut(), heuristic.as_mut(), &opts, &out).unwrap();
    out
}

fn small(algorithm: Algorithm, data: &Path) -> TrainConfig {
    TrainConfig {
        algorithm,
        dataset: data.to_owned(),
        hidden: vec![32, 32],
        batch_size: 64,
        log_every: 50,
        checkpoint_every: 100,
        fqe_steps: 50,
        ..TrainConfig::default()
    }
}

/// The README's PyTorch recipe, line for line, in tch: nothing of taxel but the two files.
fn rebuild(dir: &Path, obs: &Tensor) -> Tensor {
    let p: PolicyJson =
        serde_json::from_str(&std::fs::read_to_string(dir.join("policy.json")).unwrap()).unwrap();
    let w = Tensor::read_safetensors(dir.join("policy.safetensors")).unwrap();
    let get = |n: &str| w.iter().find(|(k, _)| k == n).unwrap().1.shallow_clone();
    let layer = |x: &Tensor, l: &Layer| {
        let y = x.matmul(&get(&l.weight).tr()) + get(&l.bias);
        match serde_json::to_value(l.activation).unwrap().as_str().unwrap() {
            "relu" => y.relu(),
            "tanh" => y.tanh(),
            _ => y,
        }
    };
    let o = &p.observation.normalizer;
    let mut x = (obs - Tensor::from_slice(&o.mean)) / Tensor::from_slice(&o.std);
    for l in &p.network.trunk {
        x = layer(&x, l);
    }
    match (&p.network.output, &p.action) {
        (Output::Q { heads, value }, _) => {
            let qs: Vec<Tensor> = heads.iter().map(|h| layer(&x, h)).collect();
            let qs: Vec<Tensor> = match value {
                Some(v) => {
                    let v = layer(&x, v);
                    qs.iter().map(|q| &v + q - q.mean_dim(1, true, Kind::Float)).collect()
                }
                None => qs,
            };
            Tensor::stack(&qs.iter().map(|q| q.argmax(1, false)).collect::<Vec<_>>(), 1)
                .to_kind(Kind::Float)
        }
        (Output::Tanh { mean }, taxel_offline_rl::data::ActionKind::Continuous { low, high }) => {
            let a = layer(&x, mean).tanh();
            let (lo, hi) = (Tensor::from_slice(low), Tensor::from_slice(high));
            &lo + (a + 1.0) / 2.0 * (hi - &lo)
        }
        (Output::Rbf { .. }, _) => panic!("the RBF policy has its own recipe"),
        _ => unreachable!(),
    }
}

#[test]
fn exported_policies_match_the_learner_and_a_rebuild_from_the_files() {
    tch::set_num_threads(1);
    let dir = tempfile::tempdir().unwrap();
    let cart = dataset(dir.path(), "cartpole", 1500);
    let pend = dataset(dir.path(), "pendulum", 1000);
    let mut factorised = small(Algorithm::Dqn, &cart);
    factorised.dqn.dueling = true;
    let cases = [
        ("dqn-dueling", factorised, &cart),
        ("sac", small(Algorithm::Sac, &pend), &pend),
        ("iql", small(Algorithm::Iql, &pend), &pend),
        ("td3bc", small(Algorithm::Td3bc, &pend), &pend),
        ("bc-discrete", small(Algorithm::Bc, &cart), &cart),
        ("bc-continuous", small(Algorithm::Bc, &pend), &pend),
        ("rbfq", small(Algorithm::Rbfq, &cart), &cart),
    ];
    for (name, config, data) in cases {
        let ds = Dataset::open(data).unwrap();
        let d = OfflineData::load(&ds, &Columns::default(), None, 0.0, 0).unwrap();
        let mut learner = config.learner(&d, Device::Cpu).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        for step in 1..=30 {
            let b = d.sample(&mut rng, 64, Device::Cpu);
            learner.update(&b, &mut rng, step);
        }
        let out = dir.path().join(name);
        std::fs::create_dir_all(&out).unwrap();
        export_policy(learner.as_ref(), &d, &config, &out).unwrap();
        let frames: Vec<u32> = (0..200).collect();
        let raw = Tensor::from_slice(
            &frames
                .iter()
                .flat_map(|&f| d.transitions.obs.row(f as usize).to_vec())
                .collect::<Vec<f32>>(),
        )
        .view([200, d.obs_dim as i64]);
        let learner_action = d.action.clone();
        let ours = learner.act(&d.observations(&frames, Device::Cpu));
        let ours_env: Vec<f32> = (0..200)
            .flat_map(|i| {
                learner_action.to_env(&Vec::<f32>::try_from(ours.get(i).flatten(0, -1)).unwrap())
            })
            .collect();
        let exported = ExportedPolicy::load(&out).unwrap().act(&raw);
        let exported: Vec<f32> = Vec::try_from(exported.flatten(0, -1)).unwrap();
        for (a, b) in ours_env.iter().zip(&exported) {
            assert!((a - b).abs() < 1e-4, "{name}: the exported policy acts {b}, the learner {a}");
        }
        if name != "rbfq" {
            let rebuilt: Vec<f32> = Vec::try_from(rebuild(&out, &raw).flatten(0, -1)).unwrap();
            for (a, b) in rebuilt.iter().zip(&exported) {
                assert!((a - b).abs() < 1e-5, "{name}: the rebuild acts {a}, taxel {b}");
            }
        }
    }
    // Seed 000's hybrid action, by its name and by its first one (the seed's folder).
    for name in ["retrieval-hybrid", "seed000-hybrid"] {
        let mut hybrid = small(Algorithm::Sac, &pend);
        hybrid.action_semantics = Some(name.into());
        hybrid.steps = 20;
        let run = dir.path().join(name);
        train(&hybrid, &run, false, Device::Cpu, &mut ()).unwrap();
        let p: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(run.join("policy.json")).unwrap())
                .unwrap();
        assert_eq!(p["semantics"]["name"], "retrieval-hybrid");
        assert_eq!(p["semantics"]["primitive_mm"], 30.0);
        assert_eq!(p["semantics"]["move_mm"], serde_json::json!([0.5, 0.2]));
    }
}

#[test]
fn resume_gives_the_metrics_of_an_uninterrupted_run() {
    tch::set_num_threads(1);
    let dir = tempfile::tempdir().unwrap();
    for (alg, env_name) in [
        (Algorithm::Dqn, "cartpole"),
        (Algorithm::Sac, "pendulum"),
        (Algorithm::Iql, "pendulum"),
        (Algorithm::Td3bc, "pendulum"),
    ] {
        let data = dir.path().join(format!("{env_name}-data"));
        if !data.exists() {
            dataset(dir.path(), env_name, 1500);
        }
        let mut config = small(alg, &data);
        config.steps = 300;
        // The first part must decay IQL's actor learning rate over the whole run's length too.
        config.iql.cosine_steps = Some(300);
        let env_name = format!("{env_name}-{}", alg.name());
        let whole = dir.path().join(format!("{env_name}-whole"));
        train(&config, &whole, false, Device::Cpu, &mut ()).unwrap();
        let parts = dir.path().join(format!("{env_name}-parts"));
        train(&TrainConfig { steps: 200, ..config.clone() }, &parts, false, Device::Cpu, &mut ())
            .unwrap();
        let err = train(&config, &parts, false, Device::Cpu, &mut ()).unwrap_err().to_string();
        assert!(err.contains("--resume"), "{err}");
        let s = train(&config, &parts, true, Device::Cpu, &mut ()).unwrap();
        assert_eq!(s.resumed_from, Some(200));
        let (a, b) = (
            read_metrics(&whole.join("metrics.csv")).unwrap(),
            read_metrics(&parts.join("metrics.csv")).unwrap(),
        );
        assert_eq!(a.len(), 6);
        assert_eq!(a, b, "{env_name}: resumed metrics differ");
        let pa = std::fs::read(whole.join("policy.safetensors")).unwrap();
        assert_eq!(
            pa,
            std::fs::read(parts.join("policy.safetensors")).unwrap(),
            "{env_name}: the final weights differ"
        );
    }
}

#[test]
fn zero_intervals_are_refused_before_anything_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let data = dataset(dir.path(), "cartpole", 300);
    for field in
        ["log_every", "checkpoint_every", "fqe_target_every", "batch_size", "td3bc.policy_delay"]
    {
        let mut config = small(Algorithm::Dqn, &data);
        match field {
            "log_every" => config.log_every = 0,
            "checkpoint_every" => config.checkpoint_every = 0,
            "fqe_target_every" => config.fqe_target_every = 0,
            "td3bc.policy_delay" => config.td3bc.policy_delay = 0,
            _ => config.batch_size = 0,
        }
        let run = dir.path().join(field);
        let err = train(&config, &run, false, Device::Cpu, &mut ()).unwrap_err().to_string();
        assert!(err.contains(&format!("{field} = 0")), "{err}");
        assert!(!run.exists(), "{field}: nothing written");
    }
}

#[test]
fn divergence_stops_with_an_error_and_keeps_the_last_good_checkpoint() {
    tch::set_num_threads(1);
    let dir = tempfile::tempdir().unwrap();
    let data = dataset(dir.path(), "cartpole", 1500);
    let mut config = small(Algorithm::Dqn, &data);
    config.lr = 1e12;
    config.dqn.loss = taxel_offline_rl::dqn::TdLoss::Mse;
    config.checkpoint_every = 1;
    config.steps = 1000;
    let run = dir.path().join("run");
    let err = train(&config, &run, false, Device::Cpu, &mut ()).unwrap_err();
    let Error::Diverged { step, checkpoint, .. } = &err else { panic!("{err}") };
    assert!(*step < 1000, "{err}");
    assert!(checkpoint.starts_with("step "), "{err}");
    let kept: Vec<_> = std::fs::read_dir(run.join("checkpoints"))
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.path().join("state.json").is_file())
        .collect();
    assert!(!kept.is_empty(), "a good checkpoint is kept");
    assert!(!run.join("policy.json").exists(), "no policy is exported from a diverged run");
}

#[test]
fn collect_writes_what_the_environment_did() {
    let dir = tempfile::tempdir().unwrap();
    let mut e = Registry::builtin().make("cartpole", &EnvOptions::default()).unwrap();
    let out = dir.path().join("d");
    let mut random = RandomPolicy::new(e.action_space(), 2);
    let c = collect(
        e.as_mut(),
        &mut random,
        &CollectOptions { epsilon: 0.0, noise: 0.0, steps: 700, seed: 2 },
        &out,
    )
    .unwrap();
    let ds = Dataset::open(&out).unwrap();
    assert_eq!(
        c.written.frames as usize,
        700 + ds.episodes.len(),
        "each episode adds its final observation"
    );
    let returns: f64 = c.returns.returns.iter().sum();
    assert_eq!(returns, 700.0, "CartPole pays 1 per step");
    let t = taxel_datasets::transitions::Transitions::load(&ds, &["observation.state"], "action")
        .unwrap();
    assert_eq!(t.len(), 700);
    // Replaying the recorded actions from the recorded first state reproduces the observations.
    let first = ds.episodes[0].clone();
    let obs = t.obs.row(first.from as usize);
    let mut cp =
        taxel_env::CartPole { state: [obs[0] as f64, obs[1] as f64, obs[2] as f64, obs[3] as f64] };
    let s =
        cp.step(&Action::Discrete(vec![t.action.row(first.from as usize)[0] as usize])).unwrap();
    let next = t.obs.row(first.from as usize + 1);
    for (a, b) in s.observation.iter().zip(next) {
        assert!((a - b).abs() < 1e-6);
    }
}
