//! End-to-end: `taxel inspect` and `taxel ingest` on the MCAP fixtures, checked against their
//! truth files, and the exit codes and messages of damaged inputs.

use std::path::PathBuf;
use std::process::{Command, Output};

use taxel_test_support::{fixtures, python, root};

fn taxel(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_taxel")).args(args).output().expect("taxel runs")
}

fn json_of(out: &Output) -> serde_json::Value {
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).unwrap()
}

fn truth(name: &str) -> serde_json::Value {
    serde_json::from_str(
        &std::fs::read_to_string(fixtures().join(format!("mcap/{name}.truth.json"))).unwrap(),
    )
    .unwrap()
}

#[test]
fn inspect_reads_the_summary_or_scans() {
    for (name, source) in [("ros2_lz4.mcap", "summary"), ("ros2_unindexed.mcap", "scan")] {
        let path = fixtures().join("mcap").join(name);
        let i = json_of(&taxel(&["--json", "inspect", path.to_str().unwrap()]));
        let t = truth(name);
        assert_eq!(i["source"], source);
        assert_eq!(i["message_count"], t["message_count"]);
        assert_eq!(i["start_time"], t["start_time"]);
        assert_eq!(i["end_time"], t["end_time"]);
        assert_eq!(i["chunks"], t["file_info"]["chunk_count"]);
        assert_eq!(i["compressions"], serde_json::json!(["lz4"]));
        for topic in t["topics"].as_array().unwrap() {
            let row = i["topics"]
                .as_array()
                .unwrap()
                .iter()
                .find(|r| r["topic"] == topic["topic"])
                .unwrap();
            assert_eq!(row["count"], topic["message_count"], "{name} {}", topic["topic"]);
            assert_eq!(row["type"], topic["message_type"]);
        }
    }
}

#[test]
fn ingest_selected_topics() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let f = fixtures().join("mcap/ros1_zstd.mcap");
    let rec = json_of(&taxel(&[
        "--json",
        "ingest",
        f.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--topics",
        "/xServTopic,/episode",
    ]));
    let names: Vec<&str> =
        rec["tables"].as_array().unwrap().iter().map(|t| t["name"].as_str().unwrap()).collect();
    assert_eq!(names, ["episode", "xServTopic"]);
    assert_eq!(rec["message_count"], 1004);
    assert_eq!(rec["skipped_messages"], 2958 - 1004);
    assert!(out.join("topics/xServTopic.parquet").is_file());
    let on_disk: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("recording.json")).unwrap())
            .unwrap();
    assert_eq!(on_disk["tables"][1]["rows"], 1000);
    assert_eq!(on_disk["tables"][1]["schema_encoding"], "ros1msg");
    assert!(on_disk["tables"][1]["schema"]
        .as_str()
        .unwrap()
        .contains("MSG: xela_server_ros/SensorFull"));

    let bad = taxel(&[
        "ingest",
        f.to_str().unwrap(),
        "--out",
        dir.path().join("x").to_str().unwrap(),
        "--topics",
        "/nope",
    ]);
    assert!(!bad.status.success());
    let err = String::from_utf8_lossy(&bad.stderr);
    assert!(err.contains("no topic /nope") && err.contains("/xServTopic"), "{err}");
    assert!(!dir.path().join("x").exists());
}

#[test]
fn damaged_files_fail_or_are_salvaged() {
    let dir = tempfile::tempdir().unwrap();
    let f = fixtures().join("corrupt/ros1_zstd_bitflip.mcap");
    let out = dir.path().join("out");
    let r = taxel(&["ingest", f.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert!(!r.status.success());
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        err.contains("ros1_zstd_bitflip.mcap")
            && err.contains("chunk at byte")
            && err.contains("CRC mismatch"),
        "{err}"
    );
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);

    let r = taxel(&["ingest", f.to_str().unwrap(), "--out", out.to_str().unwrap(), "--recover"]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    assert!(String::from_utf8_lossy(&r.stderr).contains("warning:"));
    let rec: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("recording.json")).unwrap())
            .unwrap();
    assert_eq!(rec["message_count"], 2887);
    assert_eq!(rec["warnings"].as_array().unwrap().len(), 1);
}

#[test]
fn inspect_and_ingest_bags() {
    let t: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(fixtures().join("ros1/push_lz4.bag.truth.json")).unwrap(),
    )
    .unwrap();
    for (path, format) in [
        ("ros1/push_lz4.bag", "rosbag1"),
        ("ros2/push_sqlite", "rosbag2"),
        ("ros2/push_mcap/metadata.yaml", "rosbag2"),
    ] {
        let p = fixtures().join(path);
        let i = json_of(&taxel(&["--json", "inspect", p.to_str().unwrap()]));
        assert_eq!(i["format"], format);
        assert_eq!(i["message_count"], 2958, "{path}");
        assert_eq!(i["start_time"], t["start_time"]);
        assert_eq!(i["end_time"], t["end_time"]);
        let xela =
            i["topics"].as_array().unwrap().iter().find(|r| r["topic"] == "/xServTopic").unwrap();
        assert_eq!(xela["count"], 1000);
    }
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let rec = json_of(&taxel(&[
        "--json",
        "ingest",
        fixtures().join("ros1/push_bz2.bag").to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]));
    assert_eq!(rec["message_count"], 2958);
    assert_eq!(rec["sources"][0]["format"], "rosbag1");
    let truncated = fixtures().join("corrupt/push_lz4_truncated.bag");
    let r = taxel(&[
        "ingest",
        truncated.to_str().unwrap(),
        "--out",
        dir.path().join("t").to_str().unwrap(),
    ]);
    assert!(!r.status.success());
    assert!(String::from_utf8_lossy(&r.stderr).contains("index is missing"));
    let r = taxel(&[
        "ingest",
        truncated.to_str().unwrap(),
        "--out",
        dir.path().join("t").to_str().unwrap(),
        "--recover",
    ]);
    assert!(r.status.success());
    let rec: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.path().join("t/recording.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(rec["message_count"], 1763);
}

#[test]
fn ingest_sim_reads_the_minari_fixture_and_refuses_a_non_hdf5_file() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("hand");
    let src = fixtures().join("sim/minari/handsim/three-finger-push-v0");
    let j = json_of(&taxel(&[
        "--json",
        "ingest-sim",
        src.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--task",
        "push ball",
    ]));
    let t: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(fixtures().join("sim/minari.truth.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(j["format"], "minari-hdf5");
    assert_eq!(j["written"]["episodes"], t["total_episodes"]);
    assert_eq!(
        j["steps"].as_array().unwrap().iter().map(|s| s.as_u64().unwrap()).sum::<u64>(),
        t["total_steps"].as_u64().unwrap()
    );
    assert_eq!(
        j["written"]["frames"],
        t["total_steps"].as_u64().unwrap() + t["total_episodes"].as_u64().unwrap()
    );
    assert!(out.join("meta/info.json").is_file());

    let bad = dir.path().join("log.hdf5");
    std::fs::write(&bad, b"not an HDF5 file at all").unwrap();
    let o = taxel(&[
        "ingest-sim",
        bad.to_str().unwrap(),
        "--out",
        dir.path().join("x").to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("log.hdf5") && err.contains("HDF5"), "{err}");
    assert!(!dir.path().join("x").exists());
}

#[test]
fn build_aligns_the_push_recording_and_names_what_a_bad_spec_misses() {
    let dir = tempfile::tempdir().unwrap();
    let spec = root().join("examples/push_build.toml");
    let out = dir.path().join("push");
    let rec = fixtures().join("mcap/ros2_lz4.mcap");
    let j = json_of(&taxel(&[
        "--json",
        "build",
        "--spec",
        spec.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        rec.to_str().unwrap(),
    ]));
    assert_eq!(j["written"]["episodes"], 2);
    assert_eq!(j["episodes"][0]["task"], "push");
    let info: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("meta/info.json")).unwrap())
            .unwrap();
    assert_eq!(info["features"]["observation.tactile"]["shape"], serde_json::json!([48]));
    assert_eq!(info["fps"], 10);
    // μ_FFT on the pad's 100 Hz samples: one value and its flag, not a 10 Hz constant.
    assert_eq!(info["features"]["observation.slip"]["shape"], serde_json::json!([1]));
    assert!(info["features"]["observation.slip.valid"].is_object(), "{}", info["features"]);

    let bad = dir.path().join("bad.toml");
    std::fs::write(
        &bad,
        std::fs::read_to_string(&spec).unwrap().replace("\"/ee_pose\"", "\"/ee_pos\""),
    )
    .unwrap();
    let o = taxel(&[
        "build",
        "--spec",
        bad.to_str().unwrap(),
        "--out",
        dir.path().join("x").to_str().unwrap(),
        rec.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("no topic \"/ee_pos\"") && err.contains("/ee_pose"), "{err}");
    assert!(!dir.path().join("x").exists());
}

/// Seed 004's reward (eq. 3.1, curriculum 2, heights in mm with z_d = 60 mm above the ground as
/// Table 2.1) on the MuJoCo hand log, through `ingest-sim --reward` and through `relabel` of the
/// plain import: both equal the closed form over the imported ball columns (the reward of frame t
/// reads frame t+1; the last frame reads itself).
#[test]
fn ingest_sim_reward_and_relabel_give_seed004s_closed_form() {
    let dir = tempfile::tempdir().unwrap();
    let src = fixtures().join("sim/hand_episodes.npz");
    let reward = root().join("examples/hand_ball_reward.toml");
    let (with, plain, again) =
        (dir.path().join("with"), dir.path().join("plain"), dir.path().join("again"));
    let s = |p: &PathBuf| p.to_str().unwrap().to_owned();
    json_of(&taxel(&[
        "--json",
        "ingest-sim",
        &s(&src),
        "--out",
        &s(&with),
        "--reward",
        &s(&reward),
    ]));
    json_of(&taxel(&["--json", "ingest-sim", &s(&src), "--out", &s(&plain)]));
    let j = json_of(&taxel(&[
        "--json",
        "relabel",
        "--reward",
        &s(&reward),
        &s(&plain),
        "--out",
        &s(&again),
    ]));
    assert_eq!(j["goals"], 0);
    let read = |root: &PathBuf, ep: u64, name: &str| -> Vec<f64> {
        let ds = taxel_datasets::Dataset::open(root).unwrap();
        let w = ds.info.feature(name).unwrap().width();
        let b = ds.read_episode(ep, Some(&[name])).unwrap();
        let mut v = Vec::new();
        taxel_datasets::columns::append_f64(b.column(0).as_ref(), w, &mut v).unwrap();
        v
    };
    for ep in 0..3u64 {
        let (omega, pos) = (
            read(&plain, ep, "observation.ball_ang_vel"),
            read(&plain, ep, "observation.ball_pos"),
        );
        let n = omega.len() / 3;
        // Curriculum 2 [R | R+L]: the first two of three episodes reward rotation only.
        let c_l = if ep < 2 { 0.0 } else { 0.49 };
        let want: Vec<f64> = (0..n)
            .map(|t| (t + 1).min(n - 1))
            .map(|s| 0.51 * omega[3 * s + 1] - c_l * (pos[3 * s + 2] * 1000.0 - 60.0).abs())
            .collect();
        for root in [&with, &again] {
            let got = read(root, ep, "next.reward");
            assert_eq!(got.len(), n);
            for (t, (g, w)) in got.iter().zip(&want).enumerate() {
                assert!(
                    (g - w).abs() <= 1e-5 * w.abs().max(1.0),
                    "{} episode {ep} frame {t}: {g} vs {w}",
                    root.display()
                );
            }
        }
    }
    let leftovers = std::fs::read_dir(dir.path())
        .unwrap()
        .filter(|e| e.as_ref().unwrap().file_name().to_string_lossy().contains("partial"))
        .count();
    assert_eq!(leftovers, 0, "the scratch import is removed");
}

/// Topic tables as other tools read them: pyarrow, polars and DuckDB each sum a float64 struct
/// field (the F/T force x), a float32 list (the XELA force grid), the int64 log times and a
/// uint32 field (the header's seq) of the ingested MCAP to the truth file's sums; the number
/// leaves are byte-stream split (what `writer_properties` chooses), strings plain.
#[test]
fn topic_tables_read_in_pyarrow_polars_and_duckdb() {
    let python = python();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let f = fixtures().join("mcap/ros1_zstd.mcap");
    json_of(&taxel(&["--json", "ingest", f.to_str().unwrap(), "--out", out.to_str().unwrap()]));
    let script = root().join("tests/python/read_topic_tables.py");
    let t = truth("ros1_zstd.mcap");
    let messages = |topic: &str| {
        t["topics"].as_array().unwrap().iter().find(|x| x["topic"] == topic).unwrap()["messages"]
            .as_array()
            .unwrap()
            .clone()
    };
    let wrench = messages("/ft_sensor/wrench");
    // Log times are summed after the first one: their sum would overflow an int64.
    let t0 = wrench[0]["log_time"].as_i64().unwrap();
    let seen = json_of(
        &Command::new(python)
            .arg(script)
            .arg(out.join("topics"))
            .arg(t0.to_string())
            .output()
            .expect("the test venv"),
    );

    let force_x: f64 = messages("/ft_sensor/wrench")
        .iter()
        .map(|m| m["message"]["wrench"]["force"]["x"].as_f64().unwrap())
        .sum();
    let grid: f64 = messages("/xela/force_grid")
        .iter()
        .flat_map(|m| {
            m["message"]["data"]
                .as_array()
                .unwrap()
                .iter()
                .map(|v| v.as_f64().unwrap() as f32 as f64)
        })
        .sum();
    let log_times: i64 = wrench.iter().map(|m| m["log_time"].as_i64().unwrap() - t0).sum();
    let seqs: u64 = wrench.iter().map(|m| m["message"]["header"]["seq"].as_u64().unwrap()).sum();
    // Numbers in lists in lists: taxel's own list-leaf encoding, levels and all.
    let taxel_x: u64 = messages("/xServTopic")
        .iter()
        .flat_map(|m| m["message"]["sensors"].as_array().unwrap().clone())
        .flat_map(|s| s["taxels"].as_array().unwrap().clone())
        .map(|t| t["x"].as_u64().unwrap())
        .sum();
    for tool in ["pyarrow", "polars", "duckdb"] {
        for (key, want) in [("force_x", force_x), ("grid", grid)] {
            let got = seen[tool][key].as_f64().unwrap();
            assert!(
                (got - want).abs() <= 1e-9 * want.abs().max(1.0),
                "{tool} {key}: {got}, truth {want}"
            );
        }
        assert_eq!(seen[tool]["log_time"].as_i64(), Some(log_times), "{tool} log times");
        assert_eq!(seen[tool]["seq"].as_u64(), Some(seqs), "{tool} seq");
        assert_eq!(seen[tool]["taxel_x"].as_u64(), Some(taxel_x), "{tool} taxels' x");
    }
    let enc = &seen["encodings"];
    assert_eq!(enc["wrench.force.x"], serde_json::json!(["BYTE_STREAM_SPLIT"]));
    assert!(
        enc["data.list.item"].as_array().unwrap().contains(&serde_json::json!("BYTE_STREAM_SPLIT")),
        "{enc}"
    );
    assert!(
        enc["sensors.list.item.taxels.list.item.x"]
            .as_array()
            .unwrap()
            .contains(&serde_json::json!("BYTE_STREAM_SPLIT")),
        "{enc}"
    );
    assert_eq!(enc["log_time"], serde_json::json!(["BYTE_STREAM_SPLIT"]));
    assert_eq!(enc["header.seq"], serde_json::json!(["BYTE_STREAM_SPLIT"]));
    assert_eq!(enc["header.frame_id"], serde_json::json!(["PLAIN"]));
    // Numeric scalars keep the min/max that readers prune row groups by (each file here is one
    // row group); list elements and strings go without.
    let stats = &seen["statistics"];
    // DuckDB prints the footer's values as text: read back as numbers.
    let range = |leaf: &str| -> (f64, f64) {
        let v = stats[leaf].as_array().unwrap_or_else(|| panic!("{leaf} has min/max: {stats}"));
        let number = |i: usize| v[i].as_str().unwrap().parse::<f64>().unwrap();
        (number(0), number(1))
    };
    let truth_range = |field: &dyn Fn(&serde_json::Value) -> f64| {
        let values: Vec<f64> = wrench.iter().map(|m| field(&m["message"])).collect();
        (
            values.iter().copied().fold(f64::INFINITY, f64::min),
            values.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        )
    };
    assert_eq!(
        range("wrench.force.x"),
        truth_range(&|m| m["wrench"]["force"]["x"].as_f64().unwrap())
    );
    assert_eq!(range("header.seq"), truth_range(&|m| m["header"]["seq"].as_f64().unwrap()));
    assert_eq!(stats["data.list.item"], serde_json::Value::Null, "{stats}");
    assert_eq!(stats["header.frame_id"], serde_json::Value::Null, "{stats}");
}
