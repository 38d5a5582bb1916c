//! Gradient steps per second on CPU for DQN, SAC, their CQL variants, IQL and TD3+BC with 256-256
//! MLPs, batch 256, observation dim 9 (the reference: a bare tch 9-256-256-3 MLP with
//! Adam), what sampling and normalisation cost per step, and the whole training loop. `cargo bench -p taxel-offline-rl --bench train`; with glibc's
//! allocator settings as `taxel train` sets them (`TAXEL_BENCH_GLIBC_DEFAULTS=1`: as they come).

use std::sync::Arc;
use std::time::Instant;

use arrow::array::{ArrayRef, BooleanArray, Float32Array, Int64Array};
use indexmap::IndexMap;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use taxel_datasets::columns::frames;
use taxel_datasets::{Dataset, DatasetSpec, DatasetWriter, Dtype, Feature, FrameTasks};
use taxel_offline_rl::algorithm::Algorithm;
use taxel_offline_rl::config::TrainConfig;
use taxel_offline_rl::data::{Columns, OfflineData};
use taxel_offline_rl::train::train;
use tch::nn::{self, Module, OptimizerConfig};
use tch::{Device, Kind, Tensor};

const OBS: usize = 9;

fn synthetic(dir: &std::path::Path, discrete: bool) -> std::path::PathBuf {
    let out = dir.join(if discrete { "discrete" } else { "continuous" });
    let aw = if discrete { 1 } else { 3 };
    let mut features = IndexMap::new();
    features.insert("observation.state".to_owned(), Feature::new(Dtype::Float32, vec![OBS]));
    features.insert(
        "action".to_owned(),
        Feature::new(if discrete { Dtype::Int64 } else { Dtype::Float32 }, vec![aw]),
    );
    features.insert("next.reward".to_owned(), Feature::new(Dtype::Float32, vec![1]));
    features.insert("next.done".to_owned(), Feature::new(Dtype::Bool, vec![1]));
    let mut w = DatasetWriter::create(
        &out,
        DatasetSpec {
            fps: 10,
            robot_type: None,
            features: features.clone(),
            record_sources: false,
        },
    )
    .unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    for _ in 0..100 {
        let n = 1000;
        let obs: Vec<f32> = (0..n * OBS).map(|_| rng.random::<f32>()).collect();
        let act: ArrayRef = if discrete {
            Arc::new(Int64Array::from_iter_values((0..n).map(|_| rng.random_range(0..3))))
        } else {
            Arc::new(Float32Array::from_iter_values(
                (0..n * 3).map(|_| rng.random::<f32>() * 2.0 - 1.0),
            ))
        };
        let cols: Vec<(String, ArrayRef)> = vec![
            ("observation.state".into(), Arc::new(Float32Array::from(obs))),
            ("action".into(), act),
            (
                "next.reward".into(),
                Arc::new(Float32Array::from_iter_values((0..n).map(|_| rng.random::<f32>()))),
            ),
            (
                "next.done".into(),
                Arc::new((0..n).map(|t| Some(t + 1 == n)).collect::<BooleanArray>()),
            ),
        ];
        w.write_episode(&frames(&features, cols).unwrap(), FrameTasks::Same("bench"), None)
            .unwrap();
    }
    w.finish().unwrap();
    out
}

/// Steps per second of `f`: the best of five rounds after a warm-up, since on a shared machine
/// a round can lose much of its speed to neighbours (measured: docs/benchmarks.md).
fn rate(steps: usize, f: &mut dyn FnMut(u64)) -> f64 {
    let round = steps / 5;
    let mut step = 0;
    let mut next = || {
        step += 1;
        step
    };
    for _ in 0..50 {
        f(next());
    }
    (0..5)
        .map(|_| {
            let t = Instant::now();
            for _ in 0..round {
                f(next());
            }
            round as f64 / t.elapsed().as_secs_f64()
        })
        .fold(0.0, f64::max)
}

fn main() {
    let threads: i32 =
        std::env::var("TAXEL_BENCH_THREADS").ok().and_then(|t| t.parse().ok()).unwrap_or(2);
    tch::set_num_threads(threads);
    if std::env::var_os("TAXEL_BENCH_GLIBC_DEFAULTS").is_none() {
        taxel_torch::keep_freed_memory();
    }
    let dir = tempfile::tempdir().unwrap();
    println!("CPU, {threads} threads, batch 256, observation dim 9, hidden 256-256");

    tch::manual_seed(0);
    let vs = nn::VarStore::new(Device::Cpu);
    let net = nn::seq()
        .add(nn::linear(vs.root() / "a", 9, 256, Default::default()))
        .add_fn(|x| x.relu())
        .add(nn::linear(vs.root() / "b", 256, 256, Default::default()))
        .add_fn(|x| x.relu())
        .add(nn::linear(vs.root() / "c", 256, 3, Default::default()));
    let mut opt = nn::Adam::default().build(&vs, 3e-4).unwrap();
    let x = Tensor::rand([256, 9], (Kind::Float, Device::Cpu));
    let y = Tensor::rand([256, 3], (Kind::Float, Device::Cpu));
    let bare =
        rate(2000, &mut |_| opt.backward_step(&net.forward(&x).mse_loss(&y, tch::Reduction::Mean)));
    println!("bare tch 9-256-256-3 MLP + Adam      {bare:8.0} steps/s");
    let mut ours = taxel_torch::Adam::new(&vs, 3e-4);
    let with_ours =
        rate(2000, &mut |_| ours.minimize(&net.forward(&x).mse_loss(&y, tch::Reduction::Mean)));
    println!("  the same with taxel's resumable Adam {with_ours:8.0} steps/s");

    for (alg, discrete, steps) in [
        (Algorithm::Dqn, true, 2000),
        (Algorithm::Sac, false, 1000),
        (Algorithm::Cql, true, 1000),
        (Algorithm::Cql, false, 300),
        (Algorithm::Iql, false, 1000),
        (Algorithm::Td3bc, false, 1000),
    ] {
        let path = synthetic(dir.path(), discrete);
        let ds = Dataset::open(&path).unwrap();
        let data = OfflineData::load(&ds, &Columns::default(), None, 0.0, 0).unwrap();
        let config =
            TrainConfig { algorithm: alg, dataset: path.clone(), ..TrainConfig::default() };
        let mut learner = config.learner(&data, Device::Cpu).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let sample_rate = rate(steps, &mut |_| drop(data.sample(&mut rng, 256, Device::Cpu)));
        let r = rate(steps, &mut |s| {
            let b = data.sample(&mut rng, 256, Device::Cpu);
            learner.update(&b, &mut rng, s);
        });
        let kind = if discrete { "discrete" } else { "continuous" };
        println!(
            "{:<5} {kind:<10} gradient steps         {r:8.0} steps/s = {:.2} × the bare MLP (sampling + normalising a batch alone: {sample_rate:.0}/s, {:.1} % of a step)",
            format!("{alg:?}"),
            r / bare,
            100.0 * r / sample_rate
        );
        // What `taxel train` does: the whole loop with its per-step RNG streams, metrics,
        // checkpoints and the NaN guard (without FQE, which the run reports apart).
        let run = dir.path().join(format!("run-{}-{kind}", alg.name()));
        let summary = train(
            &TrainConfig { steps: steps as u64, fqe_steps: 0, ..config },
            &run,
            false,
            Device::Cpu,
            &mut (),
        )
        .unwrap();
        let real = steps as f64 / summary.training_seconds;
        println!("      {kind:<10} the training loop        {real:8.0} steps/s = {:.2} × the gradient steps alone", real / r);
        std::fs::remove_dir_all(&path).unwrap();
    }
    if tch::Cuda::is_available() {
        println!("(a GPU is present; these numbers are CPU)");
    }
}
