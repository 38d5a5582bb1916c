//! The autoencoder's training epochs on 15 000 × 19 samples (seed 001's size), one thread
//! (numbers, not assertions).
//!
//!   cargo bench -p taxel-encoders --bench autoencoder

use std::time::Instant;

use taxel_encoders::{AeConfig, Autoencoder};

fn main() {
    taxel_torch::set_threads(1);
    tch::manual_seed(0);
    let data: Vec<f32> = Vec::try_from(
        tch::Tensor::rand([15_000, 19], (tch::Kind::Float, tch::Device::Cpu)).flatten(0, -1),
    )
    .unwrap();
    let epochs = 20;
    let t = Instant::now();
    let ae = Autoencoder::train(
        "x",
        &data,
        19,
        AeConfig { max_epochs: epochs, patience: epochs, ..Default::default() },
        tch::Device::Cpu,
    )
    .unwrap();
    let secs = t.elapsed().as_secs_f64();
    let rec = ae.meta.record.unwrap();
    println!(
        "autoencoder 19-10-5-10-19, {} train samples, batch 128, 1 thread: {:.1} ms per epoch",
        rec.train_samples,
        1e3 * secs / rec.epochs as f64
    );
}
