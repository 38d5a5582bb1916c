//! How `taxel` starts `taxel-lab`, and how `taxel-lab` makes sure it runs with the environment
//! libtorch needs before it loads: where the user fixed more than one thread, OpenMP's idle
//! threads sleeping instead of spinning ([`WAIT_POLICY`]), unless the user chose a policy. Runs
//! whose threads follow the free cores keep OpenMP's default (a brief spin), as they run one
//! thread whenever the cores are shared.

use std::path::PathBuf;
use std::process::Command;

use anyhow::{Context, Result};

/// OpenMP's waiting policy and the value taxel-lab starts with when the threads are fixed above
/// one: idle threads sleep instead of spinning, so that runs sharing the cores do not wait for
/// threads that spin in another (measured: docs/benchmarks.md). libgomp reads it once, when
/// libtorch is loaded.
pub const WAIT_POLICY: (&str, &str) = ("OMP_WAIT_POLICY", "PASSIVE");

/// Runs `taxel-lab`, installed beside this executable, with this process's arguments (`threads`:
/// the command's `--threads`); its exit status is this one's.
pub fn run_lab(threads: Option<usize>) -> Result<()> {
    let lab = lab_path()?;
    let mut command = Command::new(&lab);
    command.args(std::env::args_os().skip(1));
    if needs_wait_policy(threads) {
        command.env(WAIT_POLICY.0, WAIT_POLICY.1);
    }
    exec(command).with_context(|| format!("starting {}", lab.display()))
}

/// For `taxel-lab` itself: run directly with threads fixed above one (`threads`: the command's
/// `--threads`) and no waiting policy, it starts itself again with one, as libgomp read the
/// environment when libtorch loaded, before `main`. Returns when no policy is needed or it is set
/// (or when starting again failed; the run goes on with OpenMP's default).
pub fn ensure_wait_policy(threads: Option<usize>) {
    if !needs_wait_policy(threads) {
        return;
    }
    let Ok(exe) = std::env::current_exe() else { return };
    let mut command = Command::new(exe);
    command.args(std::env::args_os().skip(1)).env(WAIT_POLICY.0, WAIT_POLICY.1);
    if let Err(e) = exec(command) {
        eprintln!("warning: could not restart with {}={}: {e}", WAIT_POLICY.0, WAIT_POLICY.1);
    }
}

/// Whether the user left the policy open and fixed more than one thread, with `--threads`
/// (`threads`) or `OMP_NUM_THREADS`.
fn needs_wait_policy(threads: Option<usize>) -> bool {
    // Read here, not through taxel_torch::threads: any item of taxel-torch would make `taxel`
    // itself link libtorch.
    let from_env = || std::env::var("OMP_NUM_THREADS").ok()?.trim().parse::<usize>().ok();
    std::env::var_os(WAIT_POLICY.0).is_none() && threads.or_else(from_env).is_some_and(|n| n > 1)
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
