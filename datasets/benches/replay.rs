//! Dataset benchmarks (numbers, not assertions): minibatch sampling throughput from a large
//! dataset, and the peak memory of merging two large datasets.
//!
//!   cargo bench -p taxel-datasets --bench replay            (10 M frames, 2 x ~1 GB merge)
//!   TAXEL_BENCH_FRAMES=1000000 cargo bench -p taxel-datasets --bench replay
//!
//! Peak memory is Linux's VmHWM, reset through /proc/self/clear_refs before each phase.

use std::path::Path;
use std::sync::Arc;
use std::time::Instant;

use arrow::array::{ArrayRef, BooleanArray, Float32Array, RecordBatch};
use arrow::datatypes::{Field, Schema};
use indexmap::IndexMap;
use taxel_datasets::columns::wrap_rows;
use taxel_datasets::merge::{merge, MergeOptions, Source};
use taxel_datasets::transitions::{Batch, Sampler, Transitions};
use taxel_datasets::{Dataset, DatasetSpec, DatasetWriter, Dtype, Feature, FrameTasks};

const OBS: usize = 64;
const ACT: usize = 3;
const EPISODE: usize = 1000;

fn proc_status_kb(key: &str) -> u64 {
    let s = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    s.lines()
        .find_map(|l| l.strip_prefix(key))
        .and_then(|v| v.split_whitespace().next()?.parse().ok())
        .unwrap_or(0)
}

fn reset_peak() {
    let _ = std::fs::write("/proc/self/clear_refs", "5");
}

fn spec() -> DatasetSpec {
    let mut features = IndexMap::new();
    features.insert("observation.state".to_owned(), Feature::new(Dtype::Float32, vec![OBS]));
    features.insert("action".to_owned(), Feature::new(Dtype::Float32, vec![ACT]));
    features.insert("next.reward".to_owned(), Feature::new(Dtype::Float32, vec![1]));
    features.insert("next.done".to_owned(), Feature::new(Dtype::Bool, vec![1]));
    DatasetSpec { fps: 100, robot_type: None, features, record_sources: false }
}

/// Writes `frames` frames in episodes of 1000 with cheap pseudo-random values.
fn generate(out: &Path, frames: usize, salt: u32) {
    let spec = spec();
    let mut w = DatasetWriter::create(out, spec.clone()).unwrap();
    let mut x = 0x9e37_79b9u32 ^ salt;
    let mut next = move || {
        x ^= x << 13;
        x ^= x >> 17;
        x ^= x << 5;
        (x as f32 / u32::MAX as f32) * 2.0 - 1.0
    };
    let fields: Vec<Field> = spec
        .features
        .iter()
        .map(|(n, f)| Field::new(n, taxel_datasets::columns::arrow_type(f).unwrap(), true))
        .collect();
    let schema = Arc::new(Schema::new(fields));
    for e in 0..frames.div_ceil(EPISODE) {
        let n = EPISODE.min(frames - e * EPISODE);
        let col = |name: &str, width: usize, next: &mut dyn FnMut() -> f32| -> ArrayRef {
            let values = Float32Array::from_iter_values((0..n * width).map(|_| next()));
            wrap_rows(&spec.features[name], Arc::new(values)).unwrap()
        };
        let batch = RecordBatch::try_new(
            schema.clone(),
            vec![
                col("observation.state", OBS, &mut next),
                col("action", ACT, &mut next),
                col("next.reward", 1, &mut next),
                Arc::new(BooleanArray::from_iter((0..n).map(|t| Some(t + 1 == n)))),
            ],
        )
        .unwrap();
        w.write_episode(&batch, FrameTasks::Same("bench"), None).unwrap();
    }
    w.finish().unwrap();
}

fn dir_bytes(p: &Path) -> u64 {
    std::fs::read_dir(p)
        .unwrap()
        .flatten()
        .map(|e| {
            if e.file_type().unwrap().is_dir() {
                dir_bytes(&e.path())
            } else {
                e.metadata().unwrap().len()
            }
        })
        .sum()
}

fn main() {
    // `cargo bench` passes --bench; nothing else is taken from the command line.
    let frames: usize =
        std::env::var("TAXEL_BENCH_FRAMES").ok().and_then(|v| v.parse().ok()).unwrap_or(10_000_000);
    let tmp = tempfile::tempdir_in(
        std::env::var("TAXEL_BENCH_DIR")
            .unwrap_or_else(|_| std::env::temp_dir().display().to_string()),
    )
    .unwrap();

    let big = tmp.path().join("big");
    let t = Instant::now();
    generate(&big, frames, 1);
    let secs = t.elapsed().as_secs_f64();
    println!(
        "write: {frames} frames ({:.0} MB on disk) in {secs:.1} s = {:.2} M frames/s",
        dir_bytes(&big) as f64 / 1e6,
        frames as f64 / secs / 1e6
    );

    reset_peak();
    let t = Instant::now();
    let ds = Dataset::open(&big).unwrap();
    let transitions = Transitions::load(&ds, &["observation.state"], "action").unwrap();
    let loaded_mb = (transitions.obs.data.len()
        + transitions.action.data.len()
        + transitions.reward.len()) as f64
        * 4.0
        / 1e6;
    println!(
        "open + load: {:.1} s, {} transitions, columns {loaded_mb:.0} MB, peak RSS {:.0} MB",
        t.elapsed().as_secs_f64(),
        transitions.len(),
        proc_status_kb("VmHWM:") as f64 / 1e3
    );
    let mut batch = Batch::new(256, OBS, ACT);
    let mut sampler = Sampler::new(0);
    let rss_before = proc_status_kb("VmRSS:");
    let iters = 40_000;
    let t = Instant::now();
    let mut checksum = 0.0f32;
    for _ in 0..iters {
        sampler.sample(&transitions, &mut batch).expect("the bench dataset has transitions");
        checksum += batch.obs[0];
    }
    let secs = t.elapsed().as_secs_f64();
    println!(
        "sample: {iters} batches of 256 in {secs:.2} s = {:.2} M transitions/s on one core; RSS grew by {} kB (checksum {checksum:.3})",
        (iters * 256) as f64 / secs / 1e6,
        proc_status_kb("VmRSS:").saturating_sub(rss_before)
    );
    drop(transitions);
    drop(ds);

    // Two datasets of about 1 GB each (3.5 M frames of 64 + 3 + 1 floats).
    let merge_frames: usize = std::env::var("TAXEL_BENCH_MERGE_FRAMES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(3_500_000);
    let (a, b) = (tmp.path().join("a"), tmp.path().join("b"));
    generate(&a, merge_frames, 2);
    generate(&b, merge_frames, 3);
    let input_mb = (dir_bytes(&a) + dir_bytes(&b)) as f64 / 1e6;
    reset_peak();
    let t = Instant::now();
    let sources = vec![Source { tag: "a".into(), path: a }, Source { tag: "b".into(), path: b }];
    let report =
        merge(&sources, &tmp.path().join("merged"), &MergeOptions::default(), &mut |_, _| {})
            .unwrap();
    let secs = t.elapsed().as_secs_f64();
    println!(
        "merge: {input_mb:.0} MB of input, {} frames in {secs:.1} s ({:.0} MB/s), peak RSS {:.0} MB",
        report.written.frames,
        input_mb / secs,
        proc_status_kb("VmHWM:") as f64 / 1e3
    );
}
