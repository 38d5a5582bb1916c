//! Feature benchmarks (numbers, not assertions): the seed-000 observation on 100 Hz XELA frames,
//! online, one core. The autoencoder's epochs are taxel-encoders' benchmark.
//!
//!   cargo bench --workspace --bench encodings

use std::time::Instant;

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
}
