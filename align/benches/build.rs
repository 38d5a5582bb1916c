//! Build benchmark (numbers, not assertions): `taxel build` from topic tables to a 100 Hz dataset
//! of the 48 XELA forces, the wrench and the pose, in 60 s episodes. The recording (100 Hz
//! tactile and F/T, 50 Hz poses, episode markers) is written here as JSON messages by the mcap
//! crate and ingested first; only the build is timed.
//!
//!   cargo bench -p taxel-align --bench build
//!   TAXEL_BENCH_SECONDS=600 cargo bench -p taxel-align --bench build

use std::collections::BTreeMap;
use std::io::BufWriter;
use std::path::Path;
use std::time::Instant;

use serde_json::json;
use taxel_align::spec::BuildSpec;
use taxel_ingest::ingest::{ingest, IngestOptions};

fn kb(key: &str) -> u64 {
    let s = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    s.lines().find_map(|l| l.strip_prefix(key)).and_then(|v| v.split_whitespace().next()?.parse().ok()).unwrap_or(0)
}

/// `seconds` of recording, 60 s episodes one after the other.
fn recording(path: &Path, seconds: u64) {
    let f = BufWriter::new(std::fs::File::create(path).unwrap());
    let mut w = mcap::WriteOptions::new().compression(Some(mcap::Compression::Zstd)).chunk_size(Some(1 << 20)).create(f).unwrap();
    let meta = BTreeMap::new();
    let xyz = r#"{"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"},"z":{"type":"number"}}}"#;
    let schema = |w: &mut mcap::Writer<_>, name: &str, props: String| w.add_schema(name, "jsonschema", format!(r#"{{"type":"object","properties":{props}}}"#).as_bytes()).unwrap();
    let s_xela = schema(&mut w, "SensStream", format!(r#"{{"sensors":{{"type":"array","items":{{"type":"object","properties":{{"forces":{{"type":"array","items":{xyz}}}}}}}}}}}"#));
    let s_wrench = schema(&mut w, "Wrench", format!(r#"{{"wrench":{{"type":"object","properties":{{"force":{xyz},"torque":{xyz}}}}}}}"#));
    let s_pose = schema(&mut w, "Pose", format!(r#"{{"pose":{{"type":"object","properties":{{"position":{xyz}}}}}}}"#));
    let s_marker = schema(&mut w, "Marker", r#"{"data":{"type":"string"}}"#.to_owned());
    let xela = w.add_channel(s_xela, "/xServTopic", "json", &meta).unwrap();
    let wrench = w.add_channel(s_wrench, "/ft_sensor/wrench", "json", &meta).unwrap();
    let pose = w.add_channel(s_pose, "/ee_pose", "json", &meta).unwrap();
    let marker = w.add_channel(s_marker, "/episode", "json", &meta).unwrap();
    let mut put = |ch: u16, t: u64, v: serde_json::Value| w.write_to_known_channel(&mcap::records::MessageHeader { channel_id: ch, sequence: 0, log_time: t, publish_time: t }, v.to_string().as_bytes()).unwrap();
    let v = |k: u64, i: u64| ((k * 7 + i * 13) % 1000) as f64 / 1000.0;
    for k in 0..seconds * 100 {
        let t = 1_000_000_000 + k * 10_000_000;
        if k % 6000 == 0 {
            put(marker, t, json!({"data": format!("episode_start {}", k / 6000)}));
        }
        let forces: Vec<_> = (0..16).map(|i| json!({"x": v(k, i), "y": v(k, i + 1), "z": v(k, i + 2)})).collect();
        put(xela, t, json!({"sensors": [{"forces": forces}]}));
        put(wrench, t, json!({"wrench": {"force": {"x": v(k, 1), "y": v(k, 2), "z": v(k, 3)}, "torque": {"x": 0.0, "y": 0.0, "z": 0.0}}}));
        if k % 2 == 0 {
            put(pose, t, json!({"pose": {"position": {"x": v(k, 4), "y": v(k, 5), "z": v(k, 6)}}}));
        }
        if k % 6000 == 5995 || k + 1 == seconds * 100 {
            put(marker, t, json!({"data": format!("episode_end {}", k / 6000)}));
        }
    }
    w.finish().unwrap();
}

fn main() {
    let seconds: u64 = std::env::var("TAXEL_BENCH_SECONDS").ok().and_then(|v| v.parse().ok()).unwrap_or(1800);
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("bench.mcap");
    recording(&file, seconds);
    let tables = dir.path().join("tables");
    ingest(std::slice::from_ref(&file), &tables, &IngestOptions { topics: None, recover: false, jobs: 2, msg_path: None }, &mut |_, _| {}).unwrap();
    let spec: BuildSpec = toml::from_str(
        r#"
fps = 100
[episodes]
by = "markers"
topic = "/episode"
start = "episode_start"
end = "episode_end"
[[observation]]
name = "observation.tactile"
topic = "/xServTopic"
field = "sensors[0].forces[*].{x,y,z}"
[[observation]]
name = "observation.wrench"
topic = "/ft_sensor/wrench"
field = "wrench.force.{x,y,z}"
[[observation]]
name = "observation.ee_position"
topic = "/ee_pose"
field = "pose.position"
"#,
    )
    .unwrap();
    let out = dir.path().join("built");
    let _ = std::fs::write("/proc/self/clear_refs", "5");
    let t = Instant::now();
    let built = taxel_align::build(&spec, &[tables], &out, &IngestOptions { topics: None, recover: false, jobs: 1, msg_path: None }).unwrap();
    let secs = t.elapsed().as_secs_f64();
    println!(
        "build ({seconds} s recorded, 100 Hz, tactile 48 + wrench 3 + pose 3, hold): {} frames in {} episodes in {secs:.2} s = {:.0} frames/s, peak RSS {:.0} MB",
        built.written.frames,
        built.written.episodes,
        built.written.frames as f64 / secs,
        kb("VmHWM:") as f64 / 1e3
    );
}
