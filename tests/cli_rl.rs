//! End-to-end: `taxel collect` → `taxel train` → `taxel eval` on CartPole through the CLI, the
//! run directory's contents, and the refusals (an existing run without --resume, a bad learner).

use std::process::{Command, Output};

use taxel_test_support::{python, root};

fn taxel(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_taxel"))
        .args(args)
        .env("OMP_NUM_THREADS", "1")
        .output()
        .expect("taxel runs")
}

fn json_of(out: &Output) -> serde_json::Value {
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn collect_train_eval_on_cartpole() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path().join("cartpole");
    let run = dir.path().join("run");
    let (d_s, run_s) = (d.to_str().unwrap(), run.to_str().unwrap());
    let c = json_of(&taxel(&[
        "--json",
        "collect",
        "--env",
        "cartpole",
        "--policy",
        "heuristic",
        "--epsilon",
        "0.4",
        "--steps",
        "3000",
        "--seed",
        "1",
        "--out",
        d_s,
    ]));
    assert_eq!(c["returns"]["env"], "CartPole-v1");
    let cfg = dir.path().join("cfg.toml");
    std::fs::write(
        &cfg,
        "hidden = [32, 32]\nlog_every = 100\ncheckpoint_every = 200\nfqe_steps = 100\n",
    )
    .unwrap();
    let t = json_of(&taxel(&[
        "--json",
        "train",
        "dqn",
        "--dataset",
        d_s,
        "--out",
        run_s,
        "--config",
        cfg.to_str().unwrap(),
        "--steps",
        "400",
        "--seed",
        "3",
        "--threads",
        "1",
    ]));
    assert_eq!(t["steps"], 400);
    // The threads the run used are in its saved config and its summary.
    assert_eq!(t["threads"], 1);
    let saved = std::fs::read_to_string(run.join("config.toml")).unwrap();
    assert!(saved.lines().any(|l| l == "threads = 1"), "{saved}");
    let summary: serde_json::Value =
        serde_json::from_slice(&std::fs::read(run.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["threads"], 1);
    assert!(t["offline"]["td_error"].as_f64().unwrap().is_finite());
    for f in [
        "config.toml",
        "metrics.csv",
        "policy.json",
        "policy.safetensors",
        "offline_eval.json",
        "summary.json",
        "plots/loss.png",
        "checkpoints/step-0000000400/state.json",
    ] {
        assert!(run.join(f).is_file(), "{f} missing");
    }
    let metrics = std::fs::read_to_string(run.join("metrics.csv")).unwrap();
    assert_eq!(metrics.lines().next().unwrap(), "step,loss,td_error,mean_q");
    assert_eq!(metrics.lines().count(), 5);
    let e = json_of(&taxel(&[
        "--json",
        "eval",
        run_s,
        "--env",
        "cartpole",
        "--episodes",
        "3",
        "--seed",
        "2",
    ]));
    assert_eq!(e["episodes"], 3);
    let r: Vec<f64> =
        e["returns"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
    assert!(r.iter().all(|&x| (1.0..=500.0).contains(&x)));
    let mean = r.iter().sum::<f64>() / 3.0;
    assert!((e["mean"].as_f64().unwrap() - mean).abs() < 1e-9);
    // One reward per step, so an episode of L steps is worth (1 − γ^L) / (1 − γ) discounted.
    assert_eq!(e["discounted"]["gamma"], 0.99);
    let discounted = r.iter().map(|&l| (1.0 - 0.99f64.powf(l)) / 0.01).sum::<f64>() / 3.0;
    assert!((e["discounted"]["mean"].as_f64().unwrap() - discounted).abs() < 1e-9, "{e}");
    let offline = json_of(&taxel(&["--json", "eval", run_s]));
    assert_eq!(offline["on"], "holdout");

    let again = taxel(&["train", "dqn", "--dataset", d_s, "--out", run_s, "--steps", "400"]);
    assert!(!again.status.success());
    assert!(String::from_utf8_lossy(&again.stderr).contains("--resume"));
    let more =
        json_of(&taxel(&["--json", "train", "dqn", "--out", run_s, "--steps", "600", "--resume"]));
    assert_eq!(more["resumed_from"], 400);
    // --fqe-steps overrides the config's 100 (150 steps, a target copy every 50: 3 backups), and
    // 0 leaves FQE out; the summary says what training and evaluation cost.
    let fqe = dir.path().join("fqe150");
    let f = json_of(&taxel(&[
        "--json",
        "train",
        "dqn",
        "--dataset",
        d_s,
        "--out",
        fqe.to_str().unwrap(),
        "--config",
        cfg.to_str().unwrap(),
        "--steps",
        "100",
        "--fqe-steps",
        "150",
    ]));
    assert_eq!(f["offline"]["fqe_backups"], 3, "{f}");
    assert!(
        f["training_seconds"].as_f64().unwrap() > 0.0
            && f["evaluation_seconds"].as_f64().unwrap() > 0.0,
        "{f}"
    );
    let none = dir.path().join("fqe0");
    let n = json_of(&taxel(&[
        "--json",
        "train",
        "dqn",
        "--dataset",
        d_s,
        "--out",
        none.to_str().unwrap(),
        "--config",
        cfg.to_str().unwrap(),
        "--steps",
        "100",
        "--fqe-steps",
        "0",
    ]));
    assert!(
        n["offline"]["fqe_initial_value"].is_null() && n["offline"]["fqe_backups"].is_null(),
        "{n}"
    );
    assert!(std::fs::read_to_string(none.join("config.toml")).unwrap().contains("fqe_steps = 0"));
    let text = taxel(&[
        "train",
        "dqn",
        "--dataset",
        d_s,
        "--out",
        dir.path().join("fqe-text").to_str().unwrap(),
        "--config",
        cfg.to_str().unwrap(),
        "--steps",
        "100",
    ]);
    assert!(
        String::from_utf8_lossy(&text.stdout).contains("offline evaluation"),
        "{}",
        String::from_utf8_lossy(&text.stdout)
    );
    let bad =
        taxel(&["train", "ppo", "--dataset", d_s, "--out", dir.path().join("x").to_str().unwrap()]);
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("no learner \"ppo\""));
}

/// Online SAC in Pendulum: the run's replay buffer is a dataset whose every transition carries
/// the reward gymnasium's Pendulum-v1 defines for its observation and action,
/// r = −(θ² + 0.1 θ̇² + 0.001 u²), so observations, actions and rewards are aligned; the episodes
/// are logged; the exported policy runs in `eval`.
#[test]
fn online_sac_keeps_its_replay_buffer_as_a_dataset() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("online");
    let run_s = run.to_str().unwrap();
    let cfg = dir.path().join("cfg.toml");
    std::fs::write(
        &cfg,
        "hidden = [32, 32]\nbatch_size = 64\nlog_every = 100\ncheckpoint_every = 1000\n",
    )
    .unwrap();
    let t = json_of(&taxel(&[
        "--json",
        "train",
        "sac",
        "--env",
        "pendulum",
        "--online",
        "--warmup",
        "200",
        "--steps",
        "700",
        "--seed",
        "1",
        "--config",
        cfg.to_str().unwrap(),
        "--out",
        run_s,
    ]));
    assert_eq!((t["env_steps"].as_u64(), t["gradient_steps"].as_u64()), (Some(700), Some(500)));
    // 200-step episodes: three whole ones and the cut fourth.
    assert_eq!(t["episodes"].as_array().unwrap().len(), 4);
    let episodes = std::fs::read_to_string(run.join("episodes.csv")).unwrap();
    assert_eq!(episodes.lines().count(), 5, "{episodes}");
    for f in [
        "config.toml",
        "metrics.csv",
        "policy.json",
        "policy.safetensors",
        "replay/meta/info.json",
        "checkpoints/step-0000000500/state.json",
    ] {
        assert!(run.join(f).is_file(), "{f} missing");
    }
    let check = r#"
import sys, math, pyarrow.parquet as pq
rows = pq.read_table(sys.argv[1] + "/replay/data/chunk-000/file-000.parquet").to_pylist()
worst, n = 0.0, 0
for row in rows:
    if row["final_observation"]:
        continue
    c, s, w = row["observation.state"]
    a = row["action"]
    u = a[0] if isinstance(a, list) else a
    th = math.atan2(s, c)
    worst = max(worst, abs(row["next.reward"] + (th * th + 0.1 * w * w + 0.001 * u * u)))
    n += 1
print(n, worst)
"#;
    let out = Command::new(python()).args(["-c", check, run_s]).output().expect("the test venv");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8_lossy(&out.stdout).to_string();
    let (n, worst) = text.trim().split_once(' ').unwrap();
    assert_eq!(n, "700");
    assert!(
        worst.parse::<f64>().unwrap() < 1e-4,
        "largest deviation from Pendulum's reward: {worst}"
    );
    let e = json_of(&taxel(&["--json", "eval", run_s, "--env", "pendulum", "--episodes", "2"]));
    assert_eq!(e["episodes"], 2);

    // DQN online in CartPole: ε-greedy on its Q-values; the buffer holds every step and each
    // episode's final observation.
    let dqn = dir.path().join("dqn");
    let d = json_of(&taxel(&[
        "--json",
        "train",
        "dqn",
        "--env",
        "cartpole",
        "--online",
        "--warmup",
        "100",
        "--steps",
        "400",
        "--config",
        cfg.to_str().unwrap(),
        "--out",
        dqn.to_str().unwrap(),
    ]));
    assert_eq!(d["gradient_steps"], 300);
    let episodes = d["episodes"].as_array().unwrap().len() as u64;
    assert_eq!(d["replay"]["frames"].as_u64().unwrap(), 400 + episodes);
}

/// Seed 004's policy sees the hand, not the ball: the learner's state is part of the MuJoCo
/// log's columns (`observation.qpos[7:]`, the hand's joints after the ball's free joint). The
/// exported normaliser holds the means of exactly those values, as NumPy computes them from the
/// log; a part past a column's end is refused with the column's width.
#[test]
fn a_learner_reads_parts_of_columns() {
    let dir = tempfile::tempdir().unwrap();
    let log = root().join("tests/fixtures/sim/hand_episodes.npz");
    let (data, run) = (dir.path().join("hand"), dir.path().join("run"));
    let reward = root().join("examples/hand_ball_reward.toml");
    json_of(&taxel(&[
        "--json",
        "ingest-sim",
        log.to_str().unwrap(),
        "--out",
        data.to_str().unwrap(),
        "--reward",
        reward.to_str().unwrap(),
    ]));
    let state = "observation.qpos[7:],observation.qvel[6:13],observation.touch";
    let t = json_of(&taxel(&[
        "--json",
        "train",
        "bc",
        "--dataset",
        data.to_str().unwrap(),
        "--out",
        run.to_str().unwrap(),
        "--observation",
        state,
        "--steps",
        "20",
        "--fqe-steps",
        "0",
    ]));
    assert_eq!(t["steps"], 20);
    let policy: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("policy.json")).unwrap()).unwrap();
    let mean: Vec<f64> = policy["observation"]["mean"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    assert_eq!(mean.len(), 7 + 7 + 3);
    let numpy = std::process::Command::new(python())
        .args(["-c", "import numpy as np, sys, json; d = np.load(sys.argv[1]); cat = lambda k: np.concatenate([d[f'ep{e}_{k}'] for e in range(3)]); print(json.dumps(np.concatenate([cat('qpos')[:, 7:].mean(0), cat('qvel')[:, 6:13].mean(0), cat('touch').mean(0)]).tolist()))", log.to_str().unwrap()])
        .output()
        .expect("the test venv (scripts/setup.sh)");
    let want: Vec<f64> = serde_json::from_slice(&numpy.stdout)
        .unwrap_or_else(|_| panic!("{}", String::from_utf8_lossy(&numpy.stderr)));
    for (k, (g, w)) in mean.iter().zip(&want).enumerate() {
        assert!((g - w).abs() <= 1e-4 * w.abs().max(1e-2), "value {k}: {g} vs NumPy's {w}");
    }
    let past = taxel(&[
        "train",
        "bc",
        "--dataset",
        data.to_str().unwrap(),
        "--out",
        dir.path().join("x").to_str().unwrap(),
        "--observation",
        "observation.qpos[7:15]",
        "--steps",
        "5",
    ]);
    let err = String::from_utf8_lossy(&past.stderr);
    assert!(
        !past.status.success()
            && err.contains("observation.qpos[7:15]")
            && err.contains("holds 14 values"),
        "{err}"
    );
}

/// `--seeds` trains one run per seed, each the run a single `--seed` gives (the same metrics,
/// step by step, up to the rounding of the batched kernels where TD3+BC's seeds are stacked), and
/// summarises them: each metric's mean ± sample SD over the seeds.
#[test]
fn seeds_train_the_runs_of_single_seeds_and_their_spread() {
    let dir = tempfile::tempdir().unwrap();
    let (data, runs, single) =
        (dir.path().join("pendulum"), dir.path().join("runs"), dir.path().join("single"));
    let data_s = data.to_str().unwrap();
    json_of(&taxel(&[
        "--json",
        "collect",
        "--env",
        "pendulum",
        "--policy",
        "heuristic",
        "--noise",
        "0.5",
        "--steps",
        "1000",
        "--out",
        data_s,
    ]));
    let train = |learner: &str, steps: &str, fqe: &str, extra: &[&str]| {
        let mut args = vec!["--json", "train", learner, "--dataset", data_s, "--steps", steps];
        args.extend(["--fqe-steps", fqe]);
        args.extend(extra);
        json_of(&taxel(&args))
    };
    let td3bc = |extra: &[&str]| train("td3bc", "60", "20", extra);
    let stacked = dir.path().join("stacked.toml");
    std::fs::write(&stacked, "[td3bc]\nstack_seeds = true\n").unwrap();
    let stacked = ["--config", stacked.to_str().unwrap()];
    let s = td3bc(&[&["--out", runs.to_str().unwrap(), "--seeds", "4,2,9"], &stacked[..]].concat());
    assert_eq!(s["seeds"], serde_json::json!([4, 2, 9]));
    assert_eq!((&s["batched"], &s["at_a_time"]), (&true.into(), &3.into()));
    let one = td3bc(&[&["--out", single.to_str().unwrap(), "--seed", "2"], &stacked[..]].concat());
    let metrics = |run: &std::path::Path| -> Vec<f64> {
        let text = std::fs::read_to_string(run.join("metrics.csv")).unwrap();
        text.lines().skip(1).flat_map(|l| l.split(',').map(|v| v.parse::<f64>().unwrap())).collect()
    };
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-4 * b.abs().max(1.0);
    let (together, alone) = (metrics(&runs.join("seed-2")), metrics(&single));
    assert_eq!(together.len(), alone.len());
    assert!(together.iter().zip(&alone).all(|(a, b)| close(*a, *b)), "{together:?}\n{alone:?}");
    for metric in ["td_error", "initial_value", "action_agreement", "fqe_initial_value"] {
        let (a, b) = (&s["runs"][1]["offline"][metric], &one["offline"][metric]);
        assert!(close(a.as_f64().unwrap(), b.as_f64().unwrap()), "{metric}: {a} vs {b}");
    }

    let td: Vec<f64> =
        (0..3).map(|i| s["runs"][i]["offline"]["td_error"].as_f64().unwrap()).collect();
    let mean = td.iter().sum::<f64>() / 3.0;
    let sd = (td.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / 2.0).sqrt();
    let spread = &s["spread"]["td_error"];
    assert!((spread["mean"].as_f64().unwrap() - mean).abs() < 1e-12, "{spread}");
    assert!((spread["sd"].as_f64().unwrap() - sd).abs() < 1e-12, "{spread}");
    let saved: serde_json::Value =
        serde_json::from_slice(&std::fs::read(runs.join("seeds.json")).unwrap()).unwrap();
    assert_eq!(saved["spread"], s["spread"]);

    // On the CPU, TD3+BC's seeds are not stacked unless the config says so.
    let own = td3bc(&["--out", dir.path().join("own").to_str().unwrap(), "--seeds", "1,2"]);
    assert_eq!(own["batched"], false);

    // Learners without a batched form train their own runs, here one after another (the threads
    // are fixed, at one): exactly the runs.
    let (bc, bc_single) = (dir.path().join("bc"), dir.path().join("bc-single"));
    let bc_run = |extra: &[&str]| train("bc", "30", "0", extra);
    let bc_seeds = bc_run(&["--out", bc.to_str().unwrap(), "--seeds", "1,2"]);
    assert_eq!((&bc_seeds["batched"], &bc_seeds["at_a_time"]), (&false.into(), &1.into()));
    bc_run(&["--out", bc_single.to_str().unwrap(), "--seed", "2"]);
    assert_eq!(metrics(&bc.join("seed-2")), metrics(&bc_single));

    let never = dir.path().join("never");
    let repeated = taxel(&[
        "train",
        "td3bc",
        "--dataset",
        data_s,
        "--out",
        never.to_str().unwrap(),
        "--seeds",
        "1,1",
    ]);
    assert_eq!(repeated.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&repeated.stderr).contains("seed 1 twice"));
    assert!(!never.exists());
}
