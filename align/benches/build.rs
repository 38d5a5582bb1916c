//! Build benchmark (numbers, not assertions): `taxel build` from topic tables to a 100 Hz dataset
//! of the 48 XELA forces, the wrench and the pose, in 60 s episodes, from the ingest benchmark's
//! recording (its zstd MCAP, ingested first; only the build is timed).
//!
//!   cargo bench -p taxel-align --bench build
//!   TAXEL_BENCH_MB=200 cargo bench -p taxel-align --bench build

#[path = "../../ingest/benches/recording/mod.rs"]
mod recording;

use std::time::Instant;

use recording::{generate, kb};
use taxel_align::spec::BuildSpec;
use taxel_ingest::ingest::{ingest, IngestOptions};

fn main() {
    let mb: u64 = std::env::var("TAXEL_BENCH_MB").ok().and_then(|v| v.parse().ok()).unwrap_or(520);
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("bench.mcap");
    generate(&file, mb << 20);
    let tables = dir.path().join("tables");
    ingest(
        std::slice::from_ref(&file),
        &tables,
        &IngestOptions { topics: None, recover: false, jobs: 2, msg_path: None },
        &mut |_, _| {},
    )
    .unwrap();
    let spec: BuildSpec = toml::from_str(
        r#"
fps = 100
[episodes]
by = "markers"
topic = "/episode"
start = "episode_start"
end = "episode_end"
unterminated = "end"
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
    let rss_before = kb("VmRSS:");
    let _ = std::fs::write("/proc/self/clear_refs", "5");
    let t = Instant::now();
    let built = taxel_align::build(
        &spec,
        &[tables],
        &out,
        &IngestOptions { topics: None, recover: false, jobs: 1, msg_path: None },
    )
    .unwrap();
    let secs = t.elapsed().as_secs_f64();
    println!(
        "build (100 Hz, tactile 48 + wrench 3 + pose 3, hold): {} frames in {secs:.1} s = {:.0} frames/s, peak RSS {:.0} MB (was {:.0} MB before)",
        built.written.frames,
        built.written.frames as f64 / secs,
        kb("VmHWM:") as f64 / 1e3,
        rss_before as f64 / 1e3
    );
}
