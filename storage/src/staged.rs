//! Staged outputs: written under a temporary name beside the target, renamed into place on commit,
//! removed when dropped uncommitted.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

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

/// A name next to `target` that no other output of this process uses. It ends with the target's
/// own name, so writers that pick a format by extension (safetensors) see the right one.
fn temporary_name(target: &Path) -> Result<PathBuf, Error> {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let name = target.file_name().ok_or_else(|| Error::OutputName { path: target.to_owned() })?;
    let parent = target.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    std::fs::create_dir_all(parent).map_err(|e| Error::io(parent, e))?;
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    Ok(parent.join(format!(".taxel-partial-{}-{n}.{}", std::process::id(), name.to_string_lossy())))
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
}
