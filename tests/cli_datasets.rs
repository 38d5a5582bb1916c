//! End-to-end: the `taxel` binary on the LeRobot-written fixture, checked against its truth file,
//! and the datasets it writes read back by pyarrow, pandas, polars, DuckDB and Hugging Face
//! `datasets` (LeRobot's own loader needs Python >= 3.12 and torch, which this machine lacks).

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use taxel_test_support::{python, root};

fn fixture() -> PathBuf {
    root().join("tests/fixtures/lerobot/tactile_push")
}

fn truth() -> serde_json::Value {
    serde_json::from_str(
        &std::fs::read_to_string(root().join("tests/fixtures/lerobot/tactile_push.truth.json"))
            .unwrap(),
    )
    .unwrap()
}

fn taxel(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_taxel")).args(args).output().expect("taxel runs")
}

fn ok_json(args: &[&str]) -> serde_json::Value {
    let mut all = vec!["--json"];
    all.extend_from_slice(args);
    let out = taxel(&all);
    assert!(
        out.status.success(),
        "taxel {args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap_or_else(|e| {
        panic!("taxel {args:?} printed no JSON ({e}): {}", String::from_utf8_lossy(&out.stdout))
    })
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn info_reports_the_fixture() {
    let info = ok_json(&["info", s(&fixture())]);
    let truth = truth();
    assert_eq!(info["frames"], truth["frames"]);
    assert_eq!(info["episodes"], truth["episodes"]);
    assert_eq!(info["tasks"], truth["tasks"]);
    assert_eq!(info["fps"], truth["fps"]);
    let image = info["features"]
        .as_array()
        .unwrap()
        .iter()
        .find(|f| f["name"] == "observation.images.wrist")
        .unwrap();
    assert_eq!(image["shape"], serde_json::json!([32, 32, 3]));
}

#[test]
fn merge_filter_split_query_from_the_command_line() {
    let dir = tempfile::tempdir().unwrap();
    let (cuboid, cylinder, merged) =
        (dir.path().join("cuboid"), dir.path().join("cylinder"), dir.path().join("merged"));
    let f = fixture();
    ok_json(&["filter", s(&f), "--where", "task LIKE 'push cuboid%'", "--out", s(&cuboid)]);
    ok_json(&["filter", s(&f), "--where", "task LIKE 'push cylinder%'", "--out", s(&cylinder)]);
    let report = ok_json(&[
        "merge",
        "--tag",
        &format!("cuboid={}", s(&cuboid)),
        "--tag",
        &format!("cylinder={}", s(&cylinder)),
        "--out",
        s(&merged),
    ]);
    let lengths = truth()["episode_lengths"].clone();
    let len = |i: usize| lengths[i].as_u64().unwrap();
    // Tasks alternate cuboid, cylinder, cuboid, cylinder in the fixture.
    assert_eq!(report["sources"][0]["frames"].as_u64().unwrap(), len(0) + len(2));
    assert_eq!(report["sources"][1]["frames"].as_u64().unwrap(), len(1) + len(3));
    assert_eq!(report["frames"], truth()["frames"]);

    let split = ok_json(&["split", s(&merged), "--folds", "2", "--group", "source"]);
    let a = split["assignment"].as_array().unwrap();
    assert_eq!(a[0], a[1]);
    assert_eq!(a[2], a[3]);
    assert_ne!(a[0], a[2]);

    let csv = dir.path().join("returns.csv");
    let out = taxel(&[
        "query",
        s(&merged),
        "--sql",
        "SELECT source, SUM(\"next.reward\") AS r FROM frames GROUP BY source ORDER BY source",
        "--out",
        s(&csv),
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = std::fs::read_to_string(&csv).unwrap();
    assert!(text.starts_with("source,r\ncuboid,"), "{text}");
}

#[test]
fn failures_exit_non_zero_and_name_the_problem() {
    let dir = tempfile::tempdir().unwrap();
    let out = taxel(&["info", s(&dir.path().join("nope"))]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("nope/meta/info.json"), "{err}");

    let target = dir.path().join("m");
    let out = taxel(&["merge", s(&fixture()), "--out", s(&target)]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("at least two"));
    let out = taxel(&["query", s(&fixture()), "--sql", "SELECT nonexistent FROM frames"]);
    assert!(!out.status.success());
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0, "nothing written");
}

/// pyarrow, pandas, polars, DuckDB and Hugging Face `datasets` open a dataset taxel wrote, as it is.
#[test]
fn python_tools_read_taxels_datasets() {
    let python = python();
    let dir = tempfile::tempdir().unwrap();
    let merged = dir.path().join("merged");
    let f = fixture();
    ok_json(&[
        "merge",
        "--tag",
        &format!("a={}", s(&f)),
        "--tag",
        &format!("b={}", s(&f)),
        "--out",
        s(&merged),
    ]);
    let out = Command::new(python)
        .arg(root().join("tests/python/read_dataset.py"))
        .arg(&merged)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let seen: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let truth = truth();
    let frames = 2 * truth["frames"].as_u64().unwrap();
    let reward = 2.0 * truth["columns"]["next.reward"]["sum"].as_f64().unwrap();
    let state = 2.0 * truth["columns"]["observation.state"]["sum"].as_f64().unwrap();
    assert_eq!(seen["pyarrow"]["rows"], frames);
    assert_eq!(seen["pyarrow"]["state_type"], "fixed_size_list<element: float>[9]");
    assert!((seen["pyarrow"]["state_sum"].as_f64().unwrap() - state).abs() < 1e-3 * state.abs());
    assert_eq!(seen["pyarrow"]["image_fields"], serde_json::json!(["bytes", "path"]));
    assert_eq!(seen["pandas_tasks"]["index_name"], "task");
    assert_eq!(seen["pandas_tasks"]["tasks"], truth["tasks"]);
    assert_eq!(seen["polars"]["frames"], frames);
    assert_eq!(
        seen["polars"]["sources"],
        serde_json::json!(["a", "a", "a", "a", "b", "b", "b", "b"])
    );
    for tool in ["polars", "duckdb"] {
        assert!(
            (seen[tool]["reward_sum"].as_f64().unwrap() - reward).abs() < 1e-3,
            "{tool}: {}",
            seen[tool]
        );
    }
    assert_eq!(seen["duckdb"]["frames"], frames);
    let hf = &seen["hf_datasets"];
    assert_eq!(hf["rows"], frames);
    assert_eq!(
        hf["image_feature"], "Image",
        "images load as images, as LeRobot's hf_dataset needs"
    );
    assert_eq!(hf["first_image"], serde_json::json!([32, 32, "RGB"]));
    assert!((hf["state_sum"].as_f64().unwrap() - state).abs() < 1e-3 * state.abs());
    assert_eq!(
        hf["done_sum"].as_f64().unwrap(),
        2.0 * truth["columns"]["next.done"]["sum"].as_f64().unwrap()
    );
    assert_eq!(seen["duckdb"]["episodes"], 8);
}
