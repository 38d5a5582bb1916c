//! libtorch's threads as the lab commands choose them: `--threads` reaches libtorch, zero is
//! refused, more than the usable cores is lowered with a warning, and OpenMP's threads wait
//! passively however taxel-lab is started, unless the user chose a policy.

use std::process::{Command, Output};

fn doctor(exe: &str, args: &[&str], wait_policy: Option<&str>) -> Output {
    let mut command = Command::new(exe);
    command.args(["--json", "doctor"]).args(args).env_remove("OMP_NUM_THREADS");
    match wait_policy {
        Some(p) => command.env("OMP_WAIT_POLICY", p),
        None => command.env_remove("OMP_WAIT_POLICY"),
    };
    command.output().expect("the binary runs")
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
    let usable = one["usable_cores"].as_u64().unwrap();
    assert!(usable >= 1);
    let default = report(&doctor(TAXEL, &[], None));
    assert_eq!(default["threads"], usable, "the default is every usable core");

    let many = doctor(TAXEL, &["--threads", "100000"], None);
    assert_eq!(report(&many)["threads"], usable);
    let stderr = String::from_utf8_lossy(&many.stderr);
    assert!(stderr.contains("100000 threads asked for"), "{stderr}");

    let zero = doctor(TAXEL, &["--threads", "0"], None);
    assert_eq!(zero.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&zero.stderr).contains("--threads 0"));
}

#[test]
fn openmp_waits_passively_however_taxel_lab_starts() {
    assert_eq!(report(&doctor(TAXEL, &[], None))["wait_policy"], "PASSIVE");
    // Run directly, taxel-lab starts itself again with the policy set.
    assert_eq!(report(&doctor(LAB, &[], None))["wait_policy"], "PASSIVE");
    for exe in [TAXEL, LAB] {
        assert_eq!(report(&doctor(exe, &[], Some("ACTIVE")))["wait_policy"], "ACTIVE");
    }
}
