//! End-to-end: `taxel demo --quick --ablations`, the main job at CI size: every step runs, the
//! ablations included, and the report's tables agree with the measurements it saved.

use std::process::Command;

#[test]
fn the_quick_demo_writes_its_report() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("demo");
    let run = Command::new(env!("CARGO_BIN_EXE_taxel"))
        .args(["--json", "demo", "--quick", "--ablations", "--out", out.to_str().unwrap()])
        .env("OMP_NUM_THREADS", "1")
        .output()
        .expect("taxel runs");
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let report = std::fs::read_to_string(out.join("REPORT.md")).unwrap();
    let saved: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("demo.json")).unwrap()).unwrap();
    for f in [
        "recordings/cuboids.mcap",
        "recordings/cylinders.mcap",
        "datasets/focused/meta/info.json",
        "runs/bc/policy.json",
        "runs/sac/policy.json",
        "runs/sac-cql/policy.json",
        "plots/success.png",
        "affordance/cv/report.md",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let evaluations = saved["evaluations"].as_array().unwrap();
    assert_eq!(
        evaluations.iter().map(|e| e["policy"].as_str().unwrap()).collect::<Vec<_>>(),
        ["Heuristic", "BC", "SAC", "SAC+CQL"]
    );
    for e in evaluations {
        let per_object = e["per_object"].as_array().unwrap();
        assert_eq!(per_object.len(), 20);
        let (s, n) = per_object.iter().fold((0, 0), |(s, n), t| {
            (s + t["successes"].as_u64().unwrap(), n + t["trials"].as_u64().unwrap())
        });
        // Table II's row: twenty cells of successes/trials.
        let row = report
            .lines()
            .find(|l| {
                l.starts_with(&format!("| {} |", e["policy"].as_str().unwrap()))
                    && l.matches('/').count() == 20
            })
            .expect("a Table II row");
        // The last cell is the overall rate, over every trial of the twenty objects.
        let overall = row.trim_end_matches('|').rsplit('|').next().unwrap().trim().to_owned();
        assert_eq!(overall, format!("{:.0} %", 100.0 * s as f64 / n as f64), "{row}");
    }
    // IV-C's policy was evaluated without the adjustment, and IV-D's two online runs logged.
    assert_eq!(saved["ablation_no_primitive"]["adjustment_share"], 0.0);
    assert!(report.contains("| SAC (no primitive) |"));
    let curriculum = saved["ablation_curriculum"].as_array().unwrap();
    assert_eq!(curriculum.len(), 2);
    assert!(
        out.join("runs/online-curriculum/episodes.csv").is_file()
            && out.join("runs/online-fixed-50/replay/meta/info.json").is_file()
    );
    // The two recorded sets went through ingest and build into the merged buffer.
    let frames: u64 =
        saved["sets"].as_array().unwrap().iter().map(|s| s["frames"].as_u64().unwrap()).sum();
    let info: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(out.join("datasets/focused/meta/info.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(info["total_frames"].as_u64().unwrap(), frames);

    // Run again into the same folder (`make demo` twice): what the first run left is replaced.
    let again = Command::new(env!("CARGO_BIN_EXE_taxel"))
        .args(["--json", "demo", "--quick", "--no-affordance", "--out", out.to_str().unwrap()])
        .env("OMP_NUM_THREADS", "1")
        .output()
        .expect("taxel runs");
    assert!(again.status.success(), "{}", String::from_utf8_lossy(&again.stderr));
}
