//! End-to-end: `taxel features apply` and `taxel features ae train|encode|report` on the
//! LeRobot-written fixture.

use std::process::Command;

use taxel_test_support::root;

fn taxel_json(args: &[&str]) -> serde_json::Value {
    let out = Command::new(env!("CARGO_BIN_EXE_taxel")).arg("--json").args(args).output().unwrap();
    assert!(out.status.success(), "taxel {args:?}: {}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn features_and_autoencoder_commands() {
    let dir = tempfile::tempdir().unwrap();
    let data = root().join("tests/fixtures/lerobot/tactile_push");
    let (d, p) = (data.to_str().unwrap(), root().join("examples/tactile_encodings.toml"));
    let applied = dir.path().join("applied");
    let r = taxel_json(&[
        "features",
        "apply",
        "--pipeline",
        p.to_str().unwrap(),
        d,
        "--out",
        applied.to_str().unwrap(),
    ]);
    assert_eq!(r["written"]["frames"], 225);
    let info = taxel_json(&["info", applied.to_str().unwrap()]);
    let s9 = info["features"]
        .as_array()
        .unwrap()
        .iter()
        .find(|f| f["name"] == "observation.s9")
        .unwrap();
    assert_eq!(s9["shape"], serde_json::json!([9]));

    let ae = dir.path().join("ae");
    let m = taxel_json(&[
        "features",
        "ae",
        "train",
        "--dataset",
        d,
        "--input",
        "observation.tactile",
        "--out",
        ae.to_str().unwrap(),
        "--hidden",
        "10",
        "--latent",
        "5",
        "--epochs",
        "50",
    ]);
    assert_eq!(m["inputs"], 48);
    assert!(ae.join("ae.safetensors").is_file() && ae.join("ae.json").is_file());
    let enc = dir.path().join("enc");
    taxel_json(&[
        "features",
        "ae",
        "encode",
        ae.to_str().unwrap(),
        d,
        "--out",
        enc.to_str().unwrap(),
    ]);
    let info = taxel_json(&["info", enc.to_str().unwrap()]);
    let latent = info["features"]
        .as_array()
        .unwrap()
        .iter()
        .find(|f| f["name"] == "observation.latent")
        .unwrap();
    assert_eq!(latent["shape"], serde_json::json!([5]));
    let png = dir.path().join("latent.png");
    let report = taxel_json(&[
        "features",
        "ae",
        "report",
        ae.to_str().unwrap(),
        d,
        "--png",
        png.to_str().unwrap(),
        "--label",
        "task",
    ]);
    assert_eq!(report["r2_per_channel"].as_array().unwrap().len(), 48);
    assert!(report["r2"].as_f64().unwrap().is_finite());
    assert_eq!(report["legend"].as_array().unwrap().len(), 4, "one colour per task");
    assert!(std::fs::read(&png).unwrap().starts_with(b"\x89PNG\r\n\x1a\n"));
}

/// Asking for CUDA where libtorch sees none is an error that says why, not a silent CPU run.
#[test]
fn cuda_without_a_gpu_is_refused() {
    if tch::Cuda::is_available() {
        return; // a CUDA build on a GPU machine trains there instead
    }
    let dir = tempfile::tempdir().unwrap();
    let data = root().join("tests/fixtures/lerobot/tactile_push");
    let out = Command::new(env!("CARGO_BIN_EXE_taxel"))
        .args([
            "features",
            "ae",
            "train",
            "--dataset",
            data.to_str().unwrap(),
            "--input",
            "observation.ft",
            "--out",
        ])
        .arg(dir.path().join("ae"))
        .args(["--device", "cuda"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("--device cuda") && err.contains("no CUDA device"), "{err}");
    assert!(!dir.path().join("ae").exists());
}
