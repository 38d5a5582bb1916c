//! Feature benchmarks (numbers, not assertions): the seed-000 observation on 100 Hz XELA frames,
//! online, one core; and autoencoder training epochs on 15 000 × 19 samples (seed 001's size).
//!
//!   cargo bench --workspace --bench encodings

use std::time::Instant;

use taxel_features::autoencoder::{AeConfig, Autoencoder};
use taxel_features::retrieval_state::RetrievalObservation;
use taxel_features::slip::SlipParams;
use taxel_features::xela::PatchLayout;

fn main() {
    let frames = 2_000_000usize;
    let mut x = 0x1234_5678u32;
    let patches: Vec<f32> = (0..4096 * 48)
        .map(|_| {
            x ^= x << 13;
            x ^= x >> 17;
            x ^= x << 5;
            x as f32 / u32::MAX as f32
        })
        .collect();
    let mut enc = RetrievalObservation::new(PatchLayout::default(), SlipParams::default());
    let mut out = [0.0f32; 9];
    let mut checksum = 0.0f32;
    let t = Instant::now();
    for i in 0..frames {
        let p = &patches[(i % 4096) * 48..(i % 4096 + 1) * 48];
        enc.push(p, &mut out);
        checksum += out[8];
    }
    let secs = t.elapsed().as_secs_f64();
    println!("seed-000 observation (f_n, f_x, mu_FFT over 32 samples), online: {:.2} M frames/s on one core (checksum {checksum:.1})", frames as f64 / secs / 1e6);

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
