//! End-to-end: the MuJoCo retrieval task through the CLI. Episodes recorded as MCAP, read back
//! message by message by the MCAP project's own Python reader and ROS 2 decoder and compared with
//! what `taxel ingest` decoded; the bundled build spec turning them into seed 000's replay buffer;
//! the same seed giving the same file; `collect` and `eval` on the registered environment.

use std::path::Path;
use std::process::{Command, Output};

use taxel_test_support::{python, root};

fn taxel(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_taxel")).args(args).output().expect("taxel runs")
}

fn ok(out: Output) -> Output {
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    out
}

fn json_of(out: Output) -> serde_json::Value {
    serde_json::from_slice(&ok(out).stdout).unwrap()
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn record(out: &Path, seed: &str) -> serde_json::Value {
    json_of(taxel(&[
        "--json",
        "sim",
        "record",
        "--objects",
        "1,5",
        "--episodes",
        "4",
        "--epsilon",
        "0.2",
        "--seed",
        seed,
        "--out",
        s(out),
    ]))
}

#[test]
fn recordings_go_through_ingest_and_build_like_a_labs() {
    let dir = tempfile::tempdir().unwrap();
    let mcap = dir.path().join("sim.mcap");
    let recorded = record(&mcap, "1");
    let episodes = recorded["episodes"].as_array().unwrap();
    assert_eq!(episodes.len(), 4);
    assert!(episodes.iter().all(|e| [1, 5].contains(&e["object_id"].as_u64().unwrap())));

    let topics = dir.path().join("topics");
    ok(taxel(&["ingest", s(&mcap), "--out", s(&topics)]));
    let compared = Command::new(python())
        .arg(root().join("tests/python/compare_sim_recording.py"))
        .arg(&mcap)
        .arg(&topics)
        .output()
        .expect("the test venv (scripts/setup.sh)");
    let report: serde_json::Value = serde_json::from_slice(&ok(compared).stdout).unwrap();
    for topic in [
        "/xServTopic",
        "/tool_pose",
        "/object_pose",
        "/policy/observation",
        "/policy/action",
        "/policy/step",
        "/episode",
    ] {
        let t = &report[topic];
        assert!(t["mcap"].as_u64().unwrap() > 0, "{topic}: {t}");
        assert_eq!(t["mcap"], t["table"], "{topic}: {t}");
        assert_eq!(t["mismatch_count"], 0, "{topic}: {t}");
    }
    // One observation and one action per decision, and one more of each for the final state.
    let decisions: u64 = episodes.iter().map(|e| e["decisions"].as_u64().unwrap()).sum();
    assert_eq!(report["/policy/action"]["mcap"].as_u64().unwrap(), decisions + 4);
    assert_eq!(
        report["/policy/step"]["mcap"].as_u64().unwrap(),
        decisions + 4,
        "one cost per decision, and a zero one to start each episode"
    );
    // The pad at 100 Hz: ten samples per control period, the first period at rest included.
    let periods: f64 =
        episodes.iter().map(|e| e["duration_s"].as_f64().unwrap()).sum::<f64>() * 10.0;
    assert_eq!(report["/xServTopic"]["mcap"].as_f64().unwrap(), (periods * 10.0).round());

    let data = dir.path().join("data");
    let built = json_of(taxel(&[
        "--json",
        "build",
        "--spec",
        s(&root().join("examples/retrieval_build.toml")),
        "--out",
        s(&data),
        s(&topics),
    ]));
    let built_episodes = built["episodes"].as_array().unwrap();
    assert_eq!(built_episodes.len(), 4);
    for (b, e) in built_episodes.iter().zip(episodes) {
        let task = b["task"].as_str().unwrap();
        assert!(task.starts_with(&format!("retrieve Obj-{} ", e["object_id"])), "{task}");
        // A frame per decision; an episode that reached its goal ends on the terminal one.
        let frames = b["frames"].as_u64().unwrap();
        let want = e["decisions"].as_u64().unwrap();
        assert!(frames == want || frames == want + 1, "{frames} frames for {want} decisions");
        assert_eq!(b["terminated"], e["goal_reached"], "{b} {e}");
    }
    // The build's reward (the preset over the recorded columns, with the steps each adjustment
    // took) adds up to what the environment paid online, episode by episode.
    let ds = taxel_datasets::Dataset::open(&data).unwrap();
    for (k, e) in episodes.iter().enumerate() {
        let b = ds.read_episode(k as u64, Some(&["next.reward"])).unwrap();
        let mut r = Vec::new();
        taxel_datasets::columns::append_f64(b.column(0).as_ref(), 1, &mut r).unwrap();
        let (got, want) = (r.iter().sum::<f64>(), e["return"].as_f64().unwrap());
        assert!(
            (got - want).abs() < 1e-3 * want.abs().max(10.0),
            "episode {k}: built return {got}, online {want}"
        );
    }
    let info = json_of(taxel(&["--json", "info", s(&data)]));
    let text = info.to_string();
    for column in [
        "observation.state",
        "observation.tactile",
        "observation.normal",
        "observation.object_position",
        "action",
        "next.reward",
    ] {
        assert!(text.contains(column), "{column} in {text}");
    }

    // The same seed writes the same file.
    let again = dir.path().join("again.mcap");
    record(&again, "1");
    assert_eq!(std::fs::read(&mcap).unwrap(), std::fs::read(&again).unwrap());
}

#[test]
fn the_environment_is_registered_for_collect_and_eval() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("heuristic");
    let c = json_of(taxel(&[
        "--json",
        "collect",
        "--env",
        "retrieval",
        "--env-option",
        "objects=1",
        "--env-option",
        "goal=100",
        "--policy",
        "heuristic",
        "--steps",
        "600",
        "--seed",
        "0",
        "--out",
        s(&data),
    ]));
    assert!(
        c["returns"]["mean"].as_f64().unwrap() > 100.0,
        "the heuristic retrieves a light block: {c}"
    );
    let objects = ok(taxel(&["sim", "objects"]));
    let listed = String::from_utf8_lossy(&objects.stdout);
    assert_eq!(listed.lines().count(), 20, "{listed}");
    assert!(listed.contains("Obj-18") && listed.contains("mug"), "{listed}");
    let bad = taxel(&[
        "sim",
        "record",
        "--objects",
        "0-3",
        "--episodes",
        "1",
        "--out",
        s(&dir.path().join("x.mcap")),
    ]);
    assert!(!bad.status.success() && String::from_utf8_lossy(&bad.stderr).contains("objects"));
    assert!(!dir.path().join("x.mcap").exists());
}

/// Online SAC in the retrieval task, then its policy recording episodes like any other.
#[test]
fn online_training_in_the_simulator_and_its_policy_recorded() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    let cfg = dir.path().join("cfg.toml");
    std::fs::write(&cfg, "hidden = [32, 32]\nbatch_size = 32\nlog_every = 50\n").unwrap();
    let t = json_of(taxel(&[
        "--json",
        "train",
        "sac",
        "--env",
        "retrieval",
        "--env-option",
        "objects=1,5",
        "--online",
        "--warmup",
        "100",
        "--steps",
        "250",
        "--config",
        s(&cfg),
        "--out",
        s(&run),
    ]));
    assert_eq!(t["env_steps"], 250);
    let episodes = std::fs::read_to_string(run.join("episodes.csv")).unwrap();
    assert!(episodes.lines().next().unwrap().contains("advance_mm"), "{episodes}");
    let mcap = dir.path().join("learned.mcap");
    let r = json_of(taxel(&[
        "--json",
        "sim",
        "record",
        "--objects",
        "9",
        "--policy",
        s(&run),
        "--episodes",
        "1",
        "--out",
        s(&mcap),
    ]));
    assert_eq!(r["episodes"].as_array().unwrap().len(), 1);
}
