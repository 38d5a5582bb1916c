//! Ingest benchmark (numbers, not assertions). The same ≥ 500 MB recording (a 100 Hz XELA-like
//! tactile stream, 100 Hz F/T, 50 Hz poses) is written three ways: a zstd MCAP (ROS1 encoding,
//! the mcap crate's writer), an lz4 ROS1 bag and a rosbag2 `.db3` (CDR). Each is ingested to
//! Parquet with 1 and 2 worker threads; decompression alone is timed to show the bound.
//!
//!   cargo bench --workspace --bench ingest
//!   TAXEL_BENCH_MB=100 TAXEL_BENCH_FORMATS=mcap,bag,db3 cargo bench --workspace --bench ingest
//!
//! The recording's writers are in `recording/`.

mod recording;

use std::path::Path;
use std::time::Instant;

use recording::{generate, generate_bag, generate_db3, kb};
use taxel_ingest::ingest::{ingest, IngestOptions};

fn main() {
    let mb: u64 = std::env::var("TAXEL_BENCH_MB").ok().and_then(|v| v.parse().ok()).unwrap_or(520);
    let base = std::env::var("TAXEL_BENCH_DIR").unwrap_or_else(|_| std::env::temp_dir().display().to_string());
    let formats = std::env::var("TAXEL_BENCH_FORMATS").unwrap_or_else(|_| "mcap,bag,db3".into());
    let dir = tempfile::tempdir_in(base).unwrap();
    for format in formats.split(',') {
        let file = dir.path().join(format!("bench.{format}"));
        let t = Instant::now();
        match format {
            "mcap" => {
                generate(&file, mb << 20);
            }
            "bag" => generate_bag(&file, mb << 20),
            "db3" => generate_db3(&file, mb << 20),
            other => panic!("unknown format {other}: mcap, bag or db3"),
        }
        let mb_file = std::fs::metadata(&file).unwrap().len() as f64 / 1e6;
        println!("\n{format}: generated {mb_file:.0} MB in {:.1} s", t.elapsed().as_secs_f64());
        if format == "mcap" {
            decompress_only(&file, mb_file);
        }
        run_ingest(dir.path(), &file, mb_file);
        std::fs::remove_file(&file).unwrap();
    }
}

fn decompress_only(file: &Path, mb_file: f64) {
    // Decompression alone, one thread: the floor under everything else.
    let t = Instant::now();
    let mut raw = 0u64;
    for rec in taxel_ingest::mcap::McapWalker::open(file).unwrap() {
        if let mcap::records::Record::Chunk { header, data } = rec.unwrap().record {
            raw += taxel_ingest::mcap::decompress_chunk(&header, &data).unwrap().len() as u64;
        }
    }
    let secs = t.elapsed().as_secs_f64();
    println!("decompress only, 1 thread: {:.0} MB/s of file ({:.0} MB/s uncompressed)", mb_file / secs, raw as f64 / 1e6 / secs);
}

fn run_ingest(dir: &Path, file: &Path, mb_file: f64) {
    for jobs in [1, 2] {
        let out = dir.join(format!("out{jobs}"));
        let _ = std::fs::write("/proc/self/clear_refs", "5");
        let rss_before = kb("VmRSS:");
        let t = Instant::now();
        let rec = ingest(&[file.to_owned()], &out, &IngestOptions { topics: None, recover: false, jobs, msg_path: None }, &mut |_, _| {}).unwrap();
        let secs = t.elapsed().as_secs_f64();
        let parquet: u64 = std::fs::read_dir(out.join("topics")).unwrap().flatten().map(|e| e.metadata().unwrap().len()).sum();
        println!(
            "ingest --jobs {jobs}: {} messages in {secs:.1} s = {:.0} MB/s of recording ({:.0} MB/s per thread), Parquet {:.0} MB, peak RSS {:.0} MB (was {:.0} MB before)",
            rec.message_count,
            mb_file / secs,
            mb_file / secs / jobs as f64,
            parquet as f64 / 1e6,
            kb("VmHWM:") as f64 / 1e3,
            rss_before as f64 / 1e3
        );
        std::fs::remove_dir_all(&out).unwrap();
    }
}
