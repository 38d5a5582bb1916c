//! Staged outputs: written under a temporary name beside the target, renamed into place on commit,
//! removed when dropped uncommitted.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;

use crate::Error;

/// What to do when the target exists already.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Existing {
    /// An error (datasets, topic tables: the user chose `--out`).
    Refuse,
    /// Replaced at commit (checkpoints, a run's own files).
    Replace,
}

/// A file or directory being written under a temporary name.
#[derive(Debug)]
pub struct Staged {
    target: PathBuf,
    tmp: PathBuf,
    existing: Existing,
    committed: bool,
}

/// A name next to `target` that no other output uses: `.taxel-partial-PID-START-N@HOST.NAME`,
/// where PID, its start time and HOST say which process owns it, so that a later run can remove
/// what a killed one left ([`sweep_abandoned`]). It ends with the target's own name, so writers
/// that pick a format by extension (safetensors) see the right one.
fn temporary_name(target: &Path) -> Result<PathBuf, Error> {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let name = target.file_name().ok_or_else(|| Error::OutputName { path: target.to_owned() })?;
    let parent = target.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    std::fs::create_dir_all(parent).map_err(|e| Error::io(parent, e))?;
    sweep_once(parent);
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    let me = owner::current();
    Ok(parent.join(format!(
        "{PARTIAL}{}-{}-{n}@{}.{}",
        me.pid,
        me.start,
        me.host,
        name.to_string_lossy()
    )))
}

const PARTIAL: &str = ".taxel-partial-";

/// Sweeps each parent folder once per process: writers that stage many files into one folder
/// would otherwise list it once per file.
fn sweep_once(parent: &Path) {
    static SWEPT: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());
    let key = parent.canonicalize().unwrap_or_else(|_| parent.to_owned());
    let mut swept = SWEPT.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
    if !swept.contains(&key) {
        sweep_abandoned(parent);
        swept.push(key);
    }
}

/// Removes the partial outputs in `parent` whose writer, a process of this host, is gone (killed
/// before its cleanup could run), and returns how many it removed. Partial outputs of live
/// processes, of other hosts (a shared file system) and of unknown form are left alone.
pub fn sweep_abandoned(parent: &Path) -> usize {
    let Ok(entries) = std::fs::read_dir(parent) else { return 0 };
    let me = owner::current();
    let mut removed = 0;
    for entry in entries.flatten() {
        let name = entry.file_name();
        let Some(rest) = name.to_str().and_then(|n| n.strip_prefix(PARTIAL)) else { continue };
        let Some((pid, start, host_and_name)) = owner::parse(rest) else { continue };
        if !host_and_name.starts_with(&format!("{}.", me.host)) || owner::alive(pid, start) {
            continue;
        }
        let path = entry.path();
        let gone = if entry.file_type().is_ok_and(|t| t.is_dir()) {
            std::fs::remove_dir_all(&path)
        } else {
            std::fs::remove_file(&path)
        };
        removed += usize::from(gone.is_ok());
    }
    removed
}

/// Which process wrote a partial output. The start time (clock ticks since boot, from
/// `/proc/PID/stat`) tells a reused PID from the writer itself.
mod owner {
    use std::sync::OnceLock;

    pub(super) struct Owner {
        pub pid: u32,
        pub start: u64,
        pub host: String,
    }

    pub(super) fn current() -> &'static Owner {
        static ME: OnceLock<Owner> = OnceLock::new();
        ME.get_or_init(|| {
            let pid = std::process::id();
            let host = std::fs::read_to_string("/proc/sys/kernel/hostname")
                .unwrap_or_default()
                .trim()
                .chars()
                .filter(|c| c.is_ascii_alphanumeric() || *c == '-')
                .collect::<String>();
            let host = if host.is_empty() { "localhost".to_owned() } else { host };
            Owner { pid, start: start_time(pid).unwrap_or(0), host }
        })
    }

    /// `PID-START-N@REST` into its PID, start time and REST.
    pub(super) fn parse(rest: &str) -> Option<(u32, u64, &str)> {
        let (pid, rest) = rest.split_once('-')?;
        let (start, rest) = rest.split_once('-')?;
        let (n, rest) = rest.split_once('@')?;
        n.parse::<u64>().ok()?;
        Some((pid.parse().ok()?, start.parse().ok()?, rest))
    }

    /// Whether the process that wrote with `pid` and `start` still runs. Where the start time
    /// cannot be read (no `/proc`), every writer counts as alive and nothing is removed.
    pub(super) fn alive(pid: u32, start: u64) -> bool {
        if current().start == 0 {
            return true;
        }
        start_time(pid) == Some(start)
    }

    fn start_time(pid: u32) -> Option<u64> {
        let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
        // The command name (field 2) may hold spaces and parentheses: count from the last ')'.
        let after_name = &stat[stat.rfind(')')? + 1..];
        after_name.split_whitespace().nth(19)?.parse().ok()
    }
}

impl Staged {
    /// An empty directory at [`Staged::path`] that becomes `target` on commit.
    pub fn dir(target: &Path, existing: Existing) -> Result<Self, Error> {
        let staged = Self::new(target, existing)?;
        std::fs::create_dir_all(&staged.tmp).map_err(|e| Error::io(&staged.tmp, e))?;
        Ok(staged)
    }

    /// A file to create at [`Staged::path`] that becomes `target` on commit.
    pub fn file(target: &Path, existing: Existing) -> Result<Self, Error> {
        Self::new(target, existing)
    }

    fn new(target: &Path, existing: Existing) -> Result<Self, Error> {
        if existing == Existing::Refuse && target.exists() {
            return Err(Error::OutputExists { path: target.to_owned() });
        }
        Ok(Self {
            target: target.to_owned(),
            tmp: temporary_name(target)?,
            existing,
            committed: false,
        })
    }

    /// Where to write.
    pub fn path(&self) -> &Path {
        &self.tmp
    }

    pub fn target(&self) -> &Path {
        &self.target
    }

    /// Renames the output into place.
    pub fn commit(mut self) -> Result<PathBuf, Error> {
        if self.target.exists() {
            match self.existing {
                Existing::Refuse => return Err(Error::OutputExists { path: self.target.clone() }),
                Existing::Replace if self.target.is_dir() && !self.target.is_symlink() => {
                    std::fs::remove_dir_all(&self.target).map_err(|e| Error::io(&self.target, e))?
                }
                Existing::Replace => {}
            }
        }
        std::fs::rename(&self.tmp, &self.target).map_err(|e| Error::io(&self.target, e))?;
        self.committed = true;
        Ok(self.target.clone())
    }
}

impl Drop for Staged {
    fn drop(&mut self) {
        if !self.committed {
            let _ = if self.tmp.is_dir() {
                std::fs::remove_dir_all(&self.tmp)
            } else {
                std::fs::remove_file(&self.tmp)
            };
        }
    }
}

/// Writes `bytes` to `path` through a staged file, replacing what was there.
pub fn write_file(path: &Path, bytes: &[u8]) -> Result<(), Error> {
    let staged = Staged::file(path, Existing::Replace)?;
    std::fs::write(staged.path(), bytes).map_err(|e| Error::io(staged.path(), e))?;
    staged.commit().map(|_| ())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn outputs_appear_only_when_committed() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("out");
        let staged = Staged::dir(&target, Existing::Refuse).unwrap();
        std::fs::write(staged.path().join("a"), "1").unwrap();
        assert!(!target.exists());
        drop(staged);
        assert_eq!(
            std::fs::read_dir(dir.path()).unwrap().count(),
            0,
            "an abandoned output leaves nothing"
        );

        let staged = Staged::dir(&target, Existing::Refuse).unwrap();
        std::fs::write(staged.path().join("a"), "1").unwrap();
        staged.commit().unwrap();
        assert_eq!(std::fs::read_to_string(target.join("a")).unwrap(), "1");
        assert!(matches!(Staged::dir(&target, Existing::Refuse), Err(Error::OutputExists { .. })));

        let again = Staged::dir(&target, Existing::Replace).unwrap();
        std::fs::write(again.path().join("b"), "2").unwrap();
        again.commit().unwrap();
        assert!(
            !target.join("a").exists() && target.join("b").exists(),
            "a replaced directory holds only the new files"
        );

        let file = dir.path().join("f.json");
        write_file(&file, b"x").unwrap();
        write_file(&file, b"y").unwrap();
        assert_eq!(std::fs::read_to_string(&file).unwrap(), "y");
        assert_eq!(
            std::fs::read_dir(dir.path()).unwrap().count(),
            2,
            "no temporary names are left"
        );
        assert!(matches!(
            Staged::file(Path::new("/"), Existing::Replace),
            Err(Error::OutputName { .. })
        ));
    }

    #[test]
    fn a_later_run_removes_what_killed_runs_left() {
        let dir = tempfile::tempdir().unwrap();
        let me = owner::current();
        let mut child = std::process::Command::new("true").spawn().unwrap();
        child.wait().unwrap();
        let dead = child.id();
        let partial = |pid: u32, start: u64, host: &str| {
            let path = dir.path().join(format!("{PARTIAL}{pid}-{start}-0@{host}.tables"));
            std::fs::create_dir_all(path.join("topic")).unwrap();
            path
        };
        let killed = partial(dead, 1, &me.host);
        let reused_pid = partial(me.pid, me.start + 1, &me.host);
        let running = partial(me.pid, me.start, &me.host);
        let other_host = partial(dead, 1, &format!("{}-elsewhere", me.host));
        let unknown = dir.path().join(format!("{PARTIAL}{dead}-7.tables"));
        std::fs::write(&unknown, "an older form").unwrap();

        let staged = Staged::dir(&dir.path().join("tables"), Existing::Refuse).unwrap();
        assert!(!killed.exists() && !reused_pid.exists(), "the dead writers' folders are removed");
        assert!(running.exists(), "a live writer's folder is kept");
        assert!(other_host.exists(), "another host's writer cannot be checked from here");
        assert!(unknown.exists());
        assert!(staged.path().exists());
        assert_eq!(sweep_abandoned(dir.path()), 0, "the sweep removed all it could");
    }
}
