//! The command line's two binaries: `taxel` links neither libtorch, MuJoCo nor HDF5, so the data
//! commands start without them, and the commands that need them reach `taxel-lab` through it.

use std::process::Command;

/// Whether the executable's dynamic section (or anything else in it) names `library`.
fn names(exe: &str, library: &str) -> bool {
    let bytes = std::fs::read(exe).unwrap();
    bytes.windows(library.len()).any(|w| w == library.as_bytes())
}

#[test]
fn taxel_links_neither_libtorch_mujoco_nor_hdf5() {
    let taxel = env!("CARGO_BIN_EXE_taxel");
    let lab = env!("CARGO_BIN_EXE_taxel-lab");
    for library in ["libtorch_cpu.so", "libc10.so", "libmujoco.so", "libhdf5"] {
        assert!(names(lab, library), "taxel-lab should need {library}: the check sees nothing");
        assert!(!names(taxel, library), "taxel needs {library}");
    }
}

#[test]
fn lab_commands_run_through_taxel() {
    let out =
        Command::new(env!("CARGO_BIN_EXE_taxel")).args(["--json", "doctor"]).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(report.is_object(), "{report}");

    let help = Command::new(env!("CARGO_BIN_EXE_taxel")).arg("--help").output().unwrap();
    let help = String::from_utf8(help.stdout).unwrap();
    for command in ["ingest", "train", "affordance", "sim", "demo"] {
        assert!(help.contains(&format!("\n  {command} ")), "--help lists {command}:\n{help}");
    }
}

#[test]
fn a_missing_taxel_lab_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let alone = dir.path().join("taxel");
    std::fs::copy(env!("CARGO_BIN_EXE_taxel"), &alone).unwrap();
    let out = Command::new(&alone).args(["train", "bc", "--out", "run"]).output().unwrap();
    assert_eq!(out.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("taxel-lab is missing"), "{stderr}");
    // The data commands need nothing beside it.
    let version = Command::new(&alone).arg("--version").output().unwrap();
    assert!(version.status.success());
}
