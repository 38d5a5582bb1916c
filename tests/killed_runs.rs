//! End-to-end: `taxel ingest`, `build` and `merge` killed (SIGKILL, no chance to clean up) at
//! moments spread over a whole run leave their `--out` absent or whole, and the next run into the
//! same folder removes the partial folders the killed ones left and succeeds.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use taxel_test_support::{fixtures, root};

/// Every file below `dir` with its size, by relative path; JSON files by name only (a report may
/// say how long its run took).
fn listing(dir: &Path) -> BTreeMap<PathBuf, Option<u64>> {
    let mut files = BTreeMap::new();
    let mut stack = vec![dir.to_owned()];
    while let Some(d) = stack.pop() {
        for entry in std::fs::read_dir(&d).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                stack.push(path);
            } else {
                let size = path.metadata().unwrap().len();
                let json = path.extension().is_some_and(|e| e == "json");
                files.insert(path.strip_prefix(dir).unwrap().to_owned(), (!json).then_some(size));
            }
        }
    }
    files
}

fn partials(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|name| name.starts_with(".taxel-partial-"))
        .collect()
}

/// Runs `taxel ARGS --out OUT` with the temporary directory `tmp`, killed after `after` when
/// given; returns how long it ran.
fn run(args: &[&str], out: &Path, tmp: &Path, after: Option<Duration>) -> Duration {
    let mut child = Command::new(env!("CARGO_BIN_EXE_taxel"))
        .args(args)
        .arg("--out")
        .arg(out)
        .env("TMPDIR", tmp)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("taxel runs");
    let start = Instant::now();
    match after {
        Some(after) => {
            std::thread::sleep(after);
            let _ = child.kill();
            child.wait().unwrap();
        }
        None => {
            let done = child.wait_with_output().unwrap();
            assert!(done.status.success(), "{}", String::from_utf8_lossy(&done.stderr));
        }
    }
    start.elapsed()
}

/// Kills `taxel ARGS` at twelve moments from its start to a little past its end (as long as an
/// unkilled run takes here), checks each output, then reruns into the same folder.
fn killed_at_every_moment(args: &[&str]) {
    let dir = tempfile::tempdir().unwrap();
    let (parent, tmp) = (dir.path().join("outputs"), dir.path().join("tmp"));
    std::fs::create_dir_all(&tmp).unwrap();
    std::fs::create_dir_all(&parent).unwrap();
    let whole = dir.path().join("whole");
    let took = run(args, &whole, &tmp, None);
    let reference = listing(&whole);

    let mut left_partial = 0;
    for i in 0..12u32 {
        let out = parent.join(format!("killed-{i}"));
        run(args, &out, &tmp, Some(took * i / 10));
        if out.exists() {
            assert_eq!(listing(&out), reference, "{args:?} killed at {i}/10 of a run");
        }
        left_partial += partials(&parent).len() + partials(&tmp).len();
    }
    assert!(left_partial > 0, "{args:?}: no kill landed while an output was being written");

    let after = parent.join("after");
    run(args, &after, &tmp, None);
    assert_eq!(listing(&after), reference);
    assert_eq!(partials(&parent), Vec::<String>::new(), "{args:?} left partial outputs");
    assert_eq!(partials(&tmp), Vec::<String>::new(), "{args:?} left scratch folders");
}

fn s(p: &Path) -> String {
    p.to_str().unwrap().to_owned()
}

#[test]
fn killed_ingests_leave_nothing_behind() {
    let rec = s(&fixtures().join("ros1/push_uncompressed.bag"));
    killed_at_every_moment(&["ingest", "--jobs", "1", &rec]);
}

#[test]
fn killed_builds_leave_nothing_behind() {
    let (spec, rec) =
        (s(&root().join("examples/push_build.toml")), s(&fixtures().join("mcap/ros2_lz4.mcap")));
    killed_at_every_moment(&["build", "--spec", &spec, &rec]);
}

#[test]
fn killed_merges_leave_nothing_behind() {
    let pushes = s(&fixtures().join("lerobot/tactile_push"));
    killed_at_every_moment(&[
        "merge",
        "--tag",
        &format!("a={pushes}"),
        "--tag",
        &format!("b={pushes}"),
    ]);
}
