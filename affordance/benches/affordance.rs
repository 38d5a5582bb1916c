//! Seed 003's numbers to watch: AUROC of 10 million scores (sort-bound), tAGN training
//! examples per second on CPU, and the wall time of the bundled five-fold run (`synth` with its
//! defaults, then `cv` with its defaults). `cargo bench -p taxel-affordance --bench affordance`;
//! `TAXEL_BENCH_SCORES` sets the AUROC size, `TAXEL_BENCH_CV=0` leaves out the five-fold run.

use std::time::Instant;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use taxel_affordance::auroc::auroc;
use taxel_affordance::cv::{cross_validate, CvOptions, Predictor, Protocol};
use taxel_affordance::nets::Model;
use taxel_affordance::synth::{self, SynthOptions};
use taxel_affordance::train::{train, TrainOptions};
use tch::Device;

fn env_usize(name: &str, default: usize) -> usize {
    std::env::var(name).ok().and_then(|v| v.parse().ok()).unwrap_or(default)
}

fn main() {
    taxel_torch::keep_freed_memory();
    let n = env_usize("TAXEL_BENCH_SCORES", 10_000_000);
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    // Scores on a grid of 1000 values, so that ties are common as in quantised network outputs.
    let labels: Vec<bool> = (0..n).map(|_| rng.random::<f64>() < 0.3).collect();
    let scores: Vec<f64> = labels
        .iter()
        .map(|&l| ((rng.random::<f64>() + if l { 0.3 } else { 0.0 }) * 1000.0).floor() / 1000.0)
        .collect();
    let started = Instant::now();
    let value = auroc(&scores, &labels).expect("two classes");
    let s = started.elapsed().as_secs_f64();
    println!(
        "auroc: {n} scores in {s:.3} s ({:.1} M scores/s), AUROC {value:.6}",
        n as f64 / s / 1e6
    );

    let dir = tempfile::tempdir().expect("a temporary folder");
    let opts = SynthOptions::default();
    let episodes = synth::generate(&opts);
    let refs: Vec<_> = episodes.iter().collect();
    let train_opts = TrainOptions { epochs: 3, ..TrainOptions::default() };
    let started = Instant::now();
    train(&refs, Model::Tagn, &train_opts, Device::Cpu, &dir.path().join("tagn"), &mut |_, _| {})
        .expect("training");
    let s = started.elapsed().as_secs_f64();
    let metrics = std::fs::read_to_string(dir.path().join("tagn/metrics.csv")).expect("metrics");
    println!("tagn: {} epochs of the bundled test bed in {s:.2} s on {} libtorch threads; per epoch (examples/s):", train_opts.epochs, tch::get_num_threads());
    print!("{metrics}");

    if std::env::var("TAXEL_BENCH_CV").as_deref() != Ok("0") {
        let started = Instant::now();
        let data = dir.path().join("synth");
        synth::synth(&data, &opts).expect("synth");
        let ds = taxel_datasets::Dataset::open(&data).expect("the test bed");
        let cv = CvOptions {
            models: [Model::Tagn, Model::Agn, Model::Dap].map(Predictor::Network).to_vec(),
            explorations: vec![1, 2, 5],
            folds: 5,
            protocol: Protocol::Seen,
            seed: 0,
            train: TrainOptions::default(),
        };
        let report =
            cross_validate(&ds, &cv, &dir.path().join("cv"), Device::Cpu, &mut |_, _, _| {})
                .expect("cv");
        println!("five-fold run (synth + cv, defaults): {:.1} s", started.elapsed().as_secs_f64());
        print!("{}", report.markdown);
    }
}
