//! Ingest benchmark (numbers, not assertions): a ≥ 500 MB zstd MCAP with a 100 Hz XELA-like
//! tactile stream, 100 Hz F/T and 50 Hz poses (ROS1 encoding) is written with the mcap crate, then
//! ingested to Parquet with 1 and 2 worker threads; decompression alone is timed to show the bound.
//!
//!   cargo bench --workspace --bench ingest
//!   TAXEL_BENCH_MB=100 cargo bench --workspace --bench ingest
//!
//! Message bytes are laid out by a small ROS1 serialiser here: this measures speed, the
//! correctness tests use recordings made by the reference tools.

use std::collections::BTreeMap;
use std::io::BufWriter;
use std::path::Path;
use std::time::Instant;

use taxel_ingest::ingest::{ingest, IngestOptions};

const SENS_STREAM: &str = "SensorFull[] sensors\n================================================================================\nMSG: xela_server_ros/SensorFull\nfloat64 time\nstring model\nuint8 sensor_pos\nTaxel[] taxels\nForces[] forces\nfloat32[] temps\n================================================================================\nMSG: xela_server_ros/Taxel\nuint16 x\nuint16 y\nuint16 z\n================================================================================\nMSG: xela_server_ros/Forces\nfloat32 x\nfloat32 y\nfloat32 z\n";
const WRENCH: &str = "Header header\ngeometry_msgs/Wrench wrench\n================================================================================\nMSG: std_msgs/Header\nuint32 seq\ntime stamp\nstring frame_id\n================================================================================\nMSG: geometry_msgs/Wrench\ngeometry_msgs/Vector3 force\ngeometry_msgs/Vector3 torque\n================================================================================\nMSG: geometry_msgs/Vector3\nfloat64 x\nfloat64 y\nfloat64 z\n";
const POSE: &str = "Header header\ngeometry_msgs/Pose pose\n================================================================================\nMSG: std_msgs/Header\nuint32 seq\ntime stamp\nstring frame_id\n================================================================================\nMSG: geometry_msgs/Pose\ngeometry_msgs/Point position\ngeometry_msgs/Quaternion orientation\n================================================================================\nMSG: geometry_msgs/Point\nfloat64 x\nfloat64 y\nfloat64 z\n================================================================================\nMSG: geometry_msgs/Quaternion\nfloat64 x\nfloat64 y\nfloat64 z\nfloat64 w\n";

fn kb(key: &str) -> u64 {
    let s = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    s.lines().find_map(|l| l.strip_prefix(key)).and_then(|v| v.split_whitespace().next()?.parse().ok()).unwrap_or(0)
}

struct Rng(u64);
impl Rng {
    fn f(&mut self) -> f32 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 40) as f32 / (1u64 << 24) as f32
    }
}

fn header(b: &mut Vec<u8>, seq: u32, t: u64, frame: &str) {
    b.extend_from_slice(&seq.to_le_bytes());
    b.extend_from_slice(&((t / 1_000_000_000) as u32).to_le_bytes());
    b.extend_from_slice(&((t % 1_000_000_000) as u32).to_le_bytes());
    b.extend_from_slice(&(frame.len() as u32).to_le_bytes());
    b.extend_from_slice(frame.as_bytes());
}

fn generate(path: &Path, target_bytes: u64) -> u64 {
    let f = BufWriter::new(std::fs::File::create(path).unwrap());
    let mut w = mcap::WriteOptions::new().compression(Some(mcap::Compression::Zstd)).profile("ros1").chunk_size(Some(1 << 20)).create(f).unwrap();
    let meta = BTreeMap::new();
    let s1 = w.add_schema("xela_server_ros/SensStream", "ros1msg", SENS_STREAM.as_bytes()).unwrap();
    let s2 = w.add_schema("geometry_msgs/WrenchStamped", "ros1msg", WRENCH.as_bytes()).unwrap();
    let s3 = w.add_schema("geometry_msgs/PoseStamped", "ros1msg", POSE.as_bytes()).unwrap();
    let c1 = w.add_channel(s1, "/xServTopic", "ros1", &meta).unwrap();
    let c2 = w.add_channel(s2, "/ft_sensor/wrench", "ros1", &meta).unwrap();
    let c3 = w.add_channel(s3, "/ee_pose", "ros1", &meta).unwrap();
    let mut rng = Rng(0x5eed);
    let (mut written, mut tick) = (0u64, 0u32);
    let mut b = Vec::with_capacity(1024);
    let t0 = 1_717_171_717_000_000_000u64;
    while written < target_bytes {
        let t = t0 + tick as u64 * 10_000_000;
        b.clear();
        b.extend_from_slice(&1u32.to_le_bytes());
        b.extend_from_slice(&(t as f64 / 1e9).to_le_bytes());
        b.extend_from_slice(&6u32.to_le_bytes());
        b.extend_from_slice(b"uSPa44");
        b.push(1);
        b.extend_from_slice(&16u32.to_le_bytes());
        for _ in 0..16 {
            for _ in 0..3 {
                b.extend_from_slice(&(30000 + (rng.f() * 9000.0) as u16).to_le_bytes());
            }
        }
        b.extend_from_slice(&16u32.to_le_bytes());
        for _ in 0..48 {
            b.extend_from_slice(&(rng.f() * 2.0 - 1.0).to_le_bytes());
        }
        b.extend_from_slice(&16u32.to_le_bytes());
        for _ in 0..16 {
            b.extend_from_slice(&(29.3 + rng.f()).to_le_bytes());
        }
        let msg = |ch, seq, t| mcap::records::MessageHeader { channel_id: ch, sequence: seq, log_time: t, publish_time: t };
        w.write_to_known_channel(&msg(c1, tick, t + 500_000), &b).unwrap();
        written += b.len() as u64;
        b.clear();
        header(&mut b, tick, t + 3_000_000, "ft_sensor_link");
        for _ in 0..6 {
            b.extend_from_slice(&(rng.f() as f64).to_le_bytes());
        }
        w.write_to_known_channel(&msg(c2, tick, t + 3_300_000), &b).unwrap();
        written += b.len() as u64;
        if tick % 2 == 0 {
            b.clear();
            header(&mut b, tick / 2, t + 1_000_000, "base_link");
            for _ in 0..7 {
                b.extend_from_slice(&(rng.f() as f64).to_le_bytes());
            }
            w.write_to_known_channel(&msg(c3, tick / 2, t + 1_200_000), &b).unwrap();
            written += b.len() as u64;
        }
        tick += 1;
    }
    w.finish().unwrap();
    written
}

fn main() {
    let mb: u64 = std::env::var("TAXEL_BENCH_MB").ok().and_then(|v| v.parse().ok()).unwrap_or(520);
    let base = std::env::var("TAXEL_BENCH_DIR").unwrap_or_else(|_| std::env::temp_dir().display().to_string());
    let dir = tempfile::tempdir_in(base).unwrap();
    let file = dir.path().join("bench.mcap");
    let t = Instant::now();
    let payload = generate(&file, mb << 20);
    let size = std::fs::metadata(&file).unwrap().len();
    let mb_file = size as f64 / 1e6;
    println!(
        "generated {:.0} MB MCAP (zstd, 1 MiB chunks) holding {:.0} MB of messages in {:.1} s",
        mb_file,
        payload as f64 / 1e6,
        t.elapsed().as_secs_f64()
    );

    // Decompression alone, one thread: the floor under everything else.
    let t = Instant::now();
    let mut raw = 0u64;
    for rec in taxel_ingest::mcap::McapWalker::open(&file).unwrap() {
        if let mcap::records::Record::Chunk { header, data } = rec.unwrap().record {
            raw += taxel_ingest::mcap::decompress_chunk(&header, &data).unwrap().len() as u64;
        }
    }
    let secs = t.elapsed().as_secs_f64();
    println!("decompress only, 1 thread: {:.0} MB/s of file ({:.0} MB/s uncompressed)", mb_file / secs, raw as f64 / 1e6 / secs);

    for jobs in [1, 2] {
        let out = dir.path().join(format!("out{jobs}"));
        let _ = std::fs::write("/proc/self/clear_refs", "5");
        let rss_before = kb("VmRSS:");
        let t = Instant::now();
        let rec = ingest(&[file.clone()], &out, &IngestOptions { topics: None, recover: false, jobs, msg_path: None }, &mut |_, _| {}).unwrap();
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
