//! How `taxel` starts `taxel-lab`, and how `taxel-lab` makes sure it runs with the environment
//! libtorch needs before it loads: OpenMP's idle threads sleeping instead of spinning
//! ([`WAIT_POLICY`]), unless the user chose a policy.

use std::path::PathBuf;
use std::process::Command;

use anyhow::{Context, Result};

/// OpenMP's waiting policy and the value taxel-lab starts with: idle threads sleep instead of
/// spinning, so that runs sharing the cores do not wait for threads that spin in another
/// (measured: docs/benchmarks.md). libgomp reads it once, when libtorch is loaded.
pub const WAIT_POLICY: (&str, &str) = ("OMP_WAIT_POLICY", "PASSIVE");

/// Runs `taxel-lab`, installed beside this executable, with this process's arguments; its exit
/// status is this one's.
pub fn run_lab() -> Result<()> {
    let lab = lab_path()?;
    let mut command = Command::new(&lab);
    command.args(std::env::args_os().skip(1));
    with_wait_policy(&mut command);
    exec(command).with_context(|| format!("starting {}", lab.display()))
}

/// For `taxel-lab` itself: run directly, without a waiting policy, it starts itself again with
/// one, as libgomp read the environment when libtorch loaded, before `main`. Returns when the
/// policy is set (or when starting again failed; the run goes on with OpenMP's default).
pub fn ensure_wait_policy() {
    if std::env::var_os(WAIT_POLICY.0).is_some() {
        return;
    }
    let Ok(exe) = std::env::current_exe() else { return };
    let mut command = Command::new(exe);
    command.args(std::env::args_os().skip(1));
    with_wait_policy(&mut command);
    if let Err(e) = exec(command) {
        eprintln!("warning: could not restart with {}={}: {e}", WAIT_POLICY.0, WAIT_POLICY.1);
    }
}

fn with_wait_policy(command: &mut Command) {
    if std::env::var_os(WAIT_POLICY.0).is_none() {
        command.env(WAIT_POLICY.0, WAIT_POLICY.1);
    }
}

/// Replaces this process with `command` (signals, the terminal and the exit status become the
/// command's own); elsewhere than on Unix, runs it and exits with its status.
fn exec(mut command: Command) -> std::io::Result<()> {
    #[cfg(unix)]
    {
        use std::os::unix::process::CommandExt;
        Err(command.exec())
    }
    #[cfg(not(unix))]
    {
        let status = command.status()?;
        std::process::exit(status.code().unwrap_or(1))
    }
}

fn lab_path() -> Result<PathBuf> {
    let exe = std::env::current_exe().context("finding the taxel executable")?;
    let lab = exe.with_file_name(format!("taxel-lab{}", std::env::consts::EXE_SUFFIX));
    anyhow::ensure!(
        lab.is_file(),
        "{} is missing: the learner and simulator commands run in taxel-lab, which is built and \
         installed with taxel (cargo build builds both)",
        lab.display()
    );
    Ok(lab)
}
