//! libtorch's threads as the lab commands choose them: `--threads` reaches libtorch, zero is
//! refused, more than the usable cores is lowered with a warning, without a number the threads
//! follow the free cores (a run's summary says so and their mean), and OpenMP's threads wait
//! passively however taxel-lab is started when more than one thread is fixed, unless the user
//! chose a policy.

use std::process::{Command, Output};

fn run(exe: &str, args: &[&str], wait_policy: Option<&str>) -> Output {
    let mut command = Command::new(exe);
    command.arg("--json").args(args).env_remove("OMP_NUM_THREADS");
    match wait_policy {
        Some(p) => command.env("OMP_WAIT_POLICY", p),
        None => command.env_remove("OMP_WAIT_POLICY"),
    };
    command.output().expect("the binary runs")
}

fn doctor(exe: &str, args: &[&str], wait_policy: Option<&str>) -> Output {
    run(exe, &[&["doctor"], args].concat(), wait_policy)
}

fn report(out: &Output) -> serde_json::Value {
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).unwrap()
}

const TAXEL: &str = env!("CARGO_BIN_EXE_taxel");
const LAB: &str = env!("CARGO_BIN_EXE_taxel-lab");

#[test]
fn threads_reach_libtorch_and_never_exceed_the_usable_cores() {
    let one = report(&doctor(TAXEL, &["--threads", "1"], None));
    assert_eq!(one["threads"], 1);
    assert_eq!(one["follows_free_cores"], false);
    let usable = one["usable_cores"].as_u64().unwrap();
    assert!(usable >= 1);
    let default = report(&doctor(TAXEL, &[], None));
    assert_eq!(default["follows_free_cores"], true);
    let threads = default["threads"].as_u64().unwrap();
    assert!((1..=usable).contains(&threads), "{threads} threads of {usable} cores");

    let many = doctor(TAXEL, &["--threads", "100000"], None);
    assert_eq!(report(&many)["threads"], usable);
    let stderr = String::from_utf8_lossy(&many.stderr);
    assert!(stderr.contains("100000 threads asked for"), "{stderr}");

    let zero = doctor(TAXEL, &["--threads", "0"], None);
    assert_eq!(zero.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&zero.stderr).contains("--threads 0"));
}

#[test]
fn fixed_threads_wait_passively_however_taxel_lab_starts() {
    for exe in [TAXEL, LAB] {
        // Run directly, taxel-lab starts itself again with the policy set.
        assert_eq!(report(&doctor(exe, &["--threads", "2"], None))["wait_policy"], "PASSIVE");
        assert_eq!(
            report(&doctor(exe, &["--threads", "2"], Some("ACTIVE")))["wait_policy"],
            "ACTIVE"
        );
        // One thread never waits for another; the followed ones run one while the cores are
        // shared, and spin briefly (OpenMP's default) while the run has them.
        assert_eq!(
            report(&doctor(exe, &["--threads", "1"], None))["wait_policy"],
            serde_json::Value::Null
        );
        assert_eq!(report(&doctor(exe, &[], None))["wait_policy"], serde_json::Value::Null);
    }
}

/// A small CartPole dataset in `dir`, and the cores this process may use.
fn cartpole(dir: &std::path::Path) -> (std::path::PathBuf, u64) {
    let data = dir.join("cartpole");
    let collect = ["collect", "--env", "cartpole", "--policy", "heuristic", "--steps", "500"];
    report(&run(TAXEL, &[&collect[..], &["--out", data.to_str().unwrap()]].concat(), None));
    let usable = report(&doctor(TAXEL, &["--threads", "1"], None))["usable_cores"].as_u64();
    (data, usable.unwrap())
}

#[test]
fn a_run_records_whether_its_threads_followed_the_free_cores() {
    let dir = tempfile::tempdir().unwrap();
    let (data, usable) = cartpole(dir.path());
    let data_s = data.to_str().unwrap();
    let train = |name: &str, extra: &[&str]| {
        let out = dir.path().join(name);
        let args = ["train", "bc", "--dataset", data_s, "--steps", "300", "--fqe-steps", "0"];
        let summary = report(&run(
            TAXEL,
            &[&args[..], &["--out", out.to_str().unwrap()], extra].concat(),
            None,
        ));
        (summary, std::fs::read_to_string(out.join("config.toml")).unwrap())
    };

    let (followed, config) = train("followed", &[]);
    assert_eq!(followed["follows_free_cores"], true);
    assert_eq!(followed["threads"], usable, "the most it may use");
    let mean = followed["mean_threads"].as_f64().unwrap();
    assert!((1.0..=usable as f64).contains(&mean), "{mean} threads on average");
    assert!(!config.lines().any(|l| l.starts_with("threads")), "no fixed number saved:\n{config}");

    let (fixed, config) = train("fixed", &["--threads", "1"]);
    assert_eq!(fixed["follows_free_cores"], false);
    assert_eq!(fixed["mean_threads"], 1.0);
    assert!(config.lines().any(|l| l == "threads = 1"), "{config}");
}

#[test]
fn seeds_without_a_stacked_form_train_side_by_side_as_their_single_runs() {
    let dir = tempfile::tempdir().unwrap();
    let (data, usable) = cartpole(dir.path());
    let data_s = data.to_str().unwrap();
    let train = |out: &std::path::Path, extra: &[&str]| {
        let args = ["train", "dqn", "--dataset", data_s, "--steps", "200", "--fqe-steps", "0"];
        report(&run(TAXEL, &[&args[..], &["--out", out.to_str().unwrap()], extra].concat(), None))
    };
    let seeds = dir.path().join("seeds");
    let s = train(&seeds, &["--seeds", "3,5,8"]);
    assert_eq!(s["batched"], false);
    assert_eq!(s["at_a_time"], usable.min(3), "one seed per usable core");
    // The gradient steps' time: at least the longest run's, at most all of them in turn.
    let each: Vec<f64> =
        (0..3).map(|i| s["runs"][i]["training_seconds"].as_f64().unwrap()).collect();
    let seconds = s["training_seconds"].as_f64().unwrap();
    let longest = each.iter().copied().fold(0.0, f64::max);
    assert!(longest <= seconds && seconds <= each.iter().sum::<f64>(), "{seconds} of {each:?}");
    let rate = s["steps_per_second"].as_f64().unwrap();
    assert!((rate - 600.0 / seconds).abs() < 1e-9 * rate, "{rate} steps/s");
    // Each seed ran with one libtorch thread, so it is exactly the single run with that seed on
    // one thread, however the seeds' threads interleaved.
    for seed in ["3", "5", "8"] {
        let single = dir.path().join(format!("single-{seed}"));
        let alone = train(&single, &["--seed", seed, "--threads", "1"]);
        let side = seeds.join(format!("seed-{seed}"));
        let csv = |run: &std::path::Path| std::fs::read_to_string(run.join("metrics.csv")).unwrap();
        assert_eq!(csv(&side), csv(&single), "seed {seed}'s metrics.csv");
        let summary: serde_json::Value =
            serde_json::from_slice(&std::fs::read(side.join("summary.json")).unwrap()).unwrap();
        assert_eq!(summary["offline"], alone["offline"], "seed {seed}'s offline evaluation");
        assert_eq!(summary["threads"], 1);
    }
}
