//! Start-up cost of the two binaries (numbers, not assertions): wall time and peak resident
//! memory of `taxel --version`, of `taxel-lab --version` (which links libtorch and MuJoCo, as the
//! one binary did before the split), and of an ingest of a 1 MB recording, each the median of
//! several runs.
//!
//!   cargo bench -p taxel --bench startup

use std::path::Path;
use std::process::Command;
use std::time::Instant;

const RUNS: usize = 15;

/// Wall seconds and peak RSS (MiB) of one run of `command`, waited for with wait4 so that the
/// memory is this child's alone.
#[allow(clippy::zombie_processes)] // wait4 reaps it
fn measure(command: &mut Command) -> (f64, f64) {
    let start = Instant::now();
    let child = command.spawn().expect("the binary starts");
    let mut status = 0;
    // SAFETY: rusage is plain data that wait4 fills; the pid is our own child's.
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    let pid = unsafe { libc::wait4(child.id() as libc::pid_t, &mut status, 0, &mut usage) };
    let seconds = start.elapsed().as_secs_f64();
    assert!(pid > 0 && libc::WIFEXITED(status) && libc::WEXITSTATUS(status) == 0, "{command:?}");
    (seconds, usage.ru_maxrss as f64 / 1024.0)
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn report(what: &str, mut make: impl FnMut() -> Command) {
    let (mut times, mut rss) = (Vec::new(), Vec::new());
    measure(&mut make()); // the page cache warm
    for _ in 0..RUNS {
        let (t, m) = measure(&mut make());
        times.push(t);
        rss.push(m);
    }
    println!(
        "{what:<48} {:>7.1} ms  {:>6.1} MiB peak (median of {RUNS})",
        1e3 * median(times),
        median(rss)
    );
}

fn main() {
    let taxel = env!("CARGO_BIN_EXE_taxel");
    let lab = env!("CARGO_BIN_EXE_taxel-lab");
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let recording = root.join("tests/fixtures/ros1/push_uncompressed.bag");
    let mib =
        std::fs::metadata(&recording).expect("the bundled bag").len() as f64 / (1 << 20) as f64;
    let scratch = tempfile::tempdir().expect("a scratch folder");
    report("taxel --version", || {
        let mut c = Command::new(taxel);
        c.arg("--version").stdout(std::process::Stdio::null());
        c
    });
    report("taxel-lab --version (libtorch, MuJoCo)", || {
        let mut c = Command::new(lab);
        c.arg("--version").stdout(std::process::Stdio::null());
        c
    });
    let mut n = 0;
    for (name, exe) in [("taxel", taxel), ("taxel-lab", lab)] {
        report(&format!("{name} ingest of a {mib:.1} MiB ROS1 bag, one job"), || {
            n += 1;
            let mut c = Command::new(exe);
            c.args(["--quiet", "ingest"])
                .arg(&recording)
                .arg("--out")
                .arg(scratch.path().join(format!("t{n}")))
                .args(["--jobs", "1"])
                .stdout(std::process::Stdio::null());
            c
        });
    }
}
